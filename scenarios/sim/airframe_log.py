"""What a JSBSim aircraft flew: its attitude, controls and the autopilot's setpoints at every sample.

The engine logs every UAV's position, velocity, commanded and achieved acceleration; an aircraft has
more to show (is the bank the one asked for, how much throttle is left, is the height held).
:class:`AirframeRecorder` is the loop extension that records it for the UAVs whose plant is a
:class:`~chase.scenarios.sim.jsbsim_plant.JSBSimAgent`, at every sample (the state after the
previous plant step; the setpoint of its last JSBSim step), under ``extensions["airframe"]``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chase.scenarios.sim.agents import Agent
from chase.scenarios.sim.events import EventMonitor
from chase.scenarios.sim.extension import LoopExtension
from chase.scenarios.sim.jsbsim_plant import FT, JSBSimAgent

CHANNELS = {
    "bank": ("attitude/phi-rad", "rad"),
    "pitch": ("attitude/theta-rad", "rad"),
    "airspeed": ("velocities/vt-fps", "m/s"),
    "throttle": ("fcs/throttle-cmd-norm", "1"),
    "aileron": ("fcs/aileron-cmd-norm", "1"),
    "elevator": ("fcs/elevator-cmd-norm", "1"),
    "rudder": ("fcs/rudder-cmd-norm", "1"),
}
"""Logged JSBSim properties: name in the log, property, SI unit (``velocities/vt-fps`` is converted)."""
SETPOINTS = {"bank_cmd": ("bank", "rad"), "speed_ref": ("speed", "m/s"), "height_ref": ("height", "m")}
"""Logged autopilot setpoints (:class:`chase.models.fixed_wing_autopilot.Setpoint` fields)."""
COMMAND = ("cmd_along", "cmd_lateral", "cmd_vertical")
"""The command the guidance holds: along the track, to its left and up (m/s^2), in the heading frame it was
given in (:meth:`chase.models.fixed_wing_autopilot.AccelerationGuidance.hold`)."""


@dataclass(frozen=True)
class AirframeLog:
    """Per sample, per aircraft: ``(T, n)`` arrays of :data:`CHANNELS` and :data:`SETPOINTS`.

    Attributes
    ----------
    uav_index : (n,) int
        The aircraft's index among the run's UAVs (the engine's ``uav_*`` column).
    series : dict of str to (T, n) array
        ``bank``, ``pitch`` (rad), ``airspeed`` (m/s), ``throttle``, ``aileron``, ``elevator``, ``rudder``
        (JSBSim's normalised commands), ``bank_cmd`` (rad), ``speed_ref`` (m/s), ``height_ref`` (m); the
        setpoints are NaN at the first sample (none has been flown); ``cmd_along``, ``cmd_lateral``,
        ``cmd_vertical`` (m/s^2), the held command (:data:`COMMAND`).
    """

    uav_index: np.ndarray
    series: dict[str, np.ndarray]

    def arrays(self) -> dict[str, np.ndarray]:
        """``airframe_<name>`` and ``airframe_uav_index`` for ``log.npz``."""
        return {"airframe_uav_index": self.uav_index, **{f"airframe_{k}": v for k, v in self.series.items()}}

    def units(self) -> dict[str, str]:
        """The unit of each of :meth:`arrays`."""
        units = {**{k: u for k, (_, u) in {**CHANNELS, **SETPOINTS}.items()}, **dict.fromkeys(COMMAND, "m/s^2")}
        return {"airframe_uav_index": "1", **{f"airframe_{k}": units[k] for k in self.series}}


class AirframeRecorder(LoopExtension):
    """Records :data:`CHANNELS` and :data:`SETPOINTS` of every JSBSim UAV (module docstring).

    Parameters
    ----------
    uav_index : sequence of int
        The UAVs (indices into the loop's UAVs) whose plant is a JSBSim aircraft.
    n_samples : int
        Samples of the run (plant steps + 1).
    """

    key = "airframe"

    def __init__(self, uav_index: list[int], n_samples: int) -> None:
        self.uav_index = np.array(uav_index, dtype=int)
        self.series = {k: np.full((n_samples, len(uav_index)), np.nan) for k in (*CHANNELS, *SETPOINTS, *COMMAND)}

    def sample(self, k: int, t: float, uavs: list[Agent], targets: list[Agent], monitor: EventMonitor) -> str | None:
        for col, i in enumerate(self.uav_index):
            agent = uavs[i]
            if not isinstance(agent, JSBSimAgent):
                raise TypeError(f"airframe: UAV {i} ({agent.name}) is not a JSBSim aircraft")
            for name, (prop, _) in CHANNELS.items():
                self.series[name][k, col] = agent.fdm[prop] * (FT if prop.endswith("-fps") else 1.0)
            if agent.setpoint is not None:
                for name, (attr, _) in SETPOINTS.items():
                    self.series[name][k, col] = getattr(agent.setpoint, attr)
                for name, value in zip(COMMAND, agent.guidance.command):
                    self.series[name][k, col] = value
        return None

    def log(self, n_samples: int, control_update: np.ndarray) -> AirframeLog:
        return AirframeLog(self.uav_index, {k: v[:n_samples].copy() for k, v in self.series.items()})
