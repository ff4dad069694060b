"""The constant-velocity Kalman filter and the target sensor."""
from __future__ import annotations

import numpy as np
import pytest

from chase.scenarios.sim.sensing import ConstantVelocityKalman, SensingParams, TargetSensor

V_TRUE = np.array([8.0, -6.0, 0.5])  # m/s


def _track(rng: np.random.Generator, q: float, dt: float = 0.1, duration: float = 60.0):
    """Filter a constant-velocity target under 2 m noise; returns times, velocity errors, filters' sigmas."""
    f = ConstantVelocityKalman(position_noise=2.0, accel_noise=q, initial_velocity_std=20.0)
    p0 = np.array([100.0, 50.0, 10.0])
    times = np.arange(0.0, duration + dt / 2, dt)
    errors, sigmas = [], []
    for k, t in enumerate(times):
        if k:
            f.predict(dt)
        f.update(p0 + V_TRUE * t + 2.0 * rng.standard_normal(3))
        errors.append(np.linalg.norm(f.velocity - V_TRUE))
        sigmas.append(np.sqrt(np.diag(f.P)[3:]))
    return times, np.array(errors), np.array(sigmas), f


def test_velocity_converges_within_half_a_metre_per_second(rng):
    times, err, _, _ = _track(rng, q=1e-3)
    assert err[1] > 5.0  # starts from a zero-velocity prior: a real convergence, not a warm start
    assert np.max(err[times >= 40.0]) < 0.5


def test_reported_covariance_is_consistent():
    """When the truth follows the filter's own model (white-noise acceleration of PSD q), the
    normalised estimation error squared averaged over seeded runs is chi-square with 6 dof per run."""
    q, dt, steps, runs = 0.5, 0.2, 150, 40
    eye = np.eye(3)
    F = np.block([[eye, dt * eye], [np.zeros((3, 3)), eye]])
    Q = q * np.block([[dt**3 / 3 * eye, dt**2 / 2 * eye], [dt**2 / 2 * eye, dt * eye]])
    L = np.linalg.cholesky(Q)
    nees = []
    for seed in range(runs):
        rng = np.random.default_rng(1000 + seed)
        f = ConstantVelocityKalman(position_noise=2.0, accel_noise=q, initial_velocity_std=20.0)
        x = np.concatenate([[100.0, 50.0, 10.0], V_TRUE])
        f.update(x[:3] + 2.0 * rng.standard_normal(3))
        for _ in range(steps):
            x = F @ x + L @ rng.standard_normal(6)
            f.predict(dt)
            f.update(x[:3] + 2.0 * rng.standard_normal(3))
        e = f.x - x
        nees.append(e @ np.linalg.solve(f.P, e))
    # The mean of 40 chi2(6) draws is 6 with std sqrt(12 / 40): a 3-sigma band.
    assert abs(np.mean(nees) - 6.0) < 3 * np.sqrt(12 / runs)


def test_velocity_std_shrinks_to_steady_state(rng):
    _, _, sig, _ = _track(rng, q=1e-3)
    assert sig[0, 0] == pytest.approx(20.0)
    assert np.all(np.diff(sig[:, 0]) <= 1e-12)  # no process noise spike outweighs a fix at this q


def test_perfect_sensing_returns_the_truth(rng):
    sensor = TargetSensor(SensingParams(), 2, rng)
    pos, vel = rng.normal(size=(2, 3)), rng.normal(size=(2, 3))
    est_p, est_v = sensor.observe(0.0, pos, vel)
    np.testing.assert_array_equal(est_p, pos)
    np.testing.assert_array_equal(est_v, vel)


def test_noisy_sensor_is_seeded():
    params = SensingParams(position_noise=2.0)
    pos, vel = np.array([[0.0, 0.0, 0.0]]), np.array([[1.0, 0.0, 0.0]])
    a = TargetSensor(params, 1, np.random.default_rng(5))
    b = TargetSensor(params, 1, np.random.default_rng(5))
    for t in (0.0, 0.5, 1.0):
        np.testing.assert_array_equal(a.observe(t, pos + vel * t, vel)[0], b.observe(t, pos + vel * t, vel)[0])
    assert not np.allclose(a.observe(1.5, pos + vel * 1.5, vel)[0], pos + vel * 1.5)


@pytest.mark.parametrize("field, value, message", [
    ("position_noise", -1.0, "position_noise: must be in \\[0, 1e\\+06\\]"),
    ("accel_noise", 0.0, "accel_noise: must be in \\(0, 1e\\+06\\]"),
    ("initial_velocity_std", float("nan"), "initial_velocity_std: must be finite"),
])
def test_bad_sensing_parameters(field, value, message):
    with pytest.raises(ValueError, match=message):
        SensingParams(**{field: value})


def test_no_estimate_before_the_first_fix():
    with pytest.raises(RuntimeError, match="first measurement"):
        _ = ConstantVelocityKalman(2.0, 1.0, 20.0).velocity
