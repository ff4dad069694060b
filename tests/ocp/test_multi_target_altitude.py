"""Multi-target altitude (6.20-6.29): the band holds, wider clusters climb, a 1-D grid agrees."""
from __future__ import annotations

import math

import numpy as np
import pytest

from chase.ocp.altitude.multi_target import MultiTargetAltitude
from chase.ocp.altitude.params import MultiTargetAltitudeParams

RHO_LIM = math.radians(70.0)


def _cluster(spread, n=7, z=20.0, rng=None):
    angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pts = np.column_stack([spread * np.cos(angles), spread * np.sin(angles), np.full(n, z)])
    if rng is not None:
        pts += rng.normal(size=pts.shape) * [0.2 * spread, 0.2 * spread, 1.0]
    return pts


def _grid_cost(a, pos, vel, q, h_min, h_max, centre, p):
    """J_h by the thesis' definitions, independently of the Opti form, for an array of a_z."""
    T = p.lookahead
    h = pos[2] + vel[2] * T + 0.5 * a * T**2
    xy = pos[:2]  # the horizontal geometry now (Algorithm 3), not projected along the look-ahead
    l = np.linalg.norm(q[:, :2] - xy, axis=1)
    rho = np.max(np.arctan2(l[None, :], h[:, None] - q[None, :, 2]), axis=1)
    height = h_min - centre[2]
    lens = p.f_c if p.f_ref is None else p.f_ref  # the team's reference lens sets p_rmax (6.27)
    p_rlim = lens / height / 30.0 if p.p_rlim is None else p.p_rlim
    d = np.linalg.norm(np.column_stack([np.tile(xy, (a.size, 1)), h]) - centre, axis=1)
    j_x = p_rlim**2 * (d - height) ** 2 / (p.f_c - p_rlim * height) ** 2
    j_rho = np.tan(rho) ** 2 / math.tan(RHO_LIM) ** 2
    slack = np.maximum(0.0, np.maximum(h_min - h, h - h_max))
    return 0.5 * (j_x + j_rho) + p.w_band * (slack + slack**2)


WIDE = MultiTargetAltitudeParams(lookahead=5.0, uz=(-6.0, 6.0))


def test_matches_a_brute_force_grid(rng):
    alt = MultiTargetAltitude(WIDE)
    a = np.linspace(-6.0, 6.0, 240001)
    for spread, offset in ((3.0, [0, 0]), (6.0, [20.0, -10.0]), (1.0, [5.0, 5.0])):
        q = _cluster(spread, rng=rng) + [offset[0], offset[1], 0.0]
        centre = np.r_[q[:, :2].mean(axis=0), 20.0]
        pos, vel = np.array([2.0, -3.0, 75.0]), np.array([1.0, 0.5, 0.5])
        sol = alt.solve(pos, vel, q, h_min=70.0, h_max=110.0, centre=centre)
        costs = _grid_cost(a, pos, vel, q, 70.0, 110.0, centre, WIDE)
        assert sol.success
        assert sol.cost == pytest.approx(costs.min(), rel=1e-6, abs=1e-12)
        assert sol.u[0] == pytest.approx(a[np.argmin(costs)], abs=2e-3)


def test_band_holds_and_wider_clusters_climb():
    alt = MultiTargetAltitude(WIDE)
    pos, vel = np.array([0.0, 0.0, 80.0]), np.zeros(3)
    heights = []
    for spread in (0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 10.0):
        sol = alt.solve(pos, vel, _cluster(spread), h_min=70.0, h_max=90.0, centre=[0.0, 0.0, 20.0])
        assert sol.success
        assert 70.0 - 1e-6 <= sol.extra["h"] <= 90.0 + 1e-6
        heights.append(sol.extra["h"])
    assert np.all(np.diff(heights) >= -1e-6)
    assert heights[0] < 72.0 and heights[-1] == pytest.approx(90.0, abs=1e-5)
    assert np.sum(np.diff(heights) > 1e-3) >= 3


def test_outside_the_band_recovers_as_fast_as_the_box_allows():
    alt = MultiTargetAltitude(MultiTargetAltitudeParams(lookahead=2.0, uz=(-2.0, 2.0)))
    sol = alt.solve([0.0, 0.0, 40.0], [0.0, 0.0, 0.0], _cluster(3.0), h_min=70.0, h_max=90.0, centre=[0, 0, 20.0])
    assert sol.u[0] == pytest.approx(2.0, abs=1e-6) and sol.extra["band_slack"] > 0


def test_band_checks_along_the_look_ahead_stop_the_overshoot():
    """Climbing at 5 m/s inside the band with a weak box: the printed end-point band lets the held a_z
    carry the UAV over h_max before T; checking the band along the look-ahead keeps the parabola in it."""
    pos, vel, band = np.array([0.0, 0.0, 72.0]), np.array([0.0, 0.0, 5.0]), dict(h_min=70.0, h_max=90.0)
    tau = np.linspace(0.0, 10.0, 1001)
    peaks = []
    for checks in (1, 5):
        alt = MultiTargetAltitude(MultiTargetAltitudeParams(lookahead=10.0, uz=(-0.7, 0.7), band_checks=checks))
        sol = alt.solve(pos, vel, _cluster(10.0), centre=[0.0, 0.0, 20.0], **band)
        assert sol.success and sol.extra["band_slack"] < 1e-6
        peaks.append(float(np.max(pos[2] + vel[2] * tau + 0.5 * sol.u[0] * tau**2)))
    assert peaks[0] > 90.5 and peaks[1] <= 90.0 + 0.2


def test_focal_length_cancels_as_printed_but_not_with_a_fixed_calibration():
    q, kw = _cluster(3.0), dict(h_min=70.0, h_max=110.0, centre=[0.0, 0.0, 20.0])
    pos, vel = np.array([0.0, 0.0, 80.0]), np.zeros(3)
    printed = [MultiTargetAltitude(MultiTargetAltitudeParams(f_c=f, lookahead=5.0, uz=(-6.0, 6.0)))
               .solve(pos, vel, q, **kw).extra["h"] for f in (0.05, 0.06, 0.07)]
    assert np.ptp(printed) < 1e-6
    fixed = [MultiTargetAltitude(MultiTargetAltitudeParams(f_c=f, p_rlim=0.05 / 50 / 30, lookahead=5.0,
                                                           uz=(-6.0, 6.0))).solve(pos, vel, q, **kw).extra["h"]
             for f in (0.05, 0.06, 0.07)]
    assert fixed[0] == pytest.approx(printed[0], abs=1e-6)
    assert fixed[0] < fixed[1] < fixed[2]


def test_a_team_reference_lens_keeps_the_focal_length_in_j_x():
    """One p_rlim = (f_ref / h_min) / 30 for the team: a longer lens pays less J_x and climbs higher (6.22)."""
    q, kw = _cluster(3.0), dict(h_min=70.0, h_max=110.0, centre=[0.0, 0.0, 20.0])
    pos, vel = np.array([0.0, 0.0, 80.0]), np.zeros(3)
    team = [MultiTargetAltitude(MultiTargetAltitudeParams(f_c=f, f_ref=0.07, lookahead=5.0, uz=(-6.0, 6.0)))
            for f in (0.05, 0.06, 0.07)]
    sols = [alt.solve(pos, vel, q, **kw) for alt in team]
    heights = [s.extra["h"] for s in sols]
    assert heights[0] < heights[1] < heights[2]
    # One calibration for all: J_x's scale f_c / p_rlim - h_min is 1021.4, 1235.7, 1450 m at h_min = 50 m.
    p_rlim = [alt.p_rlim(50.0) for alt in team]
    assert p_rlim[0] == p_rlim[1] == p_rlim[2] == pytest.approx(0.07 / 50.0 / 30.0)
    # The own-lens reading (f_ref none) makes the three identical: the printed per-UAV calibration.
    own = [MultiTargetAltitude(MultiTargetAltitudeParams(f_c=f, lookahead=5.0, uz=(-6.0, 6.0))).p_rlim(50.0)
           for f in (0.05, 0.07)]
    assert own[0] * 0.07 == pytest.approx(own[1] * 0.05)


def test_masked_slots_and_warm_start():
    alt = MultiTargetAltitude(WIDE)
    q = _cluster(4.0, n=4)
    kw = dict(h_min=70.0, h_max=110.0, centre=[0.0, 0.0, 20.0])
    cold = alt.solve([0.0, 0.0, 80.0], [0.0, 0.0, 0.0], q, warm_start=False, **kw)
    far = np.vstack([q, [[300.0, 0.0, 20.0]]])
    assert alt.solve([0.0, 0.0, 80.0], [0.0, 0.0, 0.0], far, **kw).extra["rho"] > cold.extra["rho"] + 0.5
    again = alt.solve([0.0, 0.0, 80.0], [0.0, 0.0, 0.0], q, **kw)
    assert again.u[0] == pytest.approx(cold.u[0], abs=1e-6)
    warm = alt.solve([0.0, 0.0, 80.2], [0.0, 0.0, 0.1], q, **kw)
    fresh = MultiTargetAltitude(WIDE).solve([0.0, 0.0, 80.2], [0.0, 0.0, 0.1], q, **kw)
    assert warm.u[0] == pytest.approx(fresh.u[0], abs=1e-6)
    assert warm.iterations <= fresh.iterations


@pytest.mark.parametrize("kwargs, match", [(dict(h_min=10.0, h_max=90.0), "h_min"),
                                           (dict(h_min=70.0, h_max=60.0), "h_max")])
def test_bad_band_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MultiTargetAltitude().solve([0, 0, 80], [0, 0, 0], _cluster(3.0), centre=[0, 0, 20.0], **kwargs)


@pytest.mark.parametrize("kwargs, match", [(dict(f_c=0.0), "f_c"), (dict(rho_lim=2.0), "rho_lim"),
                                           (dict(n_targets=0), "n_targets"), (dict(pr_ratio=1.0), "pr_ratio"),
                                           (dict(band_checks=0), "band_checks")])
def test_bad_params_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MultiTargetAltitudeParams(**kwargs)
