"""Chapter 4 in closed loop: the altitude laws behind the planar min-max tracker (thesis 4.4).

The flight-path angle is recomputed from the logged velocities,
``sigma = atan2(v_z, |v_xy|)``, and the image size from (4.18) on the logged
heights; fast tests run the ``--quick`` forms, the first seconds of a scenario
(``duration=...``) or the cheap full scenario, the 1200 s and 600 s runs are slow.
"""
from __future__ import annotations

import numpy as np
import pytest

from chase.models.params import FixedWingParams
from chase.scenarios.analysis.extensions import extra_metrics, run_metrics
from chase.scenarios.config.build import run_scenario
from chase.scenarios.config.scenario import load_scenario
from chase.scenarios.pursuers.altitude_channel import AltitudeChannel
from chase.scenarios.pursuers.params import AltitudeSpec

SIGMA_MAX = 0.06
TOL = 1e-9


def _run(name: str, *overrides: str, quick: bool = False):
    scenario = load_scenario(name, list(overrides), quick=quick)
    result = run_scenario(scenario)
    return scenario, result, extra_metrics(scenario, result)


def _fpa(result, i: int) -> np.ndarray:
    v = result.uav_vel[:, i]
    return np.arctan2(v[:, 2], np.hypot(v[:, 0], v[:, 1]))


def test_channel_commands_respect_the_box_and_the_fpa_limit():
    air = FixedWingParams(v_min=15.0, v_max=40.0, ux=(-10.0, 8.0), uy=(-4.0, 4.0), uz=(-2.0, 3.0),
                          r_min=100.0, sigma_max=SIGMA_MAX)
    rng = np.random.default_rng(4)
    for law, kw in (("option1", {"z_d": 300.0}), ("option2", {"z_d": 300.0}), ("option3", {"z_d": 300.0}),
                    ("image_size", {"h_d": 150.0}), ("ocp", {"h_d": 150.0})):
        channel = AltitudeChannel(AltitudeSpec(law=law, **kw), air, dt_ctrl=0.5)
        for _ in range(20):
            v = np.array([*rng.uniform(-30.0, 30.0, 2), rng.uniform(-1.0, 1.0)])
            v[:2] *= 20.0 / max(np.hypot(*v[:2]), 1e-9)
            u_xy = rng.uniform(-3.0, 3.0, 2)
            p_a, p_g = np.array([*rng.uniform(-2000, 2000, 2), rng.uniform(0.0, 700.0)]), np.zeros(3)
            u_z = channel(p_a, v, p_g, np.zeros(3), u_xy)
            assert -2.0 - TOL <= u_z <= 3.0 + TOL
            v_next = v + np.array([*u_xy, u_z]) * 0.5
            if abs(v[2]) <= np.hypot(*v[:2]) * np.tan(SIGMA_MAX):  # started inside the limit: stays inside
                assert abs(v_next[2]) <= np.hypot(*v_next[:2]) * np.tan(SIGMA_MAX) + 1e-9


@pytest.mark.slow
def test_fpa_options_each_enter_the_band_and_stay_with_the_fpa_limited():
    scenario, result, m = _run("ch4-fpa-options")
    for i, uav in enumerate(scenario.uav):
        assert uav.controller.params.altitude.law == f"option{i + 1}"
        assert np.all(np.abs(_fpa(result, i)) <= SIGMA_MAX + TOL)
        err = np.abs(result.uav_pos[:, i, 2] - 300.0)
        k = int(np.flatnonzero(err <= 20.0)[0])
        assert m[f"uav{i}.t_enter_band"] == result.t[k] < 400.0
        assert np.all(err[k:] <= 20.0) and m[f"uav{i}.band_kept"] == 1.0
        assert m[f"uav{i}.t_enter_band"] < m[f"uav{i}.t_settle_2m"] < result.t[-1]


def test_fpa_options_first_60_s_climb_at_the_fpa_limit():
    """Far below z_d every option saturates: the UAVs climb at sigma_max and never beyond it.

    The first 60 s, before the tracker's first hard acceleration (87 s) dips the FPA for a second;
    the quick form (300 s) reaches the band, and the claims of the file judge it.
    """
    scenario, result, m = _run("ch4-fpa-options", "duration=60.0")
    climbing = result.t >= 5.0  # after the first seconds of acceleration toward the target
    for i in range(3):
        sigma = _fpa(result, i)
        assert np.all(np.abs(sigma) <= SIGMA_MAX + TOL) and m[f"uav{i}.fpa_max"] <= SIGMA_MAX + TOL
        assert np.all(sigma[climbing] >= 0.9 * SIGMA_MAX)
        assert np.all(np.diff(result.uav_pos[:, i, 2]) >= 0.0)
    assert np.isnan(m["uav0.t_enter_band"])  # 60 s at <= 2.4 m/s cannot climb 230 m


def test_fpa_options_uavs_are_independent_engagements():
    """One start, one horizontal tracker: the three UAVs overlap, which is no collision (collision_radius none)."""
    scenario, result, _ = _run("ch4-fpa-options", quick=True)
    m = run_metrics(scenario, result)
    sep = np.linalg.norm(result.uav_pos[:, 0] - result.uav_pos[:, 1], axis=1)
    assert sep.min() < 1.0  # they do overlap: with a 1 m collision radius this run recorded 3 collisions
    assert scenario.events.collision_radius is None and m["events_collision"] == 0
    assert "min_sep_uav_uav" not in m and m["min_sep_uav_target"] > 0.0


@pytest.mark.parametrize("quick, final", [pytest.param(True, 0.02, id="quick"),
                                          pytest.param(False, 0.005, id="full", marks=pytest.mark.slow)])
def test_image_size_settles_within_5_percent(quick, final):
    scenario, result, m = _run("ch4-image-size", quick=quick)
    alt = scenario.uav[0].controller.params.altitude
    height = result.uav_pos[:, 0, 2] - result.target_pos[:, 0, 2]
    size = alt.x_sw * alt.f_c / height  # (4.18) with the height above the target
    desired = alt.x_sw * alt.f_c / alt.h_d
    rel = np.abs(size / desired - 1.0)
    assert rel[0] > 0.1  # it starts 20 m too low: a 15 % larger image
    settled = result.t >= 30.0
    assert np.all(rel[settled] <= 0.05) and rel[-1] <= final
    assert m["t_image_settle_5pct"] <= 30.0 and m["image_size_err_final"] == pytest.approx(rel[-1])
    assert np.all(np.abs(_fpa(result, 0)) <= SIGMA_MAX + TOL)


@pytest.mark.parametrize("name, sign", [("ch4-below", 1.0), ("ch4-above", -1.0)])
def test_below_and_above_first_60_s_head_for_the_band(name, sign):
    _, result, _ = _run(name, "duration=60.0")  # the quick forms (250 s, 520 s) reach the band
    sigma = _fpa(result, 0)[result.t >= 5.0]
    assert np.all(sign * sigma >= 0.9 * SIGMA_MAX) and np.all(np.abs(sigma) <= SIGMA_MAX + TOL)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ch4-below", "ch4-above"])
def test_below_and_above_reach_and_keep_the_band(name):
    _, result, m = _run(name)
    assert m["t_enter_band"] < result.t[-1] and m["band_kept"] == 1.0
    assert np.all(np.abs(_fpa(result, 0)) <= SIGMA_MAX + TOL)
