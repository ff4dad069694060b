"""Test doubles registered into the scenario registry: a controller that fails on chosen solves, one
whose every solve is a long IPOPT solve, and a behaviour whose command turns NaN. Real components
otherwise (PN guidance, real plants, real IPOPT)."""
from __future__ import annotations

import os
import signal
import time
from dataclasses import dataclass
from typing import Literal

import casadi as ca
import numpy as np

from chase.scenarios.config import registry
from chase.scenarios.pursuers.baselines import ProportionalNavigation
from chase.scenarios.pursuers.params import ProportionalNavigationParams


@dataclass(frozen=True)
class FlakyParams:
    fail_every: int = 3  # every n-th solve fails (1: all of them)
    mode: Literal["unsuccessful", "raise", "nan", "interrupt"] = "unsuccessful"
    plan_dt: float = 0.0  # s, claimed prediction interval; 0: the control interval

    def __post_init__(self) -> None:
        if self.fail_every < 1:
            raise ValueError(f"fail_every: must be >= 1, got {self.fail_every}")


class Flaky:
    """PN guidance whose every ``fail_every``-th solve fails in the chosen way."""

    def __init__(self, params: FlakyParams, model, dt: float) -> None:
        self.params = params
        self.inner = ProportionalNavigation(ProportionalNavigationParams(), model, dt)
        self.plan_dt = params.plan_dt or dt
        self.calls = 0
        self.failed_at: list[float] = []

    def solve(self, obs, time_limit=None):
        self.calls += 1
        sol = self.inner.solve(obs, time_limit)
        if self.calls % self.params.fail_every:
            return sol
        self.failed_at.append(obs.t)
        if self.params.mode == "raise":
            raise RuntimeError("scripted failure")
        if self.params.mode == "interrupt":
            raise KeyboardInterrupt
        if self.params.mode == "nan":
            return sol.replace(u=np.full(3, np.nan))
        return sol.replace(success=False, status="scripted failure")


@dataclass(frozen=True)
class DivergingParams:
    after: float = 1.0  # s, from when the command is NaN


class Diverging:
    def __init__(self, params: DivergingParams) -> None:
        self.params = params

    def command(self, obs):
        return np.full(3, np.nan) if obs.t >= self.params.after else np.zeros(3)


@dataclass(frozen=True)
class SlowIpoptParams:
    size: int = 200_000  # variables of the Rosenbrock chain IPOPT solves at every update (about 2 s here)


SLOW_SOLVES: list[float] = []
"""``time.monotonic()`` at the start of every :class:`SlowIpopt` solve (a test clears it)."""


class SlowIpopt:
    """PN guidance that first solves a large Rosenbrock chain with IPOPT, so a signal lands inside CasADi."""

    def __init__(self, params: SlowIpoptParams, model, dt: float) -> None:
        x = ca.MX.sym("x", params.size)
        chain = ca.sumsqr(x[1:] - x[:-1] ** 2) + ca.sumsqr(1 - x)
        self.nlp = ca.nlpsol("chain", "ipopt", {"x": x, "f": chain},
                             {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}})
        self.x0 = ca.DM.zeros(params.size) - 1.2
        self.inner = ProportionalNavigation(ProportionalNavigationParams(), model, dt)
        self.plan_dt = dt
        self.statuses: list[str] = []

    def solve(self, obs, time_limit=None):
        SLOW_SOLVES.append(time.monotonic())
        self.nlp(x0=self.x0)
        self.statuses.append(self.nlp.stats()["return_status"])
        return self.inner.solve(obs, time_limit)


@dataclass(frozen=True)
class SelfInterruptingParams:
    at: float = 0.5  # s, when the behaviour sends the process a SIGINT from inside its command


FINISHED_AFTER_SIGNAL: list[float] = []
"""Times at which :class:`SelfInterrupting` finished a command it had sent the SIGINT from (a test clears it)."""


class SelfInterrupting:
    """Coasts, and once at ``at`` sends SIGINT to its own process in the middle of its command, then finishes it."""

    def __init__(self, params: SelfInterruptingParams) -> None:
        self.params, self.sent = params, False

    def command(self, obs):
        if obs.t >= self.params.at and not self.sent:
            self.sent = True
            os.kill(os.getpid(), signal.SIGINT)
            FINISHED_AFTER_SIGNAL.append(obs.t)
        return np.zeros(3)


def register(monkeypatch) -> None:
    """Add ``flaky``, ``slow_ipopt``, ``diverging`` and ``self_interrupting`` to the registry for one test."""
    monkeypatch.setitem(registry.CONTROLLERS, "flaky",
                        registry.Entry(FlakyParams, lambda p, ctx: Flaky(p, ctx.model, ctx.dt_ctrl)))
    monkeypatch.setitem(registry.CONTROLLERS, "slow_ipopt",
                        registry.Entry(SlowIpoptParams, lambda p, ctx: SlowIpopt(p, ctx.model, ctx.dt_ctrl)))
    monkeypatch.setitem(registry.BEHAVIOURS, "diverging", registry.Entry(DivergingParams, lambda p, ctx: Diverging(p)))
    monkeypatch.setitem(registry.BEHAVIOURS, "self_interrupting",
                        registry.Entry(SelfInterruptingParams, lambda p, ctx: SelfInterrupting(p)))
