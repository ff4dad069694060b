"""Cluster geometry (6.18, 6.19, 6.23): scipy's hull, textbook shapes, degenerate clusters."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from chase.scenarios.team.cluster import cluster_geometry, polygon_metrics


def test_random_sets_match_scipy(rng):
    for _ in range(20):
        n = int(rng.integers(3, 30))
        pts = rng.normal(size=(n, 3)) * [40.0, 25.0, 5.0] + [300.0, -200.0, 50.0]
        geo = cluster_geometry(pts)
        hull = ConvexHull(pts[:, :2])
        assert not geo.degenerate
        assert geo.area == pytest.approx(hull.volume, rel=1e-12)
        assert geo.perimeter == pytest.approx(hull.area, rel=1e-12)
        assert geo.diameter == pytest.approx(2 * math.sqrt(hull.volume / math.pi), rel=1e-12)
        assert set(geo.indices.tolist()) == set(hull.vertices.tolist())


def test_centroid_is_area_centroid_not_vertex_mean(rng):
    # Monte Carlo mean of points uniform in the hull estimates the area centroid.
    pts = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 1.0], [9.0, 2.0], [8.5, 2.5]])
    geo = cluster_geometry(pts)
    cloud = rng.uniform([0, 0], [10, 2.5], size=(400_000, 2))
    eq = ConvexHull(pts).equations
    inside = np.all(cloud @ eq[:, :2].T + eq[:, 2] <= 0, axis=1)
    assert np.allclose(geo.centroid, cloud[inside].mean(axis=0), atol=0.02)
    assert not np.allclose(geo.centroid, pts[geo.indices].mean(axis=0), atol=0.5)


def test_unit_square_with_interior_point():
    pts = [[0, 0, 5], [1, 0, 5], [1, 1, 5], [0, 1, 5], [0.3, 0.6, 7]]
    geo = cluster_geometry(pts)
    assert geo.perimeter == pytest.approx(4.0)
    assert geo.area == pytest.approx(1.0)
    assert np.allclose(geo.centroid, [0.5, 0.5])
    assert geo.diameter == pytest.approx(2 / math.sqrt(math.pi))
    assert 4 not in geo.indices


def test_345_triangle():
    geo = cluster_geometry([[0, 0], [3, 0], [0, 4]])
    assert geo.perimeter == pytest.approx(12.0)
    assert geo.area == pytest.approx(6.0)
    assert np.allclose(geo.centroid, [1.0, 4.0 / 3.0])


def test_polygon_metrics_orientation_free_and_far_from_origin():
    square = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], dtype=float) + 1e6
    for verts in (square, square[::-1]):
        perimeter, area, centroid = polygon_metrics(verts)
        assert (perimeter, area) == (pytest.approx(8.0), pytest.approx(4.0))
        assert np.allclose(centroid, [1e6 + 1, 1e6 + 1], atol=1e-9)


@pytest.mark.parametrize("pts, centroid, perimeter", [
    ([[5.0, 6.0, 1.0]], [5.0, 6.0], 0.0),
    ([[1.0, 1.0], [1.0, 1.0], [1.0, 1.0]], [1.0, 1.0], 0.0),
    ([[0.0, 0.0], [3.0, 4.0]], [1.5, 2.0], 10.0),
    ([[0.0, 0.0], [2.0, 2.0], [1.0, 1.0], [4.0, 4.0]], [2.0, 2.0], 2 * math.sqrt(32.0)),
])
def test_degenerate_clusters(pts, centroid, perimeter):
    geo = cluster_geometry(pts)
    assert geo.degenerate
    assert geo.area == 0.0 and geo.diameter == 0.0
    assert np.allclose(geo.centroid, centroid)
    assert geo.perimeter == pytest.approx(perimeter)


def test_collinear_segment_ends():
    geo = cluster_geometry([[1.0, 0.0], [-2.0, 0.0], [5.0, 0.0], [0.0, 0.0]])
    assert sorted(geo.indices.tolist()) == [1, 2]


@pytest.mark.parametrize("pts, match", [
    (np.zeros((0, 2)), "positions"),
    (np.zeros((3, 4)), "positions"),
    ([[0.0, np.nan], [1.0, 1.0], [2.0, 0.0]], "finite"),
])
def test_bad_input_rejected(pts, match):
    with pytest.raises(ValueError, match=match):
        cluster_geometry(pts)
