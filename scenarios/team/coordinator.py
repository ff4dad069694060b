"""The team layer of a closed loop: what cooperating UAVs share (thesis chapter 6).

One :class:`TeamCoordinator` per closed loop, built from the scenario's
``[team]`` table (:mod:`chase.scenarios.team.spec`). It is the team's radio and
its last line of defence:

- **Broadcasts.** After every control update each UAV broadcasts the
  command it actually flies (after its driver's fallbacks and the safety
  filter) with its state. At the next update a teammate predicts it from
  that broadcast: the command held over one prediction interval ``H``, then
  constant velocity, i.e. ``p + v h + u h^2/2 + (v + u h)(tau - h)`` with
  ``tau = t + H - t_b`` and ``h = min(tau, H)``; so every UAV uses the plans
  its teammates broadcast at the *previous* update, whatever order the engine
  asks the UAVs in (decentralised, thesis 6.3). Before the first broadcast a
  teammate is predicted from its current state at constant velocity.
- **Cluster.** The tracked targets are the active ones not assigned to a
  pursuer; the cluster centre is the area centroid of their convex hull
  (6.19, :mod:`chase.scenarios.team.cluster`) at their mean altitude, moving at their
  mean velocity.
- **Task assignment.** With ``[team.assignment]``, a target that breaks
  away toward the facility (:func:`chase.scenarios.team.task_assignment.detect_breakaway`)
  is given to the most suitable UAV (Algorithm 4 corrected); the assignment
  holds until that target is neutralised. Every UAV reads the same
  assignment (the thesis assumes reliable communication).
- **Watch orbit.** With the assignment the team fixes, once, the turning
  sense of the loiter its cluster trackers may fly about the cluster centre
  meanwhile (:class:`WatchOrbit`, flown by
  :class:`chase.scenarios.pursuers.cooperative.CooperativePursuer`).
- **Safety filter.** With ``[team.safety_filter]``, the OSQP filter of
  :mod:`chase.solvers.safety.filter` changes all commands as little as possible so
  the linearised separations hold over the look-ahead; it is the last layer
  before the plants. The pursuer's separation from the target it intercepts,
  and every separation from a neutralised target, are off.

Cluster and assignment are computed once per update (on the first request),
from the targets as sensed. :meth:`TeamCoordinator.log` returns what the
team did as a :class:`TeamLog` of arrays.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from chase.models.params import FixedWingParams
from chase.scenarios.sim.extension import LoopExtension
from chase.scenarios.team.cluster import ClusterGeometry, cluster_geometry
from chase.scenarios.team.spec import TeamSpec
from chase.scenarios.team.task_assignment import Assignment, assign_pursuit, detect_breakaway
from chase.solvers.observation import Observation
from chase.solvers.safety.filter import SafetyFilter


@dataclass(frozen=True)
class Broadcast:
    """One UAV's message after an update: time (s), position (m), velocity (m/s), held command (m/s^2)."""

    t: float
    pos: np.ndarray
    vel: np.ndarray
    u: np.ndarray


@dataclass(frozen=True)
class Cluster:
    """The targets tracked as one cluster at an update.

    Attributes
    ----------
    members : numpy.ndarray
        Target indices, ``(m,)``.
    centre : numpy.ndarray
        Hull area centroid ``(C_x, C_y)`` and mean altitude, m, ``(3,)``.
    velocity : numpy.ndarray
        Mean velocity of the members, m/s, ``(3,)``.
    geometry : ClusterGeometry
        Hull, perimeter, area, equivalent diameter.
    """

    members: np.ndarray
    centre: np.ndarray
    velocity: np.ndarray
    geometry: ClusterGeometry


@dataclass(frozen=True)
class WatchOrbit:
    """What the cluster trackers share while a break-away target is pursued: their orbit's turning sense.

    Attributes
    ----------
    sense : float
        ``+1`` counter-clockwise, ``-1`` clockwise about the cluster centre:
        the turning sense about it of the tracker nearest to it at the
        assignment (so that one need not reverse); one sense for all, so
        trackers on the circle never meet head-on.
    trackers : tuple of int
        The cluster trackers, in the assignment's order.
    """

    sense: float
    trackers: tuple[int, ...]


_TEAM_UNITS = {
    "u_des": "m/s^2", "filter_change": "m/s^2", "filter_slack": "m/s^2", "filter_active": "1", "filter_time": "s",
    "pursuer": "1", "pursued": "1", "alt_cost": "1", "alt_cost_x": "1", "cluster_centre": "m",
    "cluster_perimeter": "m", "cluster_area": "m^2", "cluster_diameter": "m", "focal_lengths": "m",
    "fov_half_angles": "rad", "band": "m", "facility": "m", "arrive_radius": "m", "intercept_radius": "m",
}


@dataclass(frozen=True)
class TeamLog:
    """What the team layer recorded, ``T`` samples (NaN or -1 where nothing was decided).

    Attributes
    ----------
    u_des : (T, Nu, 3)
        Commands before the safety filter, m/s^2 (at updates).
    filter_change : (T, Nu)
        ``|u - u_des|`` of the filter, m/s^2.
    filter_slack : (T,)
        Largest separation slack, m/s^2 (> 0: a separation could not be restored in time).
    filter_active : (T,) int
        Separation rows the filter held with equality or could not satisfy (-1 between updates).
    filter_time : (T,)
        CPU time of the filter, s.
    pursuer, pursued : (T,) int
        The UAV assigned to a break-away target and that target (-1: none), held between updates.
    alt_cost : (T, Nu)
        Each UAV's multi-target altitude cost ``J_h`` (6.20) at updates.
    alt_cost_x : (T, Nu)
        Its optical-range term ``J_x`` (6.28), the only part of ``J_h`` in which the focal length enters, at
        updates (``J_h = (J_x + J_rho) / 2``).
    cluster_centre : (T, 3)
        Cluster centre, m (at updates).
    cluster_perimeter, cluster_area, cluster_diameter : (T,)
        Hull perimeter (m), area (m^2), equivalent diameter (m) (6.18, 6.19a, 6.23).
    focal_lengths, fov_half_angles : (Nu,)
        Cameras: m and rad.
    band : (2,)
        Altitude band offsets above the cluster, m (NaN without ``[team.altitude]``).
    facility : (3,)
        Protected facility, m (NaN without ``[team.assignment]``).
    arrive_radius, intercept_radius : ()
        m.
    """

    u_des: np.ndarray
    filter_change: np.ndarray
    filter_slack: np.ndarray
    filter_active: np.ndarray
    filter_time: np.ndarray
    pursuer: np.ndarray
    pursued: np.ndarray
    alt_cost: np.ndarray
    alt_cost_x: np.ndarray
    cluster_centre: np.ndarray
    cluster_perimeter: np.ndarray
    cluster_area: np.ndarray
    cluster_diameter: np.ndarray
    focal_lengths: np.ndarray
    fov_half_angles: np.ndarray
    band: np.ndarray
    facility: np.ndarray
    arrive_radius: np.ndarray
    intercept_radius: np.ndarray

    def arrays(self) -> dict[str, np.ndarray]:
        """Every field as ``team_<name>``, for ``log.npz``."""
        return {f"team_{f.name}": getattr(self, f.name) for f in fields(self)}

    def units(self) -> dict[str, str]:
        """The SI unit of each of :meth:`arrays`, as the attributes above give them (``"1"``: counts, indices and
        the dimensionless costs ``J_h``, ``J_x``)."""
        return {f"team_{name}": u for name, u in _TEAM_UNITS.items()}


class TeamCoordinator(LoopExtension):
    """The team layer of one closed loop (see the module docstring).

    Parameters
    ----------
    spec : TeamSpec
    n_uav, n_target : int
    airframe : FixedWingParams
        The UAVs' airframe (the filter's box).
    dt_ctrl : float
        Control interval, s (the filter's step).
    n_samples : int
        Samples of the run, for the preallocated log.
    """

    key = "team"

    def __init__(self, spec: TeamSpec, n_uav: int, n_target: int, airframe: FixedWingParams, dt_ctrl: float,
                 n_samples: int) -> None:
        self.spec = spec
        self.n_uav, self.n_target = int(n_uav), int(n_target)
        self.focal_lengths = spec.cameras(self.n_uav)
        self.filter = None
        if spec.safety_filter is not None:
            self.filter = SafetyFilter(self.n_uav, self.n_target, 0, spec.safety_filter.params(dt_ctrl, airframe))
        self._broadcasts: list[Broadcast | None] = [None] * self.n_uav
        self._t: float | None = None
        self._cluster: Cluster | None = None
        self._assigned: Assignment | None = None
        self._watch: WatchOrbit | None = None
        T, nu = int(n_samples), self.n_uav
        self._log = {
            "u_des": np.full((T, nu, 3), np.nan), "filter_change": np.full((T, nu), np.nan),
            "filter_slack": np.full(T, np.nan), "filter_active": np.full(T, -1, dtype=np.int32),
            "filter_time": np.full(T, np.nan),
            "pursuer": np.full(T, -1, dtype=np.int16), "pursued": np.full(T, -1, dtype=np.int16),
            "alt_cost": np.full((T, nu), np.nan), "alt_cost_x": np.full((T, nu), np.nan),
            "cluster_centre": np.full((T, 3), np.nan),
            "cluster_perimeter": np.full(T, np.nan), "cluster_area": np.full(T, np.nan),
            "cluster_diameter": np.full(T, np.nan),
        }

    # ------------------------------------------------------------ what the UAVs read
    def teammates(self, obs: Observation, horizon: float) -> tuple[np.ndarray, np.ndarray]:
        """The teammates' predicted positions (m) and velocities (m/s) at ``obs.t + horizon``, ``(Nu - 1, 3)``."""
        pos, vel = [], []
        for j in range(self.n_uav):
            if j == obs.index:
                continue
            b = self._broadcasts[j]
            if b is None:
                b = Broadcast(obs.t, np.array(obs.team_pos[j]), np.array(obs.team_vel[j]), np.zeros(3))
            tau = obs.t + horizon - b.t
            h = min(tau, horizon)
            v_end = b.vel + b.u * h
            pos.append(b.pos + b.vel * h + 0.5 * b.u * h**2 + v_end * (tau - h))
            vel.append(v_end)
        return np.array(pos).reshape(-1, 3), np.array(vel).reshape(-1, 3)

    def assignment(self, obs: Observation) -> Assignment | None:
        """The break-away assignment in force at this update (``None``: none)."""
        self._refresh(obs.t, obs.team_pos, obs.team_vel, obs.opponent_pos, obs.opponent_vel, obs.opponent_active)
        return self._assigned

    def watch(self, obs: Observation) -> WatchOrbit | None:
        """The trackers' orbit reference of the assignment in force (``None``: none, or no cluster or tracker)."""
        self._refresh(obs.t, obs.team_pos, obs.team_vel, obs.opponent_pos, obs.opponent_vel, obs.opponent_active)
        return self._watch

    def cluster(self, obs: Observation) -> Cluster | None:
        """The cluster tracked at this update (``None``: no target left to track)."""
        self._refresh(obs.t, obs.team_pos, obs.team_vel, obs.opponent_pos, obs.opponent_vel, obs.opponent_active)
        return self._cluster

    def _refresh(self, t: float, uav_pos: np.ndarray, uav_vel: np.ndarray, target_pos: np.ndarray,
                 target_vel: np.ndarray, active: np.ndarray) -> None:
        if t == self._t:
            return
        self._t = t
        active = np.asarray(active, dtype=bool)
        if self._assigned is not None and not active[self._assigned.target]:
            self._assigned, self._watch = None, None
        fresh = self._assigned is None
        live = np.flatnonzero(active)
        if self.spec.assignment is not None and self._assigned is None and live.size >= 2:
            found = detect_breakaway(target_pos[live], target_vel[live], self.spec.assignment)
            if found.size:
                a = assign_pursuit(uav_pos, uav_vel, target_pos[live], self.spec.assignment, candidates=found)
                risk = np.full(len(active), np.nan)
                risk[live] = a.risk
                self._assigned = Assignment(int(live[a.target]), a.uav, a.trackers, risk, a.suitability)
        members = live if self._assigned is None else live[live != self._assigned.target]
        self._cluster = None
        if members.size:
            geometry = cluster_geometry(target_pos[members])
            centre = np.r_[geometry.centroid, float(np.mean(target_pos[members, 2]))]
            self._cluster = Cluster(members, centre, np.mean(target_vel[members], axis=0), geometry)
        if fresh and self._assigned is not None and self._assigned.trackers and self._cluster is not None:
            rels = {j: uav_pos[j, :2] - self._cluster.centre[:2] for j in self._assigned.trackers}
            first = min(rels, key=lambda j: float(np.hypot(*rels[j])))
            rel = rels[first]
            turn = rel[0] * uav_vel[first, 1] - rel[1] * uav_vel[first, 0]
            self._watch = WatchOrbit(1.0 if turn >= 0 else -1.0, self._assigned.trackers)

    # ------------------------------------------------------------ what the engine calls
    def commands(self, k: int, t: float, uav_pos: np.ndarray, uav_vel: np.ndarray, target_pos: np.ndarray,
                 target_vel: np.ndarray, active: np.ndarray, u_des: np.ndarray, decisions: list[Any]) -> np.ndarray:
        """The commands the UAVs fly at update ``k`` (time ``t``): filtered, logged and broadcast.

        ``target_pos``, ``target_vel`` are the targets as sensed, ``active``
        their mission flags, ``u_des`` ``(Nu, 3)`` the drivers' commands and
        ``decisions`` the drivers' :class:`~chase.solvers.receding_horizon.Decision`\\ s.
        """
        self._refresh(t, uav_pos, uav_vel, target_pos, target_vel, active)
        log = self._log
        u = np.array(u_des, dtype=float)
        log["u_des"][k] = u
        if self.filter is not None:
            mask = np.tile(np.asarray(active, dtype=bool), (self.n_uav, 1))
            if self._assigned is not None:
                mask[self._assigned.uav, self._assigned.target] = False
            start = time.process_time()  # the drivers' clock for the solves, so the two add up
            targets = (target_pos, target_vel) if self.n_target else (None, None)
            res = self.filter.filter(uav_pos, uav_vel, u, *targets, target_mask=mask)
            log["filter_time"][k] = time.process_time() - start
            log["filter_change"][k], log["filter_slack"][k] = res.changed, res.slack
            log["filter_active"][k] = res.active
            u = res.u
        for i, decision in enumerate(decisions):
            if decision.source == "controller" and "J_h" in decision.solution.extra:
                log["alt_cost"][k, i] = decision.solution.extra["J_h"]
                log["alt_cost_x"][k, i] = decision.solution.extra["J_x"]
        if self._assigned is not None:
            log["pursuer"][k], log["pursued"][k] = self._assigned.uav, self._assigned.target
        if self._cluster is not None:
            g = self._cluster.geometry
            log["cluster_centre"][k] = self._cluster.centre
            log["cluster_perimeter"][k], log["cluster_area"][k], log["cluster_diameter"][k] = (
                g.perimeter, g.area, g.diameter)
        for i in range(self.n_uav):
            self._broadcasts[i] = Broadcast(t, np.array(uav_pos[i]), np.array(uav_vel[i]), u[i].copy())
        return u

    def log(self, T: int, updates: np.ndarray) -> TeamLog:
        """The first ``T`` samples of the log; ``updates`` marks the update samples (the assignment is held)."""
        arrays = {name: value[:T].copy() for name, value in self._log.items()}
        index = np.maximum.accumulate(np.where(updates[:T], np.arange(T), 0))
        for name in ("pursuer", "pursued"):
            arrays[name] = arrays[name][index]
        spec = self.spec
        band = np.full(2, np.nan) if spec.altitude is None else np.array(
            [spec.altitude.h_min_offset, spec.altitude.h_max_offset])
        facility = np.full(3, np.nan) if spec.assignment is None else np.array(spec.assignment.facility)
        return TeamLog(**arrays, focal_lengths=np.array(self.focal_lengths),
                       fov_half_angles=np.array(spec.fov_half_angles(self.n_uav)), band=band, facility=facility,
                       arrive_radius=np.array(spec.arrive_radius), intercept_radius=np.array(spec.intercept_radius))
