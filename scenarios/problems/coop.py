"""``chase solve coop``: one UAV's cooperative-tracking problem of chapter 6 from JSON.

Input (``params`` keys optional; defaults thesis 6.6.1 and :class:`chase.ocp.cooperative.problem.CooperativeParams`)::

    {"uav": {"pos": [x, y, z], "vel": [vx, vy, vz]},
     "target": {"pos": [..], "vel": [..]},
     "teammates": [{"pos": [..], "vel": [..]}, ...],
     "params": {"index": 0, "w1": 0.5, "w2": 0.3, "w3": 0.2, "dt": 2, "v_gmax": 5,
                "d_min_uav": 6, "d_min_target": 10, "d_warn_target": 20, "k_a": 2, "a_ref": 5,
                "k_spread": 1, "spread_phase": 0, "z_offset": 200, "z_d": null, "h_band": 20,
                "lambda_a": 1e4, "lambda_v": 1,
                "v_min": 5, "v_max": 20, "ux": [-5, 5], "uy": [-5, 5], "uz": [-2, 2], "r_min": 10,
                "bank_max": 0.785, "turn_rate_max": null, "sigma_max": null, "n_sam": 1000},
     "solver": "opti" | "sampling"}

``teammates`` are the other UAVs' broadcast predictions at ``t + dt`` (their
plans), ``N_u - 1`` of them (none: a lone UAV); ``index`` is this UAV's place
in the team (its angular-spread goal, 6.14c). ``z_d`` (m) replaces
``z_target + z_offset``. A limit given as ``null`` is off.

Output: ``problem`` (``"coop"``), ``solver``, ``u`` (m/s^2), ``cost`` (the
worst-case ``J_comb``, dimensionless), ``success``, ``status``,
``iterations``, ``solve_time`` (s), ``theta`` (the worst-case target heading,
rad), the terms ``J_tr, J_avd, J_alt, J_uu, J_ut, J_spread``, the predicted
separations ``separation_uav`` (m, per teammate) and ``separation_target``
(m), ``broadcast_pos``/``broadcast_vel`` (this UAV's plan for its teammates)
and ``violation``. Every input error is a ``ValueError`` whose one line names
the key path.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

from chase.models import _validate as val
from chase.models.params import FixedWingParams
from chase.ocp.cooperative.params import CooperativeParams
from chase.ocp.nlp.solution import Solution
from chase.scenarios.config.schema import NONE_WORD, build
from chase.solvers.coop_sampling import build_cooperative
from chase.solvers.params import SamplingParams


@dataclass(frozen=True)
class StateInput:
    """A vehicle's state: position (m) and velocity (m/s), East-North-Up."""

    pos: tuple[float, float, float]
    vel: tuple[float, float, float]

    def __post_init__(self) -> None:
        val.state("pos", self.pos, 3, val.MAX_POSITION)
        val.state("vel", self.vel, 3, val.MAX_SPEED)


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


@dataclass(frozen=True)
class CoopInput:
    """The whole input file."""

    uav: StateInput
    target: StateInput
    teammates: tuple[StateInput, ...] = ()
    params: CoopParamsInput = CoopParamsInput()
    solver: Literal["opti", "sampling"] = "opti"


def _nulls_as_none(value: Any) -> Any:
    """JSON ``null`` as the schema's ``"none"`` (an optional key switched off)."""
    if value is None:
        return NONE_WORD
    if isinstance(value, dict):
        return {k: _nulls_as_none(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_nulls_as_none(v) for v in value]
    return value


_AIRFRAME = ("v_min", "v_max", "ux", "uy", "uz", "r_min", "bank_max", "turn_rate_max", "sigma_max")
_SAMPLING = ("n_sam", "n_edge")


def coop_input(doc: Any) -> tuple[CoopInput, CooperativeParams]:
    """The validated input and the :class:`~chase.ocp.cooperative.problem.CooperativeParams` it describes."""
    inp = build(CoopInput, _nulls_as_none(doc), "input" if not isinstance(doc, dict) else "")
    prm = inp.params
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
        mates_pos = [m.pos for m in inp.teammates]
        mates_vel = [m.vel for m in inp.teammates] if inp.teammates else None
        return tracker.solve(inp.uav.pos, inp.uav.vel, inp.target.pos, inp.target.vel, mates_pos, mates_vel,
                             z_d=prm.z_d, spread_phase=prm.spread_phase)

    return {"problem": "coop", "solver": inp.solver}, solve
