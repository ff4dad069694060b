"""Wind: a ramped gust over a time window plus optional Dryden-like coloured noise.

Thesis section 5.7.3 (a 5 s gust). The wind velocity ``w(t)`` (m/s,
East-North-Up) is added by the closed-loop simulation to the UAV's ground
velocity, ``p_a+ = p_a + (v_a + w) dt``: the air mass moves the aircraft, the
autopilot's own velocity state does not know about it. The models here only say
what ``w`` is:

- the deterministic gust ``w_g(t) = e(t) w_0`` with the smooth envelope
  ``e(t) = c(t - t_0) c(t_0 + T - t)``, ``c(s) = (1 - cos(pi clip(s / T_r, 0, 1))) / 2``,
  zero outside ``[t_0, t_0 + T]``, one in its middle, with continuous value and
  slope at the four corners (``T_r = 0`` gives a rectangular gust);
- optional turbulence, a first-order Gauss-Markov process per axis,
  ``tau dw_n = -w_n dt + sigma sqrt(2 tau) dW``, the Dryden longitudinal shaping
  filter ``sigma sqrt(2 L / (pi V)) / (1 + (L / V) s)`` with correlation time
  ``tau = L / V`` (length ``L`` flown through at airspeed ``V``). It is stationary
  over the whole run, not only inside the gust window; set ``noise_std = 0`` to
  switch it off.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from chase.models._validate import positive
from chase.models.params import GustParams


def _ramp(s: ca.SX, ramp_time: float) -> ca.SX:
    """``c(s)`` of the module docstring: 0 for ``s <= 0``, 1 for ``s >= T_r``."""
    if ramp_time == 0.0:
        return ca.if_else(s >= 0.0, 1.0, 0.0)
    x = ca.fmin(ca.fmax(s / ramp_time, 0.0), 1.0)
    return 0.5 - 0.5 * ca.cos(np.pi * x)


def gust_velocity(params: GustParams) -> ca.Function:
    """Deterministic gust ``w_g(t) = e(t) w_0`` (m/s), the envelope of the module docstring.

    Returns
    -------
    casadi.Function
        ``gust_velocity(t) -> w[3]``, t in s; usable inside Opti with a symbolic ``t``.
    """
    t = ca.SX.sym("t")
    t_end = params.t_start + params.duration
    envelope = _ramp(t - params.t_start, params.ramp_time) * _ramp(t_end - t, params.ramp_time)
    return ca.Function("gust_velocity", [t], [envelope * ca.DM(params.velocity)], ["t"], ["w"])


def coloured_noise(params: GustParams, dt: float, n_steps: int, rng: np.random.Generator) -> np.ndarray:
    """Samples of the Gauss-Markov turbulence at ``t_k = k dt`` (m/s).

    Exact discretisation of the shaping filter: ``w_0 ~ N(0, sigma^2)``,
    ``w_k+1 = phi w_k + sigma sqrt(1 - phi^2) xi_k``, ``phi = exp(-dt / tau)``,
    ``xi_k ~ N(0, I)``, so the samples are stationary with standard deviation
    ``sigma`` and autocorrelation ``exp(-|t_i - t_j| / tau)`` for any ``dt``.

    Parameters
    ----------
    params : GustParams
        ``noise_std`` (sigma) and ``correlation_time`` (tau).
    dt : float
        Sample spacing (s).
    n_steps : int
        Number of samples.
    rng : numpy.random.Generator
        The only source of randomness; the same seed gives the same samples.

    Returns
    -------
    numpy.ndarray
        ``(n_steps, 3)``; zeros when ``noise_std`` is zero.
    """
    dt = positive("dt", dt)
    if not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
        raise ValueError(f"n_steps: must be an integer >= 1, got {n_steps!r}")
    if params.noise_std == 0.0:
        return np.zeros((n_steps, 3))
    phi = np.exp(-dt / params.correlation_time)
    xi = rng.standard_normal((n_steps, 3))
    xi[1:] *= np.sqrt(1.0 - phi**2)
    w = np.empty_like(xi)
    w[0] = xi[0]
    for k in range(1, n_steps):
        w[k] = phi * w[k - 1] + xi[k]
    return params.noise_std * w
