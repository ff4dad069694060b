"""The cooperative tracker of chapter 6 as a closed-loop pursuer (thesis 6.3-6.5).

Each UAV solves its own :class:`chase.ocp.cooperative.problem.CooperativeTracker` problem
(``J_comb = w1 J_tr + w2 J_avd + w3 J_alt`` with hard separations), built
once and warm started, against one of two aims decided by the team layer
(:class:`chase.scenarios.team.coordinator.TeamCoordinator`, which the pursuer reads):

- the **cluster**: the centre of the active targets not given to a pursuer
  (one target: the target itself), at ``z_d = h_c + z_offset``; with
  ``[team.altitude]`` the vertical channel is instead the multi-target
  altitude problem (6.20-6.29) of this UAV's camera, whose ``a_z`` replaces
  the tracker's ``u_z`` and whose end altitude is the tracker's ``z_d``;
- a **break-away target**, when the task assignment gives it to this UAV:
  a second tracker, built once with the same costs but without the
  UAV-target separation and the angular spread, since intercepting it is
  the point (the team's safety filter likewise releases that one pair). It
  centres the min-max circle on the target's constant-velocity prediction
  ``p_g + 1.5 v_g dt``: the two-step cost is smallest with the target midway
  between the UAV's two predicted positions, ``p_a + 1.5 v dt`` for a UAV
  matching its speed, so centred on the current position (the tracker's
  target model) the UAV would trail the target by ``|v_g| dt / 2``. Its
  height band is ``pursue_band`` above the target, raised by ``pursue_glide``
  times the horizontal distance to it (a glide slope: the pursuer comes down
  as it closes, instead of crossing the cluster at the targets' height): with
  ``[team.altitude]`` the multi-target altitude problem flies it (one
  target), otherwise ``J_alt`` aims at its middle.
- while a teammate pursues, with ``watch_radius``, a **watch orbit**: the
  cluster trackers loiter on a circle of that radius about the cluster
  centre, aiming at a point on it ahead of their own bearing
  (:func:`orbit_aim`, carrot chasing on a circle) in the turning sense the
  team fixed at the assignment (:class:`chase.scenarios.team.coordinator.WatchOrbit`), with the
  spread goal on the centre's side of that point, and in the band
  ``watch_band`` above the cluster. Aimed at the centre itself, a fixed wing
  (``v >= v_min``, ``r >= r_min``) passes over a hovering cluster and turns
  back on a circle of diameter ``2 r_min`` or more beyond it, losing the
  nadir footprint on every pass; on a circle a little wider than ``r_min``
  its horizontal offset from the centre stays near the radius, so a
  footprint of radius ``h tan(alpha)`` above the radius plus the cluster's
  keeps every member in view.

Teammates enter as their broadcast plans of the previous update (the team
layer predicts them to ``t + dt``). When the aim switches, the tracker
taking over starts cold: its last solution was for another geometry.

Backends: ``"opti"`` (:class:`chase.ocp.cooperative.problem.CooperativeTracker`, IPOPT) or
``"sampling"`` (:class:`chase.solvers.coop_sampling.SamplingCooperative`, the
thesis' Algorithm 1 on the same combined cost). :meth:`CooperativePursuer.resolve`
solves the last update's problem again with the other backend, for
``chase compare``'s per-step comparison.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from chase.models.params import FixedWingParams
from chase.ocp.altitude.multi_target import MultiTargetAltitude
from chase.ocp.cooperative.costs import spread_angle
from chase.ocp.nlp.solution import Solution
from chase.scenarios.pursuers.params import CooperativePursuerParams
from chase.scenarios.team.coordinator import TeamCoordinator, WatchOrbit
from chase.scenarios.team.task_assignment import Assignment
from chase.solvers.coop_sampling import build_cooperative
from chase.solvers.observation import Observation

# Lead of the pursuit aim, in prediction intervals (see the module docstring).
_LEAD = 1.5


def orbit_aim(p: np.ndarray, centre: np.ndarray, centre_vel: np.ndarray, radius: float, speed: float, lead: float,
              sense: float) -> tuple[float, np.ndarray, np.ndarray]:
    """The aim of a UAV loitering on a circle about a moving centre (carrot chasing on a circle).

    The orbit point lies on the circle of ``radius`` (m) about ``centre``
    (m, ``(3,)``), at the UAV's bearing from the centre advanced, in the
    turning ``sense`` (+1 counter-clockwise), by ``acos(min(1, radius / d))
    + lead`` (rad), ``d`` the UAV's horizontal distance to the centre: from
    outside the circle, the tangent point plus the lead, so the UAV joins the
    circle along it rather than across it. It moves with the centre plus
    ``speed`` (m/s) along the circle.

    Returns
    -------
    phi : float
        Bearing of the orbit point from the centre, rad.
    aim, aim_vel : numpy.ndarray
        Its position (at the centre's altitude, m) and velocity (m/s), ``(3,)``.
    """
    rel = np.asarray(p, dtype=float)[:2] - np.asarray(centre, dtype=float)[:2]
    d = float(np.hypot(rel[0], rel[1]))
    phi = math.atan2(rel[1], rel[0]) + sense * (math.acos(min(1.0, radius / max(d, 1e-9))) + lead)
    radial = np.array([math.cos(phi), math.sin(phi), 0.0])
    tangent = sense * np.array([-math.sin(phi), math.cos(phi), 0.0])
    return phi, centre + radius * radial, centre_vel + speed * tangent


class CooperativePursuer:
    """One UAV's cooperative controller (see the module docstring).

    Parameters
    ----------
    params : CooperativePursuerParams
    model : chase.models.FixedWing
        The UAV's model (3D).
    index : int
        The UAV's index in the team.
    team : TeamCoordinator
        The closed loop's team layer.
    """

    def __init__(self, params: CooperativePursuerParams, model: Any, index: int, team: TeamCoordinator) -> None:
        if team is None:
            raise ValueError("team: a cooperative controller needs the scenario's [team] table")
        self.params, self.team, self.index = params, team, int(index)
        airframe: FixedWingParams = model.params
        cams = team.focal_lengths
        self._problems = {"cluster": params.tracker_params(team.n_uav, index, cams, airframe)}
        if team.spec.assignment is not None:
            self._problems["pursue"] = params.pursuit_params(team.n_uav, index, cams, airframe)
        self._trackers: dict[tuple[str, str], Any] = {}
        self.tracker = self._tracker("cluster", params.backend)
        self.pursuit = self._tracker("pursue", params.backend) if "pursue" in self._problems else None
        self.altitude = None
        if team.spec.altitude is not None:
            self.altitude = MultiTargetAltitude(team.spec.altitude.params(team.n_target, cams[index], airframe.uz,
                                                                          tuple(cams)))
        if team.spec.altitude is not None:
            params.check_watch_band(team.spec.altitude.margin)
        self.plan_dt = params.dt
        self._mode = "cluster"
        self._last: tuple[str, np.ndarray] | None = None

    def _tracker(self, mode: str, backend: str) -> Any:
        """The tracker of ``mode`` (``"cluster"``, ``"pursue"``) on ``backend``, built once."""
        key = (mode, backend)
        if key not in self._trackers:
            self._trackers[key] = build_cooperative(self._problems[mode], backend, self.params.sampling())
        return self._trackers[key]

    def _watch(self, obs: Observation, assigned: Assignment | None) -> WatchOrbit | None:
        """The team's :class:`~chase.scenarios.team.coordinator.WatchOrbit` if this UAV watches the cluster on it,
        else ``None``."""
        if assigned is None or self.params.watch_radius is None:
            return None
        watch = self.team.watch(obs)
        return watch if watch is not None and self.index in watch.trackers else None

    def resolve(self, backend: str) -> Solution | None:
        """The last update's cooperative problem (same parameters) solved by ``backend``; ``None`` before one."""
        if self._last is None:
            return None
        mode, p = self._last
        return self._tracker(mode, backend).solve_parameters(p)

    def solve(self, obs: Observation, time_limit: float | None = None) -> Solution:
        """The command for ``obs``, world-frame acceleration (m/s^2, ``(3,)``).

        ``time_limit`` is not passed on (IPOPT bounds its own iterations; the
        driver discards a solve that overruns its cap). ``extra`` holds the
        tracker's, plus ``mode`` (``"cluster"``/``"pursue"``), ``aim`` (m) and,
        with the multi-target altitude, ``J_x``, ``J_rho``, ``h_alt`` and (for
        the cluster) ``J_h``.
        """
        p, v = np.array(obs.position), np.array(obs.velocity)
        assigned = self.team.assignment(obs)
        tracker, target = self.tracker, None
        if assigned is not None and assigned.uav == self.index and self.pursuit is not None:
            tracker, target = self.pursuit, assigned.target  # the target the team assigned to this UAV
        pursuing = target is not None
        mode = "pursue" if pursuing else "cluster"
        phase = self.params.spread_phase
        if mode != self._mode:
            tracker.reset()
            self._mode = mode
        if target is not None:
            aim_vel = np.array(obs.opponent_vel[target])
            aim = np.array(obs.opponent_pos[target]) + _LEAD * aim_vel * self.params.dt
            seen, centre = obs.opponent_pos[[target]], np.array(obs.opponent_pos[target])
            rise = self.params.pursue_glide * float(np.linalg.norm(centre[:2] - p[:2]))
            lo, hi = self.params.pursue_band[0] + rise, self.params.pursue_band[1] + rise
        else:
            cluster = self.team.cluster(obs)
            if cluster is None:
                return Solution(u=np.array([0.0, 0.0, -0.5 * v[2]]), cost=math.nan, success=True, status="no_target",
                                iterations=0, solve_time=0.0, extra={"mode": "idle"})
            aim, aim_vel = cluster.centre, cluster.velocity
            seen, centre = obs.opponent_pos[cluster.members], cluster.centre
            watch = self._watch(obs, assigned)
            radius = self.params.watch_radius
            if watch is not None and radius is not None:  # _watch answers only with a watch radius
                prm = self.params
                phi, aim, aim_vel = orbit_aim(p, cluster.centre, cluster.velocity, radius, prm.watch_speed,
                                              prm.watch_lead, watch.sense)
                # Goal bearing from the orbit point: toward the centre, which keeps the UAV inside the circle.
                phase = phi + math.pi - spread_angle(self.index, self.team.n_uav)
            band = self.team.spec.altitude
            if self.altitude is not None and band is not None:  # the altitude problem comes with the team's band
                offsets = (band.h_min_offset, band.h_max_offset)
                if watch is not None and self.params.watch_band is not None:
                    offsets = self.params.watch_band
                lo, hi = offsets[0] + band.margin, offsets[1] - band.margin
        alt, z_d = None, None
        if self.altitude is not None:
            alt = self.altitude.solve(p, v, seen, h_min=centre[2] + lo, h_max=centre[2] + hi, centre=centre)
            z_d = alt.extra["h"]
        mates_p, mates_v = self.team.teammates(obs, self.params.dt)
        values = tracker.parameters(p, v, aim, aim_vel, mates_p, mates_v, z_d=z_d, spread_phase=phase)
        self._last = (mode, values)
        sol = tracker.solve_parameters(values)
        u = np.array(sol.u, dtype=float)
        extra: dict[str, Any] = {**sol.extra, "mode": mode, "aim": aim}
        if alt is None:
            return sol.replace(u=u, extra=extra)
        u[2] = alt.u[0]
        extra.update(J_x=alt.extra["J_x"], J_rho=alt.extra["J_rho"], h_alt=alt.extra["h"])
        if not pursuing:  # J_h of the cluster, the altitude cost of Fig. 6.9
            extra["J_h"] = alt.cost
        return sol.replace(u=u, success=sol.success and alt.success,
                           status=sol.status if alt.success else f"altitude:{alt.status}",
                           iterations=sol.iterations + alt.iterations, solve_time=sol.solve_time + alt.solve_time,
                           extra=extra)
