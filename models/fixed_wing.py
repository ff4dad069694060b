"""Fixed-wing UAV as a point mass with aerodynamic envelope constraints (thesis 3.2.1).

State ``x = [p, v]`` (East-North-Up, m and m/s), control ``u`` = world-frame
acceleration (m/s^2), dynamics the double integrator of thesis eq. (3.1)-(3.2)
with the kinematics (3.1b-c) corrected: the printed equations swap sin and
cos (``docs/deviations.md``, "Fixed-wing UAV and ground target").
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

from chase.models import kinematics as kin
from chase.models.constraint import Constraint
from chase.models.discretise import double_integrator, euler, zoh
from chase.models.params import FixedWingParams

_BOUND_KEYS = ("v_min", "v_max", "ux", "uy", "uz", "r_min", "bank_max", "turn_rate_max", "sigma_max")


class FixedWing:
    """Named CasADi Functions and symbolic constraints of the fixed-wing UAV.

    Parameters
    ----------
    params : FixedWingParams

    Attributes
    ----------
    dynamics : casadi.Function
        ``fixed_wing(x, u) -> xdot``, thesis eq. (3.2a).
    euler, zoh : casadi.Function
        ``(x, u, dt) -> x_next``: explicit Euler (3.5)-(3.6) and exact ZOH.
    planar_speed, heading, flight_path_angle : casadi.Function
        Of ``v``.
    body_accel, curvature, turn_rate, bank_angle : casadi.Function
        Of ``(v, u)``; ``body_accel`` returns ``[a_t, a_n(, u_z)]``.
    r_eff : casadi.Function
        ``(v, r_min, bank_max) -> r_eff``, (3.10a)-(3.11).
    """

    def __init__(self, params: FixedWingParams) -> None:
        self.params = params
        d = params.dim
        self.dim, self.nx, self.nu = d, 2 * d, d
        axes = "xyz"[:d]
        self.state_names = tuple(f"p{a}" for a in axes) + tuple(f"v{a}" for a in axes)
        self.control_names = tuple(f"u{a}" for a in axes)

        self.dynamics = double_integrator(d, name="fixed_wing")
        self.euler = euler(self.dynamics, name="fixed_wing_euler")
        self.zoh = zoh(d, name="fixed_wing_zoh")

        v, u = ca.SX.sym("v", d), ca.SX.sym("u", d)
        r_min, bank = ca.SX.sym("r_min"), ca.SX.sym("bank_max")
        self.planar_speed = ca.Function("planar_speed", [v], [kin.planar_speed(v)], ["v"], ["speed"])
        self.heading = ca.Function("heading", [v], [kin.heading(v)], ["v"], ["phi"])
        self.body_accel = ca.Function("body_accel", [v, u], [kin.body_accel(v, u)], ["v", "u"], ["a_body"])
        self.curvature = ca.Function("curvature", [v, u], [kin.curvature(v, u)], ["v", "u"], ["kappa"])
        self.turn_rate = ca.Function("turn_rate", [v, u], [kin.turn_rate(v, u)], ["v", "u"], ["omega"])
        self.bank_angle = ca.Function("bank_angle", [v, u], [kin.bank_angle(v, u, params.g)], ["v", "u"], ["bank"])
        self.r_eff = ca.Function("r_eff", [v, r_min, bank], [kin.effective_turn_radius(v, r_min, bank, params.g)],
                                 ["v", "r_min", "bank_max"], ["r_eff"])
        if d == 3:
            self.flight_path_angle = ca.Function("flight_path_angle", [v], [kin.flight_path_angle(v)],
                                                 ["v"], ["sigma"])

    # ------------------------------------------------------------------ symbolic
    def constraints(self, v: Any, u: Any, dt: Any, bounds: Mapping[str, Any] | None = None) -> list[Constraint]:
        """The switched-on constraints (3.7), (3.9)-(3.11) and the FPA limit on one stage's control.

        Parameters
        ----------
        v : casadi expression or array
            Velocity at the start of the stage (defines the heading frame).
        u : casadi expression
            World-frame acceleration over the stage (usually the decision).
        dt : float or casadi expression
            Stage length; the speed band and flight-path angle act on the
            next-step velocity ``v + u dt`` (``docs/deviations.md``, "Where
            each constraint acts").
        bounds : mapping, optional
            Overrides of the limits by name (``v_min``, ``v_max``, ``ux``, ``uy``,
            ``uz``, ``r_min``, ``bank_max``, ``turn_rate_max``, ``sigma_max``),
            e.g. the ``opti.parameter`` values the adaptive layer changes between solves.
            Which constraints exist is fixed by ``params`` (``None`` = off).

        Returns
        -------
        list of Constraint
            ``speed_band`` (on ``|v_xy|^2``), ``accel_x``/``accel_y``/``accel_z``
            (3.9b-c, 3.7c), ``curvature`` (3.9e with ``r_eff``), ``turn_rate``
            (3.10b), ``flight_path_angle``.
        """
        p = self.params
        b = {k: getattr(p, k) for k in _BOUND_KEYS}
        if bounds:
            unknown = set(bounds) - set(_BOUND_KEYS)
            if unknown:
                raise ValueError(f"bounds: unknown keys {sorted(unknown)}, allowed {list(_BOUND_KEYS)}")
            b.update(bounds)
        v = kin.as_column(v)
        v_next = v + u * dt
        a_body = kin.body_accel(v, u)
        cons = [
            Constraint("speed_band", b["v_min"] ** 2, v_next[0] ** 2 + v_next[1] ** 2, b["v_max"] ** 2),
            Constraint("accel_x", b["ux"][0], a_body[0], b["ux"][1]),
            Constraint("accel_y", b["uy"][0], a_body[1], b["uy"][1]),
        ]
        if self.dim == 3:
            cons.append(Constraint("accel_z", b["uz"][0], u[2], b["uz"][1]))
        if p.r_min is not None:
            bank = b["bank_max"] if p.bank_max is not None else None
            r_eff = b["r_min"] if bank is None else kin.effective_turn_radius(v, b["r_min"], bank, p.g)
            cons.append(Constraint("curvature", -1 / r_eff, kin.curvature(v, u), 1 / r_eff))
        if p.turn_rate_max is not None:
            w = b["turn_rate_max"]
            cons.append(Constraint("turn_rate", -w, kin.turn_rate(v, u), w))
        if self.dim == 3 and p.sigma_max is not None:
            t = ca.tan(b["sigma_max"])
            vxy_next = ca.sqrt(v_next[0] ** 2 + v_next[1] ** 2 + kin.SPEED_EPS**2)
            cons.append(Constraint("flight_path_angle", -t * vxy_next, v_next[2], t * vxy_next))
        return cons

    # ------------------------------------------------------------------ numeric
    def normal_accel_limit(self, v: np.ndarray, r_min: float | None = None) -> float:
        """Largest ``|a_n|`` the curvature, bank and turn-rate limits allow at ``v``.

        ``r_min`` (m) overrides the airframe's turn radius where its curvature
        limit is on (an adapted radius, thesis 5.6).
        """
        p = self.params
        s = float(np.hypot(v[0], v[1]))
        lim = math.inf
        if p.r_min is not None:
            r0 = p.r_min if r_min is None else r_min
            r = r0 if p.bank_max is None else max(r0, float(np.dot(v, v)) / (p.g * math.tan(p.bank_max)))
            lim = min(lim, s * s / r)
        if p.turn_rate_max is not None:
            lim = min(lim, p.turn_rate_max * s)
        return lim

    def saturate(self, v: np.ndarray, u: np.ndarray, dt: float, *, v_min: float | None = None,
                 v_max: float | None = None, r_min: float | None = None) -> np.ndarray:
        """Project a desired world-frame acceleration onto the envelope, numerically.

        Used by guidance laws, fallbacks and the plant. Order of precedence:
        the body-frame box and the normal-acceleration limit (physical limits of
        the airframe) first, then the tangential component is moved toward the
        next-step speed band as far as the box allows, then ``u_z`` is limited so
        the next-step flight-path angle stays within ``sigma_max``.
        ``v_min``, ``v_max`` (m/s) and ``r_min`` (m) override the airframe's
        speed band and turn radius for this call: the adapted bounds a pursuer
        flies (thesis 5.6); the box stays the airframe's.
        """
        p = self.params
        v_lo = p.v_min if v_min is None else v_min
        v_hi = p.v_max if v_max is None else v_max
        v = np.asarray(v, dtype=float)
        u = np.asarray(u, dtype=float)
        s = max(float(np.hypot(v[0], v[1])), kin.SPEED_EPS)
        c, sn = v[0] / s, v[1] / s
        a_t = u[0] * c + u[1] * sn
        a_n = -u[0] * sn + u[1] * c
        n_lim = self.normal_accel_limit(v, r_min)
        a_n = float(np.clip(a_n, max(p.uy[0], -n_lim), min(p.uy[1], n_lim)))
        # Next planar speed^2 = (s + a_t dt)^2 + (a_n dt)^2: solve for the a_t range.
        n2 = (a_n * dt) ** 2
        hi = (math.sqrt(max(v_hi**2 - n2, 0.0)) - s) / dt
        lo = (math.sqrt(max(v_lo**2 - n2, 0.0)) - s) / dt
        a_t = float(np.clip(a_t, lo, max(lo, hi)))
        a_t = float(np.clip(a_t, p.ux[0], p.ux[1]))
        out = np.array([a_t * c - a_n * sn, a_t * sn + a_n * c] + ([0.0] if self.dim == 3 else []))
        if self.dim == 3:
            u_z = float(np.clip(u[2], p.uz[0], p.uz[1]))
            if p.sigma_max is not None:
                vxy_next = math.hypot(v[0] + out[0] * dt, v[1] + out[1] * dt)
                vz_max = vxy_next * math.tan(p.sigma_max)
                u_z = float(np.clip(u_z, (-vz_max - v[2]) / dt, (vz_max - v[2]) / dt))
                u_z = float(np.clip(u_z, p.uz[0], p.uz[1]))
            out[2] = u_z
        return out
