"""``chase bench --quick``: it runs, writes bench.json with the table and the checks, and every NMPC
backend's closed loop agrees with IPOPT's. No timing is asserted (timings live in benchmarks/)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from chase.models.discretise import zoh_matrices
from chase.ocp.horizon.nmpc import NMPCParams
from chase.scenarios.cli.bench import NaiveNMPC, format_table
from chase.scenarios.cli.bench_problems import NMPC_BACKENDS, circle_target, closed_loop_cost
from chase.scenarios.cli.main import main

ROW_KEYS = {"name", "group", "steps", "median_ms", "p90_ms", "max_ms", "cpu_median_ms", "cpu_mean_ms", "ratio",
            "cost", "max_du", "failures", "wall", "rate", "note"}


@pytest.fixture(scope="module")
def quick_bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "bench.json"
    with pytest.MonkeyPatch.context() as mp:  # the codegen row compiles into a fresh cache, not ~/.cache
        mp.setenv("CHASE_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
        assert main(["bench", "--quick", "--out", str(out)]) == 0
    return json.loads(out.read_text())


def test_quick_bench_writes_the_table(quick_bench, capsys):
    result = quick_bench
    assert result["quick"] is True
    assert {"nproc", "cpu", "python", "casadi", "load_avg", "load_avg_start"} <= set(result["machine"])
    rows = {r["name"]: r for r in result["rows"]}
    expected = {"naive (Opti rebuilt)", *(f"nmpc {b}" for b in NMPC_BACKENDS), "nmpc ipopt (codegen)",
                "tracker opti ipopt", "tracker opti sqpmethod:qpoases (default)",
                "tracker opti sqpmethod:qrqp", "tracker sampling",
                "ch3-zigzag-jsbsim 30 s (JSBSim)", "ch3-zigzag-jsbsim 30 s (point mass)",
                "evader opti", "cooperative update (3 UAVs)", "ch5-evasive", "ch7-countermeasure",
                "monte carlo 1 worker", "monte carlo 2 workers"}
    assert expected <= set(rows)
    for row in result["rows"]:
        assert ROW_KEYS <= set(row), row["name"]
        if row["steps"]:
            assert 0.0 < row["median_ms"] <= row["p90_ms"] <= row["max_ms"]
    naive = rows["naive (Opti rebuilt)"]["median_ms"]
    for row in result["rows"]:
        if row["group"] == "canonical NMPC":  # the speed-up column: the rebuilt problem's median over the row's
            assert row["ratio"] == pytest.approx(naive / row["median_ms"], rel=1e-9), row["name"]
    assert rows["monte carlo 2 workers"]["rate"] > 0 and rows["monte carlo 2 workers"]["failures"] == 0
    assert {"ipopt_speedup", "fastest", "fastest_median_ms", "controls_within_1e-4", "costs_within_0.01%",
            "nmpc_failures", "mc_speedup"} <= set(result["checks"])
    table = format_table(result)
    assert all(name in table for name in expected)


# Known gap of fatrop (docs/deviations.md, "fatrop"), diagnosed on the canonical NMPC loop: structure detection is
# right (nx 6, nu 3, ng [9, 4, ..., 4, 1]), but on the transient steps 14-18 (speed limit active at all 20 stages, u_x
# at -5) fatrop's inertia correction adds a regularisation (10^-5 scaled, 10^0.5..10^2 unscaled) larger than the
# Hessian in u (2 w_u dt = 0.02, times the objective scale ~1e-4): scaled it stops at its dual tolerance with u 1.5e-3
# off, unscaled it stalls (dual infeasibility -1 % per iteration) and fails 43 times in 300. Not the formulation: from
# IPOPT's state at step 15 it also fails on the QP with each speed limit replaced by its tangent plane at the optimum
# (500 iterations, u 3e-2 off), which IPOPT solves.
@pytest.mark.parametrize("backend", [pytest.param(b, marks=pytest.mark.xfail(strict=True, reason="fatrop accuracy"))
                                     if b == "fatrop" else b for b in (*NMPC_BACKENDS, "ipopt (codegen)")])
def test_quick_bench_backends_agree_with_ipopt(quick_bench, backend):
    rows = {r["name"]: r for r in quick_bench["rows"]}
    row, ipopt = rows[f"nmpc {backend}"], rows["nmpc ipopt"]
    assert row["steps"] == 40 and row["failures"] == 0
    assert row["max_du"] <= 1e-4
    assert math.isclose(row["cost"], ipopt["cost"], rel_tol=1e-4)


def test_the_default_tracker_flies_ipopts_loop(quick_bench):
    """The tracker's default SQP gives IPOPT's controls at every step of the bench's closed loop (measured 1e-8)."""
    row = {r["name"]: r for r in quick_bench["rows"]}["tracker opti sqpmethod:qpoases (default)"]
    assert row["failures"] == 0 and row["max_du"] <= 1e-6


def test_naive_baseline_matches_ipopt_loop(quick_bench):
    rows = {r["name"]: r for r in quick_bench["rows"]}
    assert rows["naive (Opti rebuilt)"]["failures"] == 0
    assert math.isclose(rows["naive (Opti rebuilt)"]["cost"], rows["nmpc ipopt"]["cost"], rel_tol=1e-4)


def test_naive_baseline_and_closed_loop_cost():
    """The baseline solves the canonical problem (active speed limit), and the loop cost is eq. (7.10)'s stage sum."""
    params = NMPCParams(N=10)
    x0 = np.array([100.0, -50.0, 0.0, 0.0, 19.5, 0.0])
    u, ok = NaiveNMPC(params).solve(x0, circle_target(0.0))
    assert ok and np.all(np.abs(u) <= 5.0 + 1e-6)
    F, G = zoh_matrices(3, params.dt)
    X, U = np.array([x0, F @ x0 + G @ u]), u[None, :]
    r0 = circle_target(0.0)[0]
    expected = (np.sum((x0[:3] - r0) ** 2) + 0.1 * np.sum(u**2)) * 0.1
    assert closed_loop_cost(X, U, params) == pytest.approx(expected)


def test_unwritable_out_fails_before_running(tmp_path, capsys):
    assert main(["bench", "--quick", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("chase: error: cannot write") and err.count("\n") == 1
