"""The chapter 6 claim metrics on hand-computed cases: the lens order and share of J_h, the nearest UAV."""
from __future__ import annotations

import math

import numpy as np
import pytest

from chase.scenarios.analysis.ch6.metrics import lens_cost_order, lens_cost_share, nearest_uav

NAN = math.nan


def test_lens_order_counts_the_pairs_whose_longer_lens_costs_less():
    focal = np.array([0.05, 0.06, 0.07])
    # Medians 3, 2, 1 (NaN samples skipped): every pair in the thesis' order.
    cost = np.array([[3.0, 2.0, 1.0], [NAN, NAN, NAN], [2.0, 1.0, 0.0], [4.0, 3.0, 2.0]])
    assert lens_cost_order(focal, cost) == 1.0
    # Reversed lenses on the same costs: every pair reversed.
    assert lens_cost_order(focal[::-1], cost) == 0.0
    # Medians 1, 3, 2: (60 vs 50) reversed, (70 vs 50) reversed, (70 vs 60) ordered -> 1 of 3.
    assert lens_cost_order(focal, np.array([[1.0, 3.0, 2.0]])) == pytest.approx(1 / 3)


def test_lens_order_skips_equal_lenses_and_uavs_without_cost():
    assert math.isnan(lens_cost_order(np.array([0.05, 0.05]), np.array([[2.0, 1.0]])))
    # The third UAV has no J_h (a pursuer): only the pair 50/60 counts, and it is reversed.
    assert lens_cost_order(np.array([0.05, 0.06, 0.07]), np.array([[1.0, 2.0, NAN]])) == 0.0


def test_lens_share_is_the_median_fraction_of_jh_from_jx():
    # J_h = (J_x + J_rho) / 2: shares 1e-4 / (2 * 5e-3) = 0.01, 0.5 / (2 * 0.5) = 0.5, 0 -> median 0.01.
    j_x = np.array([[1e-4, 0.5], [0.0, NAN]])
    j_h = np.array([[5e-3, 0.5], [0.25, 0.3]])
    assert lens_cost_share(j_x, j_h) == pytest.approx(0.01)
    assert math.isnan(lens_cost_share(np.array([NAN]), np.array([1.0])))


def test_nearest_uav_by_3d_distance():
    uavs = np.array([[0.0, 0.0, 60.0], [30.0, 0.0, 10.0], [0.0, 40.0, 0.0]])
    # From [0, 0, 0]: 60, sqrt(900 + 100) = 31.6, 40 m -> the second UAV, though the first is straight above.
    assert nearest_uav(uavs, np.zeros(3)) == 1
