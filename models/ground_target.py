"""Ground target: a double integrator that may stop and reverse (thesis 3.2.1, 3.3).

Thesis eqs. (3.3)-(3.4) for the dynamics, (3.9d) and (3.18b-e) for the limits:
planar speed ``|v_xy| <= v_gmax`` (no minimum speed), a body-frame acceleration
box in its own heading frame, an optional turn-rate limit, and in 3D the
altitude following an optional terrain ``z = h(x, y)``.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

from chase.models import kinematics as kin
from chase.models.constraint import Constraint
from chase.models.discretise import double_integrator, euler, zoh
from chase.models.params import GroundTargetParams
from chase.models.terrain import terrain_function


class GroundTarget:
    """Named CasADi Functions and constraints of the ground target.

    Attributes
    ----------
    dynamics : casadi.Function
        ``ground_target(x, a) -> xdot`` (3.4a).
    euler, zoh : casadi.Function
        ``(x, u, dt) -> x_next``.
    terrain : casadi.Function or None
        ``terrain(xy) -> (h, grad)``.
    """

    def __init__(self, params: GroundTargetParams) -> None:
        self.params = params
        d = params.dim
        self.dim, self.nx, self.nu = d, 2 * d, d
        self.dynamics = double_integrator(d, name="ground_target")
        self.euler = euler(self.dynamics, name="ground_target_euler")
        self.zoh = zoh(d, name="ground_target_zoh")
        self.terrain = terrain_function(params.terrain) if params.terrain is not None else None

    def constraints(self, v: Any, a: Any, dt: Any, bounds: Mapping[str, Any] | None = None) -> list[Constraint]:
        """Speed limit on the next-step planar velocity, body box and turn rate.

        ``bounds`` may override ``v_gmax``, ``ax``, ``ay``, ``turn_rate_max``.
        """
        p = self.params
        b: dict[str, Any] = {"v_gmax": p.v_gmax, "ax": p.ax, "ay": p.ay, "turn_rate_max": p.turn_rate_max}
        b.update(bounds or {})
        v = kin.as_column(v)
        v_next = v + a * dt
        a_body = kin.body_accel(v, a)
        cons = [
            Constraint("speed", 0.0, v_next[0] ** 2 + v_next[1] ** 2, b["v_gmax"] ** 2),
            Constraint("accel_x", b["ax"][0], a_body[0], b["ax"][1]),
            Constraint("accel_y", b["ay"][0], a_body[1], b["ay"][1]),
        ]
        if p.turn_rate_max is not None:
            cons.append(Constraint("turn_rate", -b["turn_rate_max"], kin.turn_rate(v, a), b["turn_rate_max"]))
        return cons

    def saturate(self, v: np.ndarray, a: np.ndarray, dt: float) -> np.ndarray:
        """Project a desired acceleration onto the box, turn-rate and speed limits.

        In 3D the vertical component is left to :meth:`follow_terrain`.
        """
        p = self.params
        v = np.asarray(v, dtype=float)
        a = np.asarray(a, dtype=float)
        s = float(np.hypot(v[0], v[1]))
        if s < 1e-6:
            # At rest the heading frame is undefined: treat the box as world-aligned.
            c, sn = 1.0, 0.0
        else:
            c, sn = v[0] / s, v[1] / s
        a_t = float(np.clip(a[0] * c + a[1] * sn, *p.ax))
        a_n = float(np.clip(-a[0] * sn + a[1] * c, *p.ay))
        if p.turn_rate_max is not None:
            a_n = float(np.clip(a_n, -p.turn_rate_max * s, p.turn_rate_max * s))
        out = np.array([a_t * c - a_n * sn, a_t * sn + a_n * c])
        v_next = v[:2] + out * dt
        speed = float(np.linalg.norm(v_next))
        if speed > p.v_gmax:
            out = (v_next * (p.v_gmax / speed) - v[:2]) / dt
        return np.append(out, 0.0) if self.dim == 3 else out

    def follow_terrain(self, x: np.ndarray) -> np.ndarray:
        """Put a 3D state on the terrain: ``z = h(x, y)``, ``v_z = grad h . v_xy``."""
        x = np.array(x, dtype=float)
        if self.dim == 3 and self.terrain is not None:
            h, grad = self.terrain(x[:2])
            x[2] = float(h)
            x[5] = float(ca.dot(grad, ca.DM(x[3:5])))
        return x
