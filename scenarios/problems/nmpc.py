"""``chase solve nmpc``: one NMPC problem of chapter 7 from JSON, solved from a cold start.

The input is the field table :data:`NMPC` (``chase solve --help``, ``docs/solve.md``):
the states, ``params`` (every key optional; the defaults are the canonical NMPC problem of the
benchmarks, ``benchmarks/README.md``, :class:`chase.ocp.horizon.nmpc.NMPCParams`) and
``backend``. The target is predicted at constant velocity. ``"gradient"`` solves the same
problem by the gradient method of thesis 7.3.2 (:class:`chase.solvers.gradient_oc.GradientOC`
at its default descent options) instead of an NLP solver. The output fields and their units
are in ``docs/solve.md``. Every input error is a ``ValueError`` whose one line names the key path.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from chase.models import _validate as val
from chase.ocp.horizon.nmpc import NMPCParams
from chase.ocp.nlp.backend import BACKENDS, QP_SOLVERS
from chase.ocp.nlp.solution import Solution
from chase.scenarios.problems.fields import Field, Spec, check, dataclass_default, state_fields
from chase.solvers.nmpc_osqp import make_nmpc

BACKEND_NAMES = (*BACKENDS, *(f"sqpmethod:{qp}" for qp in QP_SOLVERS))
"""``backend`` words: the plugins, and ``sqpmethod`` with each QP solver."""


def _nmpc(name: str) -> Any:
    return dataclass_default(NMPCParams, name)


NMPC = Spec("nmpc", "one NMPC problem of chapter 7, thesis 7.8-7.10, solved from a cold start", (
    *state_fields((3,)),
    Field("params.N", "integer", "the horizon in stages", "", _nmpc("N"), lo=1, hi=val.MAX_STAGES, nullable=False),
    Field("params.dt", "number", "the stage length", "s", _nmpc("dt"), lo=0.0, hi=val.MAX_STEP, open_lo=True,
          nullable=False),
    Field("params.u_min", "vector", "the acceleration box's lower corner (7.8e), per world axis", "m/s^2",
          _nmpc("u_min"), sizes=(3,), nullable=False),
    Field("params.u_max", "vector", "the acceleration box's upper corner (7.8e)", "m/s^2", _nmpc("u_max"),
          sizes=(3,), nullable=False),
    Field("params.v_max", "number", "the speed limit at stages 1..N", "m/s", _nmpc("v_max"), lo=0.0, open_lo=True,
          nullable=False),
    Field("params.w_pos", "number", "the tracking-error weight of (7.10)", "", _nmpc("w_pos"), lo=0.0,
          nullable=False),
    Field("params.w_u", "number", "the control weight of (7.10)", "", _nmpc("w_u"), lo=0.0, nullable=False),
    Field("params.w_final", "number", "the terminal weight of (7.10)", "", _nmpc("w_final"), lo=0.0,
          nullable=False),
    Field("backend", "choice", "the NLP solver; osqp: the sequential QP, gradient: thesis 7.3.2", default="ipopt",
          choices=BACKEND_NAMES, nullable=False)),
    example={"uav": {"pos": [0.0, 0.0, 100.0], "vel": [15.0, 0.0, 0.0]},
             "target": {"pos": [300.0, 50.0, 100.0], "vel": [-5.0, 2.0, 0.0]},
             "params": {"N": 20, "dt": 0.1, "u_min": [-5.0, -5.0, -5.0], "u_max": [5.0, 5.0, 5.0], "v_max": 20.0,
                        "w_pos": 1.0, "w_u": 0.1, "w_final": 10.0},
             "backend": "ipopt"},
    null="not allowed (every key has a value; leave it out for the default)")
"""``chase solve nmpc``: the canonical NMPC problem of the benchmarks as its example."""


def nmpc_problem(doc: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, NMPCParams]:
    """``x0 (6,)``, target position and velocity ``(3,)`` and the validated :class:`NMPCParams` of ``doc``."""
    check(NMPC, doc)
    kwargs: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in (doc.get("params") or {}).items()}
    try:
        params = NMPCParams(**kwargs, backend=doc.get("backend") or "ipopt")
    except ValueError as exc:  # the cross-field rule u_min <= u_max
        raise ValueError(f"params.{exc}") from None
    p_a, v_a, p_q, v_q = (np.array(doc[who][k], dtype=float) for who in ("uav", "target") for k in ("pos", "vel"))
    return np.concatenate([p_a, v_a]), p_q, v_q, params


def prepare_nmpc(doc: Any) -> tuple[dict[str, str], Callable[[], Solution]]:
    """Validate ``doc`` (module docstring): the answer's header and the solve, from a cold start."""
    x0, p_q, v_q, params = nmpc_problem(doc)
    return {"problem": "nmpc"}, lambda: make_nmpc(params).solve(x0, (p_q, v_q))
