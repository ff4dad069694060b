"""The parameters of every vehicle model, validated apart from the CasADi models they configure.

Each is a frozen dataclass with units and sources, validated in ``__post_init__`` with one-line
errors naming the field. They live apart from the models (:mod:`chase.models.fixed_wing`, ...)
so that a scenario file is read and checked without CasADi; each model module re-exports its own.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from chase.models import _validate as val
from chase.models._validate import in_range, nonnegative, positive, vector

PATH_ERRORS = ("full", "cross_track")  # CascadeGains.path_error: the full error (5.13) or its cross-track part (5.18a)


@dataclass(frozen=True)
class FixedWingParams:
    """Limits of the fixed-wing UAV; defaults are thesis section 3.5.2's aircraft.

    Every optional limit is switched off by ``None``. Sources: thesis Table of
    section 3.5 (speed band, box, ``r_min``), (3.10a) for ``bank_max = pi/4``
    [257], chapter 4 for the flight-path-angle limit ``0.06 rad``.
    """

    dim: int = 3  # 2 (planar, thesis 3.2) or 3
    v_min: float = 10.0  # m/s, planar speed lower bound, (3.9a)
    v_max: float = 20.0  # m/s, planar speed upper bound, (3.9a)
    ux: tuple[float, float] = (-5.0, 6.0)  # m/s^2, tangential (body x) box, (3.9b)
    uy: tuple[float, float] = (-5.0, 5.0)  # m/s^2, normal (body y) box, (3.9c)
    uz: tuple[float, float] = (-0.5, 0.5)  # m/s^2, vertical box, (3.7c)
    r_min: float | None = 100.0  # m, minimum turn radius, (3.9e); None: no curvature limit
    bank_max: float | None = math.pi / 4  # rad, bank-angle limit folded into r_eff, (3.10a)
    turn_rate_max: float | None = None  # rad/s, (3.10b)
    sigma_max: float | None = None  # rad, flight-path-angle limit (chapter 4: 0.06)
    g: float = 9.81  # m/s^2

    def __post_init__(self) -> None:
        if self.dim not in (2, 3):
            raise ValueError(f"dim: must be 2 or 3, got {self.dim!r}")
        v_min = val.positive("v_min", self.v_min)
        v_max = val.positive("v_max", self.v_max)
        if v_min > v_max:
            raise ValueError(f"v_min: must be <= v_max ({v_max:g}), got {v_min:g}")
        for name in ("ux", "uy", "uz"):
            object.__setattr__(self, name, val.interval(name, getattr(self, name), contains_zero=True))
        if self.r_min is not None:
            val.positive("r_min", self.r_min)
        if self.bank_max is not None:
            val.in_range("bank_max", self.bank_max, 0.0, math.pi / 2, open_lo=True)
            if self.bank_max >= math.pi / 2:
                raise ValueError(f"bank_max: must be in (0, pi/2), got {self.bank_max!r}")
        if self.turn_rate_max is not None:
            val.positive("turn_rate_max", self.turn_rate_max)
        if self.sigma_max is not None:
            val.in_range("sigma_max", self.sigma_max, 0.0, math.pi / 2, open_lo=True)
        val.positive("g", self.g)


@dataclass(frozen=True)
class Hill:
    """One Gaussian hill ``height * exp(-|p_xy - centre|^2 / (2 width^2))``."""

    centre: tuple[float, float]  # m, East-North
    height: float  # m, may be negative (a valley)
    width: float  # m, standard deviation of the bump

    def __post_init__(self) -> None:
        c = val.vector("terrain.hill.centre", self.centre, 2)
        object.__setattr__(self, "centre", (float(c[0]), float(c[1])))
        val.finite("terrain.hill.height", self.height)
        val.positive("terrain.hill.width", self.width)


@dataclass(frozen=True)
class Terrain:
    """Terrain height ``h(x, y) = base + sum of hills`` (m above the datum)."""

    hills: tuple[Hill, ...] = ()
    base: float = 0.0  # m

    def __post_init__(self) -> None:
        object.__setattr__(self, "hills", tuple(h if isinstance(h, Hill) else Hill(**h) for h in self.hills))
        val.finite("terrain.base", self.base)


@dataclass(frozen=True)
class GroundTargetParams:
    """Limits of the ground target; defaults are thesis section 3.5.3's vehicle."""

    dim: int = 3  # 2 or 3 (3: altitude from terrain)
    v_gmax: float = 12.5  # m/s, planar speed limit, (3.9d)
    ax: tuple[float, float] = (-4.0, 6.0)  # m/s^2, tangential box, (3.18b)
    ay: tuple[float, float] = (-4.0, 6.0)  # m/s^2, normal box, (3.18c)
    turn_rate_max: float | None = None  # rad/s, (3.18e)
    terrain: Terrain | None = None  # None: flat ground at the initial altitude

    def __post_init__(self) -> None:
        if self.dim not in (2, 3):
            raise ValueError(f"dim: must be 2 or 3, got {self.dim!r}")
        val.positive("v_gmax", self.v_gmax)
        for name in ("ax", "ay"):
            object.__setattr__(self, name, val.interval(name, getattr(self, name), contains_zero=True))
        if self.turn_rate_max is not None:
            val.positive("turn_rate_max", self.turn_rate_max)


@dataclass(frozen=True)
class AgileTargetParams:
    """Limits of the agile target; defaults are thesis section 5.8.2's quadrotor."""

    a_min: tuple[float, float, float] = (-2.0, -2.0, -0.2)  # m/s^2, per world axis
    a_max: tuple[float, float, float] = (5.0, 2.0, 0.4)  # m/s^2, per world axis
    v_min: float = 0.0  # m/s, speed band lower bound (0: may hover)
    v_max: float = 7.0  # m/s, speed band upper bound

    def __post_init__(self) -> None:
        lo = val.vector("a_min", self.a_min, 3)
        hi = val.vector("a_max", self.a_max, 3)
        for i, axis in enumerate("xyz"):
            val.interval(f"a[{axis}]", (lo[i], hi[i]), contains_zero=True)
        object.__setattr__(self, "a_min", tuple(lo.tolist()))
        object.__setattr__(self, "a_max", tuple(hi.tolist()))
        v_min = val.nonnegative("v_min", self.v_min)
        v_max = val.positive("v_max", self.v_max)
        if v_min > v_max:
            raise ValueError(f"v_min: must be <= v_max ({v_max:g}), got {v_min:g}")


@dataclass(frozen=True)
class QuadrotorParams:
    """Physical parameters of the quadrotor, thesis section 5.2.

    5.2 prints no numbers: the defaults are the 0.18 kg frame of the thesis'
    reference [368] (``docs/deviations.md``, "Quadrotor"). The body axes are
    principal axes, so the inertia is diagonal.
    """

    mass: float = 0.18  # kg
    arm: float = 0.086  # L, m: centre of mass to rotor axis
    inertia: tuple[float, float, float] = (2.5e-4, 2.32e-4, 3.738e-4)  # (Ixx, Iyy, Izz), kg m^2
    drag_ratio: float = 0.01  # delta = k_M / k_F, m: rotor drag moment per unit thrust
    f_max: float = 2.5  # N, per rotor
    g: float = 9.81  # m/s^2

    def __post_init__(self) -> None:
        for name in ("mass", "arm", "drag_ratio", "f_max", "g"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        inertia = vector("inertia", self.inertia, 3)
        for i, value in enumerate(inertia):
            positive(f"inertia[{i}]", value)
        object.__setattr__(self, "inertia", tuple(float(v) for v in inertia))
        hover = self.mass * self.g / 4.0
        if self.f_max <= hover:
            raise ValueError(f"f_max: must be > m g / 4 = {hover:g} N so the rotors can hover, got {self.f_max!r}")

    @property
    def hover_force(self) -> float:
        """Per-rotor force at hover, ``F_i0 = m g / 4`` (5.8), N."""
        return self.mass * self.g / 4.0


@dataclass(frozen=True)
class ProjectileParams:
    """Limits and gains of the net-carrying projectile (thesis 7.5, 7.6.3).

    ``u_pmax``, ``v_pmax``, the 2 m deployment radius and the 50 m launch range are
    the thesis' numbers (7.6.3, 7.5). ``N_p``, ``k_pr`` and ``d_slow`` are not
    given by the thesis; see the module docstring for how they were chosen.
    ``v_launch`` is ours: the thesis launches with the UAV's own velocity, which
    can point away from the target; :func:`launch` adds a muzzle velocity of at
    most ``v_launch`` aimed at the collision course (``v_launch = 0`` reproduces
    the thesis).
    """

    u_pmax: float = 10.0  # m/s^2, acceleration norm limit (7.6.3)
    v_pmax: float = 20.0  # m/s, speed limit (7.6.3)
    N_p: float = 4.0  # -, navigation constant, 3..5
    k_pr: float = 1.5  # 1/s^2, retardation gain (7.18)
    d_slow: float = 12.0  # m, range at which the retardation starts (7.18's d_eng)
    capture_radius: float = 2.0  # m, net deployment and success radius (7.5)
    launch_range: float = 50.0  # m, launch when the target is this close (7.6.3)
    v_launch: float = 20.0  # m/s, largest muzzle speed relative to the UAV

    def __post_init__(self) -> None:
        positive("u_pmax", self.u_pmax)
        positive("v_pmax", self.v_pmax)
        in_range("N_p", self.N_p, 3.0, 5.0)
        nonnegative("k_pr", self.k_pr)
        nonnegative("d_slow", self.d_slow)
        positive("capture_radius", self.capture_radius)
        positive("launch_range", self.launch_range)
        nonnegative("v_launch", self.v_launch)


@dataclass(frozen=True)
class GustParams:
    """A wind gust and its turbulence (thesis 5.7.3: a 5 s gust).

    The thesis gives only the duration; the speed, start, ramp and turbulence
    numbers are ours and belong in the scenario file.
    """

    velocity: tuple[float, float, float] = (5.0, 0.0, 0.0)  # m/s, ENU gust vector w_0
    t_start: float = 0.0  # s, start of the gust window t_0
    duration: float = 5.0  # s, window length T, ramps included (5.7.3)
    ramp_time: float = 1.0  # s, cosine ramp up and down T_r, at most T / 2
    noise_std: float = 0.0  # m/s, turbulence standard deviation per axis sigma
    correlation_time: float = 1.0  # s, turbulence correlation time tau = L / V

    def __post_init__(self) -> None:
        object.__setattr__(self, "velocity", tuple(vector("velocity", self.velocity, 3).tolist()))
        nonnegative("t_start", self.t_start)
        duration = positive("duration", self.duration)
        ramp = nonnegative("ramp_time", self.ramp_time)
        if ramp > duration / 2:
            raise ValueError(f"ramp_time: must be in [0, duration / 2 = {duration / 2:g}], got {self.ramp_time!r}")
        nonnegative("noise_std", self.noise_std)
        positive("correlation_time", self.correlation_time)


@dataclass(frozen=True)
class CascadeGains:
    """Gains of the position and attitude PD loops.

    Both loops are written per unit of inertia (accelerations), so each axis is
    the second-order system ``e'' + kd e' + kp e = 0`` with natural frequency
    ``sqrt(kp)`` and damping ratio ``kd / (2 sqrt(kp))``. The defaults: position
    ``omega_n = 2.5 rad/s``, ``zeta = 1`` (no overshoot); roll and pitch
    ``omega_n = 20 rad/s``, ``zeta = 0.9``, eight times faster than the position
    loop so the cascade separates, and slow enough for a 100 Hz controller;
    yaw ``omega_n = 10 rad/s``, ``zeta = 0.9``, as the rotor drag moment gives
    little yaw authority (``delta = 0.01 m``).
    """

    kp_pos: tuple[float, float, float] = (6.25, 6.25, 6.25)  # 1/s^2
    kd_pos: tuple[float, float, float] = (5.0, 5.0, 5.0)  # 1/s
    kp_att: tuple[float, float, float] = (400.0, 400.0, 100.0)  # roll, pitch, yaw; 1/s^2
    kd_att: tuple[float, float, float] = (36.0, 36.0, 18.0)  # roll, pitch, yaw; 1/s
    tilt_max: float = 0.6  # rad: desired roll and pitch are clipped to +-tilt_max
    path_error: str = "full"  # "full" (5.13) or "cross_track" (5.18a)
    compensate_tilt: bool = False  # divide the thrust by cos(roll) cos(pitch); thesis: no

    def __post_init__(self) -> None:
        for name in ("kp_pos", "kd_pos", "kp_att", "kd_att"):
            gains = vector(name, getattr(self, name), 3)
            for i, value in enumerate(gains):
                positive(f"{name}[{i}]", value)
            object.__setattr__(self, name, tuple(float(v) for v in gains))
        tilt = positive("tilt_max", self.tilt_max)
        if tilt >= 0.5 * np.pi:
            raise ValueError(f"tilt_max: must be in (0, pi/2) rad, got {self.tilt_max!r}")
        object.__setattr__(self, "tilt_max", tilt)
        if not isinstance(self.compensate_tilt, bool):
            raise ValueError(f"compensate_tilt: must be True or False, got {self.compensate_tilt!r}")
        if self.path_error not in PATH_ERRORS:
            raise ValueError(f"path_error: must be one of {PATH_ERRORS}, got {self.path_error!r}")


@dataclass(frozen=True)
class AutopilotGains:
    """Gains and limits of the fixed-wing autopilot (:mod:`chase.models.fixed_wing_autopilot`).

    Not from the thesis, whose UAV is a point mass: tuned on JSBSim's J3Cub at 25-35 m/s
    (``docs/models.md``, "Fixed-wing autopilot"). Surface commands are JSBSim's normalised
    ``[-1, 1]`` (throttle ``[0, 1]``), so the attitude gains are per radian of error.
    The speed and height loops are a total-energy law: the throttle drives the specific
    energy rate ``dV/dt / g + gamma`` to its demand, the pitch the balance ``gamma - dV/dt / g``.
    """

    k_phi: float = 1.5  # 1/rad, aileron per rad of bank error
    k_p: float = 0.3  # s/rad, aileron per rad/s of roll rate
    k_theta: float = 2.0  # 1/rad, elevator per rad of pitch error
    k_q: float = 0.5  # s/rad, elevator per rad/s of pitch rate
    k_r: float = 1.0  # s/rad, rudder per rad/s of yaw rate beyond the turn's
    k_beta: float = 3.0  # 1/rad, rudder per rad of sideslip
    tau_speed: float = 3.0  # s, time constant of the speed error's rate demand
    tau_height: float = 4.0  # s, time constant of the height error's climb-rate demand
    k_thr: float = 4.0  # throttle per unit of specific energy rate error
    k_thr_i: float = 1.0  # 1/s, throttle integrator gain
    k_pitch: float = 1.0  # rad of pitch per unit of energy balance rate error
    k_pitch_i: float = 0.5  # 1/s, pitch integrator gain
    pitch_max: float = 0.35  # rad, pitch command limit (both signs)
    climb_max: float = 3.0  # m/s, climb and sink rate limit of the height law
    speed_rate_max: float = 1.5  # m/s^2, limit of the speed rate demand
    leash_speed: float = 3.0  # m/s, largest gap between the reference speed and the speed
    leash_height: float = 15.0  # m, largest gap between the reference height and the height
    g: float = 9.81  # m/s^2

    def __post_init__(self) -> None:
        for name in ("k_phi", "k_p", "k_theta", "k_q", "k_thr", "k_pitch", "tau_speed", "tau_height", "climb_max",
                     "speed_rate_max", "leash_speed", "leash_height", "g"):
            positive(name, getattr(self, name))
        for name in ("k_r", "k_beta", "k_thr_i", "k_pitch_i"):
            nonnegative(name, getattr(self, name))
        in_range("pitch_max", self.pitch_max, 0.0, math.pi / 4, open_lo=True)
