"""The receding-horizon driver: its fallback chain and counters, with scripted test-double controllers."""
from __future__ import annotations

import math
import signal
import time

import numpy as np
import pytest

from chase.ocp.nlp.solution import FALLBACK_FROM, Solution
from chase.solvers import interrupts
from chase.solvers.observation import Observation
from chase.solvers.receding_horizon import RecedingHorizonDriver, SafeHold

PLAN = np.arange(15.0).reshape(5, 3)  # a 5-stage plan, stage k = [3k, 3k+1, 3k+2]


def obs(t: float, target=(500.0, 200.0, 0.0), vel=(15.0, 0.0, 1.0)) -> Observation:
    return Observation(t, 0, np.array([[0.0, 0.0, 100.0]]), np.array([vel]),
                       np.array([target]), np.zeros((1, 3)), np.array([True]))


def solution(success=True, u=(1.0, 0.0, 0.0), U=None) -> Solution:
    return Solution(u=np.array(u, dtype=float), cost=0.0, success=success, status="test", iterations=1,
                    solve_time=0.0, U=U)


class Scripted:
    """A controller that plays a script: 'ok' (the 5-stage plan), 'fail', 'raise', 'nan', 'slow'."""

    plan_dt = 0.5

    def __init__(self, script):
        self.script = list(script)
        self.limits = []

    def solve(self, o, time_limit=None):
        self.limits.append(time_limit)
        what = self.script.pop(0)
        if what == "raise":
            raise RuntimeError("solver exploded")
        if what == "slow":
            start = time.process_time()
            while time.process_time() - start < 2 * time_limit:
                pass
        if what == "nan":
            return solution(u=(math.nan, 0.0, 0.0), U=PLAN)
        return solution(success=what != "fail", u=PLAN[0], U=PLAN)


HOLD = SafeHold(lateral_accel=4.0, interval=0.1, vertical_gain=0.5)


def test_success_is_applied_and_counted():
    d = RecedingHorizonDriver(Scripted(["ok"]), HOLD)
    out = d.step(obs(0.0))
    assert out.source == "controller" and out.success
    np.testing.assert_array_equal(out.u, PLAN[0])
    assert d.stats.solves == 1 and d.stats.failures == 0 and d.stats.fallbacks == 0


def test_a_converged_answer_of_the_fallback_backend_is_applied_and_counted_as_a_backend_fallback():
    class Rescued(Scripted):
        def solve(self, o, time_limit=None):
            sol = super().solve(o, time_limit)
            return sol.replace(extra={FALLBACK_FROM: "sqpmethod: Search_Direction_Becomes_Too_Small"})

    d = RecedingHorizonDriver(Rescued(["ok", "fail"]), HOLD)
    out = d.step(obs(0.0))
    assert out.source == "backend" and out.success and out.solution.status == "fallback:backend"
    np.testing.assert_array_equal(out.u, PLAN[0])
    # converged (by the slower solver): not a failed solve, but a fallback of its own kind
    assert (d.stats.failures, d.stats.unsuccessful, d.stats.backend, d.stats.fallbacks) == (0, 0, 1, 1)
    # an unconverged answer is a failed solve whichever backend gave it; the rescued plan is the one to shift
    out = d.step(obs(0.5))
    assert out.source == "previous_plan" and not out.success
    np.testing.assert_array_equal(out.u, PLAN[1])
    assert (d.stats.failures, d.stats.unsuccessful, d.stats.backend, d.stats.previous_plan) == (1, 1, 1, 1)


def test_failure_shifts_the_previous_plan_by_elapsed_stages():
    d = RecedingHorizonDriver(Scripted(["ok", "fail", "fail", "fail"]), HOLD)
    d.step(obs(0.0))
    # The control interval (0.5 s here, then 0.25 s) need not equal the plan's stage (0.5 s).
    for t, stage in ((0.5, 1), (0.75, 1), (1.5, 3)):
        out = d.step(obs(t))
        assert out.source == "previous_plan" and not out.success
        np.testing.assert_array_equal(out.u, PLAN[stage])
        np.testing.assert_array_equal(out.solution.U, PLAN[stage:])
        assert out.solution.status == "fallback:previous_plan"
    assert d.stats.failures == 3 and d.stats.unsuccessful == 3 and d.stats.previous_plan == 3


def test_an_exhausted_plan_falls_to_the_reference():
    ref_calls = []

    def reference(o):
        ref_calls.append(o.t)
        return solution(u=(0.0, 2.0, 0.0))

    d = RecedingHorizonDriver(Scripted(["ok", "fail"]), HOLD, reference=reference)
    d.step(obs(0.0))
    out = d.step(obs(2.5))  # stage 5 of a 5-stage plan: run out
    assert out.source == "reference" and ref_calls == [2.5]
    np.testing.assert_array_equal(out.u, [0.0, 2.0, 0.0])
    assert d.stats.reference == 1 and d.stats.previous_plan == 0


@pytest.mark.parametrize("bad_reference", [
    lambda o: solution(success=False),
    lambda o: solution(u=(np.inf, 0.0, 0.0)),
    lambda o: 1 / 0,
])
def test_a_failing_reference_falls_to_the_safe_hold(bad_reference, lenient):
    d = RecedingHorizonDriver(Scripted(["fail"]), HOLD, reference=bad_reference)
    out = d.step(obs(0.0))
    assert out.source == "safe_hold"
    assert d.stats.safe_hold == 1 and d.stats.fallbacks == 1


@pytest.mark.parametrize("target_y, expected_side", [(200.0, -1.0), (-200.0, 1.0)])
def test_safe_hold_keeps_speed_and_turns_level_away_from_the_target(target_y, expected_side):
    o = obs(0.0, target=(500.0, target_y, 0.0), vel=(15.0, 0.0, 1.0))
    u = HOLD(o)
    assert u[1] == pytest.approx(expected_side * 4.0)  # full lateral acceleration, away from the target
    assert u[2] == pytest.approx(-0.5 * 1.0)  # levels the climb
    # Holding u for the interval while the velocity turns keeps the planar speed (to second order).
    v = np.array([15.0, 0.0])
    for _ in range(100):
        v = v + u[:2] * 0.001
    assert abs(np.linalg.norm(v) - 15.0) < 1e-4
    assert abs(u[0]) < 0.1  # the correction is small


@pytest.mark.parametrize("event, counter", [("raise", "exceptions"), ("nan", "nonfinite"), ("fail", "unsuccessful"),
                                            ("slow", "timeouts")])
def test_every_failure_kind_is_counted_and_survived(event, counter, lenient):
    controller = Scripted([event])
    d = RecedingHorizonDriver(controller, HOLD, cpu_time_cap=0.02)
    out = d.step(obs(0.0))
    assert out.source == "safe_hold" and np.all(np.isfinite(out.u))
    assert getattr(d.stats, counter) == 1 and d.stats.failures == 1
    assert controller.limits == [0.02]  # the cap is handed to the controller


def test_a_strict_driver_reraises_the_controllers_exception():
    class Broken:
        plan_dt = 0.5

        def solve(self, obs, time_limit=None):
            return obs.no_such_field  # a bug: AttributeError

    with pytest.raises(AttributeError, match="no_such_field"):
        RecedingHorizonDriver(Broken(), HOLD, strict=True).step(obs(0.0))


def test_a_strict_driver_reraises_the_references_exception_too():
    def reference(o):
        raise TypeError("reference bug")

    d = RecedingHorizonDriver(Scripted(["fail"]), HOLD, reference=reference, strict=True)
    with pytest.raises(TypeError, match="reference bug"):
        d.step(obs(0.0))


def test_strictness_defaults_to_the_environment(monkeypatch):
    monkeypatch.setenv("CHASE_STRICT", "1")
    assert RecedingHorizonDriver(Scripted([]), HOLD).strict
    monkeypatch.setenv("CHASE_STRICT", "0")
    assert not RecedingHorizonDriver(Scripted([]), HOLD).strict
    monkeypatch.delenv("CHASE_STRICT")
    assert not RecedingHorizonDriver(Scripted([]), HOLD).strict  # users: counted and survived
    assert RecedingHorizonDriver(Scripted([]), HOLD, strict=True).strict


def test_a_timed_out_plan_is_not_reused():
    d = RecedingHorizonDriver(Scripted(["slow", "fail"]), HOLD, cpu_time_cap=0.02)
    d.step(obs(0.0))
    assert d.step(obs(0.5)).source == "safe_hold"


def test_a_solution_without_plan_is_held_for_its_prediction_interval():
    class OneStep:
        plan_dt = 2.0

        def __init__(self):
            self.calls = 0

        def solve(self, o, time_limit=None):
            self.calls += 1
            return solution(success=self.calls == 1, u=(0.5, 0.0, 0.0))

    d = RecedingHorizonDriver(OneStep(), HOLD)
    d.step(obs(0.0))
    assert d.step(obs(1.5)).source == "previous_plan"
    assert d.step(obs(2.0)).source == "safe_hold"


def test_keyboard_interrupt_is_not_swallowed():
    class Interrupted:
        plan_dt = 1.0

        def solve(self, o, time_limit=None):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        RecedingHorizonDriver(Interrupted(), HOLD).step(obs(0.0))


def test_a_stop_request_that_a_solve_swallowed_stops_the_driver_uncounted():
    """CasADi runs the signal handler inside a solve and turns its KeyboardInterrupt into a failed solve."""
    class SwallowingSolve:
        plan_dt = 1.0

        def solve(self, o, time_limit=None):
            try:
                interrupts.request(signal.SIGINT)  # what the handler does when Ctrl-C arrives mid-solve
            except KeyboardInterrupt:
                pass  # ... and what CasADi then does with the exception
            return solution(success=False)

    d = RecedingHorizonDriver(SwallowingSolve(), HOLD, strict=False)
    with interrupts.handled():
        with pytest.raises(interrupts.Interrupted) as caught:
            d.step(obs(0.0))
    assert caught.value.signum == signal.SIGINT
    assert d.stats.failures == 0 and d.stats.fallbacks == 0  # an interrupted solve is not a failed one
    assert interrupts.requested() is None  # the request ends with the block
    assert RecedingHorizonDriver(Scripted(["fail"]), HOLD).step(obs(1.0)).source == "safe_hold"  # as before


def test_bad_cap_is_rejected():
    with pytest.raises(ValueError, match="cpu_time_cap: must be > 0"):
        RecedingHorizonDriver(Scripted([]), HOLD, cpu_time_cap=0.0)


def test_observation_is_read_only():
    o = obs(0.0)
    with pytest.raises(ValueError):
        o.team_pos[0, 0] = 1.0
    assert o.nearest_opponent() == 0


class BrokenByInterrupt:
    """A solve that a stop request ended without results: CasADi hands back a None, the controller trips on it."""

    plan_dt = 0.5

    def solve(self, o, time_limit=None):
        try:
            interrupts.request(signal.SIGINT)  # the handler, mid-solve; CasADi swallows what it raises
        except interrupts.Interrupted:
            pass
        raise AttributeError("'NoneType' object has no attribute 'ravel'")


@pytest.mark.parametrize("strict", [True, False], ids=["strict", "lenient"])
def test_an_exception_of_a_solve_a_stop_request_broke_is_the_interrupt(strict):
    d = RecedingHorizonDriver(BrokenByInterrupt(), HOLD, strict=strict)
    with interrupts.handled(), pytest.raises(interrupts.Interrupted):
        d.step(obs(0.0))
    assert d.stats.exceptions == d.stats.failures == 0  # not counted as a controller bug or a failed solve


def test_a_stop_request_waits_for_the_solve_and_a_second_one_does_not():
    """The first Ctrl-C lets the solve end (CasADi has nothing to swallow and print); a second one raises in it."""
    class Solve:
        plan_dt = 1.0
        raised: list[int] = []

        def __init__(self, requests: int):
            self.requests = requests

        def solve(self, o, time_limit=None):
            for k in range(self.requests):
                try:
                    interrupts.request(signal.SIGINT)
                except interrupts.Interrupted:
                    self.raised.append(k)
                    raise
            return solution()

    first = Solve(1)
    with interrupts.handled(), pytest.raises(interrupts.Interrupted):
        RecedingHorizonDriver(first, HOLD, strict=False).step(obs(0.0))
    assert first.raised == []  # the solve ran to its end; the driver raised after it
    second = Solve(2)
    with interrupts.handled(), pytest.raises(interrupts.Interrupted):
        RecedingHorizonDriver(second, HOLD, strict=False).step(obs(0.0))
    assert second.raised == [1]
