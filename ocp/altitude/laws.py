"""Altitude laws of chapter 4: vertical-velocity commands for the fixed-wing UAV (thesis 4.2-4.3).

Every law maps ``(uav_pos, uav_vel, target_pos, target_vel) -> vz_cmd`` (m/s,
East-North-Up, positions in m, velocities in m/s) and has ``reset()``, so a
scenario picks one by name through :func:`altitude_law` and the closed loop
calls all of them the same way. :func:`vertical_command_to_uz` then turns the
command into the vertical acceleration ``u_z`` the airframe can fly.

The desired altitude is ``z_d`` when given (absolute, m), else ``z_g + h_d``
(a height above the target), so the same law serves chapter 4's fixed
``z_d = 300 m`` and chapter 6's ``z_d = z_g + 200 m``.

- Option 1 (4.1)-(4.3): ``sigma = clip((z_d - z_a) / |z_d - z_g|, +-sigma_max)``.
- Option 2 (4.4)-(4.5), relative to the desired altitude so that it converges:
  ``sigma = clip(atan((z_d - z_a) / (|v| tau)), +-sigma_max)``.
- Option 3 (4.17): ``sigma = sign(z_d - z_a) atan(|z_d - z_a| / sqrt(d_h^2 - (z_d - z_g)^2))``,
  ``+-sigma_max`` when ``d_h <= |z_d - z_g|``.
- Image-size PD (4.18)-(4.23): drives the image size ``x_si = x_sw f_c / (z_a - z_g)``
  to ``x_si_des = x_sw f_c / h_d``.

The three flight-path-angle (FPA) options command ``v_z = |v_xy| tan(sigma)`` (4.3d).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any, Generic, Protocol, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from chase.models import _validate as val
from chase.models.params import FixedWingParams

# Keeps option 2's division by the speed defined at rest; far below any flight speed.
_EPS = 1e-9


class AltitudeLaw(Protocol):
    """What the closed loop needs from an altitude law."""

    def __call__(self, uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike,
                 target_vel: ArrayLike) -> float: ...

    def reset(self) -> None: ...


def _sigma_max(value: float) -> float:
    return val.in_range("sigma_max", value, 0.0, math.pi / 2, open_lo=True)


@dataclass(frozen=True)
class FPAParams:
    """Parameters shared by the FPA options (thesis 4.2); option 3 uses exactly these.

    Attributes
    ----------
    sigma_max : float
        FPA limit, rad, in ``(0, pi/2]``; 0.06 in chapter 4.
    h_d : float
        Desired height above the target, m (>= 0); used when ``z_d`` is None.
    z_d : float or None
        Absolute desired altitude, m; when given it replaces ``z_g + h_d``.
    """

    sigma_max: float = 0.06  # rad
    h_d: float = 200.0  # m
    z_d: float | None = None  # m

    def __post_init__(self) -> None:
        object.__setattr__(self, "sigma_max", _sigma_max(self.sigma_max))
        object.__setattr__(self, "h_d", val.nonnegative("h_d", self.h_d))
        if self.z_d is not None:
            object.__setattr__(self, "z_d", val.finite("z_d", self.z_d))

    def desired_altitude(self, z_g: float) -> float:
        """``z_d`` if given, else ``z_g + h_d`` (m)."""
        return self.z_d if self.z_d is not None else z_g + self.h_d


@dataclass(frozen=True)
class Option1Params(FPAParams):
    """Parameters of option 1: those of :class:`FPAParams` and the guard of (4.1).

    Attributes
    ----------
    z_scale_min : float
        Floor of the denominator ``|z_d - z_g|``, m (> 0). It guards
        ``z_d = z_g``, where (4.1) divides by zero; the law is then a saturated
        proportional law with a ``z_scale_min`` proportional zone.
    """

    z_scale_min: float = 1.0  # m

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "z_scale_min", val.positive("z_scale_min", self.z_scale_min))


@dataclass(frozen=True)
class Option2Params(FPAParams):
    """Parameters of option 2: those of :class:`FPAParams` and the time constant ``tau``.

    Attributes
    ----------
    tau : float
        Time over which the altitude error would be closed at the current
        speed, s (> 0); 1 s by default. The thesis has no such constant:
        its printed Option 2 (4.4)-(4.5) does not converge (``docs/deviations.md``,
        "Altitude control").
    """

    tau: float = 1.0  # s

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "tau", val.positive("tau", self.tau))


def _state(uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike,
           target_vel: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    return (val.vector("uav_pos", uav_pos, 3), val.vector("uav_vel", uav_vel, 3),
            val.vector("target_pos", target_pos, 3), val.vector("target_vel", target_vel, 3))


_P = TypeVar("_P", bound=FPAParams)


class _FPALaw(Generic[_P]):
    """An FPA law: ``sigma`` from the geometry, then ``v_z = |v_xy| tan(sigma)`` (4.3d).

    Generic in its parameters, which each option extends with its own.
    """

    params: _P

    def flight_path_angle(self, uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike,
                          target_vel: ArrayLike) -> float:
        """Commanded flight-path angle, rad, within ``+-sigma_max``."""
        p_a, v_a, p_g, _ = _state(uav_pos, uav_vel, target_pos, target_vel)
        sigma = self._sigma(p_a, v_a, p_g, self.params.desired_altitude(float(p_g[2])))
        return float(np.clip(sigma, -self.params.sigma_max, self.params.sigma_max))

    def __call__(self, uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike,
                 target_vel: ArrayLike) -> float:
        """Vertical-velocity command ``|v_xy| tan(sigma)``, m/s, (4.3d)."""
        sigma = self.flight_path_angle(uav_pos, uav_vel, target_pos, target_vel)
        v_a = np.asarray(uav_vel, dtype=float)
        return float(math.hypot(v_a[0], v_a[1]) * math.tan(sigma))

    def reset(self) -> None:
        """Stateless: nothing to reset."""

    def _sigma(self, p_a: np.ndarray, v_a: np.ndarray, p_g: np.ndarray, z_d: float) -> float:
        raise NotImplementedError


class Option1(_FPALaw[Option1Params]):
    """Option 1, FPA from relative altitudes, (4.1)-(4.3).

    ``sigma = clip((z_d - z_a) / max(|z_d - z_g|, z_scale_min), +-sigma_max)``. The
    thesis divides by ``z_d - z_g``; its absolute value keeps the law pointing
    toward ``z_d`` when the desired altitude is below the target, and the floor
    guards ``z_d = z_g``.
    """

    def __init__(self, params: Option1Params = Option1Params()) -> None:
        self.params = params

    def _sigma(self, p_a: np.ndarray, v_a: np.ndarray, p_g: np.ndarray, z_d: float) -> float:
        scale = max(abs(z_d - p_g[2]), self.params.z_scale_min)
        return (z_d - p_a[2]) / scale


class Option2(_FPALaw[Option2Params]):
    """Option 2, FPA from the 3D speed, (4.4)-(4.5) made convergent.

    ``sigma = clip(atan((z_d - z_a) / (|v| tau)), +-sigma_max)``. As printed,
    ``atan((z_a - z_g) / v_a)`` is positive whenever the UAV is above the
    target, so the UAV climbs for ever; measuring the error from the desired
    altitude ``z_g + h_d`` makes ``z_d`` the equilibrium, approached with time
    constant ``tau`` once inside the proportional zone ``|v| tau tan(sigma_max)``.
    """

    def __init__(self, params: Option2Params = Option2Params()) -> None:
        self.params = params

    def _sigma(self, p_a: np.ndarray, v_a: np.ndarray, p_g: np.ndarray, z_d: float) -> float:
        speed = max(float(np.linalg.norm(v_a)), _EPS)
        return math.atan((z_d - p_a[2]) / (speed * self.params.tau))


class Option3(_FPALaw[FPAParams]):
    """Option 3, FPA from the triangle geometry of Fig. 4.4, (4.17).

    ``sigma = sign(z_d - z_a) atan(sqrt((z_d - z_a)^2 / (d_h^2 - (z_d - z_g)^2)))``
    with ``d_h`` the horizontal UAV-target distance (m). When
    ``d_h <= |z_d - z_g|`` the square root is undefined (the UAV is inside the
    cone of the desired altitude above the target) and the law saturates at
    ``sign(z_d - z_a) sigma_max``.
    """

    def __init__(self, params: FPAParams = FPAParams()) -> None:
        self.params = params

    def _sigma(self, p_a: np.ndarray, v_a: np.ndarray, p_g: np.ndarray, z_d: float) -> float:
        dz = z_d - p_a[2]
        d_h = math.hypot(p_a[0] - p_g[0], p_a[1] - p_g[1])
        room = d_h**2 - (z_d - p_g[2]) ** 2
        if room <= 0.0:
            return math.copysign(self.params.sigma_max, dz) if dz != 0.0 else 0.0
        return math.copysign(math.atan(abs(dz) / math.sqrt(room)), dz)


@dataclass(frozen=True)
class ImageSizeParams:
    """Parameters of the image-size PD law, thesis 4.3 and 4.4.2.

    Attributes
    ----------
    x_sw : float
        Size of the target's box in the world, m (> 0); 10 m in 4.4.2.
    f_c : float
        Camera focal length, m (> 0); 0.2 m (200 mm) in 4.4.2.
    h_d : float
        Desired height above the target, m (> 0); sets ``x_si_des = x_sw f_c / h_d``.
    kp : float
        Proportional gain on the image-size error, 1/s (> 0).
    kd : float
        Derivative gain on the image-size error, dimensionless (>= 0).
    dt : float
        Time between calls, s (> 0), for the backward-difference derivative.
    h_floor : float
        Smallest height above the target used in (4.18), m (> 0): at or below
        the target the image is undefined, and the law then commands a climb.
    """

    x_sw: float = 10.0  # m
    f_c: float = 0.2  # m
    h_d: float = 150.0  # m
    kp: float = 0.1  # 1/s
    kd: float = 0.5  # -
    dt: float = 0.1  # s
    h_floor: float = 1.0  # m

    def __post_init__(self) -> None:
        for name in ("x_sw", "f_c", "h_d", "kp", "dt", "h_floor"):
            object.__setattr__(self, name, val.positive(name, getattr(self, name)))
        object.__setattr__(self, "kd", val.nonnegative("kd", self.kd))

    @property
    def x_si_des(self) -> float:
        """Desired image size ``x_sw f_c / h_d``, m, (4.18) at the desired height."""
        return self.x_sw * self.f_c / self.h_d


def image_size(z_a: float, z_g: float, x_sw: float, f_c: float) -> float:
    """Size of the target's image on the camera plane ``x_sw f_c / (z_a - z_g)``, m, (4.18).

    The thesis writes ``f_c / z_a``, the altitude above a target at zero
    height; the height above the target is what the camera sees.
    """
    return x_sw * f_c / (z_a - z_g)


class ImageSizePD:
    """PD law on the image-size error, through the chain rule of (4.21).

    With ``h = z_a - z_g`` and ``x_si = x_sw f_c / h`` (4.18), ``dx_si/dt =
    -(x_si^2 / (x_sw f_c)) dh/dt`` (the first-derivative form of 4.21). The PD
    asks for the image-size rate ``K_p e + K_d de/dt`` with ``e = x_si_des - x_si``
    (4.23), and the chain rule turns it into a height rate; the target's
    vertical speed is fed forward:

    ``v_z = v_gz - (x_sw f_c / x_si^2) (K_p e + K_d de/dt)``.

    ``de/dt`` is the backward difference of the measured error over ``dt`` (a
    camera measures the image, not the UAV's speed); it is zero on the first
    call after :meth:`reset`. Near the equilibrium ``v_z - v_gz ~ -K_p (h - h_d)``,
    so ``1 / K_p`` is the time constant of the height error.
    """

    def __init__(self, params: ImageSizeParams = ImageSizeParams()) -> None:
        self.params = params
        self._e_prev: float | None = None

    def reset(self) -> None:
        """Forget the previous error (start of an episode)."""
        self._e_prev = None

    def __call__(self, uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike,
                 target_vel: ArrayLike) -> float:
        """Vertical-velocity command, m/s; updates the derivative's memory."""
        p = self.params
        p_a, _, p_g, v_g = _state(uav_pos, uav_vel, target_pos, target_vel)
        height = max(float(p_a[2] - p_g[2]), p.h_floor)
        e = p.x_si_des - image_size(p_g[2] + height, p_g[2], p.x_sw, p.f_c)
        de = 0.0 if self._e_prev is None else (e - self._e_prev) / p.dt
        self._e_prev = e
        dh_dx = height**2 / (p.x_sw * p.f_c)  # = x_sw f_c / x_si^2, the chain-rule factor
        return float(v_g[2] - dh_dx * (p.kp * e + p.kd * de))


_LAWS: dict[str, tuple[Callable[[Any], AltitudeLaw], type]] = {
    "option1": (Option1, Option1Params),
    "option2": (Option2, Option2Params),
    "option3": (Option3, FPAParams),
    "image_size": (ImageSizePD, ImageSizeParams),
}
LAW_NAMES = tuple(_LAWS)


def altitude_law(name: str, **params: Any) -> AltitudeLaw:
    """Build a law by its scenario-file name with its parameters as keywords.

    Parameters
    ----------
    name : str
        ``"option1"``, ``"option2"``, ``"option3"`` or ``"image_size"``.
    **params
        Fields of the law's parameter dataclass; unknown keys are rejected.

    Examples
    --------
    >>> law = altitude_law("option1", z_d=300.0, sigma_max=0.06)
    """
    if name not in _LAWS:
        raise ValueError(f"altitude law: must be one of {', '.join(LAW_NAMES)}, got {name!r}")
    make, params_type = _LAWS[name]
    allowed = [f.name for f in fields(params_type)]
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise ValueError(f"{name}: unknown parameters {unknown}, allowed {allowed}")
    return make(params_type(**params))


def vertical_command_to_uz(v: ArrayLike, vz_cmd: float, dt: float, params: FixedWingParams, *,
                           tau_v: float | None = None, u_xy: ArrayLike = (0.0, 0.0)) -> float:
    """Vertical acceleration that tracks a vertical-speed command within the envelope.

    First-order tracking ``u_z = (vz_cmd - v_z) / tau_v``, then clipped to the
    ``uz`` box (3.7c) and so that the next-step velocity ``v + u dt`` keeps
    ``|sigma| <= sigma_max`` (chapter 4), as :meth:`chase.models.FixedWing.saturate`
    orders them: the box wins when the two conflict.

    Parameters
    ----------
    v : array_like, shape (3,)
        Current UAV velocity, m/s.
    vz_cmd : float
        Commanded vertical speed, m/s.
    dt : float
        Step over which ``u_z`` is held, s (> 0).
    params : FixedWingParams
        Supplies ``uz`` and ``sigma_max`` (``None``: no FPA limit).
    tau_v : float, optional
        Time constant of the vertical-speed loop, s (``>= dt``). Default ``dt``:
        deadbeat, the command is reached in one step when the box allows. The
        discrete loop's error shrinks by ``1 - dt / tau_v`` per step, so a
        smaller ``tau_v`` would overshoot (and diverge below ``dt / 2``).
    u_xy : array_like, shape (2,)
        Planar acceleration over the same step, m/s^2, which sets the
        next-step planar speed of the FPA limit.

    Returns
    -------
    float
        ``u_z``, m/s^2.
    """
    v = val.vector("v", v, 3)
    dt = val.positive("dt", dt)
    tau = dt if tau_v is None else val.in_range("tau_v", tau_v, dt, math.inf)
    u_xy = val.vector("u_xy", u_xy, 2)
    lo, hi = params.uz
    u_z = float(np.clip((val.finite("vz_cmd", vz_cmd) - v[2]) / tau, lo, hi))
    if params.sigma_max is not None:
        vz_max = math.hypot(v[0] + u_xy[0] * dt, v[1] + u_xy[1] * dt) * math.tan(params.sigma_max)
        u_z = float(np.clip(u_z, (-vz_max - v[2]) / dt, (vz_max - v[2]) / dt))
        u_z = float(np.clip(u_z, lo, hi))
    return u_z
