"""The timed problems ``chase bench`` shares between its table and its scaling sweeps (``benchmarks/README.md``).

The canonical NMPC closed loop (:func:`canonical_loop`), the control updates of a scenario's team
(:func:`update_costs`), a row of per-step times (:class:`Row`, :func:`timing_stats`) and the
machine a run is on (:func:`machine`).
"""
from __future__ import annotations

import copy
import os
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import casadi as ca
import numpy as np
import tomllib

from chase.models.discretise import zoh_matrices
from chase.ocp.horizon.nmpc import NMPCParams
from chase.scenarios.config.build import run_scenario
from chase.scenarios.config.scenario import resolve_path, scenario_from_table
from chase.scenarios.report.machine import cpu_model
from chase.scenarios.sim.engine import ClosedLoopResult
from chase.solvers.nmpc_osqp import make_nmpc

X0 = np.array([100.0, -50.0, 0.0, 0.0, 10.0, 0.0])  # canonical UAV start: p (m), v (m/s)
NMPC_BACKENDS = ("ipopt", "fatrop", "sqpmethod:qrqp", "sqpmethod:hpipm", "sqpmethod:osqp", "osqp")


def circle_target(t: float) -> tuple[np.ndarray, np.ndarray]:
    """Canonical target position (m) and velocity (m/s) at time ``t`` (s): 60 m circle at 30 m, 6 m/s."""
    return (np.array([60.0 * np.cos(0.1 * t), 60.0 * np.sin(0.1 * t), 30.0]),
            np.array([-6.0 * np.sin(0.1 * t), 6.0 * np.cos(0.1 * t), 0.0]))


def timing_stats(times: Sequence[float], cpu_times: Sequence[float]) -> dict[str, int | float | None]:
    """Steps, median, 90th percentile and maximum of the wall times, median and mean of the CPU times, in ms.

    ``None`` for a statistic of no samples.
    """
    t, c = np.asarray(times, dtype=float), np.asarray(cpu_times, dtype=float)
    return {"steps": int(t.size),
            "median_ms": float(1e3 * np.median(t)) if t.size else None,
            "p90_ms": float(1e3 * np.percentile(t, 90)) if t.size else None,
            "max_ms": float(1e3 * t.max()) if t.size else None,
            "cpu_median_ms": float(1e3 * np.median(c)) if c.size else None,
            "cpu_mean_ms": float(1e3 * np.mean(c)) if c.size else None}


@dataclass
class Row:
    """One benchmark row, filled as its loop runs; times in seconds."""

    name: str
    group: str
    times: list[float] = field(default_factory=list)
    cpu_times: list[float] = field(default_factory=list)
    failures: int = 0
    cost: float | None = None
    max_du: float | None = None
    wall: float | None = None
    rate: float | None = None
    note: str = ""

    def summary(self, naive_median: float | None) -> dict[str, Any]:
        """The row as written to ``bench.json``: its fields, :func:`timing_stats` and the speed-up over the
        naive baseline's median ``naive_median`` (s; canonical NMPC rows only)."""
        out = {k: v for k, v in asdict(self).items() if k not in ("times", "cpu_times")}
        out.update(timing_stats(self.times, self.cpu_times))
        med = out["median_ms"]
        out["ratio"] = 1e3 * naive_median / med if naive_median and med and self.group == "canonical NMPC" else None
        return out


def closed_loop_cost(X: np.ndarray, U: np.ndarray, params: NMPCParams) -> float:
    """``sum_k (w_pos |p_k - r(t_k)|^2 + w_u |u_k|^2) dt`` of an applied trajectory (true target)."""
    t = np.arange(U.shape[0]) * params.dt
    r = np.array([circle_target(tk)[0] for tk in t])
    return float(np.sum(params.w_pos * np.sum((X[:-1, :3] - r) ** 2, axis=1)
                        + params.w_u * np.sum(U**2, axis=1)) * params.dt)


def canonical_loop(name: str, solve: Callable[[np.ndarray, tuple], tuple[np.ndarray, bool]], steps: int,
                   params: NMPCParams) -> tuple[Row, np.ndarray]:
    """``steps`` closed-loop steps of the canonical problem; the row and the applied controls."""
    F, G = zoh_matrices(3, params.dt)
    X, U = np.empty((steps + 1, 6)), np.empty((steps, 3))
    X[0] = X0
    row = Row(name, "canonical NMPC")
    for k in range(steps):
        start, cpu = time.perf_counter(), time.thread_time()
        u, ok = solve(X[k], circle_target(k * params.dt))
        row.times.append(time.perf_counter() - start)
        row.cpu_times.append(time.thread_time() - cpu)
        row.failures += not ok
        U[k] = u
        X[k + 1] = F @ X[k] + G @ u
    row.cost = closed_loop_cost(X, U, params)
    return row, U


def nmpc_loop(name: str, params: NMPCParams, steps: int) -> tuple[Row, np.ndarray]:
    """:func:`canonical_loop` of the NMPC of ``params`` (:func:`chase.solvers.nmpc_osqp.make_nmpc`), built once
    before the loop and warm started from its previous step at every step."""
    mpc = make_nmpc(params)

    def solve(x: np.ndarray, target: tuple) -> tuple[np.ndarray, bool]:
        sol = mpc.solve(x, target)
        return sol.u, sol.success

    return canonical_loop(name, solve, steps, params)


def scenario_table(name: str) -> dict[str, Any]:
    """A bundled scenario's table without its ``[campaign]`` (its randomised keys name the file's own UAVs)."""
    with resolve_path(name).open("rb") as fh:
        table = tomllib.load(fh)
    table.pop("campaign", None)
    return table


def alone(table: dict[str, Any], k: int) -> dict[str, Any]:
    """The scenario table with UAV ``k`` alone (its camera the team's only one)."""
    out = copy.deepcopy(table)
    out["uav"] = [out["uav"][k]]
    cameras = out.get("team", {}).get("focal_lengths")
    if cameras is not None:
        out["team"]["focal_lengths"] = [cameras[k]]
    return out


def fly(table: dict[str, Any], seed: int, quick: bool) -> ClosedLoopResult:
    """The closed loop of a scenario table at ``seed``."""
    return run_scenario(scenario_from_table(table, seed=seed, quick=quick))


def update_costs(result: ClosedLoopResult) -> np.ndarray:
    """CPU time (s) of every control update of a team's run: the UAVs' solves plus the team's safety filter."""
    updates = result.control_update
    return np.nansum(result.solve_time[updates], axis=1) + np.nan_to_num(result.extensions["team"].filter_time[updates])


def machine() -> dict[str, Any]:
    """nproc, CPU model (as the report finds it), load, Python and CasADi versions."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    casadi_version = ca.__version__  # type: ignore[attr-defined]  # casadi's stubs omit what its __init__ sets
    return {"nproc": os.cpu_count(), "cpu": cpu_model(), "load_avg": [round(x, 2) for x in load],
            "python": platform.python_version(), "casadi": casadi_version, "numpy": np.__version__}
