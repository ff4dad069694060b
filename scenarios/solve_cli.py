"""``chase solve PROBLEM --input FILE.json [--plot PNG]``: one OCP, JSON in, JSON out (SPEC 6).

The answer goes to stdout as one JSON object: ``u``, ``cost``, ``success``,
``status``, ``iterations``, ``solve_time``, ``solver``, the problem's extras
(``theta`` for the min-max problems: the worst-case target heading for
``minmax``, the UAV's best-response heading for ``evader``; ``U`` and ``X``
for ``altitude``) and ``violation`` (largest constraint violation, m/s or
m/s^2). A state from which no control satisfies every limit (say a speed band
the acceleration box cannot reach in one step) is a valid question: the answer
has ``success: false`` and the least-violating control. A malformed file, a
missing or unknown key, a non-finite number or a structurally impossible limit
(``v_min > v_max``, a box not containing 0) exits with status 2 and one line.
Non-finite numbers in the answer are written as ``null`` (strict JSON).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ocp.altitude import ALTITUDE_LAYOUT, AltitudeOCP, altitude_stage_problem
from ocp.solution import Solution
from solvers.sampling import SamplingParams, SamplingSolver, build_evader, build_tracker

from .contour import plot_cost_contours
from .solve_coop import solve_coop_json
from .solve_input import PROBLEMS, ProblemInput, parse_problem, read_json
from .solve_nmpc import solve_nmpc_json


def _solve_altitude(inp: ProblemInput) -> Solution:
    s, b = inp.state, inp.band
    z_d = b["z_d"] if "z_d" in b else float(s.target_pos[2]) + b["h_d"]
    values = {"z_a": float(s.uav_pos[2]), "v_z": float(s.uav_vel[2]), "z_d": z_d, "h": b["h"],
              "v_xy": float(np.hypot(*s.uav_vel[:2])), "d": float(np.linalg.norm(s.uav_pos - s.target_pos))}
    if inp.solver == "opti":
        sol = AltitudeOCP(inp.altitude).solve(values["z_a"], values["v_z"], z_d=z_d, h=b["h"], v_xy=values["v_xy"],
                                              d=values["d"])
        return sol.replace(extra={**sol.extra, "z_d": z_d})
    problem = altitude_stage_problem(inp.altitude)
    # Ray bisection needs a 2D or 3D control; the altitude plan has N entries.
    raw = SamplingSolver(problem, SamplingParams(n_rays=0)).solve(ALTITUDE_LAYOUT.pack(values))
    plan = np.asarray(raw.u, dtype=float)
    return raw.replace(u=plan[:1], U=plan[:, None], extra={"violation": raw.extra["violation"], "z_d": z_d})


def solve_input(inp: ProblemInput) -> Solution:
    """Solve a validated input with its solver (a fresh build; never raises on solver failure)."""
    s = inp.state
    if inp.problem == "altitude":
        return _solve_altitude(inp)
    if inp.problem == "minmax":
        return build_tracker(inp.tracker, inp.solver).solve(s.uav_pos, s.uav_vel, s.target_pos, s.target_vel)
    sol = build_evader(inp.evader, inp.solver).solve(s.uav_pos, s.uav_vel, s.target_pos, s.target_vel)
    return sol.replace(extra={**sol.extra, "theta": sol.extra.get("theta_a")})


JSON_PROBLEMS: dict[str, Callable[[dict[str, Any]], dict[str, Any]]] = {"nmpc": solve_nmpc_json,
                                                                       "coop": solve_coop_json}
"""Problems of other chapters: ``name -> solve(doc) -> answer`` (each validates its own input,
raising a one-line ``ValueError``); a chapter adds its problem here with one line."""


def problem_names() -> tuple[str, ...]:
    """Every ``PROBLEM`` that ``chase solve`` takes."""
    return (*PROBLEMS, *JSON_PROBLEMS)


def _strict(value: Any) -> Any:
    """JSON-ready: non-finite floats as ``None``, recursively."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_strict(v) for v in value]
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return _strict(value.item())
    return value


def answer(inp: ProblemInput, sol: Solution) -> dict[str, Any]:
    """The JSON object ``chase solve`` prints."""
    return _strict({"problem": inp.problem, "solver": inp.solver, **sol.to_json()})


def add_solve_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``solve`` to the ``chase`` subcommands; the handler is ``args.func = cmd_solve``."""
    p = subparsers.add_parser(
        "solve", help="solve one optimal-control problem (JSON in, JSON out)",
        description="Solve one problem given as JSON and print the answer as JSON on stdout: u, cost, success, "
        "status, iterations, solve_time, solver and the problem's extras (theta for minmax and evader). "
        "minmax: {\"uav\": {\"pos\": [x, y], \"vel\": [vx, vy]}, \"target\": {...}, \"params\": {\"v_min\", "
        "\"v_max\", \"ux\": [lo, hi], \"uy\": [lo, hi], \"v_gmax\", optional \"dt\" (2 s), \"r_min\", "
        "\"bank_max\", \"turn_rate_max\", \"target_model\": \"kim\"|\"flee\"}, \"solver\": \"opti\"|\"sampling\"}; "
        "three entries per vector make it 3D (\"uz\", \"mode\": \"native3d\"|\"moving_frame\"). evader: the same "
        "shape with the target's v_gmax, ax, ay (turn_rate_max) and the UAV's v_max. altitude: 3D states, "
        "params h and z_d or h_d. A limit given as null or left out is off.")
    p.add_argument("problem", metavar="PROBLEM", choices=problem_names(), help=", ".join(problem_names()))
    p.add_argument("--input", metavar="FILE.json", required=True, help="the problem as JSON")
    p.add_argument("--plot", metavar="PNG", help="minmax and evader: save both players' cost contours over the "
                   "control plane with the limits and both optima (thesis Fig. 3.6)")
    p.set_defaults(func=cmd_solve)
    return p


def _fail(message: str) -> int:
    print(f"chase: error: {message}", file=sys.stderr)
    return 2


def cmd_solve(args: argparse.Namespace) -> int:
    """Run ``chase solve``; 0 on an answer (successful or not), 2 on a bad input."""
    try:
        if args.plot is not None:
            if args.problem not in ("minmax", "evader"):
                raise ValueError("--plot: the contour plot is for minmax and evader")
            if not Path(args.plot).parent.is_dir():
                raise ValueError(f"--plot {args.plot}: the folder does not exist")
        doc = read_json(args.input)
        if args.problem in JSON_PROBLEMS:
            print(json.dumps(_strict(JSON_PROBLEMS[args.problem](doc)), allow_nan=False))
            return 0
        inp = parse_problem(args.problem, doc)
    except OSError as exc:
        return _fail(f"cannot read {exc.filename or args.input}: {exc.strerror or exc}")
    except ValueError as exc:
        return _fail(str(exc).splitlines()[0])
    sol = solve_input(inp)
    if args.plot is not None:
        s = inp.state
        plot_cost_contours(s.uav_pos, s.uav_vel, s.target_pos, s.target_vel, inp.tracker, inp.evader,
                           solver=inp.solver, path=args.plot)
    print(json.dumps(answer(inp, sol), allow_nan=False))
    return 0
