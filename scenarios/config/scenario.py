"""Scenario files: TOML loaded into validated frozen dataclasses, and written back.

A scenario file (``scenarios/data/NAME.toml``; format in ``scenarios/README.md``)
holds the run settings, ``[arena]``, ``[sensing]``, ``[events]``,
``[metrics]``, and the agents: ``[uav]`` / ``[[uav]]`` and ``[target]`` /
``[[target]]``, each with its model's parameters inline, a ``controller`` or
``behaviour`` table chosen by ``type`` from :mod:`chase.scenarios.config.registry`, and for
UAVs a ``driver`` table (CPU-time cap, reference solver) and the optional
chapter 5 layers ``[uav.safety]`` and ``[uav.adaptive]``; an optional
``[wind]`` gust; an optional chapter 6 ``[team]`` table
(:mod:`chase.scenarios.team.spec`); an optional ``[campaign]`` table, validated here and used by
``chase mc`` only. Every error is a ``ValueError`` whose one line names the
key path.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import tomllib

from chase.models import _validate as val
from chase.models.params import GustParams
from chase.scenarios.config import registry
from chase.scenarios.config.campaign import CampaignSpec
from chase.scenarios.config.claims import Claim, split_claims, split_twin
from chase.scenarios.config.overrides import apply_overrides
from chase.scenarios.config.schema import build, join, unparse
from chase.scenarios.mission.params import MissionParams
from chase.scenarios.sim.events import Arena, EventParams
from chase.scenarios.sim.sensing import SensingParams
from chase.scenarios.team.spec import TeamSpec, check_team
from chase.solvers.safety.layer import SafetyParams

AGENT_LISTS = ("uav", "target")
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
"""A scenario's ``name``: the default output folder ``out/NAME``, so no path separator, no leading dot."""


@dataclass(frozen=True)
class MetricParams:
    """Parameters of the metrics (table ``[metrics]``)."""

    track_range: tuple[float, float] = (0.0, 100.0)  # m, distance band that counts as tracking
    fov_half_angle: float = 1.2217  # rad, half-angle of the nadir camera cone (rho_lim = 70 deg, 6.4.2)

    def __post_init__(self) -> None:
        lo, hi = val.interval("track_range", self.track_range)
        if lo < 0:
            raise ValueError(f"track_range: must satisfy 0 <= lo, got [{lo:g}, {hi:g}]")
        object.__setattr__(self, "track_range", (lo, hi))
        val.in_range("fov_half_angle", self.fov_half_angle, 0.0, math.pi / 2, open_lo=True)


@dataclass(frozen=True)
class ComponentSpec:
    """A controller or behaviour: its registry ``type`` and its validated parameters."""

    type: str
    params: Any


@dataclass(frozen=True)
class DriverSpec:
    """The receding-horizon driver of one UAV (table ``[uav.driver]``)."""

    cpu_time_cap: float | None = None  # s per solve; None: no cap
    reference: str = "none"  # a controller type (default parameters) used as the reference fallback
    hold_vertical_gain: float = 0.5  # 1/s, levelling gain of the safe hold

    def __post_init__(self) -> None:
        if self.cpu_time_cap is not None:
            val.positive("cpu_time_cap", self.cpu_time_cap)
        val.positive("hold_vertical_gain", self.hold_vertical_gain)
        if self.reference != "none":
            entry = registry.CONTROLLERS.get(self.reference)
            if entry is None:
                known = ", ".join(["none", *sorted(registry.CONTROLLERS)])
                raise ValueError(f"reference: unknown controller {self.reference!r} (known: {known})")
            try:
                entry.params()
            except TypeError:
                raise ValueError(f"reference: controller {self.reference!r} has required parameters") from None


@dataclass(frozen=True)
class UavSpec:
    """One pursuer: start state, fixed-wing parameters, controller and driver."""

    name: str
    pos: tuple[float, float, float]  # m
    vel: tuple[float, float, float]  # m/s
    params: Any  # the model's parameter dataclass, e.g. FixedWingParams
    controller: ComponentSpec
    driver: DriverSpec = DriverSpec()
    model: str = "fixed_wing"
    safety: SafetyParams | None = None  # [uav.safety]: collision-avoidance layer (thesis 5.5); absent: none
    adaptive: ComponentSpec | None = None  # [uav.adaptive]: type "heuristic" | "pd" (thesis 5.6); absent: none

    def __post_init__(self) -> None:
        check_start = getattr(self.params, "check_start", None)  # a plant that starts trimmed (JSBSim)
        if check_start is not None:
            check_start(self.pos, self.vel)
        if self.adaptive is not None and self.controller.type not in registry.BOUNDED_CONTROLLERS:
            known = ", ".join(sorted(registry.BOUNDED_CONTROLLERS))
            raise ValueError(f"adaptive: needs a controller that takes bounds ({known}), "
                             f"got {self.controller.type!r}")


@dataclass(frozen=True)
class TargetSpec:
    """One target: start state, model parameters and behaviour."""

    name: str
    pos: tuple[float, float, float]  # m
    vel: tuple[float, float, float]  # m/s
    params: Any  # GroundTargetParams, AgileTargetParams, ...
    behaviour: ComponentSpec
    model: str = "ground"


@dataclass(frozen=True)
class Scenario:
    """A complete, validated experiment."""

    name: str
    description: str
    duration: float  # s
    dt_ctrl: float  # s, control update interval
    dt_sim: float  # s, plant step; dt_ctrl is an integer multiple of it
    uav: tuple[UavSpec, ...]
    target: tuple[TargetSpec, ...] = ()
    seed: int = 0
    quick_duration: float = 20.0  # s, the duration cap of --quick
    max_steps: int = 2_000_000  # plant steps x agents a run may take (its log grows with it); raise it to go past
    arena: Arena = Arena()
    sensing: SensingParams = SensingParams()
    events: EventParams = EventParams()
    metrics: MetricParams = MetricParams()
    mission: MissionParams | None = None  # chapter 7: target selection and neutralisation by the mission
    wind: GustParams | None = None  # chapter 5: a gust added to every UAV's ground velocity (5.7.3)
    team: TeamSpec | None = None  # chapter 6: cameras, safety filter, cluster altitude, task assignment

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not NAME.fullmatch(self.name):
            raise ValueError(f"name: must be 1-64 letters, digits, '.', '_' or '-', starting with a letter or digit "
                             f"(it names the output folder), got {self.name!r}")
        val.positive("duration", self.duration)
        dt_sim = val.positive("dt_sim", self.dt_sim)
        dt_ctrl = val.positive("dt_ctrl", self.dt_ctrl)
        ratio = dt_ctrl / dt_sim
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ValueError(f"dt_ctrl: must be an integer multiple of dt_sim ({dt_sim:g}), got {dt_ctrl:g}")
        if self.duration < dt_ctrl:
            raise ValueError(f"duration: must be >= dt_ctrl ({dt_ctrl:g}), got {self.duration:g}")
        if self.seed < 0:
            raise ValueError(f"seed: must be >= 0, got {self.seed}")
        val.positive("quick_duration", self.quick_duration)
        if self.max_steps < 1:
            raise ValueError(f"max_steps: must be >= 1, got {self.max_steps}")
        if not self.uav:
            raise ValueError("uav: at least one UAV is required")
        names = [a.name for a in self.uav] + [a.name for a in self.target]
        duplicate = next((n for n in names if names.count(n) > 1), None)
        if duplicate is not None:
            raise ValueError(f"name: agent names must be unique, {duplicate!r} is repeated")
        if self.mission is not None:
            if len(self.uav) != 1:
                raise ValueError(f"mission: needs exactly one UAV, got {len(self.uav)}")
            if not self.target:
                raise ValueError("mission: needs at least one target")
            for key in ("capture_radius", "engage_radius"):
                if getattr(self.events, key) is not None:
                    raise ValueError(f"events.{key}: leave it unset with a [mission] (the mission neutralises)")
        if self.wind is not None and any(u.model == "jsbsim" for u in self.uav):
            raise ValueError("wind: not flown by a JSBSim UAV yet (the gust would have to become JSBSim's own "
                             "wind); remove [wind] or use model = \"fixed_wing\"")
        check_team(self)


def _component(table_name: str, entries: Mapping[str, registry.Entry]) -> Callable[[Any, str], ComponentSpec]:
    def parse(table: Any, path: str) -> ComponentSpec:
        if not isinstance(table, dict):
            raise ValueError(f"{path}: must be a table with a 'type' key")
        kind = table.get("type")
        if kind is None:
            raise ValueError(f"{join(path, 'type')}: required key missing (known: {', '.join(sorted(entries))})")
        if not isinstance(kind, str) or kind not in entries:  # a list or table is not hashable
            known = ", ".join(sorted(entries))
            raise ValueError(f"{join(path, 'type')}: unknown {table_name} {kind!r} (known: {known})")
        params = build(entries[kind].params, {k: v for k, v in table.items() if k != "type"}, path, ignore={"type"})
        return ComponentSpec(kind, params)
    return parse


def _agent(kind: str, table: Any, path: str, index: int) -> Any:
    cls, models, component, entries, default_model = _KINDS[kind]
    if not isinstance(table, dict):
        raise ValueError(f"{path}: must be a table")
    own = {f.name for f in dataclasses.fields(cls)} - {"params"}
    custom = {component: _component(component, entries),
              **{name: _component(name, table) for name, table in _LAYERS.get(kind, {}).items()}}
    model = table.get("model", default_model)
    if not isinstance(model, str) or model not in models:
        raise ValueError(f"{join(path, 'model')}: unknown model {model!r} (known: {', '.join(sorted(models))})")
    given = {k: v for k, v in table.items() if k not in own}
    try:
        derived = models[model].defaults(table)
    except ValueError as exc:
        raise ValueError(f"{path}.{exc}") from None
    params = build(models[model].params, {**derived, **given}, path, ignore=own)
    mine = {"name": f"{kind}{index}", **{k: v for k, v in table.items() if k in own}}
    spec = build(cls, mine, path, custom=custom, extra={"params": params})
    if model == "ground" and spec.params.terrain is None and spec.vel[2] != 0:
        raise ValueError(f"{join(path, 'vel')}: a ground target on flat ground needs vz = 0, got {spec.vel[2]:g}")
    return spec


# Per agent key: spec class, models, component key, component registry, default model.
_KINDS: dict[str, tuple[type, registry.Registry, str, registry.Registry, str]] = {
    "uav": (UavSpec, registry.UAV_MODELS, "controller", registry.CONTROLLERS, "fixed_wing"),
    "target": (TargetSpec, registry.TARGET_MODELS, "behaviour", registry.BEHAVIOURS, "ground"),
}
# Per agent key: its optional components chosen by type, and their registries.
_LAYERS: dict[str, dict[str, registry.Registry]] = {"uav": {"adaptive": registry.ADAPTERS}}


def _agents(kind: str, value: Any, single: bool) -> tuple[Any, ...]:
    items = value if isinstance(value, list) else [value]
    return tuple(_agent(kind, item, kind if single else join(kind, i), i) for i, item in enumerate(items))


def parse_scenario(table: dict[str, Any], singles: frozenset[str] = frozenset()) -> Scenario:
    """Validate a parsed scenario table.

    ``singles`` names the agent keys written as one table (``[uav]``) rather
    than an array (``[[uav]]``); their messages say ``uav.r_min``, not ``uav[0].r_min``.
    """
    custom = {kind: (lambda value, path, kind=kind: _agents(kind, value, kind in singles)) for kind in AGENT_LISTS}
    scenario = build(Scenario, table, "", custom=custom)
    for kind in AGENT_LISTS:
        for i, spec in enumerate(getattr(scenario, kind)):
            where = kind if kind in singles else join(kind, i)
            if not scenario.arena.contains(spec.pos):
                raise ValueError(f"{where}.pos: {list(spec.pos)} lies outside the arena "
                                 f"{list(scenario.arena.lo)} .. {list(scenario.arena.hi)}")
            _check_start_speed(spec, where)
    return scenario


# The speed limit of each model, and whether it bounds the horizontal speed (a ground vehicle) or the speed.
_SPEED_LIMITS = (("v_max", False), ("v_gmax", True))
START_SPEED_FACTOR = 2.0
"""A start may exceed its agent's top speed up to this factor: the plant saturates it into the band in its first
step, and the campaigns' Gaussian starts need it (ch5's reach 1.07 v_max); a start beyond it is a typo."""


def _check_start_speed(spec: UavSpec | TargetSpec, where: str) -> None:
    """A start no faster than :data:`START_SPEED_FACTOR` times the agent's own limit (slower than a UAV's stall band
    is allowed: the chapter 7 campaigns draw starts below it)."""
    for key, horizontal in _SPEED_LIMITS:
        limit = getattr(spec.params, key, None)
        if limit is None:
            continue
        speed = math.hypot(*(spec.vel[:2] if horizontal else spec.vel))
        if speed > START_SPEED_FACTOR * limit:
            raise ValueError(f"{where}.vel: {'horizontal ' if horizontal else ''}speed {speed:.6g} m/s exceeds "
                             f"{START_SPEED_FACTOR:g} {key} = {START_SPEED_FACTOR * limit:g} m/s")


def data_dir() -> Path:
    """The folder of the bundled scenario files."""
    return Path(str(resources.files("chase.scenarios") / "data"))


def scenario_names() -> list[tuple[str, str]]:
    """``(name, description)`` of every bundled scenario, sorted by name."""
    out = []
    for path in sorted(data_dir().glob("*.toml")):
        try:
            with path.open("rb") as fh:
                description = str(tomllib.load(fh).get("description", ""))
        except (OSError, tomllib.TOMLDecodeError) as exc:
            description = f"(unreadable: {exc})"
        out.append((path.stem, description.strip().splitlines()[0] if description.strip() else ""))
    return out


def resolve_path(source: str | Path) -> Path:
    """A bundled scenario's file from its name, or ``source`` itself when it is a path."""
    text = str(source)
    if text.endswith(".toml") or "/" in text or "\\" in text:
        return Path(text)
    path = data_dir() / f"{text}.toml"
    if not path.is_file():
        raise ValueError(f"unknown scenario {text!r} (`chase list` shows the scenarios; a file needs .toml)")
    return path


MAX_FILE_BYTES = 4 * 2**20
"""The largest scenario file read (the bundled ones are under 20 kB)."""


def read_table(path: Path) -> dict[str, Any]:
    """The parsed TOML of a scenario file: a regular file of at most :data:`MAX_FILE_BYTES`, read no further.

    Raises
    ------
    ValueError
        Not a regular file, too large, or not valid TOML (one line naming the path).
    OSError
        The file cannot be read.
    """
    if path.exists() and not path.is_file():
        raise ValueError(f"{path}: not a regular file")
    with path.open("rb") as fh:
        data = fh.read(MAX_FILE_BYTES + 1)
    if len(data) > MAX_FILE_BYTES:
        raise ValueError(f"{path}: larger than {MAX_FILE_BYTES // 2**20} MB; a scenario file is a few kB")
    try:
        return tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ValueError(f"{path}: arrays or tables nested too deeply") from None


def check_work(scenario: Scenario) -> None:
    """Refuse a run longer than its ``max_steps`` before anything is allocated (one line, with the estimate).

    The work counts every agent's integration steps: a plant step, or the ``ceil(dt_sim / inner_dt)``
    inner steps a quadrotor target flies in it (``fdm_dt`` for a JSBSim UAV; a tiny one multiplies the run's cost).
    """
    steps = scenario.duration / scenario.dt_sim  # a float: a hostile ratio may not fit an integer
    agents = [(join("uav", i), s) for i, s in enumerate(scenario.uav)] + \
        [(join("target", j), s) for j, s in enumerate(scenario.target)]
    inner = [(where, key, getattr(s.params, key)) for where, s in agents
             for key in ("inner_dt", "fdm_dt") if hasattr(s.params, key)]
    per_step = len(agents) + sum(max(1.0, math.ceil(scenario.dt_sim / dt - 1e-9)) - 1.0 for _, _, dt in inner)
    if steps * per_step <= scenario.max_steps:
        return
    worst = min(inner, key=lambda item: item[2], default=None)
    ratio = scenario.dt_sim / worst[2] if worst is not None else 1.0
    if worst is not None and ratio > 1.0 and steps * ratio > scenario.max_steps:
        where, key, dt = worst
        raise ValueError(f"{where}.{key}: {dt:g} s is {ratio:.3g} "
                         f"inner steps per plant step of {scenario.dt_sim:g} s ({steps * per_step:.3g} agent-steps "
                         f"in all), over max_steps = {scenario.max_steps:.3g}; lengthen {key} or raise max_steps "
                         f"(--set max_steps=N)")
    raise ValueError(f"duration: {scenario.duration:g} s at dt_sim = {scenario.dt_sim:g} s is {steps:.3g} plant "
                     f"steps for {len(agents)} agents ({steps * per_step:.3g} "
                     f"agent-steps), over max_steps = {scenario.max_steps:.3g}; shorten the run or raise max_steps "
                     f"(--set max_steps=N)")


def load_scenario(source: str | Path, overrides: list[str] | tuple[str, ...] = (), *, seed: int | None = None,
                  quick: bool = False) -> Scenario:
    """Load, override and validate a scenario.

    Parameters
    ----------
    source : str or Path
        A bundled scenario name (``demo-pursuit``) or a path to a ``.toml`` file.
    overrides : sequence of str
        ``dotted.key=value`` items (see :mod:`chase.scenarios.config.overrides`), applied in order.
    seed : int, optional
        Replaces the file's ``seed``.
    quick : bool
        Cap ``duration`` at ``quick_duration`` (for tests and smoke runs).

    Raises
    ------
    ValueError
        A bad name, file content or value; the message is one line.
    OSError
        The file cannot be read.
    """
    return scenario_from_table(read_table(resolve_path(source)), overrides, seed=seed, quick=quick)


def scenario_from_table(table: dict[str, Any], overrides: list[str] | tuple[str, ...] = (), *,
                        seed: int | None = None, quick: bool = False) -> Scenario:
    """:func:`load_scenario` for an already parsed TOML table (not modified)."""
    table = copy.deepcopy(table)
    campaign = table.pop("campaign", None)  # the Monte Carlo table and the thesis' claims are not part of
    if campaign is not None:  # one run, but a broken one is an error of the file for `chase run` too
        CampaignSpec.from_table(campaign)
    split_claims(table)
    twin = split_twin(table)
    if twin and twin not in {n for n, _ in scenario_names()}:
        raise ValueError(f"twin_of: {twin!r} is not a bundled scenario (chase list)")
    apply_overrides(table, list(overrides))
    if seed is not None:
        table["seed"] = seed
    singles = frozenset(k for k in AGENT_LISTS if isinstance(table.get(k), dict))
    scenario = parse_scenario(table, singles)
    if quick and scenario.duration > scenario.quick_duration:
        scenario = dataclasses.replace(scenario, duration=max(scenario.quick_duration, scenario.dt_ctrl))
    check_work(scenario)
    return scenario


def load_claims(source: str | Path) -> tuple[Claim, ...]:
    """The validated ``[[claim]]`` tables of a scenario (:mod:`chase.scenarios.config.claims`)."""
    return split_claims(read_table(resolve_path(source)))


def scenario_table(scenario: Scenario) -> dict[str, Any]:
    """The resolved scenario as a TOML table (every default explicit), loadable again."""
    out = unparse(scenario, skip=AGENT_LISTS)
    for kind, component in (("uav", "controller"), ("target", "behaviour")):
        rows = []
        layers = tuple(_LAYERS.get(kind, {}))
        for spec in getattr(scenario, kind):
            row = unparse(spec, skip=("params", component, *layers))
            row.update(unparse(spec.params))
            for name in (component, *layers):
                part = getattr(spec, name)
                if part is not None:
                    row[name] = {"type": part.type, **unparse(part.params)}
            rows.append(row)
        if rows:
            out[kind] = rows
    return out
