"""The parameter tables of every pursuer (``[uav.controller]``), validated apart from the pursuers.

A pursuer builds CasADi problems and solvers; its table is read and checked with the scenario
file, before anything is built, so the tables live here, importable without CasADi. Each
pursuer module re-exports its own.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from typing import Any, Literal

import numpy as np

from chase.models import _validate as val
from chase.models.params import FixedWingParams
from chase.ocp.altitude.laws import FPAParams, ImageSizeParams, altitude_law
from chase.ocp.altitude.params import AltitudeParams
from chase.ocp.cooperative.params import CooperativeParams
from chase.ocp.horizon.tracking import TrackingProblem
from chase.ocp.nlp.backend import as_backend
from chase.solvers.params import GradientOCParams, RandomShootingParams, SamplingParams

# The pursuit tracker's UAV-target term and constraint are switched off by
# shrinking them to this (m); CooperativeParams needs them positive.
_NO_SEPARATION = 0.1

LAWS = ("none", "option1", "option2", "option3", "image_size", "ocp")


_LAW_KEYS: dict[str, tuple[str, ...]] = {
    "none": (),
    "option1": ("z_d", "h_d", "sigma_max", "z_scale_min"),
    "option2": ("z_d", "h_d", "sigma_max", "tau"),
    "option3": ("z_d", "h_d", "sigma_max"),
    "image_size": ("h_d", "x_sw", "f_c", "kp", "kd"),
    "ocp": ("z_d", "h_d", "sigma_max", "lambda_a", "lambda_v"),
}


_OCP_FIELDS = frozenset(f.name for f in fields(AltitudeParams))


_OPTIONAL = ("z_d", "h_d", "sigma_max", "z_scale_min", "tau", "x_sw", "f_c", "kp", "kd", "lambda_a", "lambda_v")


@dataclass(frozen=True)
class AltitudeSpec:
    """Which altitude law closes the vertical channel, and its parameters (thesis chapter 4).

    Unset (``None``) parameters take the law's own defaults
    (:mod:`chase.ocp.altitude.laws`, :class:`chase.ocp.altitude.problem.AltitudeParams`);
    ``sigma_max`` defaults to the airframe's flight-path-angle limit when it
    has one. A parameter the chosen law does not take is an error.
    """

    law: Literal["none", "option1", "option2", "option3", "image_size", "ocp"] = "none"  # "none": level flight
    z_d: float | None = None  # m, absolute desired altitude (4.4.1: 300 m); None: z_g + h_d
    h_d: float | None = None  # m, desired height above the target (4.4.2: 150 m)
    band: float = 20.0  # m, half-width h of the band z_d +- h (Fig. 4.1): the ocp law's constraint and the metrics'
    sigma_max: float | None = None  # rad, FPA limit of the law; None: the airframe's, else 0.06
    z_scale_min: float | None = None  # m, option 1's guard of z_d = z_g
    tau: float | None = None  # s, option 2's time constant
    x_sw: float | None = None  # m, target size in the world (image_size, 4.4.2: 10 m)
    f_c: float | None = None  # m, focal length (image_size, 4.4.2: 0.2 m)
    kp: float | None = None  # 1/s, image-size proportional gain
    kd: float | None = None  # -, image-size derivative gain
    lambda_a: float | None = None  # m^2, ocp law's FPA-term weight (6.16)
    lambda_v: float | None = None  # s^2, ocp law's vertical-speed weight (6.16)
    tau_v: float | None = None  # s, time constant of the vertical-speed loop (>= dt_ctrl); None: dt_ctrl

    def __post_init__(self) -> None:
        if self.law not in LAWS:
            raise ValueError(f"law: must be one of {', '.join(LAWS)}, got {self.law!r}")
        allowed = _LAW_KEYS[self.law]
        for name in _OPTIONAL:
            if getattr(self, name) is not None and name not in allowed:
                raise ValueError(f"{name}: not a parameter of law {self.law!r} (it takes: "
                                 f"{', '.join(allowed) or 'none'})")
        val.positive("band", self.band)
        if self.tau_v is not None:
            val.positive("tau_v", self.tau_v)
        if self.z_d is not None and self.h_d is not None:
            raise ValueError("z_d: give either z_d (absolute) or h_d (above the target), not both")
        if self.law in ("option1", "option2", "option3", "ocp") and self.z_d is None and self.h_d is None:
            raise ValueError(f"z_d: law {self.law!r} needs z_d or h_d")
        if self.law != "none":
            self.law_params(None)  # the law's own validation, at load time

    def law_params(self, airframe_sigma: float | None) -> dict[str, float]:
        """Keyword parameters of the law (:func:`chase.ocp.altitude.laws.altitude_law`, or
        :class:`chase.ocp.altitude.problem.AltitudeParams` for ``"ocp"``), validated by it."""
        out = {k: getattr(self, k) for k in _LAW_KEYS[self.law] if getattr(self, k) is not None}
        if "sigma_max" in _LAW_KEYS[self.law] and "sigma_max" not in out and airframe_sigma is not None:
            out["sigma_max"] = airframe_sigma
        if self.law == "ocp":
            out = {k: v for k, v in out.items() if k in _OCP_FIELDS}
            AltitudeParams(**out)
        elif self.law != "none":
            altitude_law(self.law, **out)
        return out

    def desired_altitude(self, z_g: float | np.ndarray) -> float | np.ndarray:
        """``z_d``, or ``z_g + h_d`` (with the law's default ``h_d`` when unset), m."""
        z_g = np.asarray(z_g, dtype=float)
        if self.z_d is not None:
            out = np.full(z_g.shape, self.z_d)
        else:
            default = ImageSizeParams().h_d if self.law == "image_size" else FPAParams().h_d
            out = z_g + (self.h_d if self.h_d is not None else default)
        return float(out) if out.ndim == 0 else out


BACKENDS = ("opti", "sampling")


TRACKER_BOUNDS = ("v_min", "v_max", "r_min")  # adaptive bounds the tracker takes per solve (thesis 5.6)


@dataclass(frozen=True)
class MinMaxPursuerParams:
    """Table ``[uav.controller]`` with ``type = "minmax"``; the airframe limits come from the UAV's model.

    ``v_gmax`` is what the tracker assumes of the target (its ``c = v_gmax dt``);
    the tracker ignores the target's acceleration limits (thesis, below 3.13).
    """

    mode: Literal["2d", "moving_frame", "native3d"] = "2d"
    backend: Literal["opti", "sampling"] = "opti"
    dt: float = 2.0  # s, prediction interval of the two-step problem
    v_gmax: float = 10.0  # m/s, target top speed assumed by the tracker
    target_model: Literal["kim", "flee"] = "kim"
    n_sam: int = 1000  # sampling backend: interior samples (the thesis' n_sam; the reference uses 1000)
    n_edge: int | None = None  # sampling backend: samples per edge or arc; None: n_sam // 10 (the reference's 100)
    altitude: AltitudeSpec = field(default_factory=AltitudeSpec)

    def __post_init__(self) -> None:
        val.positive("dt", self.dt)
        val.positive("v_gmax", self.v_gmax)
        self.sampling()

    def sampling(self) -> SamplingParams:
        """The sampling backend's settings (validated by :class:`chase.solvers.sampling.SamplingParams`)."""
        return SamplingParams(n_sam=self.n_sam, n_edge=self.n_edge)


Box = tuple[float, float, float]


@dataclass(frozen=True)
class HorizonParams:
    """Keys common to the three horizon pursuers (table ``[uav.controller]``).

    A scenario that uses only these keys can switch ``type`` alone, which is
    how ``chase compare`` pairs the controllers on identical runs.
    """

    N: int = 20  # stages of the horizon
    dt: float = 0.2  # s, stage length
    u_min: Box | None = None  # m/s^2, world-frame box; None: from the airframe
    u_max: Box | None = None  # m/s^2
    v_max: float | None = None  # m/s, speed limit on the plan; None: the airframe's v_max
    w_pos: float = 1.0  # weight of |p_k - r_k|^2 dt, (7.10)
    w_u: float = 0.1  # weight of |u_k|^2 dt
    w_final: float = 10.0  # weight of |p_N - r_N|^2
    adaptive: bool = False  # adapt the weights to the tracking error (7.8)
    e_ref: float = 20.0  # m, error at which half the adaptation applies
    adapt_gain: float = 1.0  # largest relative change of each weight

    def __post_init__(self) -> None:
        if (self.u_min is None) != (self.u_max is None):
            raise ValueError("u_min: give both u_min and u_max, or neither (then both come from the airframe)")
        # TrackingProblem holds the checks of N, dt, the box, v_max and the weights.
        placeholder = {} if self.u_min is None or self.u_max is None else {"u_min": self.u_min, "u_max": self.u_max}
        TrackingProblem(N=self.N, dt=self.dt, v_max=1.0 if self.v_max is None else self.v_max,
                        w_pos=self.w_pos, w_u=self.w_u, w_final=self.w_final, **placeholder)
        if not isinstance(self.adaptive, bool):
            raise ValueError(f"adaptive: must be true or false, got {self.adaptive!r}")
        val.positive("e_ref", self.e_ref)
        val.nonnegative("adapt_gain", self.adapt_gain)

    def problem(self, model: Any) -> dict[str, Any]:
        """Keyword arguments of :class:`chase.ocp.horizon.tracking.TrackingProblem`, limits resolved from ``model``."""
        u_min, u_max = self.u_min, self.u_max
        if u_min is None:
            p = model.params
            a = min(-p.ux[0], p.ux[1], -p.uy[0], p.uy[1])
            uz = p.uz if model.dim == 3 else (0.0, 0.0)
            u_min, u_max = (-a, -a, uz[0]), (a, a, uz[1])
        v_max = float(model.params.v_max) if self.v_max is None else self.v_max
        return {"N": self.N, "dt": self.dt, "u_min": u_min, "u_max": u_max, "v_max": v_max,
                "w_pos": self.w_pos, "w_u": self.w_u, "w_final": self.w_final}


@dataclass(frozen=True)
class NMPCPursuerParams(HorizonParams):
    """The NMPC pursuer: backend, iteration and time caps, soft terminal constraint."""

    backend: str = "ipopt"  # "ipopt", "fatrop", "sqpmethod", "sqpmethod:<qrqp|hpipm|osqp>", "osqp" or "gradient"
    max_iter: int = 200  # solver iterations per solve
    max_cpu_time: float = 1.0  # s per solve (IPOPT only)
    soft_terminal: bool = False  # add the L1 soft terminal constraint (7.8d relaxed)
    terminal_penalty: float = 1e3  # penalty on its slack

    def __post_init__(self) -> None:
        super().__post_init__()
        try:
            backend = as_backend(self.backend)
        except ValueError:
            raise ValueError("backend: must be ipopt, fatrop, sqpmethod, sqpmethod:<qrqp|hpipm|osqp>, osqp or "
                             f"gradient, got {self.backend!r}") from None
        dataclasses.replace(backend, max_iter=self.max_iter, max_cpu_time=self.max_cpu_time)
        if not isinstance(self.soft_terminal, bool):
            raise ValueError(f"soft_terminal: must be true or false, got {self.soft_terminal!r}")
        val.positive("terminal_penalty", self.terminal_penalty)


@dataclass(frozen=True)
class GradientPursuerParams(HorizonParams):
    """The gradient optimal-control pursuer (Algorithm 6 on the NMPC's constrained problem)."""

    mode: Literal["receding", "open_loop"] = "receding"
    max_iter: int = 5000  # gradient steps per plan, over all multiplier updates
    pg_tol: float = 1e-6  # m/s^2, projected-gradient norm of the Lagrangian at which a plan is optimal
    feas_tol: float = 1e-7  # m/s, speed-limit violation (and complementarity) at which a plan is feasible
    penalty: float = 10.0  # initial augmented-Lagrangian penalty on the speed limit, cost per (m/s)^2

    def __post_init__(self) -> None:
        super().__post_init__()
        GradientOCParams(max_iter=self.max_iter, pg_tol=self.pg_tol, feas_tol=self.feas_tol, penalty=self.penalty)


@dataclass(frozen=True)
class RandomShootingPursuerParams(HorizonParams):
    """The sampling pursuer (random shooting refined by cross-entropy); defaults sized for a closed loop."""

    n_samples: int = 200  # candidates per iteration
    n_elite: int = 20  # elite plans per iteration
    n_iter: int = 15  # iterations per solve
    std_init: float = 0.5  # initial spread of a cold start, fraction of the box half-width
    std_warm: float = 0.2  # initial spread of a warm start, same units
    speed_penalty: float = 1e5  # L1 speed-limit penalty per m/s

    def __post_init__(self) -> None:
        super().__post_init__()
        RandomShootingParams(n_samples=self.n_samples, n_elite=self.n_elite, n_iter=self.n_iter,
                             std_init=self.std_init, std_warm=self.std_warm, speed_penalty=self.speed_penalty)


@dataclass(frozen=True)
class PursuitParams:
    """Gains shared by the baseline pursuers (table ``[uav.controller]``)."""

    speed: float | None = None  # m/s, commanded planar speed; None: the model's v_max
    tau_speed: float = 2.0  # s, time constant of the speed hold
    altitude_offset: float | None = None  # m, hold this height above the target; None: intercept
    tau_z: float = 5.0  # s, time constant of the vertical channel
    fpa_max: float = 0.5  # rad, steepest flight-path angle the intercept's vertical channel commands
    heading_gain: float = 0.5  # 1/s, pure pursuit's turn rate per radian of heading error

    def __post_init__(self) -> None:
        if self.speed is not None:
            val.positive("speed", self.speed)
        val.positive("tau_speed", self.tau_speed)
        if self.altitude_offset is not None:
            val.finite("altitude_offset", self.altitude_offset)
        val.positive("tau_z", self.tau_z)
        val.in_range("fpa_max", self.fpa_max, 0.0, math.pi / 2, open_lo=True)
        val.positive("heading_gain", self.heading_gain)


@dataclass(frozen=True)
class PurePursuitParams(PursuitParams):
    """Pure pursuit: turn the velocity toward the line of sight."""


@dataclass(frozen=True)
class ProportionalNavigationParams(PursuitParams):
    """Pure proportional navigation: turn at N times the line-of-sight rate."""

    gain: float = 4.0  # navigation constant N (3-5 is usual)

    def __post_init__(self) -> None:
        super().__post_init__()
        val.in_range("gain", self.gain, 0.0, 10.0, open_lo=True)


@dataclass(frozen=True)
class CooperativePursuerParams:
    """Table ``[uav.controller]`` with ``type = "cooperative"``: the fields of
    :class:`chase.ocp.cooperative.params.CooperativeParams`.

    The airframe comes from the UAV, ``n_uav``, ``index`` and the focal
    lengths from the scenario (``[team]``).
    """

    w1: float = 0.5  # weight of J_tr (6.3)
    w2: float = 0.3  # weight of J_avd
    w3: float = 0.2  # weight of J_alt
    dt: float = 2.0  # s, prediction interval
    v_gmax: float = 5.0  # m/s, target's assumed top speed
    d_min_uav: float = 6.0  # m, hard UAV-UAV separation
    d_min_target: float = 10.0  # m, hard UAV-target separation
    d_warn_target: float = 20.0  # m, where the UAV-target term starts
    k_a: float = 2.0  # avoidance gain of (6.10b)
    a_ref: float = 5.0  # m/s^2, normalises J_uu
    k_spread: float = 1.0  # weight of the angular spread inside J_avd
    spread_phase: float = 0.0  # rad, rotation of the spread goals (6.14c)
    z_offset: float = 200.0  # m, desired height above the aim (6.16)
    h_band: float = 20.0  # m, altitude error at which J_alt's first term is 1
    lambda_a: float = 1e4  # m^2, FPA term weight of (6.16)
    lambda_v: float = 1.0  # s^2, vertical-speed weight of (6.16)
    pursue_band: tuple[float, float] = (2.0, 6.0)  # m above a break-away target while intercepting it
    pursue_glide: float = 0.0  # m/m, the band's rise per metre of horizontal distance to the target
    pursue_w1: float = 0.6  # weights while intercepting (w2 = 1 - w1 - w3)
    pursue_w3: float = 0.3
    watch_radius: float | None = None  # m, the trackers' loiter about the centre in a pursuit; None: aim at the centre
    watch_speed: float = 5.0  # m/s, speed of the orbit point along the circle
    watch_lead: float = 0.5  # rad, the orbit point's lead on the circle beyond the tangent point
    watch_band: tuple[float, float] | None = None  # m above the cluster while watching; None: [team.altitude]'s
    backend: Literal["opti", "sampling"] = "opti"  # IPOPT, or the sampling reference on the same J_comb
    n_sam: int = 1000  # sampling backend: interior samples (the thesis' n_sam)
    n_edge: int | None = None  # sampling backend: samples per edge or arc; None: n_sam // 10

    def __post_init__(self) -> None:
        self.sampling()
        airframe = FixedWingParams(dim=3)
        self.tracker_params(1, 0, (0.05,), airframe)
        self.pursuit_params(1, 0, (0.05,), airframe)
        val.finite("spread_phase", self.spread_phase)
        val.nonnegative("pursue_glide", self.pursue_glide)
        lo, _ = val.interval("pursue_band", self.pursue_band)
        if lo <= 0:
            raise ValueError(f"pursue_band: must lie above the target (0 < lo < hi), got {list(self.pursue_band)}")
        if self.watch_radius is not None:
            val.positive("watch_radius", self.watch_radius)
        val.positive("watch_speed", self.watch_speed)
        val.in_range("watch_lead", self.watch_lead, 0.0, math.pi / 2)
        if self.watch_band is not None:
            lo, hi = val.interval("watch_band", self.watch_band)
            if not 0 < lo < hi:
                raise ValueError(f"watch_band: must lie above the cluster (0 < lo < hi), got {list(self.watch_band)}")

    def check_watch_band(self, margin: float, field: str = "watch_band") -> None:
        """Require ``watch_band`` wider than twice ``[team.altitude]``'s ``margin`` (m), the UAVs aiming inside it."""
        if self.watch_band is not None and self.watch_band[1] - self.watch_band[0] <= 2 * margin:
            raise ValueError(f"{field}: must be wider than twice [team.altitude]'s margin ({2 * margin:g}), "
                             f"got {list(self.watch_band)}")

    def sampling(self) -> SamplingParams:
        """The sampling backend's settings (validated by :class:`chase.solvers.sampling.SamplingParams`)."""
        return SamplingParams(n_sam=self.n_sam, n_edge=self.n_edge)

    def tracker_params(self, n_uav: int, index: int, focal_lengths: tuple[float, ...],
                       airframe: FixedWingParams) -> CooperativeParams:
        """The cluster tracker's :class:`~chase.ocp.cooperative.problem.CooperativeParams`."""
        # ``backend`` here picks opti or sampling; CooperativeParams' is the NLP backend (its default).
        own = {f.name: getattr(self, f.name) for f in dataclasses.fields(CooperativeParams)
               if f.name in {g.name for g in dataclasses.fields(self)} - {"backend"}}
        try:
            return CooperativeParams(n_uav=n_uav, index=index, focal_lengths=focal_lengths, uav=airframe, **own)
        except ValueError as exc:
            if str(exc).startswith("w1, w2, w3"):
                raise ValueError(str(exc).replace("w1, w2, w3", "w1", 1)) from None
            raise

    def pursuit_params(self, n_uav: int, index: int, focal_lengths: tuple[float, ...],
                       airframe: FixedWingParams) -> CooperativeParams:
        """The break-away pursuit tracker's parameters: own weights and aim, no UAV-target separation."""
        w2 = 1.0 - self.pursue_w1 - self.pursue_w3
        if min(self.pursue_w1, self.pursue_w3, w2) < 0 or max(self.pursue_w1, self.pursue_w3) > 1:
            raise ValueError(f"pursue_w1: pursue_w1 and pursue_w3 must be >= 0 with a sum <= 1, "
                             f"got {self.pursue_w1!r} and {self.pursue_w3!r}")
        base = self.tracker_params(n_uav, index, focal_lengths, airframe)
        return dataclasses.replace(base, w1=self.pursue_w1, w2=w2, w3=self.pursue_w3,
                                   z_offset=0.5 * (self.pursue_band[0] + self.pursue_band[1]), k_spread=0.0,
                                   d_min_target=_NO_SEPARATION, d_warn_target=2 * _NO_SEPARATION)
