"""``chase bench [--quick] [--scaling]``: solve times of every solver in one process (``benchmarks/README.md``).

Runs, in this order and in this process:

- the canonical NMPC problem (3D point mass, exact ZOH, ``dt = 0.1 s``,
  ``N = 20``, ``|u_i| <= 5``, ``|v| <= 20`` at stages 1..N, cost
  ``sum_{k<N} (|p_k - r_k|^2 + 0.1 |u_k|^2) dt + 10 |p_N - r_N|^2``, ``r_k`` the
  constant-velocity prediction of a target on ``[60 cos(0.1 t), 60 sin(0.1 t), 30]``,
  UAV from ``p = [100, -50, 0]``, ``v = [0, 10, 0]``) in closed loop with the
  exact ZOH plant, for the naive baseline (the Opti problem rebuilt and solved
  cold at every step) and every NMPC backend;
- the min-max tracker (Opti with IPOPT, with its default sqpmethod/qpOASES and with sqpmethod/qrqp, and the
  sampling reference) and the evader maximiser (Opti) on a short closed loop
  of the planar problem;
- the control updates of the ``ch6-coop-single`` team (three solves and the safety filter) and of
  each of its UAVs flying the scenario alone;
- the ``ch5-evasive`` closed loop (600 steps) and one ``ch7-countermeasure``
  mission, where those scenarios exist;
- Monte Carlo throughput of a small campaign of ``demo-pursuit`` with 1 and 2 workers.

Every row reports the median, 90th percentile and maximum time per step (ms),
the ratio of the naive baseline's median to its own, and for the NMPC the
closed-loop cost ``sum_k (|p_k - r(t_k)|^2 + 0.1 |u_k|^2) dt`` of the applied
controls and the largest deviation of its controls from IPOPT's loop.
Timings are wall times of the solver calls; ``bench.json`` holds the table,
the machine and the checks of the performance targets (``benchmarks/README.md``).
With ``--scaling`` it holds, instead of the table, the scaling sweeps of
:mod:`chase.scenarios.cli.scaling` under ``scaling``, whose figures are written beside it.
"""
from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import json
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from chase.models.discretise import zoh
from chase.models.params import FixedWingParams
from chase.ocp.horizon.nmpc import NMPCParams
from chase.ocp.horizon.tracking import constant_velocity
from chase.ocp.minmax.tracker import TrackerParams
from chase.ocp.nlp.backend import Backend
from chase.scenarios.campaigns.executors import run_tasks
from chase.scenarios.campaigns.runner import execute_task, plan_tasks
from chase.scenarios.campaigns.task import run_engine
from chase.scenarios.cli.bench_problems import (
    NMPC_BACKENDS,
    Row,
    alone,
    canonical_loop,
    fly,
    machine,
    nmpc_loop,
    scenario_table,
    update_costs,
)
from chase.scenarios.cli.errors import fail
from chase.scenarios.cli.scaling import FULL, QUICK, draw_scaling, format_scaling, run_scaling
from chase.scenarios.config.build import run_scenario
from chase.scenarios.config.campaign import CampaignSpec
from chase.scenarios.config.scenario import load_scenario, scenario_names
from chase.solvers.sampling import build_evader, build_tracker

# (full, quick); 40 short Monte Carlo runs so a hiccup of the other core does not set the rate
_STEPS = {"canonical": (300, 40), "tracker": (200, 20), "evader": (100, 10), "mc_runs": (40, 3)}
AIRFRAME_DURATION = (300.0, 30.0)  # s, (full, quick): the JSBSim closed loop against its point-mass twin


# -- the canonical NMPC problem ----------------------------------------------------------------
class NaiveNMPC:
    """The baseline: the canonical Opti problem built from scratch and solved cold at every call."""

    def __init__(self, params: NMPCParams) -> None:
        self.params = params

    def solve(self, x0: np.ndarray, target: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, bool]:
        p, step = self.params, zoh(3)
        R = constant_velocity(target[0], target[1], p.N, p.dt)
        opti = ca.Opti()
        X, U = opti.variable(6, p.N + 1), opti.variable(3, p.N)
        opti.subject_to(X[:, 0] == x0)
        cost = 0
        for k in range(p.N):
            opti.subject_to(X[:, k + 1] == step(X[:, k], U[:, k], p.dt))
            opti.subject_to(opti.bounded(np.array(p.u_min), U[:, k], np.array(p.u_max)))
            opti.subject_to(ca.sumsqr(X[3:, k + 1]) <= p.v_max**2)
            cost += (p.w_pos * ca.sumsqr(X[:3, k] - R[k]) + p.w_u * ca.sumsqr(U[:, k])) * p.dt
        opti.minimize(cost + p.w_final * ca.sumsqr(X[:3, p.N] - R[p.N]))
        # the built-once backends' own plugin options (expanded to SX, quiet, tol 1e-8), nothing reused
        opti.solver("ipopt", {"print_time": False, "error_on_fail": False, "expand": True},
                    {"print_level": 0, "sb": "yes", "tol": 1e-8})
        sol = opti.solve()
        return np.asarray(sol.value(U[:, 0]), dtype=float).ravel(), bool(opti.stats()["success"])


def bench_canonical(steps: int) -> list[Row]:
    """The naive baseline and every NMPC backend on the canonical closed loop."""
    params = NMPCParams()
    naive = NaiveNMPC(params)
    rows = [canonical_loop("naive (Opti rebuilt)", naive.solve, steps, params)[0]]
    reference = None
    # the codegen row pays its compile once per machine, here at build time, outside the timed loop
    variants = [(b, NMPCParams(backend=b)) for b in NMPC_BACKENDS] + [("ipopt (codegen)", NMPCParams(codegen=True))]
    for backend, variant in variants:
        row, U = nmpc_loop(f"nmpc {backend}", variant, steps)
        reference = U if reference is None else reference
        row.max_du = float(np.abs(U - reference).max())
        rows.append(row)
    return rows


# -- the chapter 3-6 stage problems ----------------------------------------------------------------
def _planar_loop(name: str, group: str, solver: Any, steps: int, h: float = 0.2) -> tuple[Row, np.ndarray]:
    """A UAV (2D, the tracker's default airframe) closing on a straight-running target, ``steps`` updates.

    Returns the row and the applied controls.
    """
    pa, va = np.array([0.0, 0.0]), np.array([12.0, 0.0])
    pg, vg = np.array([300.0, 60.0]), np.array([-8.0, 3.0])
    row, U = Row(name, group), np.empty((steps, 2))
    for k in range(steps):
        start, cpu = time.perf_counter(), time.thread_time()
        sol = solver.solve(pa, va, pg, vg)
        row.times.append(time.perf_counter() - start)
        row.cpu_times.append(time.thread_time() - cpu)
        row.failures += not sol.success
        U[k] = sol.u
        pa, va = pa + va * h + 0.5 * sol.u * h**2, va + sol.u * h
        pg = pg + vg * h
    return row, U


def bench_stage_problems(quick: bool) -> list[Row]:
    """Tracker (Opti with IPOPT, its default SQP and qrqp's, sampling) and evader (Opti) per-solve times.

    ``max_du`` of the tracker rows is the largest control difference from the IPOPT tracker's loop.
    """
    n_trk, n_ev = (_STEPS["tracker"][quick], _STEPS["evader"][quick])
    # trial steps of the SQP line search reach tau = 0 of the cone lift, where g is inf: not an error
    qrqp = Backend("sqpmethod", "qrqp", options={"show_eval_warnings": False})
    trackers = [("tracker opti ipopt", build_tracker(TrackerParams(backend=Backend("ipopt"), fallback=None))),
                ("tracker opti sqpmethod:qpoases (default)", build_tracker(solver="opti")),
                ("tracker opti sqpmethod:qrqp", build_tracker(TrackerParams(backend=qrqp, fallback=None))),
                ("tracker sampling", build_tracker(solver="sampling"))]
    rows, reference = [], None
    for name, tracker in trackers:
        row, U = _planar_loop(name, "min-max tracker", tracker, n_trk)
        reference = U if reference is None else reference
        row.max_du = float(np.abs(U - reference).max())
        rows.append(row)
    return rows + [_planar_loop("evader opti", "evader", build_evader(solver="opti"), n_ev)[0]]


def bench_cooperative(quick: bool, name: str = "ch6-coop-single") -> list[Row]:
    """One control update of the ``name`` team, and of each of its UAVs flying the same scenario alone.

    Per update: every UAV's solve and the safety filter, CPU time. The team
    flies the scenario's seed and two more (the quick form the seed only,
    over ``quick_duration``); the lone rows pool the UAVs' lone runs.
    """
    table = scenario_table(name)
    n_uav, seed = len(table["uav"]), int(table["seed"])
    seeds = [seed] if quick else [seed, seed + 1, seed + 2]
    team, lone = Row(f"cooperative update ({n_uav} UAVs)", "cooperative"), Row("cooperative update (1 UAV)",
                                                                               "cooperative")
    for s in seeds:
        team.cpu_times += update_costs(fly(table, s, quick)).tolist()
        for k in range(n_uav):
            lone.cpu_times += update_costs(fly(alone(table, k), s, quick)).tolist()
    for row in (team, lone):
        row.times = row.cpu_times
        row.note = f"{name}, seeds {seeds[0]}-{seeds[-1]}: CPU mean {1e3 * np.mean(row.cpu_times):.3g} ms"
    return [team, lone]


# -- scenarios and campaigns ---------------------------------------------------------------------
def bench_scenario(name: str, group: str, quick: bool) -> Row:
    """One closed loop of a bundled scenario: wall time, and its per-step solve times."""
    if name not in {n for n, _ in scenario_names()}:
        return Row(name, group, note="skipped: scenario not available yet")
    scenario = load_scenario(name, quick=quick)
    start = time.perf_counter()
    result = run_scenario(scenario)
    row = Row(name, group, wall=time.perf_counter() - start)
    solve_time = np.asarray(result.solve_time, dtype=float).reshape(len(result.t), -1)
    solved = np.isfinite(solve_time)  # NaN: no solve at that step (e.g. a neutralised pursuer's target)
    row.times = [float(t.max()) for t, ok in zip(solve_time, solved) if ok.any()]
    row.failures = int(np.sum(~np.asarray(result.success, dtype=bool).reshape(solve_time.shape)[solved]))
    row.note = f"{len(result.t)} steps"
    return row


def point_mass_twin(scenario: Any) -> Any:
    """``scenario`` with every JSBSim UAV replaced by the point mass its planners predict with (the same limits)."""
    def plant(spec: Any) -> Any:
        if spec.model != "jsbsim":
            return spec
        fields = {f.name: getattr(spec.params, f.name) for f in dataclasses.fields(FixedWingParams)}
        return dataclasses.replace(spec, model="fixed_wing", params=FixedWingParams(**fields))
    return dataclasses.replace(scenario, uav=tuple(plant(u) for u in scenario.uav))


def bench_airframe(quick: bool, name: str = "ch3-zigzag-jsbsim") -> list[Row]:
    """The JSBSim closed loop against its point-mass twin: wall time of one 300 s run each (30 s quick).

    The same scenario, the same planner, the same limits; only the plant differs. The full form flies
    each twice, alternately, and keeps the faster, so that the other core's load sets neither.
    """
    duration = AIRFRAME_DURATION[int(quick)]
    aircraft = dataclasses.replace(load_scenario(name), duration=duration)
    rows = [Row(f"{name} {duration:g} s (JSBSim)", "airframe"),
            Row(f"{name} {duration:g} s (point mass)", "airframe")]
    walls: list[list[float]] = [[], []]
    for _ in range(1 if quick else 2):
        for row, times, scenario in zip(rows, walls, (aircraft, point_mass_twin(aircraft))):
            start = time.perf_counter()
            result = run_scenario(scenario)
            times.append(time.perf_counter() - start)
            row.failures = int(np.sum(~np.asarray(result.success, dtype=bool)[np.asarray(result.control_update)]))
    for row, times in zip(rows, walls):
        row.wall = min(times)
    rows[0].note = f"{min(walls[0]) / min(walls[1]):.2f} x the point mass's wall time"
    return rows


def bench_campaign(runs: int, workers: int) -> Row:
    """Runs per minute of a ``demo-pursuit --quick`` campaign through the campaign's executor.

    ``wall`` includes starting the worker processes; ``rate`` (runs/min) is
    the steady throughput after the first wave of ``workers`` runs, which
    leaves that start-up out.
    """
    tasks = plan_tasks(run_engine, "demo-pursuit", CampaignSpec(), runs=runs, seed=0, quick=True)
    start = time.perf_counter()
    done, failed = [], 0
    for _, outcome in run_tasks(execute_task, tasks, workers=workers):
        done.append(time.perf_counter() - start)
        failed += getattr(outcome, "status", "failed") != "ok"
    first_wave = done[min(workers, runs) - 1]
    rate = 60.0 * (runs - workers) / (done[-1] - first_wave) if runs > workers else 60.0 * runs / done[-1]
    return Row(f"monte carlo {workers} worker{'s' if workers > 1 else ''}", "monte carlo", failures=failed,
               wall=done[-1], rate=rate, note=f"{rate:.1f} runs/min after the first wave ({runs} runs)")


# -- the whole benchmark ---------------------------------------------------------------------------
def checks(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The performance targets of ``benchmarks/README.md``, evaluated on this run."""
    by = {r["name"]: r for r in rows}
    nmpc = [r for r in rows if r["group"] == "canonical NMPC" and r["name"].startswith("nmpc ")]
    ipopt = by["nmpc ipopt"]
    fastest = min(nmpc, key=lambda r: r["median_ms"])
    out: dict[str, Any] = {
        "ipopt_speedup": ipopt["ratio"], "ipopt_speedup_ok": ipopt["ratio"] >= 4.0,
        "fastest": fastest["name"], "fastest_median_ms": fastest["median_ms"],
        "fastest_speedup": fastest["ratio"],
        "fastest_ok": fastest["ratio"] >= 15.0 and fastest["median_ms"] <= 1.0,
        "costs_within_0.01%": all(abs(r["cost"] - ipopt["cost"]) <= 1e-4 * abs(ipopt["cost"]) for r in nmpc),
        "controls_within_1e-4": all(r["max_du"] <= 1e-4 for r in nmpc),
        "nmpc_failures": sum(r["failures"] for r in nmpc),
        "tracker_opti_ok": any(r["median_ms"] <= 2.0 and r["failures"] == 0 for r in rows
                               if r["name"].startswith("tracker opti")),
        "tracker_sampling_ok": by["tracker sampling"]["median_ms"] <= 0.5,
    }
    for name, limit in (("ch5-evasive", 5.0), ("ch7-countermeasure", 10.0)):
        wall = by.get(name, {}).get("wall")
        out[f"{name}_wall_s"] = wall
        out[f"{name}_ok"] = None if wall is None else wall <= limit
    # thesis 6: one control update of three UAVs at most three single-UAV updates. CPU time (load-insensitive),
    # by means: the cost of a run adds up by means, while the median of a sum of skewed times exceeds
    # the sum of the medians.
    coop3, coop1 = by["cooperative update (3 UAVs)"], by["cooperative update (1 UAV)"]
    out["coop_ratio"] = coop3["cpu_mean_ms"] / coop1["cpu_mean_ms"]
    out["coop_ratio_median"] = coop3["cpu_median_ms"] / coop1["cpu_median_ms"]
    out["coop_ratio_ok"] = out["coop_ratio"] <= 3.0
    aircraft = [r for r in rows if r["group"] == "airframe"]
    if aircraft:  # issue 19: a JSBSim closed loop at most 1.5 times its point-mass twin's wall time
        out["jsbsim_wall_ratio"] = aircraft[0]["wall"] / aircraft[1]["wall"]
        out["jsbsim_wall_ratio_ok"] = out["jsbsim_wall_ratio"] <= 1.5
    one, two = by["monte carlo 1 worker"], by["monte carlo 2 workers"]
    out["mc_speedup"] = two["rate"] / one["rate"]
    out["mc_speedup_ok"] = out["mc_speedup"] >= 1.7
    return out


def run_bench(quick: bool = False) -> dict[str, Any]:
    """Every benchmark row, the machine and the checks, as written to ``bench.json``."""
    q = int(quick)
    before = machine()["load_avg"]
    rows = bench_canonical(_STEPS["canonical"][q])
    rows += bench_stage_problems(quick)
    rows += bench_cooperative(quick)
    rows.append(bench_scenario("ch5-evasive", "scenario", quick))
    rows.append(bench_scenario("ch7-countermeasure", "scenario", quick))
    rows += bench_airframe(quick) if "ch3-zigzag-jsbsim" in {n for n, _ in scenario_names()} and \
        importlib.util.find_spec("jsbsim") else []
    rows += [bench_campaign(_STEPS["mc_runs"][q], w) for w in (1, 2)]
    naive = float(np.median(rows[0].times))
    table = [r.summary(naive) for r in rows]
    return {"quick": quick, "machine": {**machine(), "load_avg_start": before}, "rows": table,
            "checks": checks(table)}


def run_bench_scaling(quick: bool = False) -> dict[str, Any]:
    """The scaling sweeps (:mod:`chase.scenarios.cli.scaling`) and the machine, as written to ``bench.json``."""
    before = machine()["load_avg"]
    scaling = run_scaling(QUICK if quick else FULL)
    return {"quick": quick, "machine": {**machine(), "load_avg_start": before}, "scaling": scaling}


_COLUMNS = (("median", "median_ms", 8, ".3f"), ("p90", "p90_ms", 8, ".3f"), ("max", "max_ms", 8, ".2f"),
            ("cpu med", "cpu_median_ms", 8, ".3f"), ("x naive", "ratio", 8, ".1f"), ("cost", "cost", 12, ".6g"),
            ("max|du|", "max_du", 9, ".1e"), ("fail", "failures", 4, "d"), ("wall s", "wall", 7, ".2f"))


def format_table(result: dict[str, Any]) -> str:
    """The rows as an aligned text table."""
    head = f"{'benchmark':<28}" + "".join(f" {title:>{width}}" for title, _, width, _ in _COLUMNS) + "  note"
    lines = [head, "-" * len(head)]
    for r in result["rows"]:
        cells = "".join(f" {'-' if r[key] is None else format(r[key], spec):>{width}}"
                        for _, key, width, spec in _COLUMNS)
        lines.append(f"{r['name']:<28}{cells}  {r['note']}")
    lines.append("ms per step, wall clock; cpu med: this thread's CPU time per step (less sensitive to load); "
                 "scenario rows: the slowest solver of each step")
    m = result["machine"]
    lines.append(f"machine: {m['nproc']} x {m['cpu']}, load {m['load_avg_start']} -> {m['load_avg']}, "
                 f"python {m['python']}, casadi {m['casadi']}")
    return "\n".join(lines)


def add_bench_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``bench`` to the ``chase`` subcommands."""
    p = subparsers.add_parser("bench", help="time every solver and backend (performance table)",
                              description="Run the canonical NMPC problem with the naive baseline and every "
                              "backend, the trackers, the evader, a cooperative update, the ch5/ch7 scenarios "
                              "and Monte Carlo throughput in this process; print the table and write bench.json.")
    p.add_argument("--quick", action="store_true", help="a reduced run (well under a minute), for tests")
    p.add_argument("--scaling", action="store_true",
                   help="instead of the table, the scaling sweeps (NMPC horizon, team size, altitude targets, "
                        "campaign runs; some ten minutes, --quick well under a minute): bench.json's 'scaling' "
                        "and the figures scaling_*.png beside it")
    p.add_argument("--out", metavar="FILE", type=Path, default=Path("bench.json"),
                   help="where to write the JSON (default: ./bench.json)")
    p.set_defaults(func=cmd_bench)
    return p


def cmd_bench(args: argparse.Namespace) -> int:
    """Run ``chase bench``; the JSON appears only when complete (a bad ``--out`` fails before the run)."""
    out: Path = args.out
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        if out.is_dir() or not os.access(out.parent, os.W_OK):
            raise PermissionError(13, "not a writable file path")
    except OSError as exc:
        return fail(f"cannot write {out}: {exc.strerror or exc}")
    if args.scaling:
        result = run_bench_scaling(quick=args.quick)
        print(format_scaling(result["scaling"]))
        print(json.dumps(result["scaling"]["checks"], indent=1))
    else:
        result = run_bench(quick=args.quick)
        print(format_table(result))
        print(json.dumps(result["checks"], indent=1))
    with tempfile.NamedTemporaryFile("w", dir=out.parent, suffix=".tmp", delete=False) as fh:
        json.dump(result, fh, indent=1)
    os.replace(fh.name, out)
    print(f"wrote {out}")
    if args.scaling:
        for path in draw_scaling(result["scaling"], out.parent):
            print(f"wrote {path}")
    return 0
