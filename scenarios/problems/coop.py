"""``chase solve coop``: one UAV's cooperative-tracking problem of chapter 6 from JSON.

The input is the field table :data:`COOP` (``chase solve --help``, ``docs/solve.md``): the
states, ``teammates`` (the other UAVs' broadcast predictions at ``t + dt``, their plans;
``N_u - 1`` of them, none for a lone UAV), ``params`` (every key optional; the defaults are
:class:`CoopParamsInput`, thesis 6.6.1 and
:class:`chase.ocp.cooperative.problem.CooperativeParams`) and ``solver``. ``index`` is this
UAV's place in the team (its angular-spread goal, 6.14c); ``z_d`` (m) replaces ``z_target +
z_offset``. A limit given as ``null`` is off. The output fields and their units are in
``docs/solve.md``. Every input error is a ``ValueError`` whose one line names the key path.
"""
from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from chase.models import _validate as val
from chase.models.params import FixedWingParams
from chase.ocp.cooperative.params import CooperativeParams
from chase.ocp.nlp.solution import Solution
from chase.scenarios.problems.fields import Field, Spec, check, dataclass_default, state_fields
from chase.solvers.coop_sampling import build_cooperative
from chase.solvers.params import SamplingParams


@dataclass(frozen=True)
class CoopParamsInput:
    """``params`` of ``chase solve coop`` (see the module docstring)."""

    index: int = 0
    w1: float = 0.5
    w2: float = 0.3
    w3: float = 0.2
    dt: float = 2.0  # s
    v_gmax: float = 5.0  # m/s
    d_min_uav: float = 6.0  # m
    d_min_target: float = 10.0  # m
    d_warn_target: float = 20.0  # m
    k_a: float = 2.0
    a_ref: float = 5.0  # m/s^2
    k_spread: float = 1.0
    spread_phase: float = 0.0  # rad
    z_offset: float = 200.0  # m
    z_d: float | None = None  # m; none: z_target + z_offset
    h_band: float = 20.0  # m
    lambda_a: float = 1e4  # m^2
    lambda_v: float = 1.0  # s^2
    v_min: float = 5.0  # m/s
    v_max: float = 20.0  # m/s
    ux: tuple[float, float] = (-5.0, 5.0)  # m/s^2
    uy: tuple[float, float] = (-5.0, 5.0)  # m/s^2
    uz: tuple[float, float] = (-2.0, 2.0)  # m/s^2
    r_min: float | None = 10.0  # m
    bank_max: float | None = math.pi / 4  # rad
    turn_rate_max: float | None = None  # rad/s
    sigma_max: float | None = None  # rad
    n_sam: int = 1000  # sampling solver: interior samples
    n_edge: int | None = None  # sampling solver: samples per edge or arc


_PI2 = math.pi / 2
_META: dict[str, tuple[str, str, float | None, float | None, bool, bool]] = {
    # name: (meaning, unit, lo, hi, open_lo, open_hi); the defaults are CoopParamsInput's
    "index": ("this UAV's place in the team, below 1 + len(teammates) (6.14c)", "", 0, None, False, False),
    "w1": ("the weight of J_tr; w1 + w2 + w3 = 1 (6.3, 6.4)", "", 0.0, 1.0, False, False),
    "w2": ("the weight of J_avd", "", 0.0, 1.0, False, False),
    "w3": ("the weight of J_alt", "", 0.0, 1.0, False, False),
    "dt": ("the prediction interval", "s", 0.0, val.MAX_STEP, True, False),
    "v_gmax": ("the target's assumed top speed", "m/s", 0.0, val.MAX_SPEED, True, False),
    "d_min_uav": ("the hard UAV-UAV separation", "m", 0.0, None, True, False),
    "d_min_target": ("the hard UAV-target separation", "m", 0.0, None, True, False),
    "d_warn_target": ("where the UAV-target term starts to grow, > d_min_target", "m", 0.0, None, True, False),
    "k_a": ("the avoidance gain of (6.10b)", "", 0.0, None, False, False),
    "a_ref": ("the acceleration normalising J_uu", "m/s^2", 0.0, None, True, False),
    "k_spread": ("the weight of the angular-spread term in J_avd", "", 0.0, None, False, False),
    "spread_phase": ("the team's angular-spread offset", "rad", None, None, False, False),
    "z_offset": ("the desired height above the target (6.16)", "m", -val.MAX_POSITION, val.MAX_POSITION, False,
                 False),
    "z_d": ("the desired altitude, absolute", "m", -val.MAX_POSITION, val.MAX_POSITION,
            False, False),
    "h_band": ("the altitude error at which J_alt's first term is 1", "m", 0.0, None, True, False),
    "lambda_a": ("the FPA term's weight of (6.16)", "m^2", 0.0, None, False, False),
    "lambda_v": ("the vertical-speed weight of (6.16)", "s^2", 0.0, None, False, False),
    "v_min": ("the UAV's lowest planar speed", "m/s", 0.0, val.MAX_SPEED, True, False),
    "v_max": ("the UAV's highest planar speed", "m/s", 0.0, val.MAX_SPEED, True, False),
    "ux": ("the UAV's tangential acceleration box", "m/s^2", None, None, False, False),
    "uy": ("the UAV's normal acceleration box", "m/s^2", None, None, False, False),
    "uz": ("the UAV's vertical acceleration box", "m/s^2", None, None, False, False),
    "r_min": ("the UAV's minimum turn radius", "m", 0.0, None, True, False),
    "bank_max": ("the UAV's bank-angle limit, folded into r_eff", "rad", 0.0, _PI2, True, True),
    "turn_rate_max": ("the UAV's turn-rate limit", "rad/s", 0.0, None, True, False),
    "sigma_max": ("the UAV's flight-path-angle limit", "rad", 0.0, _PI2, True, False),
    "n_sam": ("sampling solver: interior samples", "", 1, None, False, False),
    "n_edge": ("sampling solver: samples per edge or arc", "", 2, None, False, False),
}


_IN_WORDS = {"z_d": "z_target + z_offset", "n_edge": "n_sam // 10"}
"""The defaults that ``None`` stands for, in words."""


def _param_fields() -> tuple[Field, ...]:
    """The ``params`` rows: kind, default and nullability from :class:`CoopParamsInput`, the rest from ``_META``."""
    hints = typing.get_type_hints(CoopParamsInput)
    rows = []
    for f in dataclasses.fields(CoopParamsInput):
        doc, unit, lo, hi, open_lo, open_hi = _META[f.name]
        hint = hints[f.name]
        nullable = type(None) in typing.get_args(hint)
        inner = next(a for a in typing.get_args(hint) if a is not type(None)) if nullable else hint
        kind = "box" if typing.get_origin(inner) is tuple else {int: "integer", float: "number"}[inner]
        default = _IN_WORDS.get(f.name, dataclass_default(CoopParamsInput, f.name))
        rows.append(Field(f"params.{f.name}", kind, doc, unit, default, lo=lo,
                          hi=hi, open_lo=open_lo, open_hi=open_hi, nullable=nullable))
    return tuple(rows)


COOP = Spec("coop", "one UAV's cooperative-tracking problem of chapter 6, thesis 6.3-6.16", (
    *state_fields((3,)),
    Field("teammates", "states", "the other UAVs' predicted states at t + dt (their broadcast plans)", "m, m/s",
          [], nullable=False),
    *_param_fields(),
    Field("solver", "choice", "opti: the Opti problem (IPOPT); sampling: the thesis' sampling method",
          default="opti", choices=("opti", "sampling"), nullable=False)),
    example={"uav": {"pos": [-200.0, 50.0, 190.0], "vel": [14.0, 3.0, 0.5]},
             "target": {"pos": [0.0, 0.0, 0.0], "vel": [2.0, 1.0, 0.0]},
             "teammates": [{"pos": [-150.0, 80.0, 200.0], "vel": [14.0, 0.0, 0.0]},
                           {"pos": [-230.0, 20.0, 195.0], "vel": [14.0, 0.0, 0.0]}],
             "params": {"index": 1, "w1": 0.5, "w2": 0.3, "w3": 0.2, "dt": 2.0, "v_gmax": 5.0},
             "solver": "opti"},
    null="switches an optional limit off (keys whose default is off); not allowed for the others")
"""``chase solve coop``: the middle UAV of a thesis 6.6.1 team of three as its example."""


@dataclass(frozen=True)
class CoopInput:
    """A checked input: the states (m, m/s), the teammates' predictions, ``params`` and the solver."""

    uav_pos: tuple[float, ...]
    uav_vel: tuple[float, ...]
    target_pos: tuple[float, ...]
    target_vel: tuple[float, ...]
    teammates: tuple[dict[str, list[float]], ...]
    params: CoopParamsInput
    solver: str


_AIRFRAME = ("v_min", "v_max", "ux", "uy", "uz", "r_min", "bank_max", "turn_rate_max", "sigma_max")
_SAMPLING = ("n_sam", "n_edge")


def coop_input(doc: Any) -> tuple[CoopInput, CooperativeParams]:
    """The validated input and the :class:`~chase.ocp.cooperative.problem.CooperativeParams` it describes."""
    check(COOP, doc)
    given: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in (doc.get("params") or {}).items()}
    prm = CoopParamsInput(**given)
    inp = CoopInput(tuple(doc["uav"]["pos"]), tuple(doc["uav"]["vel"]), tuple(doc["target"]["pos"]),
                    tuple(doc["target"]["vel"]), teammates=tuple(doc.get("teammates") or ()), params=prm,
                    solver=doc.get("solver") or "opti")
    n_uav = len(inp.teammates) + 1
    own = {k: v for k, v in dataclasses.asdict(prm).items() if k not in (*_AIRFRAME, *_SAMPLING, "z_d",
                                                                          "spread_phase")}
    try:
        airframe = FixedWingParams(dim=3, **{k: getattr(prm, k) for k in _AIRFRAME})
        SamplingParams(**{k: getattr(prm, k) for k in _SAMPLING})
        params = CooperativeParams(n_uav=n_uav, focal_lengths=(0.05,) * n_uav, uav=airframe, **own)
    except ValueError as exc:
        message = str(exc).replace("w1, w2, w3:", "w1:", 1)
        raise ValueError(f"params.{message}") from None
    return inp, params


def prepare_coop(doc: Any) -> tuple[dict[str, str], Callable[[], Solution]]:
    """Validate ``doc`` (module docstring): the answer's header and the solve (a fresh build)."""
    inp, params = coop_input(doc)
    prm = inp.params

    def solve() -> Solution:
        tracker = build_cooperative(params, inp.solver, SamplingParams(n_sam=prm.n_sam, n_edge=prm.n_edge))
        mates_pos = [m["pos"] for m in inp.teammates]
        mates_vel = [m["vel"] for m in inp.teammates] if inp.teammates else None
        return tracker.solve(inp.uav_pos, inp.uav_vel, inp.target_pos, inp.target_vel, mates_pos, mates_vel,
                             z_d=prm.z_d, spread_phase=prm.spread_phase)

    return {"problem": "coop", "solver": inp.solver}, solve
