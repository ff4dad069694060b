"""The five ``chase solve`` problems: one OCP from its JSON input, answered as JSON.

The answer is one JSON object: ``u``, ``cost``, ``success``,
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

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from chase.ocp.altitude.problem import ALTITUDE_LAYOUT, AltitudeOCP, altitude_stage_problem
from chase.ocp.nlp.solution import Solution
from chase.scenarios.problems.coop import COOP, prepare_coop
from chase.scenarios.problems.fields import Spec
from chase.scenarios.problems.inputs import PROBLEMS as ENGAGEMENTS
from chase.scenarios.problems.inputs import SPECS as ENGAGEMENT_SPECS
from chase.scenarios.problems.inputs import ProblemInput, parse_problem
from chase.scenarios.problems.nmpc import NMPC, prepare_nmpc
from chase.solvers.params import SamplingParams
from chase.solvers.sampling import SamplingSolver, build_evader, build_tracker


def _solve_altitude(inp: ProblemInput) -> Solution:
    s, b = inp.state, inp.band
    if b is None:  # parse_problem always sets it; an input built by hand may not
        raise ValueError("altitude: the input has no band (h and z_d or h_d)")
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


def _prepare_engagement(problem: str) -> Callable[[Any], tuple[dict[str, str], Callable[[], Solution]]]:
    def prepare(doc: Any) -> tuple[dict[str, str], Callable[[], Solution]]:
        inp = parse_problem(problem, doc)
        return {"problem": problem, "solver": inp.solver}, lambda: solve_input(inp)
    return prepare


PROBLEMS: dict[str, Callable[[Any], tuple[dict[str, str], Callable[[], Solution]]]] = {
    **{name: _prepare_engagement(name) for name in ENGAGEMENTS},
    "nmpc": prepare_nmpc,
    "coop": prepare_coop,
}
"""``name -> prepare(doc) -> (header, solve)``: ``prepare`` validates the JSON input (a one-line
``ValueError`` naming the key path), ``solve()`` builds and solves it and returns the
:class:`~chase.ocp.nlp.solution.Solution`; ``header`` leads the answer. A chapter adds its problem here."""


SPECS: dict[str, Spec] = {**ENGAGEMENT_SPECS, "nmpc": NMPC, "coop": COOP}
"""``name -> Spec``: each problem's field table, the one source of its validation, ``--schema``, ``--example``,
the help and ``docs/solve.md``."""


def spec(problem: str) -> Spec:
    """The field table of ``problem``."""
    if problem not in SPECS:
        raise ValueError(f"problem: unknown problem {problem!r} (known: {', '.join(SPECS)})")
    return SPECS[problem]


def problem_names() -> tuple[str, ...]:
    """Every ``PROBLEM`` that ``chase solve`` takes."""
    return tuple(PROBLEMS)


def prepare(problem: str, doc: Any) -> tuple[dict[str, str], Callable[[], Solution]]:
    """Validate ``doc`` as the input of ``problem`` (``ValueError`` naming the key): its header and its solve."""
    if problem not in PROBLEMS:
        raise ValueError(f"problem: unknown problem {problem!r} (known: {', '.join(PROBLEMS)})")
    return PROBLEMS[problem](doc)


def strict_json(value: Any) -> Any:
    """JSON-ready: non-finite floats as ``None``, recursively."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return strict_json(value.item())
    return value


def answer(header: dict[str, str], sol: Solution) -> dict[str, Any]:
    """The JSON object ``chase solve`` prints: the header, then the solution (strict JSON)."""
    return strict_json({**header, **sol.to_json()})
