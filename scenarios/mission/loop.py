"""The chapter 7 mission inside the closed loop (thesis 7.2, 7.6).

:class:`MissionSupervisor` is the closed loop's
:class:`~chase.scenarios.sim.extension.LoopExtension` when a scenario has a ``[mission]`` table. It steps a
:class:`chase.scenarios.mission.Mission` at every plant sample (so the 5 s dwell, the
2 m capture and the projectile are resolved at ``dt_sim``, not at the slower
control rate), and keeps the engine's own bookkeeping in step with it:

- the pursuer sees only the tracked target (:attr:`tracked_mask`), so its
  controller chases the target the decision score (7.5)-(7.6) chose;
- a target that leaves the mission is taken out of the event monitor's
  ``active`` set, with a ``neutralised`` (and, for the 2 m rule, ``capture``) or
  ``reached_facility`` event, so it stops sensing and steering;
- a neutralised target then falls (:func:`chase.scenarios.mission.ballistic_fall`)
  to the facility's ground height and stays there (thesis 7.7); an intruder
  that reached the facility stays where it is;
- the run ends when no target is left (termination ``"mission_complete"``).

What the mission decided is logged per sample in a :class:`MissionLog`: the
tracked target, the projectile's position, which targets are neutralised, and
the mission's event log with the scores at every selection.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chase.scenarios.mission import Mission, MissionEvent, MissionParams, ballistic_fall
from chase.scenarios.mission.events import LAUNCH, NEUTRALISED, REACHED_FACILITY
from chase.scenarios.sim.agents import Agent
from chase.scenarios.sim.events import Event, EventMonitor
from chase.scenarios.sim.extension import LoopExtension

COMPLETE = "mission_complete"
"""The termination of a run whose mission has no target left."""


@dataclass(frozen=True)
class MissionLog:
    """What the mission decided, per sample ``k`` of the run (``T`` samples, ``Nq`` targets).

    Attributes
    ----------
    tracked : (T,) int
        Target tracked on ``[t_k, t_{k+1})``, ``-1`` for none.
    neutralised : (T, Nq) bool
        Whether each target is neutralised at sample ``k``.
    projectile_pos : (T, 3)
        Position of the projectile in flight, m; NaN when none flies.
    shot : (T,) int
        Which launch (0, 1, ... in launch order) is in flight at sample ``k``, ``-1`` for none.
    events : tuple of MissionEvent
        The mission's log in order, the decision scores at each ``select``.
    facility : 3 floats
        The protected facility, m.
    """

    tracked: np.ndarray
    neutralised: np.ndarray
    projectile_pos: np.ndarray
    shot: np.ndarray
    events: tuple[MissionEvent, ...]
    facility: tuple[float, float, float]

    def arrays(self) -> dict[str, np.ndarray]:
        """Plain arrays for ``log.npz``: the per-sample log and the events column by column.

        ``mission_event_scores`` is ``(n_events, Nq)``, NaN on rows that are not a ``select``.
        """
        n_q = self.neutralised.shape[1]
        scores = np.full((len(self.events), n_q), np.nan)
        for row, e in enumerate(self.events):
            if e.scores:
                scores[row] = e.scores
        return {
            "tracked": self.tracked, "neutralised": self.neutralised, "projectile_pos": self.projectile_pos,
            "shot": self.shot,
            "facility": np.array(self.facility, dtype=float),
            "mission_event_t": np.array([e.t for e in self.events], dtype=float),
            "mission_event_kind": np.array([e.kind for e in self.events], dtype=str),
            "mission_event_target": np.array([-1 if e.target is None else e.target for e in self.events], dtype=int),
            "mission_event_detail": np.array([e.detail for e in self.events], dtype=str),
            "mission_event_distance": np.array([e.distance for e in self.events], dtype=float),
            "mission_event_scores": scores,
        }

    def units(self) -> dict[str, str]:
        """The SI unit of each of :meth:`arrays` (``"1"``: indices, flags, labels, the dimensionless scores)."""
        return {"tracked": "1", "neutralised": "1", "projectile_pos": "m", "shot": "1", "facility": "m",
                "mission_event_t": "s", "mission_event_kind": "1", "mission_event_target": "1",
                "mission_event_detail": "1", "mission_event_distance": "m", "mission_event_scores": "1"}


class MissionSupervisor(LoopExtension):
    """Runs a :class:`~chase.scenarios.mission.Mission` for one UAV inside the closed loop.

    Parameters
    ----------
    params : MissionParams
    uav_name : str
    target_names : sequence of str
    n_samples : int
        Samples of the run (``n_steps + 1``), for the preallocated log.
    """

    key = "mission"

    def __init__(self, params: MissionParams, uav_name: str, target_names: list[str], n_samples: int) -> None:
        self.params = params
        self.mission = Mission(params, len(target_names))
        self.uav_name = uav_name
        self.target_names = list(target_names)
        self.ground = float(params.facility[2])
        self._tracked = np.full(n_samples, -1, dtype=int)
        self._neutralised = np.zeros((n_samples, len(target_names)), dtype=bool)
        self._projectile = np.full((n_samples, 3), np.nan)
        self._shot = np.full(n_samples, -1, dtype=int)
        self._launches = 0

    @property
    def tracked_mask(self) -> np.ndarray:
        """``(Nq,)`` bool, true only at the tracked target: the pursuer's ``opponent_active``."""
        return self.mission.tracked_mask

    def opponents_seen(self, active: np.ndarray) -> np.ndarray:
        """The pursuer sees only the tracked target (:attr:`tracked_mask`)."""
        return self.tracked_mask

    def sample(self, step: int, t: float, uavs: list[Agent], targets: list[Agent],
               monitor: EventMonitor) -> str | None:
        """Advance the mission to sample ``step`` (time ``t``, s) on the agents' true states.

        Returns
        -------
        str or None
            :data:`COMPLETE` once no target is left in the mission.
        """
        uav = np.concatenate([uavs[0].position, uavs[0].velocity])
        q = np.array([np.concatenate([a.position, a.velocity]) for a in targets], dtype=float)
        selected, events = self.mission.update(t, uav, q)
        for e in events:
            self._record(step, t, e, monitor)
            self._launches += e.kind == LAUNCH
        self._tracked[step] = -1 if selected is None else selected
        self._neutralised[step] = self.mission.neutralised
        projectile = self.mission.projectile_state
        if projectile is not None:
            self._projectile[step] = projectile[:3]
            self._shot[step] = self._launches - 1
        return COMPLETE if self.mission.done else None

    def _record(self, step: int, t: float, e: MissionEvent, monitor: EventMonitor) -> None:
        # Both kinds always name their target (only ``complete`` and an empty ``select`` have none).
        if e.kind not in (NEUTRALISED, REACHED_FACILITY) or e.target is None:
            return
        name = self.target_names[e.target]
        monitor.active[e.target] = False
        if e.kind == REACHED_FACILITY:
            monitor.events.append(Event(t, step, "reached_facility", (name,), f"{e.distance:.2f} m from the facility"))
            return
        if e.detail == "capture":
            monitor.events.append(Event(t, step, "capture", (self.uav_name, name), f"range {e.distance:.2f} m"))
        monitor.events.append(Event(t, step, "neutralised", (name,), f"{e.detail} by {self.uav_name}"))

    def inactive_target_step(self, j: int, agent: Agent, dt: float) -> None:
        """Move target ``j``, out of the mission, over one plant step of ``dt`` s.

        A neutralised target falls ballistically to the ground; one that
        reached the facility (or a plant without a 3D ``[p, v]`` state) stays.
        """
        if self.mission.neutralised[j] and np.size(agent.state) == 6:
            agent.state = ballistic_fall(agent.state, dt, ground=self.ground)

    def log(self, n_samples: int, control_update: np.ndarray | None = None) -> MissionLog:
        """The log of the first ``n_samples`` samples (the run may end early)."""
        return MissionLog(self._tracked[:n_samples].copy(), self._neutralised[:n_samples].copy(),
                          self._projectile[:n_samples].copy(), self._shot[:n_samples].copy(), self.mission.events,
                          self.params.facility)
