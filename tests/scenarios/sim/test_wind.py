"""Wind: gust window and ramps, Gauss-Markov turbulence statistics, validation."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from chase.models.params import GustParams
from chase.models.wind import coloured_noise, gust_velocity

GUST = GustParams(velocity=(4.0, -3.0, 1.0), t_start=10.0, duration=5.0, ramp_time=1.0)
W0 = np.array(GUST.velocity)
T_END = GUST.t_start + GUST.duration


def _gust(params: GustParams, times: np.ndarray) -> np.ndarray:
    """``(len(times), 3)`` samples of the gust Function."""
    return np.asarray(gust_velocity(params).map(len(times))(times.reshape(1, -1))).T


def test_gust_is_zero_outside_its_window():
    times = np.concatenate([np.linspace(0.0, GUST.t_start, 200), np.linspace(T_END, T_END + 20.0, 200)])
    np.testing.assert_array_equal(_gust(GUST, times), 0.0)


def test_gust_equals_the_set_vector_between_the_ramps():
    times = np.linspace(GUST.t_start + GUST.ramp_time, T_END - GUST.ramp_time, 101)
    np.testing.assert_allclose(_gust(GUST, times), np.tile(W0, (101, 1)), rtol=1e-15)


def test_gust_ramps_are_continuous_cosines():
    """Steps between fine samples stay under the cosine's largest slope ``|w_0| pi / (2 T_r)``."""
    h = 1e-3
    times = np.arange(GUST.t_start - 1.0, T_END + 1.0, h)
    w = _gust(GUST, times)
    slope_max = np.linalg.norm(W0) * np.pi / (2 * GUST.ramp_time)
    assert np.linalg.norm(np.diff(w, axis=0), axis=1).max() <= slope_max * h * (1 + 1e-6)
    mid_up, mid_down = GUST.t_start + GUST.ramp_time / 2, T_END - GUST.ramp_time / 2
    np.testing.assert_allclose(_gust(GUST, np.array([mid_up, mid_down])), np.tile(W0 / 2, (2, 1)), rtol=1e-12)
    t = ca.MX.sym("t")
    slope = ca.Function("gust_slope", [t], [ca.jacobian(gust_velocity(GUST)(t), t)])
    np.testing.assert_allclose(np.asarray(slope(mid_up)).ravel(), W0 * slope_max / np.linalg.norm(W0), rtol=1e-9)
    np.testing.assert_allclose(np.asarray(slope(GUST.t_start)).ravel(), 0.0, atol=1e-12)  # C1 at the corner


def test_rectangular_gust_without_ramp():
    rect = GustParams(velocity=(2.0, 0.0, 0.0), t_start=1.0, duration=2.0, ramp_time=0.0)
    w = _gust(rect, np.array([0.99, 1.0, 2.0, 3.0, 3.01]))
    np.testing.assert_array_equal(w[:, 0], [0.0, 2.0, 2.0, 2.0, 0.0])


def test_coloured_noise_has_the_requested_std_and_correlation_time(rng):
    """200 000 samples at dt = tau / 20: ~5000 independent stretches per axis.

    Sampling spread (30 seeds, offline): std ratio 0.4 %, tau estimate 1.2 %, |mean| 0.02 m/s;
    the tolerances are about 5 of those.
    """
    params = GustParams(noise_std=1.5, correlation_time=1.0)
    dt, lag = 0.05, 20  # lag * dt = tau
    w = coloured_noise(params, dt, 200_000, rng)
    assert w.shape == (200_000, 3)
    assert np.abs(w.mean(axis=0)).max() < 0.1
    np.testing.assert_allclose(w.std(axis=0), params.noise_std, rtol=0.03)
    wc = w - w.mean(axis=0)

    def autocorrelation(k: int) -> float:
        return float((wc[k:] * wc[:-k]).sum() / (wc * wc).sum())

    assert -lag * dt / np.log(autocorrelation(lag)) == pytest.approx(params.correlation_time, rel=0.06)
    assert autocorrelation(2 * lag) == pytest.approx(np.exp(-2.0), abs=0.03)  # exponential, not just one lag


def test_coloured_noise_is_reproducible_for_a_seed():
    params = GustParams(noise_std=0.8, correlation_time=2.0)
    a = coloured_noise(params, 0.1, 500, np.random.default_rng(7))
    b = coloured_noise(params, 0.1, 500, np.random.default_rng(7))
    c = coloured_noise(params, 0.1, 500, np.random.default_rng(8))
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    np.testing.assert_array_equal(coloured_noise(GustParams(), 0.1, 5, np.random.default_rng(7)), 0.0)


@pytest.mark.parametrize("field, kwargs", [
    ("duration", {"duration": -1.0}),
    ("duration", {"duration": 0.0}),
    ("velocity", {"velocity": (1.0, 2.0)}),
    ("velocity", {"velocity": (1.0, np.inf, 0.0)}),
    ("ramp_time", {"ramp_time": 3.0}),
    ("ramp_time", {"ramp_time": -0.1}),
    ("t_start", {"t_start": -1.0}),
    ("noise_std", {"noise_std": -0.5}),
    ("correlation_time", {"correlation_time": 0.0}),
])
def test_invalid_parameters_name_the_field(field, kwargs):
    with pytest.raises(ValueError, match=f"^{field}:"):
        GustParams(**kwargs)


@pytest.mark.parametrize("dt, n_steps, field", [(0.0, 10, "dt"), (0.1, 0, "n_steps"), (0.1, 2.5, "n_steps")])
def test_invalid_noise_request_names_the_argument(dt, n_steps, field):
    with pytest.raises(ValueError, match=f"^{field}:"):
        coloured_noise(GustParams(noise_std=1.0), dt, n_steps, np.random.default_rng(0))


def test_gust_in_a_small_opti_problem():
    """Find when the ramp-up reaches half the gust: the cosine ramp gives mid-ramp exactly."""
    params = GustParams(velocity=(4.0, 0.0, 0.0), t_start=10.0, duration=5.0, ramp_time=1.0)
    wind = gust_velocity(params)
    opti = ca.Opti()
    t = opti.variable()
    opti.subject_to(opti.bounded(10.0, t, 11.0))
    opti.minimize((wind(t)[0] - 2.0) ** 2)
    opti.set_initial(t, 10.2)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
    assert opti.solve().value(t) == pytest.approx(10.5, abs=1e-6)
    assert wind.name_in(0) == "t"
