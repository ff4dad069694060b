"""The closed loop: pursuers and evaders stepped at fixed rates, logged into preallocated arrays.

Three rates: the plant advances every ``dt_sim`` (exact zero-order hold of the
held acceleration, so it is at least as accurate as any controller's
prediction; the rigid-body quadrotor target sub-steps its attitude cascade
and RK4 inside, :mod:`chase.scenarios.sim.quadrotor_plant`), decisions are made every
``dt_ctrl`` (an integer multiple of ``dt_sim``), and each controller predicts
with its own interval inside its problem. At a control update every agent
decides on the same snapshot: the sensor turns the targets' true states into
the pursuers' estimates, each pursuer's receding-horizon driver returns a
command, each active target's behaviour another; the commands are held until
the next update.

Sample ``k`` is time ``t_k = k dt_sim``. ``uav_acc[k]`` is the acceleration
applied on ``[t_k, t_{k+1})``, so the last row is NaN (no step follows it);
``solve_time[k]`` is NaN where no update happened.

What a chapter adds to every step (a team's safety filter, a mission, the wind) plugs in as a
:class:`~chase.scenarios.sim.extension.LoopExtension`; the engine knows none of them.
"""
from __future__ import annotations

import logging
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from chase.scenarios.sim.agents import Agent
from chase.scenarios.sim.behaviours import Behaviour
from chase.scenarios.sim.events import Event, EventMonitor
from chase.scenarios.sim.extension import LoopExtension
from chase.scenarios.sim.sensing import TargetSensor
from chase.solvers import interrupts
from chase.solvers.observation import Observation
from chase.solvers.receding_horizon import SOURCES, DriverStats, RecedingHorizonDriver

logger = logging.getLogger(__name__)  # (run() keeps its arrays in `log`)

FRAME = ("ENU: x east, y north, z up, m, from the world origin that the scenario's positions (pos) are given in; "
         "t in s from the start of the run")
"""The frame of every position, velocity and acceleration of a run, as ``log.npz`` names it."""

ARRAY_UNITS = {
    "t": "s", "uav_pos": "m", "uav_vel": "m/s", "uav_acc": "m/s^2", "uav_cmd": "m/s^2", "target_pos": "m",
    "target_vel": "m/s", "target_acc": "m/s^2", "target_est_pos": "m", "target_est_vel": "m/s",
    "target_active": "1", "control_update": "1", "solve_time": "s", "success": "1", "source": "1",
    "uav_names": "1", "target_names": "1", "termination": "1", "dt_sim": "s", "dt_ctrl": "s", "sources": "1",
    "event_t": "s", "event_step": "1", "event_kind": "1", "event_agents": "1", "event_detail": "1",
}
"""SI unit of each array :meth:`ClosedLoopResult.arrays` holds of its own (``"1"``: flags, indices, labels)."""

ProgressCallback = Callable[[float, float], None]
"""``progress(t, duration)``: the simulated time reached and the run's length, s (``chase run``'s bar)."""

class SimulationError(RuntimeError):
    """The simulation cannot continue (a non-finite state); one line naming agent and step."""


@dataclass(frozen=True)
class Pursuer:
    """A UAV: its plant, the driver of its controller and the controller's layers.

    ``layers`` are the wrappers around the controller (the chapter 5 safety and
    adaptive layers) whose ``counts() -> dict[str, int]`` the result reports.
    """

    agent: Agent
    driver: RecedingHorizonDriver
    layers: tuple[Any, ...] = ()


@dataclass(frozen=True)
class Evader:
    """A target: its plant and its behaviour."""

    agent: Agent
    behaviour: Behaviour


@dataclass(frozen=True)
class ClosedLoopResult:
    """Everything a run produced; arrays are indexed by sample ``k`` (``T`` samples).

    Attributes
    ----------
    t : (T,) s
    uav_pos, uav_vel, uav_acc, uav_cmd : (T, Nu, 3)
        Position (m), velocity (m/s), applied and commanded (pre-saturation)
        acceleration (m/s^2) of each UAV.
    target_pos, target_vel, target_acc : (T, Nq, 3)
        The targets' true states and applied accelerations.
    target_est_pos, target_est_vel : (T, Nq, 3)
        What the pursuers saw at the last update (equal to the truth at
        update samples when sensing is perfect).
    target_active : (T, Nq) bool
        Whether the target was in the mission on reaching sample ``k``
        (True at the sample of its neutralisation, False after).
    control_update : (T,) bool
        Samples at which the agents decided.
    solve_time : (T, Nu)
        CPU time of each controller solve, s (NaN between updates).
    success : (T, Nu) bool
        Whether the command in force came from a usable controller solve.
    source : (T, Nu) int8
        Index into :data:`chase.solvers.receding_horizon.SOURCES` of the command in force.
    events : tuple of Event
    termination : str
        ``"duration"`` or the stop condition that ended the run.
    stats : tuple of DriverStats
        Each UAV's driver counters.
    uav_names, target_names : tuple of str
    dt_sim, dt_ctrl : float
        s.
    extensions : mapping of str to log
        What each :class:`~chase.scenarios.sim.extension.LoopExtension` recorded, by its key:
        ``"mission"`` (:class:`~chase.scenarios.mission.loop.MissionLog`, the chapter 7 mission's
        decisions), ``"team"`` (:class:`~chase.scenarios.team.coordinator.TeamLog`, the chapter 6
        team layer), ``"wind"`` (:class:`~chase.scenarios.sim.wind.WindLog`), when the scenario has them.
    layer_counts : tuple of dict
        Per UAV, the counters of its controller layers (e.g.
        ``safety_activations``, ``adaptive_updates``); empty dicts without layers.
    """

    t: np.ndarray
    uav_pos: np.ndarray
    uav_vel: np.ndarray
    uav_acc: np.ndarray
    uav_cmd: np.ndarray
    target_pos: np.ndarray
    target_vel: np.ndarray
    target_acc: np.ndarray
    target_est_pos: np.ndarray
    target_est_vel: np.ndarray
    target_active: np.ndarray
    control_update: np.ndarray
    solve_time: np.ndarray
    success: np.ndarray
    source: np.ndarray
    events: tuple[Event, ...]
    termination: str
    stats: tuple[DriverStats, ...]
    uav_names: tuple[str, ...]
    target_names: tuple[str, ...]
    dt_sim: float
    dt_ctrl: float
    extensions: Mapping[str, Any] = field(default_factory=dict)
    layer_counts: tuple[dict[str, int], ...] = ()

    def arrays(self) -> dict[str, np.ndarray]:
        """The log as plain arrays (no objects), for ``numpy.savez`` without pickling.

        Besides the data: ``frame`` (:data:`FRAME`, a 0-d string array) and ``units``, an ``(N, 2)``
        string array of ``(array name, SI unit)`` rows for every other array (``dict(log["units"])``).
        """
        out = {f.name: getattr(self, f.name) for f in fields(self) if isinstance(getattr(self, f.name), np.ndarray)}
        out.update(
            uav_names=np.array(self.uav_names, dtype=str),
            target_names=np.array(self.target_names, dtype=str),
            termination=np.array(self.termination),
            dt_sim=np.array(self.dt_sim),
            dt_ctrl=np.array(self.dt_ctrl),
            sources=np.array(SOURCES),
            event_t=np.array([e.t for e in self.events], dtype=float),
            event_step=np.array([e.step for e in self.events], dtype=int),
            event_kind=np.array([e.kind for e in self.events], dtype=str),
            event_agents=np.array([",".join(e.agents) for e in self.events], dtype=str),
            event_detail=np.array([e.detail for e in self.events], dtype=str),
        )
        units = dict(ARRAY_UNITS)
        for log in self.extensions.values():
            out.update(log.arrays())
            units.update(log.units())
        out["frame"] = np.array(FRAME)
        out["units"] = np.array([[name, units[name]] for name in out if name != "frame"], dtype=str).reshape(-1, 2)
        return out


class _Log:
    """Preallocated arrays for ``T`` samples."""

    def __init__(self, T: int, nu: int, nq: int) -> None:
        nan = np.nan
        self.t = np.full(T, nan)
        self.uav_pos, self.uav_vel, self.uav_acc, self.uav_cmd = (np.full((T, nu, 3), nan) for _ in range(4))
        self.target_pos, self.target_vel, self.target_acc, self.target_est_pos, self.target_est_vel = (
            np.full((T, nq, 3), nan) for _ in range(5))
        self.target_active = np.zeros((T, nq), dtype=bool)
        self.control_update = np.zeros(T, dtype=bool)
        self.solve_time = np.full((T, nu), nan)
        self.success = np.zeros((T, nu), dtype=bool)
        self.source = np.zeros((T, nu), dtype=np.int8)

    def truncated(self, T: int) -> dict[str, np.ndarray]:
        return {k: v[:T].copy() for k, v in vars(self).items()}


class ClosedLoop:
    """Pursuers against evaders at fixed rates.

    Parameters
    ----------
    pursuers, evaders : sequence
        :class:`Pursuer` and :class:`Evader` entries (at least one pursuer).
    duration, dt_ctrl, dt_sim : float
        Length of the run and the two fixed rates, s; ``dt_ctrl`` must be an
        integer multiple of ``dt_sim``.
    sensor : TargetSensor
    monitor : EventMonitor
    extensions : sequence of LoopExtension
        Loop-wide layers called at fixed points of every sample, in this
        order (:mod:`chase.scenarios.sim.extension`): the wind field, the
        chapter 6 team layer, the chapter 7 mission.
    """

    def __init__(self, pursuers: list[Pursuer], evaders: list[Evader], *, duration: float, dt_ctrl: float,
                 dt_sim: float, sensor: TargetSensor, monitor: EventMonitor,
                 extensions: Sequence[LoopExtension] = ()) -> None:
        if not pursuers:
            raise ValueError("pursuers: at least one is needed")
        ratio = dt_ctrl / dt_sim
        if dt_sim <= 0 or ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ValueError(f"dt_ctrl: must be a positive integer multiple of dt_sim ({dt_sim:g}), got {dt_ctrl:g}")
        self.pursuers, self.evaders = list(pursuers), list(evaders)
        self.n_steps = int(round(duration / dt_sim))
        self.every = int(round(ratio))
        self.dt_sim, self.dt_ctrl = float(dt_sim), float(dt_ctrl)
        self.sensor, self.monitor = sensor, monitor
        self.extensions = list(extensions)
        keys = [e.key for e in self.extensions]
        if len(set(keys)) != len(keys) or not all(keys):
            raise ValueError(f"extensions: each needs its own non-empty key, got {keys}")

    def _states(self, agents: list[Agent]) -> tuple[np.ndarray, np.ndarray]:
        pos = np.array([a.position for a in agents], dtype=float).reshape(-1, 3)
        vel = np.array([a.velocity for a in agents], dtype=float).reshape(-1, 3)
        return pos, vel

    def run(self, progress: ProgressCallback | None = None) -> ClosedLoopResult:
        """Simulate until the duration ends or a stop condition holds.

        Parameters
        ----------
        progress : callable, optional
            ``progress(t, duration)`` after every plant step (simulated time, s); none by default
            (the library shows no bar of its own: ``chase run`` passes one).

        Raises
        ------
        SimulationError
            When an agent's state becomes NaN or infinite.
        """
        uavs = [p.agent for p in self.pursuers]
        targets = [e.agent for e in self.evaders]
        nu, nq = len(uavs), len(targets)
        logger.info("closed loop: %d UAV(s), %d target(s), %d steps of %g s", nu, nq, self.n_steps, self.dt_sim)
        log = _Log(self.n_steps + 1, nu, nq)
        cmd_u, cmd_q = np.zeros((nu, 3)), np.zeros((nq, 3))
        est_p, est_v = self._states(targets)
        success, source = np.zeros(nu, dtype=bool), np.zeros(nu, dtype=np.int8)
        termination = "duration"
        stop = None
        # A target counts at the sample where it is neutralised (the capture
        # range is a distance of the run), so log activity before the events.
        arrived_active = self.monitor.active.copy()
        stop = self._sample(0, 0.0, uavs, targets, None)
        termination = stop or termination
        for k in range(self.n_steps + 1):
            # A first stop request waits for this check: raised inside a plant's, a behaviour's or an extension's
            # CasADi or numpy call it surfaces as that library's error (a SystemError from DM.__array__ in the
            # quadrotor's RK4), not as the stop it is; a solve may also have swallowed it.
            interrupts.check()
            with interrupts.deferred():
                t = k * self.dt_sim
                up, uv = self._states(uavs)
                qp, qv = self._states(targets)
                log.t[k], log.uav_pos[k], log.uav_vel[k], log.target_pos[k], log.target_vel[k] = t, up, uv, qp, qv
                log.target_active[k] = arrived_active
                if k == self.n_steps or stop is not None:
                    break
                if k % self.every == 0:
                    log.control_update[k] = True
                    est_p, est_v = self.sensor.observe(t, qp, qv)
                    active = self.monitor.active.copy()
                    for ext in self.extensions:
                        active = ext.opponents_seen(active)
                    decisions = []
                    for i, pursuer in enumerate(self.pursuers):
                        decision = pursuer.driver.step(Observation(t, i, up, uv, est_p, est_v, active))
                        cmd_u[i] = decision.u
                        log.solve_time[k, i] = decision.cpu_time
                        success[i], source[i] = decision.success, SOURCES.index(decision.source)
                        decisions.append(decision)
                    for ext in self.extensions:
                        cmd_u = ext.commands(k, t, up, uv, est_p, est_v, active, cmd_u, decisions)
                    for j, evader in enumerate(self.evaders):
                        if self.monitor.active[j]:
                            cmd_q[j] = evader.behaviour.command(Observation(t, j, qp, qv, up, uv, np.ones(nu, bool)))
                log.uav_cmd[k], log.success[k], log.source[k] = cmd_u, success, source
                log.target_est_pos[k], log.target_est_vel[k] = est_p, est_v
                for i, agent in enumerate(uavs):
                    log.uav_acc[k, i] = agent.step(cmd_u[i], self.dt_sim)
                    for ext in self.extensions:
                        ext.after_uav_step(k, agent, self.dt_sim)
                    self._check(agent, "uav", i, k)
                for j, agent in enumerate(targets):
                    if self.monitor.active[j]:
                        log.target_acc[k, j] = agent.step(cmd_q[j], self.dt_sim)
                        self._check(agent, "target", j, k)
                    else:
                        log.target_acc[k, j] = 0.0
                        for ext in self.extensions:
                            ext.inactive_target_step(j, agent, self.dt_sim)
                arrived_active = self.monitor.active.copy()
                stop = self.monitor.check(k + 1, t + self.dt_sim, self.dt_sim,
                                          self._states(uavs)[0], self._states(targets)[0])
                stop = self._sample(k + 1, t + self.dt_sim, uavs, targets, stop)
                termination = stop or termination
                if progress is not None:
                    progress(t + self.dt_sim, self.n_steps * self.dt_sim)
        interrupts.check()  # a request during the last sample
        T = k + 1
        arrays = log.truncated(T)
        # The sample after the last step has no command of its own: carry the one in force.
        for name in ("uav_cmd", "target_est_pos", "target_est_vel", "success", "source"):
            arrays[name][-1] = arrays[name][-2]
        return ClosedLoopResult(
            **arrays, events=tuple(self.monitor.events), termination=termination,
            stats=tuple(p.driver.stats for p in self.pursuers),
            uav_names=tuple(a.name for a in uavs), target_names=tuple(a.name for a in targets),
            dt_sim=self.dt_sim, dt_ctrl=self.dt_ctrl,
            extensions={e.key: log for e in self.extensions if (log := e.log(T, arrays["control_update"])) is not None},
            layer_counts=tuple({k: v for layer in p.layers for k, v in layer.counts().items()}
                               for p in self.pursuers))

    def _sample(self, k: int, t: float, uavs: list[Agent], targets: list[Agent], stop: str | None) -> str | None:
        # A stop condition already met ends the run before later extensions see the sample.
        for ext in self.extensions:
            stop = stop or ext.sample(k, t, uavs, targets, self.monitor)
        return stop

    def _check(self, agent: Agent, kind: str, index: int, k: int) -> None:
        if not np.all(np.isfinite(agent.state)):
            raise SimulationError(
                f"{kind}[{index}] '{agent.name}': non-finite state after step {k} "
                f"(t = {(k + 1) * self.dt_sim:.3f} s): {np.asarray(agent.state).tolist()}")
