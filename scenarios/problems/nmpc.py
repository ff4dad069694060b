"""``chase solve nmpc``: one NMPC problem of chapter 7 from JSON, solved from a cold start.

Input (every ``params`` key optional; the defaults are the canonical NMPC problem
of the benchmarks, ``benchmarks/README.md``, :class:`chase.ocp.horizon.nmpc.NMPCParams`)::

    {"uav": {"pos": [x, y, z], "vel": [vx, vy, vz]},
     "target": {"pos": [..], "vel": [..]},
     "params": {"N": 20, "dt": 0.1, "u_min": [-5, -5, -5], "u_max": [5, 5, 5], "v_max": 20,
                "w_pos": 1, "w_u": 0.1, "w_final": 10},
     "backend": "ipopt" | "fatrop" | "sqpmethod" | "sqpmethod:hpipm" ... | "osqp" | "gradient"}

The target is predicted at constant velocity. ``"gradient"`` solves the same problem by
the gradient method of thesis 7.3.2 (:class:`chase.solvers.gradient_oc.GradientOC` at its
default descent options) instead of an NLP solver. Output: ``problem`` (``"nmpc"``),
``u`` (first control, m/s^2), ``U`` (N x 3), ``X`` (N + 1 x 6), ``cost`` (eq.
7.10), ``success``, ``status``, ``iterations``, ``solve_time`` (s) and ``backend``, and the
backend's own diagnostics (``"gradient"``: ``projected_gradient``, ``violation`` in m/s,
``multipliers``, ...). Every input error is a ``ValueError`` whose one line names the key path.
"""
from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import numpy as np

from chase.ocp.horizon.nmpc import NMPCParams
from chase.ocp.nlp.solution import Solution
from chase.scenarios.problems.inputs import bounded, number, vector
from chase.solvers.nmpc_osqp import make_nmpc

TOP_KEYS = ("uav", "target", "params", "backend")
PARAM_KEYS = ("N", "dt", "u_min", "u_max", "v_max", "w_pos", "w_u", "w_final")


def _object(path: str, value: Any, keys: tuple[str, ...], required: tuple[str, ...] = ()) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ValueError(f"{path}: must be an object, got {json.dumps(value)}")
    unknown = sorted(set(value) - set(keys))
    if unknown:
        raise ValueError(f"{path}.{unknown[0]}: unknown key (allowed: {', '.join(keys)})")
    missing = [k for k in required if k not in value]
    if missing:
        raise ValueError(f"{path}.{missing[0]}: required key missing")
    return value


def nmpc_problem(doc: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, NMPCParams]:
    """``x0 (6,)``, target position and velocity ``(3,)`` and the validated :class:`NMPCParams` of ``doc``."""
    doc = _object("input", doc, TOP_KEYS, ("uav", "target"))
    states = {}
    for who in ("uav", "target"):
        table = _object(who, doc[who], ("pos", "vel"), ("pos", "vel"))
        states[who] = [bounded(f"{who}.{k}", vector(f"{who}.{k}", table[k], (3,)), k) for k in ("pos", "vel")]
    given = _object("params", doc.get("params", {}), PARAM_KEYS)
    kwargs: dict[str, Any] = {}
    for key, value in given.items():
        if key == "N":
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f"params.N: must be an integer >= 1, got {json.dumps(value)}")
            kwargs[key] = value
        elif key in ("u_min", "u_max"):
            kwargs[key] = tuple(vector(f"params.{key}", value, (3,)))
        else:
            kwargs[key] = number(f"params.{key}", value)
    backend = doc.get("backend", "ipopt")
    if not isinstance(backend, str):
        raise ValueError(f"backend: must be a string, got {json.dumps(backend)}")
    try:
        params = NMPCParams(**kwargs, backend=backend)
    except ValueError as exc:
        field = str(exc).split(":", 1)[0]
        prefix = "" if field.startswith("backend") else "params."
        raise ValueError(f"{prefix}{exc}") from None
    (p_a, v_a), (p_q, v_q) = states["uav"], states["target"]
    return np.concatenate([p_a, v_a]), p_q, v_q, params


def prepare_nmpc(doc: Any) -> tuple[dict[str, str], Callable[[], Solution]]:
    """Validate ``doc`` (module docstring): the answer's header and the solve, from a cold start."""
    x0, p_q, v_q, params = nmpc_problem(doc)
    return {"problem": "nmpc"}, lambda: make_nmpc(params).solve(x0, (p_q, v_q))
