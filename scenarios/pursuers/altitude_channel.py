"""The vertical channel of a pursuer: a chapter 4 altitude law turned into ``u_z`` (thesis 4.2-4.3, 6.3.3).

The planar min-max tracker of chapter 3 says nothing about altitude; the thesis
closes the vertical channel with the laws of chapter 4 (Options 1-3 and the
image-size PD, :mod:`chase.ocp.altitude.laws`) or, as chapter 6's altitude cost,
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
from typing import Any

import numpy as np

from chase.models import _validate as val
from chase.models.params import FixedWingParams
from chase.ocp.altitude.laws import altitude_law, vertical_command_to_uz
from chase.ocp.altitude.params import AltitudeParams
from chase.ocp.altitude.problem import AltitudeOCP
from chase.scenarios.pursuers.params import AltitudeSpec

# Which optional fields of AltitudeSpec each law takes (all others must stay unset).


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
        # Floats, passed on as keywords of the law or of AltitudeParams, whose other fields are not all floats.
        kwargs: dict[str, Any] = spec.law_params(airframe.sigma_max)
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
