"""The wind of a run, sampled once per plant step (thesis 5.7.3).

The scenario's ``[wind]`` table is a :class:`chase.models.GustParams`. The engine
adds the wind to every UAV's ground velocity, ``p_a(t + dt) = p_a' + w_k dt``
after the plant's own step to ``p_a'``: the air mass carries the aircraft
while its autopilot's velocity state (the air-relative velocity) is
unchanged. ``w_k`` is the gust at the step's midpoint ``(k + 1/2) dt`` (the
midpoint rule for the displacement ``int w dt``, exact to ``O(dt^3)`` on the
smooth ramps) plus the seeded Gauss-Markov turbulence sample ``k``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from chase.models import _validate as val
from chase.models.params import GustParams
from chase.models.wind import coloured_noise, gust_velocity
from chase.scenarios.sim.agents import Agent, Drifting
from chase.scenarios.sim.extension import LoopExtension


@dataclass(frozen=True)
class WindLog:
    """The wind of a run, ``T`` samples.

    Attributes
    ----------
    velocity : (T, 3)
        Wind velocity (m/s, ENU) added to every UAV's ground velocity on ``[t_k, t_{k+1})``
        (last row NaN: no step follows it).
    """

    velocity: np.ndarray

    def arrays(self) -> dict[str, np.ndarray]:
        """``wind`` for ``log.npz``."""
        return {"wind": self.velocity}

    def units(self) -> dict[str, str]:
        """The unit of each of :meth:`arrays`."""
        return {"wind": "m/s"}


class WindField(LoopExtension):
    """The per-step wind of one run, precomputed; in the closed loop, each UAV drifts by ``w_k dt`` after its step.

    Parameters
    ----------
    params : GustParams
    dt : float
        Plant step, s.
    n_steps : int
        Number of plant steps.
    rng : numpy.random.Generator
        The turbulence's own stream.

    Attributes
    ----------
    samples : numpy.ndarray
        ``(n_steps, 3)`` wind velocity ``w_k`` (m/s, ENU) applied on ``[t_k, t_k+1)``.
    """

    def __init__(self, params: GustParams, dt: float, n_steps: int, rng: np.random.Generator) -> None:
        self.params = params
        dt = val.positive("dt", dt)
        midpoints = (np.arange(n_steps) + 0.5) * dt
        gust = np.asarray(gust_velocity(params).map(n_steps)(midpoints.reshape(1, -1)), dtype=float).T
        self.samples = gust + coloured_noise(params, dt, n_steps, rng)
        self.samples.flags.writeable = False

    key = "wind"

    def __call__(self, k: int) -> np.ndarray:
        """``w_k``, m/s, shape ``(3,)``."""
        return self.samples[k]

    @property
    def window(self) -> tuple[float, float]:
        """The gust's time window ``[t_0, t_0 + T]``, s."""
        return self.params.t_start, self.params.t_start + self.params.duration

    def after_uav_step(self, k: int, agent: Agent, dt: float) -> None:
        """The air mass carries the UAV by ``w_k dt`` (its air-relative velocity state is unchanged)."""
        # Every UAV plant is a DoubleIntegratorAgent, which drifts; no per-step runtime check.
        cast(Drifting, agent).drift(self.samples[k] * dt)

    def log(self, n_samples: int, control_update: np.ndarray) -> WindLog:
        """The wind on the first ``n_samples - 1`` steps and a NaN last row."""
        velocity = np.full((n_samples, 3), np.nan)
        velocity[:n_samples - 1] = self.samples[:n_samples - 1]
        return WindLog(velocity)
