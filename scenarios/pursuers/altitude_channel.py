"""The vertical channel of a pursuer: a chapter 4 altitude law turned into ``u_z`` (SPEC 3.3).

The planar min-max tracker of chapter 3 says nothing about altitude; the thesis
closes the vertical channel with the laws of chapter 4 (Options 1-3 and the
image-size PD, :mod:`chase.ocp.altitude.laws`) or, as SPEC 3.3's "altitude cost",
with the (6.16) Opti problem of :mod:`chase.ocp.altitude.problem`. :class:`AltitudeSpec` is
the scenario table ``[uav.controller.altitude]`` that picks one;
:class:`AltitudeChannel` is the built law, called once per control update.

Every command respects the airframe's ``u_z`` box and ``|sigma| <= sigma_max``:
the laws' vertical-speed commands go through
:func:`chase.ocp.altitude.laws.vertical_command_to_uz`, the Opti problem has both as
constraints.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Literal

import numpy as np

from chase.models import _validate as val
from chase.models.fixed_wing import FixedWingParams
from chase.ocp.altitude.laws import FPAParams, ImageSizeParams, altitude_law, vertical_command_to_uz
from chase.ocp.altitude.problem import AltitudeOCP, AltitudeParams

LAWS = ("none", "option1", "option2", "option3", "image_size", "ocp")
# Which optional fields of AltitudeSpec each law takes (all others must stay unset).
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


class AltitudeChannel:
    """A built vertical channel: ``u_z`` (m/s^2) from the UAV's and the target's states.

    Parameters
    ----------
    spec : AltitudeSpec
    airframe : FixedWingParams
        The UAV's limits (``uz`` box, ``sigma_max``).
    dt_ctrl : float
        Control update interval, s: the command is held that long.
    """

    def __init__(self, spec: AltitudeSpec, airframe: FixedWingParams, dt_ctrl: float) -> None:
        self.spec = spec
        self.airframe = airframe
        self.dt = val.positive("dt_ctrl", dt_ctrl)
        self.tau_v = max(spec.tau_v, self.dt) if spec.tau_v is not None else self.dt
        kwargs = spec.law_params(airframe.sigma_max)
        self._law = self._ocp = None
        if spec.law == "ocp":
            self._ocp = AltitudeOCP(AltitudeParams(uz=airframe.uz, **kwargs))
        elif spec.law != "none":
            if spec.law == "image_size":
                kwargs["dt"] = self.dt
            self._law = altitude_law(spec.law, **kwargs)

    def reset(self) -> None:
        """Forget the law's memory (image-size derivative, OCP warm start)."""
        if self._law is not None:
            self._law.reset()
        if self._ocp is not None:
            self._ocp.reset()

    def vertical_speed_command(self, uav_pos: np.ndarray, uav_vel: np.ndarray, target_pos: np.ndarray,
                               target_vel: np.ndarray) -> float:
        """The law's vertical-speed command, m/s (0 for level flight; NaN for the OCP law)."""
        if self._law is None:
            return 0.0 if self._ocp is None else math.nan
        return float(self._law(uav_pos, uav_vel, target_pos, target_vel))

    def __call__(self, uav_pos: np.ndarray, uav_vel: np.ndarray, target_pos: np.ndarray, target_vel: np.ndarray,
                 u_xy: np.ndarray) -> float:
        """``u_z`` for the next ``dt_ctrl`` seconds, within the ``u_z`` box and the FPA limit.

        ``u_xy`` is the planar acceleration applied over the same interval; it
        sets the next-step planar speed of the FPA limit.
        """
        if self._ocp is None:
            vz_cmd = self.vertical_speed_command(uav_pos, uav_vel, target_pos, target_vel)
            return vertical_command_to_uz(uav_vel, vz_cmd, self.dt, self.airframe, tau_v=self.tau_v, u_xy=u_xy)
        z_d = float(self.spec.desired_altitude(float(target_pos[2])))
        sol = self._ocp.solve(float(uav_pos[2]), float(uav_vel[2]), z_d=z_d, h=self.spec.band,
                              v_xy=float(math.hypot(uav_vel[0], uav_vel[1])),
                              d=float(np.linalg.norm(np.asarray(uav_pos) - np.asarray(target_pos))))
        # The OCP's first u_z already respects the box and its FPA limit; the
        # deadbeat conversion re-applies both at the actual next-step speed.
        vz_next = float(uav_vel[2] + sol.u[0] * self.dt)
        return vertical_command_to_uz(uav_vel, vz_next, self.dt, self.airframe, u_xy=u_xy)
