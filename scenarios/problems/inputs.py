"""The JSON input of ``chase solve`` (``chase solve --help``), read into validated problem objects.

Each problem's keys are a field table (:class:`~chase.scenarios.problems.fields.Spec`):
:data:`MINMAX` (thesis 3.12-3.15), :data:`EVADER` (3.16-3.23) and :data:`ALTITUDE` (6.16).
The table checks an input (unknown and missing keys, types, lengths, ranges); the
parameter dataclasses it is then built into check the cross-field rules (``v_min <=
v_max``). ``null`` is the same as leaving a key out; an optional limit left out is off.
``docs/solve.md`` and ``chase solve --help`` print the tables.

Every error is a ``ValueError`` whose one line names the key path.
"""
from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from chase.models import _validate as val
from chase.models.params import FixedWingParams, GroundTargetParams
from chase.ocp.altitude.params import MIDDLE_TERMS, AltitudeParams
from chase.ocp.minmax.evader import EvaderParams
from chase.ocp.minmax.tracker import TrackerParams
from chase.scenarios.problems.fields import (
    REQUIRED,
    Field,
    Spec,
    check,
    dataclass_default,
    state_fields,
    word,
)

PROBLEMS = ("minmax", "evader", "altitude")
SOLVERS = ("opti", "sampling")
_PI2 = math.pi / 2
_UAV = FixedWingParams()
_SOLVER = Field("solver", "choice", "opti: the Opti problem (IPOPT); sampling: the thesis' Algorithm 1",
                default="opti", choices=SOLVERS)
_TRACKER_SOLVER = Field("solver", "choice", "opti: the Opti problem (sqpmethod with qpOASES, IPOPT where it fails); "
                        "sampling: the thesis' Algorithm 1", default="opti", choices=SOLVERS)
_TARGET_MODEL = Field("params.target_model", "choice", "the target's one-step model: kim (3.13) or flee",
                      default="kim", choices=("kim", "flee"))


def _speed(path: str, doc: str, default: Any = REQUIRED) -> Field:
    return Field(path, "number", doc, "m/s", default, lo=0.0, hi=val.MAX_SPEED, open_lo=True)


def _step(default: float) -> Field:
    return Field("params.dt", "number", "the prediction step", "s", default, lo=0.0, hi=val.MAX_STEP, open_lo=True)


def _positive(path: str, doc: str, unit: str, default: Any = None) -> Field:
    return Field(path, "number", doc, unit, default, lo=0.0, open_lo=True)


def _angle(path: str, doc: str, default: Any = None, *, open_hi: bool = True) -> Field:
    return Field(path, "number", doc, "rad", default, lo=0.0, hi=_PI2, open_lo=True, open_hi=open_hi)


MINMAX = Spec("minmax", "the UAV's two-step min-max tracking problem, thesis 3.12-3.15", (
    *state_fields((2, 3)),
    _speed("params.v_min", "the UAV's lowest planar speed (3.9a)"),
    _speed("params.v_max", "the UAV's highest planar speed (3.9a)"),
    Field("params.ux", "box", "the UAV's tangential (body x) acceleration box (3.9b)", "m/s^2"),
    Field("params.uy", "box", "the UAV's normal (body y) acceleration box (3.9c)", "m/s^2"),
    _speed("params.v_gmax", "the target's top speed (3.9d)"),
    _step(2.0),
    _TARGET_MODEL,
    _positive("params.r_min", "the UAV's minimum turn radius (3.9e)", "m"),
    _angle("params.bank_max", "the UAV's bank-angle limit, folded into r_eff (3.10a)"),
    _positive("params.turn_rate_max", "the UAV's turn-rate limit (3.10b)", "rad/s"),
    _angle("params.sigma_max", "the UAV's flight-path-angle limit (3D)", open_hi=False),
    Field("params.uz", "box", "the UAV's vertical acceleration box (3D, 3.7c)", "m/s^2", list(_UAV.uz)),
    Field("params.mode", "choice", "the 3D formulation (3D only)", default="native3d",
          choices=("native3d", "moving_frame")),
    Field("params.ax", "box", "the target's tangential box: the contour plot's target side only", "m/s^2",
          "+-2 v_gmax/dt"),
    Field("params.ay", "box", "the target's normal box: the contour plot's target side only", "m/s^2",
          "+-2 v_gmax/dt"),
    _TRACKER_SOLVER),
    example={"uav": {"pos": [0.0, 0.0], "vel": [30.0, 0.0]}, "target": {"pos": [150.0, 120.0], "vel": [-8.0, 10.0]},
             "params": {"v_min": 20.0, "v_max": 40.0, "ux": [-10.0, 8.0], "uy": [-4.0, 4.0], "r_min": 400.0,
                        "v_gmax": 16.7, "dt": 2.0, "target_model": "kim"},
             "solver": "opti"})
"""``chase solve minmax``: the thesis 3.5.4 engagement as its example."""

EVADER = Spec("evader", "the target's two-step max-min evasion problem, thesis 3.16-3.23", (
    *state_fields((2, 3)),
    _speed("params.v_gmax", "the target's top speed (3.18d)"),
    Field("params.ax", "box", "the target's tangential acceleration box (3.18b)", "m/s^2"),
    Field("params.ay", "box", "the target's normal acceleration box (3.18c)", "m/s^2"),
    _speed("params.v_max", "the UAV's top speed, its one-step reach (3.22)"),
    _step(2.0),
    _TARGET_MODEL,
    _positive("params.turn_rate_max", "the target's turn-rate limit (3.18e)", "rad/s"),
    _speed("params.v_min", "the UAV's lowest speed: the contour plot's UAV side only", f"min({_UAV.v_min:g}, v_max)"),
    Field("params.ux", "box", "the UAV's tangential box: the contour plot only", "m/s^2", list(_UAV.ux)),
    Field("params.uy", "box", "the UAV's normal box: the contour plot only", "m/s^2", list(_UAV.uy)),
    _positive("params.r_min", "the UAV's minimum turn radius: the contour plot only", "m"),
    _SOLVER),
    example={"uav": {"pos": [0.0, 0.0], "vel": [15.0, 2.0]}, "target": {"pos": [150.0, 80.0], "vel": [8.0, -4.0]},
             "params": {"v_gmax": 12.5, "ax": [-4.0, 6.0], "ay": [-4.0, 6.0], "v_max": 20.0, "dt": 2.0},
             "solver": "opti"})
"""``chase solve evader``: the thesis 3.5.3 ground vehicle against the 3.5.2 UAV as its example."""


def _altitude(name: str) -> Any:
    return dataclass_default(AltitudeParams, name)


ALTITUDE = Spec("altitude", "the UAV's altitude-band horizon problem, thesis (6.16)", (
    *state_fields((3,)),
    Field("params.h", "number", "the half-width of the altitude band", "m", lo=0.0, hi=val.MAX_POSITION),
    Field("params.z_d", "number", "the band's centre, absolute (give z_d or h_d)", "m", "z_d or h_d",
          lo=-val.MAX_POSITION, hi=val.MAX_POSITION),
    Field("params.h_d", "number", "the band's centre above the target (give z_d or h_d)", "m", "z_d or h_d",
          lo=-val.MAX_POSITION, hi=val.MAX_POSITION),
    Field("params.N", "integer", "the horizon in stages", "", _altitude("N"), lo=1, hi=val.MAX_STAGES),
    _step(_altitude("dt")),
    Field("params.uz", "box", "the vertical acceleration box (4.4)", "m/s^2", _altitude("uz")),
    _angle("params.sigma_max", "the flight-path-angle limit (4.4)", _altitude("sigma_max")),
    Field("params.lambda_a", "number", "the FPA term's weight", "m^2", _altitude("lambda_a"), lo=0.0),
    Field("params.lambda_v", "number", "the vertical-speed weight", "s^2", _altitude("lambda_v"), lo=0.0),
    _positive("params.w_band", "the band slacks' weight", "1/m, 1/m^2", _altitude("w_band")),
    Field("params.middle_term", "choice", "fpa: the FPA term as derived; printed: as the thesis prints it",
          default=_altitude("middle_term"), choices=MIDDLE_TERMS),
    _SOLVER),
    example={"uav": {"pos": [1000.0, 1000.0, 50.0], "vel": [25.0, 0.0, 0.0]},
             "target": {"pos": [0.0, 50.0, 0.0], "vel": [10.0, 0.0, 0.0]},
             "params": {"h_d": 200.0, "h": 20.0, "N": 10, "dt": 1.0}, "solver": "opti"},
    exactly_one=("params.z_d", "params.h_d"))
"""``chase solve altitude``: a UAV 150 m under the thesis' band (200 m above the target, 6.16) as its example."""

SPECS = {spec.name: spec for spec in (MINMAX, EVADER, ALTITUDE)}

def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number JSON allows")


MAX_INPUT_BYTES = 2**20
"""The largest JSON input read (a problem is under 1 kB)."""


def _read_bytes(path: str | Path) -> bytes:
    """At most ``MAX_INPUT_BYTES + 1`` bytes of a regular file, or of standard input for ``"-"``."""
    if str(path) == "-":
        return sys.stdin.buffer.read(MAX_INPUT_BYTES + 1)
    file = Path(path)
    if file.exists() and not file.is_file():
        raise ValueError(f"{path}: not a regular file")
    with file.open("rb") as fh:
        return fh.read(MAX_INPUT_BYTES + 1)


def read_json(path: str | Path) -> dict[str, Any]:
    """The parsed file (``"-"``: standard input); ``NaN``/``Infinity`` literals are rejected.

    Raises ``ValueError`` (too large, not UTF-8, not JSON, nested too deeply) or ``OSError``.
    """
    data = _read_bytes(path)
    path = "standard input" if str(path) == "-" else path
    if len(data) > MAX_INPUT_BYTES:
        raise ValueError(f"{path}: larger than {MAX_INPUT_BYTES // 2**20} MB; a problem is a few hundred bytes")
    if not data.strip():  # `chase solve P` run with nothing piped in: say so rather than "Expecting value"
        raise ValueError(f"{path}: empty; give a problem as JSON (chase solve PROBLEM --example prints one)")
    try:
        doc = json.loads(data.decode("utf-8"), parse_constant=_reject_constant)
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})") from None
    except RecursionError:
        raise ValueError(f"{path}: arrays or objects nested too deeply") from None
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: must hold a JSON object, got {type(doc).__name__}")
    return doc


@dataclass(frozen=True)
class Engagement:
    """The state of one ``chase solve`` input: positions (m) and velocities (m/s), 2 or 3 entries."""

    uav_pos: np.ndarray
    uav_vel: np.ndarray
    target_pos: np.ndarray
    target_vel: np.ndarray

    @property
    def dim(self) -> int:
        """2 or 3."""
        return self.uav_pos.size


def _engagement(doc: dict[str, Any]) -> Engagement:
    """The states of a checked input (:func:`~chase.scenarios.problems.fields.check`)."""
    return Engagement(*(np.array(doc[who][k], dtype=float) for who in ("uav", "target") for k in ("pos", "vel")))

def _prefixed(build: Any) -> Any:
    """Call ``build()``; a parameter dataclass's one-line error gets the ``params.`` prefix."""
    try:
        return build()
    except ValueError as exc:
        raise ValueError(f"params.{exc}") from None


@dataclass(frozen=True)
class ProblemInput:
    """A validated ``chase solve`` input.

    Attributes
    ----------
    problem : str
        ``"minmax"``, ``"evader"`` or ``"altitude"``.
    solver : str
        ``"opti"`` or ``"sampling"``.
    state : Engagement
    tracker : TrackerParams or None
        The UAV's problem (``minmax``; for ``evader`` the UAV side of the contour plot).
    evader : EvaderParams or None
        The target's problem (``evader``; for ``minmax`` the target side of the contour plot).
    altitude : AltitudeParams or None
    band : dict
        ``altitude`` only: ``h`` and ``z_d`` or ``h_d``.
    """

    problem: str
    solver: str
    state: Engagement
    tracker: TrackerParams | None = None
    evader: EvaderParams | None = None
    altitude: AltitudeParams | None = None
    band: dict[str, float] | None = None


class _Params:
    """The ``params`` of a checked input: each key's value, or its default from the field table."""

    def __init__(self, spec: Spec, params: dict[str, Any]) -> None:
        self.params = params
        self.fields = {f.key: f for f in spec.children("params")}

    def get(self, key: str, default: Any = None) -> Any:
        """The value (a box as a tuple), else the table's default, else ``default`` (a default in words, or a
        key this problem's table does not have)."""
        value, f = self.params.get(key), self.fields.get(key)
        if value is None:
            if f is None or f.required or f.default_in_words:
                return default
            value = f.default
        return tuple(float(v) for v in value) if isinstance(value, list) else value


def _uav(params: _Params, dim: int, own: bool) -> FixedWingParams:
    """The UAV's limits: its own problem's (``own``), or the UAV side of an evader's contour plot.

    In an evader input ``turn_rate_max`` is the target's, and the UAV's box
    and lower speed default to the model's (thesis 3.5.2) values.
    """
    v_max = params.get("v_max")
    kwargs = dict(dim=dim, v_max=v_max, v_min=params.get("v_min", min(_UAV.v_min, v_max)),
                  ux=params.get("ux"), uy=params.get("uy"), uz=params.get("uz", _UAV.uz), r_min=params.get("r_min"))
    for key in ("bank_max", "turn_rate_max", "sigma_max"):
        kwargs[key] = params.get(key) if own else None
    return _prefixed(lambda: FixedWingParams(**kwargs))


def _tracker(params: _Params, dim: int, own: bool) -> TrackerParams:
    """The UAV's min-max problem (``own``: the minmax input; else the evader input's plot side)."""
    mode = "2d" if dim == 2 else params.get("mode", "native3d")
    uav = _uav(params, dim, own)
    dt, v_gmax, model = params.get("dt"), params.get("v_gmax"), params.get("target_model")
    return _prefixed(lambda: TrackerParams(dt=dt, v_gmax=v_gmax, mode=mode, uav=uav, target_model=model))


def _evader(params: _Params, own: bool) -> EvaderParams:
    """The target's max-min problem (``own``: the evader input; else the minmax input's plot side).

    In a minmax input the target's box defaults to one the speed disc lies
    inside (the tracker assumes no acceleration limit, thesis below 3.13).
    """
    v_gmax, dt = params.get("v_gmax"), params.get("dt")
    reach = (-2.0 * v_gmax / dt, 2.0 * v_gmax / dt)
    ax, ay = (params.get(k, reach) for k in ("ax", "ay"))
    turn = params.get("turn_rate_max") if own else None
    target = _prefixed(lambda: GroundTargetParams(dim=2, v_gmax=v_gmax, ax=ax, ay=ay, turn_rate_max=turn))
    model = params.get("target_model")
    return _prefixed(lambda: EvaderParams(dt=dt, v_amax=params.get("v_max"), target=target, target_model=model))


def parse_problem(problem: str, doc: Any) -> ProblemInput:
    """Validate ``doc`` as the input of ``problem`` (its field table, then the parameter dataclasses)."""
    spec = SPECS[word("problem", problem, PROBLEMS)]
    check(spec, doc)
    solver = doc.get("solver") or "opti"
    state = _engagement(doc)
    params = _Params(spec, doc.get("params") or {})
    if problem == "altitude":
        band = {k: float(params.params[k]) for k in ("h", "z_d", "h_d") if params.params.get(k) is not None}
        kwargs = {k: params.get(k) for k in ("N", "dt", "uz", "sigma_max", "lambda_a", "lambda_v", "w_band",
                                             "middle_term")}
        altitude = _prefixed(lambda: AltitudeParams(**kwargs))
        return ProblemInput(problem, solver, state, altitude=altitude, band=band)
    own_uav = problem == "minmax"
    return ProblemInput(problem, solver, state, tracker=_tracker(params, state.dim, own_uav),
                        evader=_evader(params, not own_uav))
