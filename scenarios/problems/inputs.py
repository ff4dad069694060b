"""The JSON input of ``chase solve`` (``chase solve --help``), read into validated problem objects.

Every problem file has ``uav`` and ``target`` (each ``{"pos": [..], "vel": [..]}``,
2 or 3 entries, all four the same length), ``params`` and an optional
``"solver": "opti" | "sampling"`` (default ``"opti"``). Unknown keys are
errors. An optional limit given as ``null`` or left out is switched off.

- ``minmax`` (thesis 3.12-3.15): ``params`` ``v_min, v_max, ux, uy, v_gmax``
  required; ``dt`` (2 s), ``target_model`` (``"kim"``), ``r_min``,
  ``bank_max``, ``turn_rate_max``, ``sigma_max`` optional; in 3D also ``uz``
  (default +-0.5 m/s^2) and ``mode`` (``"native3d"`` default, or
  ``"moving_frame"``). ``ax, ay`` (the target's box) are used only by the
  contour plot.
- ``evader`` (thesis 3.16-3.23): ``params`` ``v_gmax, ax, ay`` (the target's limits)
  and ``v_max`` (the UAV's top speed) required; ``dt``, ``target_model``,
  ``turn_rate_max`` (the target's) optional; ``v_min, ux, uy, r_min``
  (the UAV's limits) are used only by the contour plot.
- ``altitude`` (the (6.16) problem): 3D states; ``params`` ``h``
  (band half-width, m) and one of ``z_d`` (absolute) or ``h_d`` (above the
  target) required; ``N, dt, uz, sigma_max, lambda_a, lambda_v, w_band,
  middle_term`` optional (:class:`chase.ocp.altitude.problem.AltitudeParams`).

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
from chase.ocp.altitude.params import AltitudeParams
from chase.ocp.minmax.evader import EvaderParams
from chase.ocp.minmax.tracker import TrackerParams

PROBLEMS = ("minmax", "evader", "altitude")
SOLVERS = ("opti", "sampling")
TOP_KEYS = {"uav", "target", "params", "solver"}
_PARAMS = {
    "minmax": ({"v_min", "v_max", "ux", "uy", "v_gmax"},
               {"dt", "target_model", "r_min", "bank_max", "turn_rate_max", "sigma_max", "uz", "mode", "ax", "ay"}),
    "evader": ({"v_gmax", "ax", "ay", "v_max"}, {"dt", "target_model", "turn_rate_max", "v_min", "ux", "uy", "r_min"}),
    "altitude": ({"h"}, {"z_d", "h_d", "N", "dt", "uz", "sigma_max", "lambda_a", "lambda_v", "w_band", "middle_term"}),
}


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


def _table(doc: dict[str, Any], key: str, allowed: set[str], required: set[str]) -> dict[str, Any]:
    value = doc.get(key)
    if value is None:
        raise ValueError(f"{key}: required key missing")
    if not isinstance(value, dict):
        raise ValueError(f"{key}: must be an object, got {type(value).__name__}")
    unknown = sorted(set(value) - allowed - required)
    if unknown:
        raise ValueError(f"{key}.{unknown[0]}: unknown key (allowed: {', '.join(sorted(allowed | required))})")
    missing = sorted(k for k in required if value.get(k) is None)
    if missing:
        raise ValueError(f"{key}.{missing[0]}: required key missing")
    return value


def number(path: str, value: Any) -> float:
    """A finite JSON number (an integer too large for a float is refused, not overflowed)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{path}: must be a finite number, got {json.dumps(value)}")
    try:
        x = float(value)
    except OverflowError:
        raise ValueError(f"{path}: must be a finite number, got an integer of {len(str(abs(value)))} digits") from None
    if not math.isfinite(x):
        raise ValueError(f"{path}: must be a finite number, got {value!r}")
    return x


def vector(path: str, value: Any, sizes: tuple[int, ...]) -> np.ndarray:
    """A JSON array of one of ``sizes`` finite numbers."""
    if not isinstance(value, list) or len(value) not in sizes:
        allowed = " or ".join(map(str, sizes))
        raise ValueError(f"{path}: must be an array of {allowed} numbers, got {json.dumps(value)}")
    return np.array([number(f"{path}[{i}]", v) for i, v in enumerate(value)])


def bounded(path: str, value: np.ndarray, kind: str) -> np.ndarray:
    """A state vector (``kind`` ``"pos"``, m, or ``"vel"``, m/s) within the problems' bounds."""
    return val.state(path, value, value.size, val.MAX_POSITION if kind == "pos" else val.MAX_SPEED)


def _pair(path: str, value: Any) -> tuple[float, float]:
    lo, hi = vector(path, value, (2,))
    return float(lo), float(hi)


def _integer(path: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{path}: must be an integer, got {json.dumps(value)}")
    return value


def _word(path: str, value: Any, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise ValueError(f"{path}: must be one of {', '.join(map(repr, choices))}, got {json.dumps(value)}")
    return value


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


def _engagement(doc: dict[str, Any], sizes: tuple[int, ...]) -> Engagement:
    vectors = []
    for who in ("uav", "target"):
        table = _table(doc, who, set(), {"pos", "vel"})
        vectors += [bounded(f"{who}.{k}", vector(f"{who}.{k}", table[k], sizes), k) for k in ("pos", "vel")]
    dims = {v.size for v in vectors}
    if len(dims) > 1:
        raise ValueError(f"uav, target: pos and vel must all have the same length, got {[v.size for v in vectors]}")
    return Engagement(*vectors)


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


def _optional(params: dict[str, Any], key: str, parse: Any, *args: Any, default: Any = None) -> Any:
    """``params[key]`` parsed, or ``default`` when it is absent or ``null``."""
    value = params.get(key)
    return default if value is None else parse(f"params.{key}", value, *args)


def _uav(params: dict[str, Any], dim: int, own: bool) -> FixedWingParams:
    """The UAV's limits: its own problem's (``own``), or the UAV side of an evader's contour plot.

    In an evader input ``turn_rate_max`` is the target's, and the UAV's box
    and lower speed default to the model's (thesis 3.5.2) values.
    """
    d = FixedWingParams(dim=dim)
    v_max = _optional(params, "v_max", number)
    kwargs = dict(dim=dim, v_max=v_max, v_min=_optional(params, "v_min", number, default=min(d.v_min, v_max)),
                  ux=_optional(params, "ux", _pair, default=d.ux), uy=_optional(params, "uy", _pair, default=d.uy),
                  uz=_optional(params, "uz", _pair, default=d.uz), r_min=_optional(params, "r_min", number))
    for key in ("bank_max", "turn_rate_max", "sigma_max"):
        kwargs[key] = _optional(params, key, number) if own else None
    return _prefixed(lambda: FixedWingParams(**kwargs))


def _tracker(params: dict[str, Any], dim: int, own: bool) -> TrackerParams:
    """The UAV's min-max problem (``own``: the minmax input; else the evader input's plot side)."""
    mode = "2d" if dim == 2 else _optional(params, "mode", _word, ("native3d", "moving_frame"), default="native3d")
    uav = _uav(params, dim, own)
    dt, v_gmax = _optional(params, "dt", number, default=2.0), _optional(params, "v_gmax", number)
    model = _optional(params, "target_model", _word, ("kim", "flee"), default="kim")
    return _prefixed(lambda: TrackerParams(dt=dt, v_gmax=v_gmax, mode=mode, uav=uav, target_model=model))


def _evader(params: dict[str, Any], own: bool) -> EvaderParams:
    """The target's max-min problem (``own``: the evader input; else the minmax input's plot side).

    In a minmax input the target's box defaults to one the speed disc lies
    inside (the tracker assumes no acceleration limit, thesis below 3.13).
    """
    v_gmax = _optional(params, "v_gmax", number)
    dt = _optional(params, "dt", number, default=2.0)
    reach = (-2.0 * abs(v_gmax) / dt, 2.0 * abs(v_gmax) / dt) if dt > 0 else (-1.0, 1.0)
    ax, ay = (_optional(params, k, _pair, default=reach) for k in ("ax", "ay"))
    turn = _optional(params, "turn_rate_max", number) if own else None
    target = _prefixed(lambda: GroundTargetParams(dim=2, v_gmax=v_gmax, ax=ax, ay=ay, turn_rate_max=turn))
    v_amax = _optional(params, "v_max", number)
    model = _optional(params, "target_model", _word, ("kim", "flee"), default="kim")
    return _prefixed(lambda: EvaderParams(dt=dt, v_amax=v_amax, target=target, target_model=model))


def parse_problem(problem: str, doc: dict[str, Any]) -> ProblemInput:
    """Validate ``doc`` as the input of ``problem`` (see the module docstring)."""
    _word("problem", problem, PROBLEMS)
    unknown = sorted(set(doc) - TOP_KEYS)
    if unknown:
        raise ValueError(f"{unknown[0]}: unknown key (allowed: {', '.join(sorted(TOP_KEYS))})")
    solver = _word("solver", doc.get("solver", "opti"), SOLVERS)
    required, optional = _PARAMS[problem]
    params = _table(doc, "params", optional, required)
    if problem == "altitude":
        state = _engagement(doc, (3,))
        if (params.get("z_d") is None) == (params.get("h_d") is None):
            raise ValueError("params.z_d: give exactly one of z_d (absolute, m) or h_d (above the target, m)")
        band = {k: number(f"params.{k}", params[k]) for k in ("h", "z_d", "h_d") if params.get(k) is not None}
        if band["h"] < 0:
            raise ValueError(f"params.h: must be >= 0, got {band['h']:g}")
        kwargs: dict[str, Any] = {k: _optional(params, k, number)
                                  for k in ("dt", "sigma_max", "lambda_a", "lambda_v", "w_band")}
        kwargs.update(N=_optional(params, "N", _integer), uz=_optional(params, "uz", _pair),
                      middle_term=_optional(params, "middle_term", _word, ("fpa", "printed")))
        altitude = _prefixed(lambda: AltitudeParams(**{k: v for k, v in kwargs.items() if v is not None}))
        return ProblemInput(problem, solver, state, altitude=altitude, band=band)
    state = _engagement(doc, (2, 3))
    own_uav = problem == "minmax"
    return ProblemInput(problem, solver, state, tracker=_tracker(params, state.dim, own_uav),
                        evader=_evader(params, not own_uav))
