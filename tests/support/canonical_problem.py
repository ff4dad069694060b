"""The canonical NMPC problem of the benchmarks (benchmarks/README.md), shared by the chapter-7 tests.

UAV at ``p = [100, -50, 0]``, ``v = [0, 10, 0]``; target on the circle
``[60 cos(0.1 t), 60 sin(0.1 t), 30]`` (speed 6 m/s), predicted with constant
velocity; ``dt = 0.1``, ``N = 20``, ``|u_i| <= 5``, ``|v| <= 20``, weights 1, 0.1, 10
(the defaults of ``chase.ocp.horizon.tracking.TrackingProblem``).
"""
from __future__ import annotations

import numpy as np

X0 = np.array([100.0, -50.0, 0.0, 0.0, 10.0, 0.0])


def circle_target(t: float) -> tuple[np.ndarray, np.ndarray]:
    """Target position (m) and velocity (m/s) at time ``t`` (s)."""
    return (np.array([60 * np.cos(0.1 * t), 60 * np.sin(0.1 * t), 30.0]),
            np.array([-6 * np.sin(0.1 * t), 6 * np.cos(0.1 * t), 0.0]))
