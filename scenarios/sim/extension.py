"""What a chapter plugs into the closed loop without the engine knowing it: a :class:`LoopExtension`.

The engine (:class:`chase.scenarios.sim.engine.ClosedLoop`) calls every extension it was given
at five fixed points of each sample, in the order the extensions were given:

1. :meth:`~LoopExtension.sample` on reaching sample ``k`` (also ``k = 0``), on the agents' true
   states; it may take targets out of the event monitor's active set, append events, or end the
   run by returning a termination (the chapter 7 mission);
2. at a control update, :meth:`~LoopExtension.opponents_seen` narrows the targets the pursuers
   see (the mission's tracked target);
3. after every pursuer's driver, :meth:`~LoopExtension.commands` may change the commands the
   UAVs fly (the chapter 6 team's safety filter and radio);
4. after a UAV's plant step, :meth:`~LoopExtension.after_uav_step` may move it (the wind's
   drift, thesis 5.7.3); a target out of the run is moved only by
   :meth:`~LoopExtension.inactive_target_step` (a neutralised target falls);
5. at the end, :meth:`~LoopExtension.log` returns what the extension recorded, an object with
   ``arrays() -> dict[str, numpy.ndarray]`` and ``units() -> dict[str, str]`` (the SI unit of each
   array, ``"1"`` when dimensionless); the result keeps it under :attr:`LoopExtension.key`
   (``ClosedLoopResult.extensions``) and ``log.npz`` gains its arrays.

Every hook has a do-nothing default, so an extension overrides only what it needs.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from chase.scenarios.sim.agents import Agent
from chase.scenarios.sim.events import EventMonitor


class LoopExtension:
    """A loop-wide layer of one closed loop (see the module docstring); subclass and override hooks."""

    key: str = ""
    """Name of the extension's log in ``ClosedLoopResult.extensions`` (unique within a loop)."""

    def sample(self, k: int, t: float, uavs: list[Agent], targets: list[Agent], monitor: EventMonitor) -> str | None:
        """Sample ``k`` (time ``t``, s) has been reached; return a termination to end the run, else ``None``."""
        return None

    def opponents_seen(self, active: np.ndarray) -> np.ndarray:
        """The ``(Nq,)`` mask of targets the pursuers decide on, given those still ``active``."""
        return active

    def commands(self, k: int, t: float, uav_pos: np.ndarray, uav_vel: np.ndarray, target_pos: np.ndarray,
                 target_vel: np.ndarray, active: np.ndarray, u: np.ndarray, decisions: list[Any]) -> np.ndarray:
        """The ``(Nu, 3)`` commands flown at update ``k``, given the drivers' ``u`` and ``decisions``.

        ``target_pos``, ``target_vel`` are the targets as sensed and ``active`` the mask the
        pursuers saw.
        """
        return u

    def after_uav_step(self, k: int, agent: Agent, dt: float) -> None:
        """UAV ``agent`` has made plant step ``k`` of ``dt`` s."""

    def inactive_target_step(self, j: int, agent: Agent, dt: float) -> None:
        """Target ``j``, out of the run, over one plant step of ``dt`` s (it does not steer)."""

    def log(self, n_samples: int, control_update: np.ndarray) -> Any:
        """What the extension recorded over the run's first ``n_samples`` samples (``None``: nothing)."""
        return None
