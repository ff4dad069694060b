"""Sensing of the targets: perfect, or noisy positions through a constant-velocity Kalman filter.

With ``position_noise = 0`` the pursuers see the targets' true states. Otherwise
each control update measures every target's position with independent
Gaussian noise, ``z = p + w``, ``w ~ N(0, sigma^2 I)``, and a Kalman filter per
target on the constant-velocity model (continuous white-noise acceleration of
power spectral density ``q``, Bar-Shalom, Li & Kirubarajan, *Estimation with
Applications to Tracking and Navigation*, section 6.2.2) estimates position and
velocity for the controllers.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chase.models import _validate as val

NOISE_MAX = 1e6
"""The largest noise level of ``[sensing]`` (m, m^2/s^3, m/s)."""


@dataclass(frozen=True)
class SensingParams:
    """The sensing model of a scenario (table ``[sensing]``)."""

    position_noise: float = 0.0  # m, std of each measured position coordinate; 0: perfect sensing
    accel_noise: float = 1.0  # m^2/s^3, PSD q of the filter's white-noise acceleration
    initial_velocity_std: float = 20.0  # m/s, prior std of the velocity before the first fix

    def __post_init__(self) -> None:
        # The filter squares these (covariances): past 1e6 they say nothing physical and only overflow.
        val.in_range("position_noise", self.position_noise, 0.0, NOISE_MAX)
        val.in_range("accel_noise", self.accel_noise, 0.0, NOISE_MAX, open_lo=True)
        val.in_range("initial_velocity_std", self.initial_velocity_std, 0.0, NOISE_MAX, open_lo=True)


class ConstantVelocityKalman:
    """Kalman filter on ``x = [p(3), v(3)]`` with position measurements.

    Prediction over ``dt``: ``x+ = F x``, ``P+ = F P F^T + Q`` with
    ``F = [[I, dt I], [0, I]]`` and
    ``Q = q [[dt^3/3 I, dt^2/2 I], [dt^2/2 I, dt I]]``; update with
    ``z = H x + w``, ``H = [I, 0]``, ``R = sigma^2 I``, Joseph form.

    Parameters
    ----------
    position_noise : float
        ``sigma``, m (> 0).
    accel_noise : float
        ``q``, m^2/s^3.
    initial_velocity_std : float
        Prior velocity std, m/s; the first measurement sets the position prior.
    """

    def __init__(self, position_noise: float, accel_noise: float, initial_velocity_std: float) -> None:
        self.sigma = val.positive("position_noise", position_noise)
        self.q = val.positive("accel_noise", accel_noise)
        self.v0_std = val.positive("initial_velocity_std", initial_velocity_std)
        self.x: np.ndarray | None = None
        self.P: np.ndarray | None = None

    @property
    def position(self) -> np.ndarray:
        """Estimated position, m."""
        return self._estimate()[0][:3].copy()

    @property
    def velocity(self) -> np.ndarray:
        """Estimated velocity, m/s."""
        return self._estimate()[0][3:].copy()

    def _estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """The state and its covariance, both set by the first measurement."""
        if self.x is None or self.P is None:
            raise RuntimeError("the filter has no estimate before its first measurement")
        return self.x, self.P

    def predict(self, dt: float) -> None:
        """Propagate the estimate and its covariance over ``dt`` seconds."""
        x, P = self._estimate()
        dt = val.nonnegative("dt", dt)
        eye = np.eye(3)
        F = np.block([[eye, dt * eye], [np.zeros((3, 3)), eye]])
        Q = self.q * np.block([[dt**3 / 3 * eye, dt**2 / 2 * eye], [dt**2 / 2 * eye, dt * eye]])
        self.x = F @ x
        self.P = F @ P @ F.T + Q

    def update(self, z: np.ndarray) -> None:
        """Fuse one position measurement ``z`` (m); the first one initialises the filter."""
        z = np.asarray(z, dtype=float)
        if self.x is None or self.P is None:
            self.x = np.concatenate([z, np.zeros(3)])
            self.P = np.diag([self.sigma**2] * 3 + [self.v0_std**2] * 3)
            return
        H = np.hstack([np.eye(3), np.zeros((3, 3))])
        R = self.sigma**2 * np.eye(3)
        S = H @ self.P @ H.T + R
        K = np.linalg.solve(S, H @ self.P).T
        self.x = self.x + K @ (z - H @ self.x)
        A = np.eye(6) - K @ H
        self.P = A @ self.P @ A.T + K @ R @ K.T


class TargetSensor:
    """The pursuers' shared view of the targets.

    Parameters
    ----------
    params : SensingParams
    n_targets : int
    rng : numpy.random.Generator
        Source of the measurement noise.
    """

    def __init__(self, params: SensingParams, n_targets: int, rng: np.random.Generator) -> None:
        self.params = params
        self.rng = rng
        self.filters = ([ConstantVelocityKalman(params.position_noise, params.accel_noise,
                                                params.initial_velocity_std) for _ in range(n_targets)]
                        if params.position_noise > 0 else None)
        self._t: float | None = None

    def observe(self, t: float, pos: np.ndarray, vel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Estimated ``(positions, velocities)``, each ``(n_targets, 3)``, from the truth at ``t``."""
        if self.filters is None:
            return np.array(pos, dtype=float), np.array(vel, dtype=float)
        z = pos + self.params.position_noise * self.rng.standard_normal(np.shape(pos))
        for f, zi in zip(self.filters, z):
            if self._t is not None:
                f.predict(t - self._t)
            f.update(zi)
        self._t = t
        return (np.array([f.position for f in self.filters]).reshape(-1, 3),
                np.array([f.velocity for f in self.filters]).reshape(-1, 3))
