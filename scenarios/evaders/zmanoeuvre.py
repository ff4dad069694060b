"""Z-shaped path with hovers (thesis 5.8.2, scenario 2): straight legs, a hover at every corner."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from chase.models import _validate as val
from chase.models.min_snap import Trajectory, line
from chase.scenarios.evaders.path import PathFollowing, PathGains, validate_gains


class HoverChain:
    """Rest-to-rest minimum-snap legs between corners, hovering ``hover_time`` at each corner.

    Every leg starts and ends at rest with zero acceleration and jerk
    (:func:`chase.models.min_snap.line`), so the chained reference is continuous up to
    the jerk and the hovers are exact equilibria.

    Parameters
    ----------
    legs : sequence of chase.models.Trajectory
        Consecutive legs, each starting where the previous one ends.
    hover_time : float
        Hover after each leg, s.
    """

    def __init__(self, legs: list[Trajectory], hover_time: float) -> None:
        if not legs:
            raise ValueError("legs: must hold at least one trajectory")
        self.legs = list(legs)
        self.hover_time = val.nonnegative("hover_time", hover_time)
        spans = np.array([leg.duration + self.hover_time for leg in self.legs])
        self.starts = np.concatenate([[0.0], np.cumsum(spans)[:-1]])

    @property
    def duration(self) -> float:
        """Time to the end of the last leg, s (the final hover lasts for ever)."""
        return float(self.starts[-1] + self.legs[-1].duration)

    def derivative(self, t: Any, order: int) -> np.ndarray:
        """``d^order p / dt^order`` at the scalar time ``t`` (s), shape (3,)."""
        t = float(t)
        k = max(int(np.searchsorted(self.starts, t, side="right")) - 1, 0)
        return self.legs[k].derivative(t - self.starts[k], order)


@dataclass(frozen=True)
class ZManoeuvreParams:
    """Corners, hover time and speed of the Z manoeuvre, and the follower's gains.

    The thesis draws the Z (Fig. 5.11) but gives no numbers; the default is a
    Z in plan view whose diagonal climbs 15 m, flown at 4 m/s with 5 s hovers,
    about 60 s in all: inside the agile target's limits of thesis 5.8.2.
    """

    waypoints: tuple[tuple[float, float, float], ...] = (
        (0.0, 0.0, 0.0), (40.0, 0.0, 0.0), (0.0, 40.0, 15.0), (40.0, 40.0, 15.0))  # m
    hover_time: float = 5.0  # s, at every corner
    speed: float = 4.0  # m/s, cruise speed of each leg
    accel: float = 1.0  # m/s^2, start/stop of each leg (min_snap.allocate_durations)
    kp: float = PathGains.kp  # 1/s^2
    kd: float = PathGains.kd  # 1/s
    t_start: float = 0.0  # s

    def __post_init__(self) -> None:
        w = np.asarray(self.waypoints, dtype=float)
        if w.ndim != 2 or w.shape[1] != 3 or w.shape[0] < 2 or not np.all(np.isfinite(w)):
            raise ValueError(f"waypoints: must be at least two finite [x, y, z] points, got shape {w.shape}")
        if np.any(np.linalg.norm(np.diff(w, axis=0), axis=1) == 0.0):
            raise ValueError("waypoints: consecutive corners must differ")
        object.__setattr__(self, "waypoints", tuple(tuple(p) for p in w.tolist()))
        val.nonnegative("hover_time", self.hover_time)
        val.positive("speed", self.speed)
        val.positive("accel", self.accel)
        validate_gains(self.kp, self.kd, self.t_start)


def z_manoeuvre(params: ZManoeuvreParams | None = None) -> PathFollowing:
    """A :class:`PathFollowing` target on the :class:`HoverChain` through ``params.waypoints``."""
    params = params or ZManoeuvreParams()
    w = params.waypoints
    legs = [line(a, b, speed=params.speed, accel=params.accel) for a, b in zip(w[:-1], w[1:])]
    return PathFollowing(HoverChain(legs, params.hover_time), PathGains(params.kp, params.kd, params.t_start))
