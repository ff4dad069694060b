"""Geometry of a target cluster seen from above (thesis 6.4.2, eqs. 6.18, 6.19, 6.23).

The UAVs treat a swarm as one polygon: the convex hull of the targets'
horizontal positions (``scipy.spatial.ConvexHull``). Its perimeter (6.18),
area (6.19a) and area centroid (6.19b-c, the centroid of the polygon's area,
not the mean of its vertices) and the diameter of the circle of equal area
(6.23) describe the cluster to the altitude and task-assignment layers.

Degenerate clusters, where Qhull has no 2-D hull to give:

- one target, or all targets at one point: ``vertices`` is that point,
  perimeter, area and diameter are 0, the centroid is the point;
- two targets, or all targets on a line (Qhull raises ``QhullError``): the
  hull is the segment between the two extreme targets, ``vertices`` its two
  ends; the perimeter is twice its length (the closed polygon of 6.18 walks
  the segment there and back), the area and so the equivalent diameter
  ``2 sqrt(A / pi)`` are 0, and the centroid is the segment's midpoint (the
  limit of the area centroid of an ever thinner polygon).

``degenerate`` is true in both cases.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import ConvexHull, QhullError

# Relative spread (of the largest extent) below which targets count as one
# point or as collinear; Qhull's own precision is far finer.
_RANK_TOL = 1e-9


@dataclass(frozen=True)
class ClusterGeometry:
    """The convex hull of a cluster's horizontal positions and its metrics.

    Attributes
    ----------
    vertices : numpy.ndarray
        Hull vertices ``(k, 2)``, m, counter-clockwise (``k = 1`` or ``2`` when degenerate).
    indices : numpy.ndarray
        Indices of the targets at ``vertices``, ``(k,)``.
    perimeter : float
        Hull perimeter ``S``, m, (6.18).
    area : float
        Hull area ``A_p``, m^2, (6.19a).
    centroid : numpy.ndarray
        Area centroid ``(C_x, C_y)``, m, (6.19b-c).
    diameter : float
        Equivalent diameter ``d_p = 2 sqrt(A_p / pi)``, m, (6.23).
    degenerate : bool
        Whether the targets span no area (see the module docstring).
    """

    vertices: np.ndarray
    indices: np.ndarray
    perimeter: float
    area: float
    centroid: np.ndarray
    diameter: float
    degenerate: bool


def polygon_metrics(vertices: ArrayLike) -> tuple[float, float, np.ndarray]:
    """Perimeter (6.18), area (6.19a) and area centroid (6.19b-c) of a simple polygon.

    Parameters
    ----------
    vertices : array_like
        Vertices ``(k, 2)`` in order (either orientation), ``k >= 3``, m.

    Returns
    -------
    tuple of (float, float, numpy.ndarray)
        Perimeter (m), area (m^2, non-negative) and centroid ``(2,)`` (m).
    """
    v = np.asarray(vertices, dtype=float)
    nxt = np.roll(v, -1, axis=0)
    perimeter = float(np.sum(np.linalg.norm(nxt - v, axis=1)))
    # Shoelace about the first vertex: the same sums as (6.19), less cancellation far from the origin.
    origin = v[0]
    a, b = v - origin, nxt - origin
    cross = a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]
    signed = 0.5 * float(np.sum(cross))
    centroid = origin + np.sum((a + b) * cross[:, None], axis=0) / (6.0 * signed)
    return perimeter, abs(signed), centroid


def cluster_geometry(positions: ArrayLike) -> ClusterGeometry:
    """Convex-hull geometry of the targets' horizontal positions.

    Parameters
    ----------
    positions : array_like
        Target positions ``(N_q, 2)`` or ``(N_q, 3)``, m; only ``x, y`` are used.

    Returns
    -------
    ClusterGeometry
        Degenerate clusters (one point, two targets, collinear targets) are
        handled as the module docstring says; never raises for them.

    Raises
    ------
    ValueError
        If ``positions`` is empty, not 2-D with 2 or 3 columns, or not finite.
    """
    p = np.asarray(positions, dtype=float)
    if p.ndim != 2 or p.shape[0] < 1 or p.shape[1] not in (2, 3):
        raise ValueError(f"positions: must have shape (N_q, 2) or (N_q, 3) with N_q >= 1, got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("positions: must be finite")
    xy = p[:, :2]
    centre = xy.mean(axis=0)
    extent = float(np.max(np.linalg.norm(xy - centre, axis=1)))
    if extent <= _RANK_TOL * max(1.0, float(np.max(np.abs(xy)))):
        return ClusterGeometry(xy[:1].copy(), np.array([0]), 0.0, 0.0, xy[0].copy(), 0.0, True)
    if xy.shape[0] >= 3:
        try:
            hull = ConvexHull(xy)
        except QhullError:
            hull = None
        if hull is not None and hull.volume > _RANK_TOL * extent**2:
            vertices = xy[hull.vertices]
            perimeter, area, centroid = polygon_metrics(vertices)
            return ClusterGeometry(vertices, hull.vertices.copy(), perimeter, area, centroid,
                                   2.0 * float(np.sqrt(area / np.pi)), False)
    # The targets lie on a line: its direction is the principal axis of the spread.
    _, _, vt = np.linalg.svd(xy - centre, full_matrices=False)
    along = (xy - centre) @ vt[0]
    ends = np.array([int(np.argmin(along)), int(np.argmax(along))])
    segment = xy[ends]
    length = float(np.linalg.norm(segment[1] - segment[0]))
    return ClusterGeometry(segment.copy(), ends, 2.0 * length, 0.0, segment.mean(axis=0), 0.0, True)
