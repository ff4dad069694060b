"""Zig-zag target (thesis 3.5.3): cruise and alternate a lateral acceleration."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from chase.models import _validate as val
from chase.scenarios.evaders.base import BehaviourBase, unit


@dataclass(frozen=True)
class ZigZagParams:
    """Cruise speed and the alternating lateral acceleration of the zig-zag target.

    The thesis calls its 3.5.3 target "somewhat zig-zag" and gives no numbers;
    the defaults (10 m/s cruise, 1 m/s^2 lateral, 20 s period) swing the heading
    by ``a_lat period / (4 speed) = 0.5 rad`` either side, well inside thesis
    3.5.3's ground-target limits (12.5 m/s, a +-4 m/s^2 normal box).
    """

    speed: float = 10.0  # m/s, cruise speed held along the heading
    a_lat: float = 1.0  # m/s^2, lateral (normal) acceleration magnitude
    period: float = 20.0  # s, one full zig and zag
    heading: float = 0.0  # rad, initial heading (used while the target is at rest)
    k_v: float = 1.0  # 1/s, speed-hold gain
    t_start: float = 0.0  # s, time at which the first zig starts

    def __post_init__(self) -> None:
        val.positive("speed", self.speed)
        val.nonnegative("a_lat", self.a_lat)
        val.positive("period", self.period)
        val.finite("heading", self.heading)
        val.positive("k_v", self.k_v)
        val.finite("t_start", self.t_start)


class ZigZag(BehaviourBase):
    """``a = k_v (speed - |v_xy|) t + s(t) a_lat n``, horizontal, thesis 3.5.3.

    ``t`` is the planar unit velocity, ``n`` its left normal, and
    ``s(t) = sign(cos(2 pi (t - t_start) / period))``: a square wave whose first
    and last quarter-periods are positive, so the heading swings symmetrically
    by ``+-a_lat period / (4 speed)`` about the initial heading. The vehicle
    model's acceleration box clips it; the vertical channel is the terrain's.
    """

    def __init__(self, params: ZigZagParams | None = None) -> None:
        self.params = params or ZigZagParams()
        self._initial = np.array([math.cos(self.params.heading), math.sin(self.params.heading)])

    def side(self, t: float) -> float:
        """``s(t)``, +1 (left) or -1 (right)."""
        p = self.params
        return 1.0 if math.cos(2.0 * math.pi * (t - p.t_start) / p.period) >= 0.0 else -1.0

    def __call__(self, t: float, own_pos: np.ndarray, own_vel: np.ndarray,
                 pursuers_pos: np.ndarray, pursuers_vel: np.ndarray) -> np.ndarray:
        """Desired acceleration, m/s^2, shape (3,); zero vertical component."""
        p = self.params
        v_xy = np.asarray(own_vel, dtype=float)[:2]
        tangent = unit(v_xy, fallback=self._initial)
        normal = np.array([-tangent[1], tangent[0]])
        a_xy = p.k_v * (p.speed - float(np.linalg.norm(v_xy))) * tangent + self.side(t) * p.a_lat * normal
        return np.array([a_xy[0], a_xy[1], 0.0])
