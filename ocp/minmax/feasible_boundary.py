"""Boundary samples of the planar feasible sets of chapter 3 (thesis Fig. 3.3, Algorithm 1 steps 4-10).

In the heading frame ``(a_t, a_n)`` every planar envelope of the toolkit is a
rectangle (the body box, with the curvature and turn-rate limits as bounds
on ``a_n``) intersected with an annulus (the speed band on ``v + a dt``,
centred at ``-|v|/dt`` on the ``a_t`` axis): the UAV's has both circles, the
ground target's only the outer one. Algorithm 1 replaces box edges by these
arcs; here the edges and arcs are sampled and the exact constraints decide.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np


@lru_cache(maxsize=8)
def _unit_interval(n: int) -> np.ndarray:
    """``n`` equally spaced fractions of an edge, ends included; cached as :func:`_unit_circle`."""
    s = np.linspace(0.0, 1.0, n)
    s.flags.writeable = False
    return s


@lru_cache(maxsize=8)
def _unit_circle(m: int) -> tuple[np.ndarray, np.ndarray]:
    """``(cos, sin)`` of ``m`` equally spaced angles from ``-pi``; cached: every solve asks for the same ``m``."""
    alpha = np.linspace(-np.pi, np.pi, m, endpoint=False)
    c, s = np.cos(alpha), np.sin(alpha)
    c.flags.writeable = s.flags.writeable = False
    return c, s


def rectangle_annulus_boundary(at: tuple[float, float], an: tuple[float, float], centre_t: float,
                               radii: tuple[float, float], n: int) -> np.ndarray:
    """Boundary candidates of ``{(a_t, a_n)}``-rectangle ``cap`` annulus, ``(m, 2)`` heading-frame points.

    ``n`` points on each rectangle edge and ``n`` on the part of each circle
    (centre ``(centre_t, 0)``, radius ``radii[i]``; a radius of ``inf`` or 0 is
    skipped) that lies inside the rectangle. Points are candidates: the caller
    filters them with the exact constraints.
    """
    s = _unit_interval(n)
    edges = np.empty((4 * n, 2))
    edges[:2 * n, 0] = np.tile(at[0] + s * (at[1] - at[0]), 2)
    edges[:n, 1], edges[n:2 * n, 1], edges[2 * n:3 * n, 0], edges[3 * n:, 0] = an[0], an[1], at[0], at[1]
    edges[2 * n:, 1] = np.tile(an[0] + s * (an[1] - an[0]), 2)
    pts = [edges]
    cos, sin = _unit_circle(40 * n)
    for radius in radii:
        if not 0 < radius < math.inf:
            continue
        ct, cn = centre_t + radius * cos, radius * sin
        inside = np.flatnonzero((ct >= at[0]) & (ct <= at[1]) & (cn >= an[0]) & (cn <= an[1]))
        if inside.size:
            pick = inside[np.linspace(0, inside.size - 1, min(n, inside.size)).astype(int)]
            pts.append(np.column_stack([ct[pick], cn[pick]]))
    return np.vstack(pts)
