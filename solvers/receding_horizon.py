"""The receding-horizon driver: one controller, its fallback chain and its counters (``scenarios/README.md``).

Every control update the driver asks its controller for a plan. Warm starting
is the controller's own business; the driver owns what happens when a solve
is unusable, i.e. reports ``success=False``, raises, returns a non-finite or
misshaped control, or takes longer than the CPU-time cap. Then it falls back,
in order, to

0. the controller's fallback backend: a problem whose own (fast) backend
   failed solves again with its fallback (IPOPT) within the same solve and
   marks the solution (``extra[FALLBACK_FROM]``); the driver applies that
   answer if it is usable, i.e. converged, and counts it as a ``backend``
   fallback, not as a failed solve (the problem was solved to optimality,
   by the slower solver); one that is not converged is a failed solve and
   falls further like any other;
1. the previous usable plan, shifted to the current time (while it lasts),
2. a reference solution (a pluggable callable, e.g. the sampling reference),
3. a safe hold: keep speed, level turn away from the nearest target.

Each failure and each fallback is counted; :class:`DriverStats` is the tally.
"""
from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Protocol

import numpy as np

from chase.ocp.nlp.solution import FALLBACK_FROM, Solution
from chase.solvers import interrupts
from chase.solvers.observation import Observation

log = logging.getLogger(__name__)

SOURCES = ("controller", "previous_plan", "reference", "safe_hold", "backend")
"""Where a command came from; the index is the code logged per step (``backend``, the
controller's fallback backend, came last, so the earlier codes kept their values)."""

Reference = Callable[[Observation], Solution]

STRICT_ENV = "CHASE_STRICT"
"""Environment variable: ``"1"`` makes every driver strict (controller exceptions re-raise)."""


class Controller(Protocol):
    """What the driver needs of a pursuer's controller.

    Attributes
    ----------
    plan_dt : float
        Stage length of the returned plan ``U`` in s (the controller's own
        prediction interval); a solution without ``U`` is a one-stage plan ``[u]``.
    """

    plan_dt: float

    def solve(self, obs: Observation, time_limit: float | None = None) -> Solution:
        """Plan from ``obs``; ``time_limit`` is the CPU-time budget in s (``None``: none).

        Returns a :class:`~chase.ocp.nlp.solution.Solution` whose ``u`` is the desired
        world-frame acceleration (m/s^2, shape ``(3,)``); must not raise on
        solver failure (the driver survives it anyway). A solution that its
        fallback backend found because the controller's own backend failed
        carries ``extra[FALLBACK_FROM]`` (:data:`chase.ocp.nlp.solution.FALLBACK_FROM`).
        """
        ...


@dataclass(frozen=True)
class SafeHold:
    """Last-resort command: keep speed, level turn away from the nearest target.

    ``u = s a_n n + a_t t - k_z v_z e_z`` with ``t``, ``n`` the horizontal unit
    tangent and left normal of the velocity, ``s = -1`` when the target lies
    to the left. The command is held for ``interval`` while the velocity turns
    by ``omega = a_n / |v_xy|``, so a fixed world-frame normal acceleration
    gains a mean tangential part ``a_n omega interval / 2``; ``a_t`` cancels it
    and the speed is kept. The plant's saturation applies the airframe's limits.

    Attributes
    ----------
    lateral_accel : float
        Commanded normal acceleration ``a_n``, m/s^2 (the airframe's box).
    interval : float
        How long the command is held (the control interval), s.
    vertical_gain : float
        ``k_z`` in 1/s; levels the flight path.
    normal_limit : callable, optional
        ``v -> a_n max`` (m/s^2) of the curvature, bank and turn-rate limits at
        velocity ``v``; ``a_n`` is reduced to it so the correction matches
        the turn the plant will fly.
    """

    lateral_accel: float
    interval: float
    vertical_gain: float = 0.5
    normal_limit: Callable[[np.ndarray], float] | None = None

    def __post_init__(self) -> None:
        for name in ("lateral_accel", "interval", "vertical_gain"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: must be > 0, got {value!r}")

    def __call__(self, obs: Observation) -> np.ndarray:
        v = obs.velocity
        speed = math.hypot(v[0], v[1])
        a_n = self.lateral_accel
        if self.normal_limit is not None:
            a_n = min(a_n, self.normal_limit(np.array(v)))
        if speed < 1e-9:
            tangent, a_t = np.array([1.0, 0.0]), 0.0
        else:
            tangent = np.array([v[0], v[1]]) / speed
            a_t = -(a_n**2) * self.interval / (2 * speed)
        left = np.array([-tangent[1], tangent[0]])
        j = obs.nearest_opponent()
        side = 1.0
        if j is not None and float(np.dot(obs.opponent_pos[j, :2] - obs.position[:2], left)) > 0:
            side = -1.0
        horizontal = side * a_n * left + a_t * tangent
        return np.array([*horizontal, -self.vertical_gain * v[2]])


@dataclass(frozen=True)
class DriverStats:
    """Counters of one driver over a run.

    ``failures`` is the number of failed solves, split by reason into
    ``unsuccessful`` (``success=False``), ``exceptions``, ``nonfinite`` and
    ``timeouts``; the fallbacks count which rung of the chain acted. ``backend``
    counts the converged answers of the controller's fallback backend where its
    own backend failed: applied as they are, so not failures, but fallbacks.
    """

    solves: int = 0
    failures: int = 0
    unsuccessful: int = 0
    exceptions: int = 0
    nonfinite: int = 0
    timeouts: int = 0
    previous_plan: int = 0
    reference: int = 0
    safe_hold: int = 0
    backend: int = 0

    @property
    def fallbacks(self) -> int:
        """Total number of fallback commands."""
        return self.previous_plan + self.reference + self.safe_hold + self.backend

    def as_dict(self) -> dict[str, int]:
        """The counters by name, ``fallbacks`` included."""
        return {**asdict(self), "fallbacks": self.fallbacks}


@dataclass(frozen=True)
class Decision:
    """The outcome of one driver step.

    Attributes
    ----------
    u : numpy.ndarray
        Desired world-frame acceleration to hand to the plant, m/s^2, ``(3,)``.
    source : str
        One of :data:`SOURCES`.
    solution : Solution
        The solution ``u`` comes from: the controller's own, or one whose
        ``status`` is ``"fallback:<source>"``.
    cpu_time : float
        CPU time of the controller's solve, s.
    success : bool
        Whether the controller's solve was usable (true where its fallback backend answered, converged).
    """

    u: np.ndarray
    source: str
    solution: Solution
    cpu_time: float
    success: bool


def _unusable(sol: Solution) -> str | None:
    """Why a solution cannot be applied, or ``None``."""
    u = np.asarray(sol.u, dtype=float)
    if u.shape != (3,) or not np.all(np.isfinite(u)):
        return "nonfinite"
    if not sol.success:
        return "unsuccessful"
    return None


class RecedingHorizonDriver:
    """Run one controller in a receding-horizon loop with the fallback chain.

    Parameters
    ----------
    controller : Controller
        The pursuer's planner.
    hold : SafeHold
        The last rung of the chain.
    reference : callable, optional
        ``reference(obs) -> Solution``, the second rung (skipped when ``None``).
    cpu_time_cap : float, optional
        Per-solve CPU-time budget in s, passed to the controller; a solve that
        exceeds it counts as a failure (its plan is not used).
    strict : bool, optional
        Re-raise an exception of the controller or the reference instead of
        counting it and falling back. An exception is a bug in the controller,
        not a failed solve: strict mode makes it a failing test. ``None`` (the
        default) reads the environment variable ``CHASE_STRICT`` (``"1"``: on),
        which the test suite sets for itself and every process it starts.
    """

    def __init__(self, controller: Controller, hold: SafeHold, *, reference: Reference | None = None,
                 cpu_time_cap: float | None = None, strict: bool | None = None) -> None:
        if cpu_time_cap is not None and not (math.isfinite(cpu_time_cap) and cpu_time_cap > 0):
            raise ValueError(f"cpu_time_cap: must be > 0, got {cpu_time_cap!r}")
        self.controller = controller
        self.hold = hold
        self.reference = reference
        self.cpu_time_cap = cpu_time_cap
        self.strict = os.environ.get(STRICT_ENV) == "1" if strict is None else bool(strict)
        self._counts = dict.fromkeys(DriverStats.__dataclass_fields__, 0)
        self._plan: tuple[float, Solution] | None = None

    @property
    def stats(self) -> DriverStats:
        """A snapshot of the counters."""
        return DriverStats(**self._counts)

    def step(self, obs: Observation) -> Decision:
        """One control update: solve, or fall back down the chain."""
        self._counts["solves"] += 1
        start = time.process_time()
        try:
            with interrupts.deferred():
                sol = self.controller.solve(obs, self.cpu_time_cap)
            interrupts.check()  # a stop request that the solve swallowed is not a failed solve
            reason = _unusable(sol)
        except Exception as exc:  # a controller bug must not end a user's run; it is counted
            # Unless a stop request broke the solve: CasADi then returns without its results (a None where an
            # array was due), and what the controller raised is the interrupt's doing, not a bug.
            interrupts.check()
            if self.strict:
                raise
            first = self._counts["exceptions"] == 0
            log.log(logging.WARNING if first else logging.DEBUG, "controller raised at t = %.3f s: %s%s", obs.t,
                    exc, " (further exceptions are counted and logged at debug level)" if first else "")
            return self._fall_back(obs, "exceptions", time.process_time() - start)
        cpu = time.process_time() - start
        if reason is None and self.cpu_time_cap is not None and cpu > self.cpu_time_cap:
            reason = "timeouts"
        if reason is None:
            self._plan = (obs.t, sol)
            failed = sol.extra.get(FALLBACK_FROM)
            if failed is not None:
                self._counts["backend"] += 1
                log.debug("controller's backend failed at t = %.3f s (%s); its fallback backend answered, converged",
                          obs.t, failed)
                return Decision(np.asarray(sol.u, dtype=float), "backend", sol.replace(status="fallback:backend"),
                                cpu, True)
            return Decision(np.asarray(sol.u, dtype=float), "controller", sol, cpu, True)
        return self._fall_back(obs, reason, cpu)

    def _fall_back(self, obs: Observation, reason: str, cpu: float) -> Decision:
        """Count a solve that cannot be applied (``reason``, a counter) and decide by the fallback chain."""
        self._counts["failures"] += 1
        self._counts[reason] += 1
        log.debug("solve unusable at t = %.3f s (%s)", obs.t, reason)
        source, fallback = self._fallback(obs)
        self._counts[source] += 1
        return Decision(np.asarray(fallback.u, dtype=float), source, fallback, cpu, False)

    def _fallback(self, obs: Observation) -> tuple[str, Solution]:
        shifted = self._shifted_plan(obs.t)
        if shifted is not None:
            return "previous_plan", shifted
        if self.reference is not None:
            try:
                with interrupts.deferred():
                    ref = self.reference(obs)
                if _unusable(ref) is None:
                    return "reference", ref.replace(status="fallback:reference")
            except Exception as exc:  # the reference is a fallback: its failure falls further
                interrupts.check()  # (a reference solve broken by a stop request is the stop request)
                if self.strict:
                    raise
                log.debug("reference raised at t = %.3f s: %s", obs.t, exc)
        u = self.hold(obs)
        return "safe_hold", Solution(u=u, cost=math.nan, success=False, status="fallback:safe_hold",
                                     iterations=0, solve_time=0.0)

    def _shifted_plan(self, t: float) -> Solution | None:
        """The last usable plan advanced to ``t``, or ``None`` once it has run out."""
        if self._plan is None:
            return None
        t0, sol = self._plan
        U = np.atleast_2d(sol.u) if sol.U is None else np.asarray(sol.U, dtype=float)
        # The small slack keeps a stage boundary that float rounding puts just
        # short of t from selecting the stage that has already ended.
        k = int(math.floor((t - t0) / self.controller.plan_dt + 1e-9))
        if k >= len(U) or not np.all(np.isfinite(U[k])):
            return None
        X = None if sol.X is None else np.asarray(sol.X)[k:]
        return sol.replace(u=U[k].copy(), U=U[k:], X=X, success=False, status="fallback:previous_plan")
