"""Chapter 7 metrics (7.20) on hand-computed straight-line runs."""
from __future__ import annotations

import math

import numpy as np
import pytest

from chase.scenarios.analysis.ch7.metrics import MissionMetrics, mission_metrics
from chase.scenarios.analysis.ch7.run_files import in_index_order

T = np.arange(11.0)  # s, 1 s samples
UAV = np.stack([10.0 * T, 0 * T, 0 * T], axis=1)  # 10 m/s along x
CHASED = np.stack([50.0 + 5.0 * T, 0 * T, 0 * T], axis=1)  # 5 m/s along x, 50 m ahead
ONCOMING = np.stack([200.0 - 2.0 * T, 0 * T, 0 * T], axis=1)  # 2 m/s toward the UAV


def test_one_chased_target():
    """s_u = 100, s_q = 50, d falls linearly 50 -> 0 (mean 25): p_met = 100 / (0.5 * 10 * 25)."""
    targets = np.stack([CHASED, ONCOMING], axis=1)
    m = mission_metrics(T, UAV, targets, np.zeros(11, dtype=int))
    assert (m.s_utot, m.s_qtot, m.eps_f, m.t_tot) == pytest.approx((100.0, 50.0, 0.5, 10.0))
    assert m.d_rel == pytest.approx(25.0)
    assert m.p_met == pytest.approx(0.8)
    assert all(math.isnan(x) for x in m.t_neutralised)


def test_switching_targets_charges_each_interval_to_the_tracked_one():
    """Target 0 on [0, 5) (d 50 -> 25), target 1 on [5, 10) (d 140 -> 80); the untracked target's
    motion is not counted: s_q = 5 * 5 + 5 * 2, d_rel = (37.5 * 5 + 110 * 5) / 10."""
    targets = np.stack([CHASED, ONCOMING], axis=1)
    tracked = np.array([0] * 5 + [1] * 6)
    neutralised = np.zeros((11, 2), dtype=bool)
    neutralised[5:, 0] = True
    m = mission_metrics(T, UAV, targets, tracked, neutralised)
    assert m.s_qtot == pytest.approx(35.0)
    assert m.eps_f == pytest.approx(0.35)
    assert m.d_rel == pytest.approx(73.75)
    assert m.p_met == pytest.approx(100.0 / (0.35 * 10.0 * 73.75))
    assert m.t_neutralised[0] == pytest.approx(5.0) and math.isnan(m.t_neutralised[1])


def test_samples_after_the_last_target_count_in_time_and_path_but_not_in_d_rel():
    t = np.arange(13.0)
    uav = np.stack([10.0 * t, 0 * t, 0 * t], axis=1)
    targets = np.stack([50.0 + 5.0 * t, 0 * t, 0 * t], axis=1)[:, None, :]
    tracked = np.array([0] * 10 + [-1] * 3)
    m = mission_metrics(t, uav[:, None, :], targets, tracked)
    assert (m.s_utot, m.s_qtot, m.t_tot, m.d_rel) == pytest.approx((120.0, 50.0, 12.0, 25.0))


def test_undefined_ratios_are_nan():
    static = np.zeros((11, 3))
    m = mission_metrics(T, static, CHASED[:, None, :], np.zeros(11, dtype=int))
    assert m.s_utot == 0.0 and math.isnan(m.eps_f) and math.isnan(m.p_met)
    none = mission_metrics(T, UAV, CHASED[:, None, :], -np.ones(11, dtype=int))
    assert none.s_qtot == 0.0 and math.isnan(none.d_rel) and math.isnan(none.p_met)


def test_as_dict_is_flat():
    m = MissionMetrics(1.0, 2.0, 2.0, 3.0, 4.0, 5.0, (6.0, math.nan))
    d = m.as_dict()
    assert d["p_met"] == 5.0 and d["target0.t_neutralised"] == 6.0 and math.isnan(d["target1.t_neutralised"])
    assert len(d) == 8


@pytest.mark.parametrize("kwargs, field", [
    ({"t": np.r_[0.0, 2.0, 1.0]}, "t"),
    ({"t": np.zeros(1)}, "t"),
    ({"uav_pos": np.zeros((3, 2))}, "uav_pos"),
    ({"target_pos": np.zeros((3, 3))}, "target_pos"),
    ({"tracked": np.array([0, 1, 2])}, "tracked"),
    ({"tracked": np.array([0.0, 0.0, 0.0])}, "tracked"),
    ({"neutralised": np.zeros((3, 2), dtype=bool)}, "neutralised"),
])
def test_invalid_arrays_are_rejected_naming_the_argument(kwargs, field):
    args = {"t": np.arange(3.0), "uav_pos": np.zeros((3, 3)), "target_pos": np.zeros((3, 1, 3)),
            "tracked": np.zeros(3, dtype=int), **kwargs}
    with pytest.raises(ValueError, match=f"^{field}: "):
        mission_metrics(**args)


@pytest.mark.parametrize("order, n_q, expected", [
    ([0, 1, 2], 3, 1.0),  # target-1, -2, -3: the thesis' sequence
    ([0, 2, 1], 3, 0.0),  # all three, another order
    ([0, 1], 3, 0.0),  # one never neutralised
    ([], 0, 0.0),  # no target: nothing was neutralised in any order
])
def test_neutralised_in_order_is_one_only_for_every_target_in_index_order(order, n_q, expected):
    assert in_index_order(order, n_q) == expected
