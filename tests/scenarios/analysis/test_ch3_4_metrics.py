"""The chapter 3-4 metrics on hand-made tracks: turns, heading sweep, evasion, limits compared, level-off, image."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from chase.scenarios.analysis.ch3_4.metrics import (
    approach_stats,
    chapter_metrics,
    evasion_stats,
    image_size_stats,
    level_off_stats,
    limit_stats,
    turn_stats,
)
from chase.scenarios.config.scenario import load_scenario


def _result(t, uav_pos, uav_vel, uav_acc=None, target_pos=None, target_vel=None, target_acc=None):
    """A ClosedLoopResult stand-in with the fields the chapter 3-4 metrics read ((T, N, 3) arrays)."""
    uav_pos = np.asarray(uav_pos, dtype=float)
    target_pos = np.zeros((len(t), 1, 3)) if target_pos is None else np.asarray(target_pos, dtype=float)
    zeros_q = np.zeros_like(target_pos)
    return SimpleNamespace(
        t=np.asarray(t, dtype=float), uav_pos=uav_pos, uav_vel=np.asarray(uav_vel, dtype=float),
        uav_acc=np.zeros_like(uav_pos) if uav_acc is None else np.asarray(uav_acc, dtype=float),
        target_pos=target_pos, target_vel=zeros_q if target_vel is None else np.asarray(target_vel, dtype=float),
        target_acc=zeros_q if target_acc is None else np.asarray(target_acc, dtype=float),
        target_active=np.ones(target_pos.shape[:2], dtype=bool),
        uav_names=tuple(f"u{i}" for i in range(uav_pos.shape[1])),
        target_names=tuple(f"q{j}" for j in range(target_pos.shape[1])))


def test_turn_radius_and_reversals_by_hand():
    """a_n = (v_x u_y - v_y u_x)/|v_xy|: +2 (R 50 m), +1 (R 100 m), 0, -0.05 (R 2000 m, in the dead band), -3."""
    vel = np.array([[10.0, 0, 0], [0, 10, 0], [10, 0, 0], [10, 0, 0], [20, 0, 0]])
    acc = np.array([[0.0, 2, 0], [-1, 0, 0], [1, 0, 0], [0, -0.05, 0], [0, -3, 0]])
    out = turn_stats(vel, acc)
    assert out["turn_radius_min"] == pytest.approx(50.0)  # 10^2 / 2
    assert out["turn_reversals"] == 1.0  # sides +, +, - among |a_n| >= 0.1: one change
    straight = turn_stats(vel, np.zeros_like(acc))
    assert math.isnan(straight["turn_radius_min"]) and straight["turn_reversals"] == 0.0


def test_heading_sweep_counts_from_the_first_approach():
    """Inside 300 m from sample 1 on; headings 0, 0, pi/2, pi, 3 pi/2, pi: the largest turn is 3 pi/2."""
    t = np.arange(6.0)
    pos = np.array([[[500.0, 0, 0]], [[250, 0, 0]], [[200, 0, 0]], [[150, 0, 0]], [[100, 0, 0]], [[50, 0, 0]]])
    headings = [math.pi, 0.0, math.pi / 2, math.pi, 1.5 * math.pi, math.pi]
    vel = np.array([[[10 * math.cos(h), 10 * math.sin(h), 0.0]] for h in headings])
    out = approach_stats(_result(t, pos, vel), 0)
    assert out["t_first_horiz_300"] == 1.0
    assert out["heading_sweep_after_300"] == pytest.approx(1.5 * math.pi)
    assert out["horiz_dist_max_after_300"] == 250.0 and out["horiz_dist_mean_after_300"] == pytest.approx(150.0)
    never = approach_stats(_result(t, pos + [1000.0, 0, 0], vel), 0)
    assert math.isnan(never["heading_sweep_after_300"])


def test_target_turns_harder_near_the_uav():
    """The target drives east at 10 m/s; |a_n| is 2 m/s^2 on the two steps with the UAV within 300 m, else 0.5."""
    t = np.arange(5.0)
    uav = np.array([[[x, 0.0, 100.0]] for x in (1000.0, 800.0, 200.0, 100.0, 900.0)])
    target_vel = np.tile([10.0, 0.0, 0.0], (5, 1, 1))
    target_acc = np.array([[[0.0, a, 0.0]] for a in (0.5, -0.5, 2.0, -2.0, 0.0)])
    out = evasion_stats(_result(t, uav, np.zeros_like(uav), target_vel=target_vel, target_acc=target_acc), 0)
    assert out["target_lateral_near_300"] == pytest.approx(2.0)
    assert out["target_lateral_far_300"] == pytest.approx(0.5)
    assert out["target_lateral_ratio_300"] == pytest.approx(4.0)


def test_limits_compared_part_the_tracks_at_the_first_sharp_step():
    """UAV 0 (no limits) turns at 12 m/s^2 on step 2: bank atan(12/9.81) = 0.885 > pi/4; UAV 1 at 5 m/s^2."""
    t = np.arange(4.0)
    x = np.array([0.0, 10.0, 20.0, 30.0])
    pos = np.zeros((4, 2, 3))
    pos[:, :, 0] = x[:, None]
    pos[3, 0, 1], pos[3, 1, 1] = 6.0, 2.5  # the tracks part after the sharp step: gap 3.5 m
    vel = np.tile([10.0, 0.0, 0.0], (4, 2, 1))
    acc = np.zeros((4, 2, 3))
    acc[2, 0, 1], acc[2, 1, 1] = 12.0, 5.0  # bank 0.885 and 0.471 rad, turn rate 1.2 and 0.5 rad/s
    out = limit_stats(_result(t, pos, vel, acc), [(None, None), (math.pi / 4, 0.75)], g=9.81)
    assert out == {"t_first_sharp": 2.0, "track_gap_before_sharp": 0.0, "track_gap_max": pytest.approx(3.5)}
    acc[2, 0, 1] = 5.0  # within both limits: nothing sharp, the gap before it is the run's
    calm = limit_stats(_result(t, pos, vel, acc), [(None, None), (math.pi / 4, 0.75)], g=9.81)
    assert math.isnan(calm["t_first_sharp"]) and calm["track_gap_before_sharp"] == pytest.approx(3.5)


def test_level_off_by_hand():
    """Climb to z_d = 40 m at the limit until t = 3 s, then round off; within 2 m from t = 5 s (z = 38 m)."""
    t = np.arange(11.0)
    z = np.array([0.0, 10, 20, 30, 35, 38, 39.5, 40, 40, 40, 40])
    sigma = np.array([0.06, 0.06, 0.06, 0.06, 0.03, 0.02, 0.01, 0, 0, 0, 0])
    out = level_off_stats(t, z, np.full(11, 40.0), sigma, sigma_max=0.06)
    assert out == {"t_reach_2m": 5.0, "t_level_off": 3.0, "level_off_time": 2.0, "alt_err_at_level_off": 10.0}
    low = level_off_stats(t, z, np.full(11, 100.0), sigma, sigma_max=0.06)
    assert all(math.isnan(v) for v in low.values())  # never within 2 m of 100 m


def test_image_size_starts_from_the_geometry():
    """x_sw f_c / h: 10 m * 0.2 m / 130 m = 15.4 mm at the start, 13.3 mm at the desired 150 m."""
    out = image_size_stats(np.array([0.0, 1.0]), np.array([130.0, 150.0]), 10.0, 0.2, 150.0)
    assert out["image_size_initial"] == pytest.approx(2.0 / 130.0)
    assert out["image_size_final"] == pytest.approx(out["image_size_des"]) and out["image_size_err_final"] < 1e-12


def test_chapter_metrics_compare_the_uavs_of_one_run():
    """ch4-fpa-options' three UAVs leave the FPA limit at 2, 4 and 4 s; ch3-evasive-3d's twins keep 100 m and 50 m."""
    scenario = load_scenario("ch4-fpa-options")
    t = np.arange(8.0)
    z = np.array([[260.0, 260, 260], [285, 280, 280], [290, 290, 290], [295, 294, 294], [298, 296, 296],
                  [299, 298, 298], [300, 300, 300], [300, 300, 300]])
    at_limit = np.array([[1, 1, 1], [1, 1, 1], [1, 1, 1], [0, 1, 1], [0, 1, 1], [0, 0, 0], [0, 0, 0], [0, 0, 0]])
    pos = np.zeros((8, 3, 3))
    pos[:, :, 2] = z
    vel = np.zeros((8, 3, 3))
    vel[:, :, 0] = 15.0
    vel[:, :, 2] = 15.0 * math.tan(0.06) * at_limit
    m = chapter_metrics(scenario, _result(t, pos, vel, target_pos=np.full((8, 1, 3), [0.0, 0.0, 0.0])))
    assert [m[f"uav{i}.t_level_off"] for i in range(3)] == [2.0, 4.0, 4.0]
    assert [m[f"uav{i}.t_level_off_lead"] for i in range(3)] == [2.0, -2.0, -2.0]
    assert m["uav0.level_off_time"] == 2.0  # within 2 m (298 m) at 4 s
    assert "t_first_sharp" not in m and "horiz_dist_mean_ratio" not in m  # equal limits, one target

    twins = load_scenario("ch3-evasive-3d")
    uav = np.tile([[0.0, 0.0, 500.0], [0.0, 15000.0, 500.0]], (3, 1, 1))
    targets = np.tile([[100.0, 0.0, 50.0], [50.0, 15000.0, 50.0]], (3, 1, 1))
    m = chapter_metrics(twins, _result(np.arange(3.0), uav, np.tile([20.0, 0, 0], (3, 2, 1)), target_pos=targets))
    assert m["uav0.horiz_dist_mean"] == pytest.approx(100.0) and m["horiz_dist_mean_ratio"] == pytest.approx(2.0)
