"""The ``[team]`` table of a scenario: what a team of cooperating UAVs shares (thesis chapter 6).

::

    [team]
    focal_lengths = [0.05, 0.06, 0.07]   # m, one camera per UAV (6.6.2)
    sensor_size = 0.036                  # m, side of the square image sensor
    [team.safety_filter]                 # the OSQP filter over every UAV command ("none": off)
    steps = 10
    [team.altitude]                      # multi-target altitude while tracking a cluster (6.20-6.29)
    h_min_offset = 50.0
    h_max_offset = 70.0
    [team.assignment]                    # break-away task assignment (6.32-6.33)
    facility = [400.0, 300.0, 0.0]

Field of view. Each UAV carries a nadir camera of focal length ``f_c`` on a
square sensor of side ``s``; a target counts as in view when it lies in the
cone of half-angle ``atan(s / (2 f_c))``, the circle inscribed in the square
footprint (so the count does not depend on the camera's yaw). The default
``s = 36 mm`` is the long side of a full-frame sensor: with the thesis' 50,
60, 70 mm lenses the half-angles are 19.8, 16.7 and 14.4 degrees.

:func:`check_team` holds the checks that need the whole scenario (one entry
per UAV, identical airframes under one filter, enough targets for a cluster).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from chase.models import _validate as val
from chase.models.params import FixedWingParams
from chase.ocp.altitude.params import MultiTargetAltitudeParams
from chase.solvers.params import SafetyFilterParams

DEFAULT_FOCAL_LENGTH = 0.05  # m, the shortest lens of 6.6.2, for a team that gives none


_SUM_TOL = 1e-9  # of the assignment weights' sum (6.33)

@dataclass(frozen=True)
class SafetyFilterSpec:
    """Table ``[team.safety_filter]``: :class:`chase.solvers.safety.filter.SafetyFilter` over all UAVs.

    The filter runs after every UAV's driver (so after any fallback) with the
    control interval as its step; the defaults are thesis 6.6.1's separations.
    """

    steps: int = 10  # separations checked at dt_ctrl, 2 dt_ctrl, ..., steps dt_ctrl
    d_min_uav: float = 6.0  # m, UAV-UAV separation
    d_min_target: float = 10.0  # m, UAV-target separation
    penalty: float = 1e2  # m/s^2, exact penalty on a separation that cannot be restored in time

    def __post_init__(self) -> None:
        self.params(1.0, FixedWingParams())

    def params(self, dt: float, airframe: FixedWingParams) -> SafetyFilterParams:
        """The filter's parameters for control interval ``dt`` (s) and the team's airframe."""
        return SafetyFilterParams(dt=dt, steps=self.steps, d_min_uav=self.d_min_uav,
                                  d_min_target=self.d_min_target, penalty=self.penalty, uav=airframe)


@dataclass(frozen=True)
class ClusterAltitudeSpec:
    """Table ``[team.altitude]``: each UAV's :class:`chase.ocp.altitude.multi_target.MultiTargetAltitude`.

    The band is ``h_c + h_min_offset <= h <= h_c + h_max_offset`` with ``h_c``
    the cluster's altitude (its mean target altitude), thesis 6.6.2. The
    UAVs aim inside it by ``margin`` on each side: ``J_h`` (6.20) is often
    smallest on the band's edge, where a UAV would otherwise sit on the line.
    """

    h_min_offset: float = 50.0  # m above the cluster
    h_max_offset: float = 70.0  # m above the cluster
    rho_lim: float = math.radians(70.0)  # rad, worst admissible off-vertical angle
    pr_ratio: float = 30.0  # p_rmax / p_rlim, used when p_rlim is none
    p_rlim: float | None = None  # a fixed calibration constant instead of p_rmax / pr_ratio
    # Algorithm 3 takes one p_rlim for the team, so by default the longest lens's p_rmax sets it and f_c stays in J_x
    p_rlim_lens: str = "team"  # whose p_rmax sets p_rlim: "team" (the longest lens) or "own" (f_c cancels from J_x)
    lookahead: float = 2.0  # s
    w_band: float = 100.0  # exact penalty on leaving the band
    band_checks: int = 1  # points along the look-ahead where the band holds (1: at its end, as printed)
    margin: float = 0.0  # m, the UAVs aim this far inside the band

    def __post_init__(self) -> None:
        lo = val.positive("h_min_offset", self.h_min_offset)
        if val.finite("h_max_offset", self.h_max_offset) <= lo:
            raise ValueError(f"h_max_offset: must be > h_min_offset ({lo:g}), got {self.h_max_offset!r}")
        if self.p_rlim_lens not in ("team", "own"):
            raise ValueError(f"p_rlim_lens: must be 'team' or 'own', got {self.p_rlim_lens!r}")
        if not 0 <= val.finite("margin", self.margin) < (self.h_max_offset - lo) / 2:
            raise ValueError(f"margin: must be in [0, {(self.h_max_offset - lo) / 2:g}), got {self.margin!r}")
        self.params(1, DEFAULT_FOCAL_LENGTH, (-1.0, 1.0), (DEFAULT_FOCAL_LENGTH,))

    def params(self, n_targets: int, f_c: float, uz: tuple[float, float],
               team_lenses: tuple[float, ...]) -> MultiTargetAltitudeParams:
        """One UAV's problem settings: ``n_targets`` slots, focal length ``f_c`` (m), vertical box ``uz``
        (m/s^2) and every UAV's focal length ``team_lenses`` (m; the longest sets ``p_rlim`` with ``"team"``)."""
        f_ref = max(team_lenses) if self.p_rlim_lens == "team" else None
        return MultiTargetAltitudeParams(n_targets=n_targets, f_c=f_c, rho_lim=self.rho_lim,
                                         pr_ratio=self.pr_ratio, p_rlim=self.p_rlim, f_ref=f_ref,
                                         lookahead=self.lookahead,
                                         uz=uz, w_band=self.w_band, band_checks=self.band_checks)


@dataclass(frozen=True)
class TeamSpec:
    """Table ``[team]`` (see the module docstring)."""

    focal_lengths: tuple[float, ...] | None = None  # m, one per UAV; none: 0.05 each
    sensor_size: float = 0.036  # m, side of the square image sensor
    safety_filter: SafetyFilterSpec | None = SafetyFilterSpec()
    altitude: ClusterAltitudeSpec | None = None  # none: a single target's J_alt (6.16)
    assignment: TaskAssignmentParams | None = None  # none: no break-away pursuit
    arrive_radius: float = 10.0  # m, a break-away target this close to the facility has reached it
    intercept_radius: float = 10.0  # m, the pursuer this close to it has intercepted it

    def __post_init__(self) -> None:
        if self.focal_lengths is not None:
            if not self.focal_lengths:
                raise ValueError("focal_lengths: must have one entry per UAV, got none")
            for k, f in enumerate(self.focal_lengths):
                val.positive(f"focal_lengths[{k}]", f)
        val.positive("sensor_size", self.sensor_size)
        val.positive("arrive_radius", self.arrive_radius)
        val.positive("intercept_radius", self.intercept_radius)

    def cameras(self, n_uav: int) -> tuple[float, ...]:
        """Every UAV's focal length, m."""
        return self.focal_lengths if self.focal_lengths is not None else (DEFAULT_FOCAL_LENGTH,) * n_uav

    def fov_half_angles(self, n_uav: int) -> tuple[float, ...]:
        """Every UAV's camera half-angle ``atan(s / (2 f_c))``, rad."""
        return tuple(math.atan(self.sensor_size / (2.0 * f)) for f in self.cameras(n_uav))


def check_team(scenario: Any) -> None:
    """The checks of ``[team]`` that need the whole scenario; one-line ``ValueError``.

    Called by :class:`chase.scenarios.config.scenario.Scenario` on every load.
    """
    team: TeamSpec | None = scenario.team
    cooperative = [i for i, u in enumerate(scenario.uav) if u.controller.type == "cooperative"]
    if team is None:
        if cooperative:
            raise ValueError(f"team: uav[{cooperative[0]}] has a cooperative controller, which needs a [team] table")
        referenced = [i for i, u in enumerate(scenario.uav) if u.driver.reference == "cooperative"]
        if referenced:
            raise ValueError(f"uav[{referenced[0]}].driver.reference: the cooperative controller needs a [team] "
                             "table")
        return
    n = len(scenario.uav)
    if team.focal_lengths is not None and len(team.focal_lengths) != n:
        raise ValueError(f"team.focal_lengths: must have one entry per UAV ({n}), got {len(team.focal_lengths)}")
    for i in cooperative:
        if scenario.uav[i].params.dim != 3:
            raise ValueError(f"uav[{i}].dim: a cooperative controller needs a 3D UAV, got {scenario.uav[i].params.dim}")
    if team.safety_filter is not None:
        first = scenario.uav[0].params
        for i, u in enumerate(scenario.uav):
            if not isinstance(u.params, FixedWingParams):
                raise ValueError(f"uav[{i}].model: the safety filter needs fixed-wing UAVs, got {u.model!r}")
            if u.params != first:
                raise ValueError(f"uav[{i}]: the safety filter needs every UAV on the airframe of uav[0]")
    if team.altitude is not None and not scenario.target:
        raise ValueError("team.altitude: the multi-target altitude needs at least one target")
    if team.altitude is not None:
        for i in cooperative:
            scenario.uav[i].controller.params.check_watch_band(team.altitude.margin,
                                                                f"uav[{i}].controller.watch_band")
    if team.assignment is not None and len(scenario.target) < 2:
        raise ValueError(f"team.assignment: a break-away needs a cluster of at least 2 targets, "
                         f"got {len(scenario.target)}")


@dataclass(frozen=True)
class TaskAssignmentParams:
    """Risk, suitability and detection parameters; the thesis gives no values.

    ``facility`` defaults to the chapter 7 facility (ours; the thesis gives
    none), ``k`` makes the risk
    fall to ``1/e`` at 100 m.
    """

    facility: tuple[float, float, float] = (40.0, 120.0, 0.0)  # m, the protected facility
    k: float = 0.01  # 1/m, risk rate of (6.32)
    w_pos: float = 0.5  # weight of proximity in (6.33)
    w_vel: float = 0.2  # weight of speed in (6.33)
    w_int: float = 0.3  # weight of heading alignment in (6.33)
    d_ref: float = 200.0  # m, proximity scale of F_pos
    v_ref: float = 20.0  # m/s, speed at which F_vel saturates
    r_break: float = 40.0  # m, distance from the others' centroid that counts as having left
    v_toward: float = 0.5  # m/s, speed toward the facility that counts as heading for it

    def __post_init__(self) -> None:
        object.__setattr__(self, "facility", tuple(val.vector("facility", self.facility, 3).tolist()))
        val.positive("k", self.k)
        weights = [val.nonnegative(n, getattr(self, n)) for n in ("w_pos", "w_vel", "w_int")]
        if abs(sum(weights) - 1.0) > _SUM_TOL:
            raise ValueError(f"w_pos + w_vel + w_int: must equal 1, got {sum(weights):g}")
        for name in ("d_ref", "v_ref", "r_break"):
            val.positive(name, getattr(self, name))
        val.nonnegative("v_toward", self.v_toward)
