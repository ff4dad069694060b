"""Names a scenario file may use: models, controllers and behaviours.

A scenario names a component by ``type`` (or ``model``); its other keys are the
fields of the entry's parameter dataclass, validated by that dataclass. Each
table is a :class:`Registry`: the components chase ships, those added at run
time (``CONTROLLERS["mine"] = Entry(MyParams, build)``, or :func:`chase.register`)
and those that installed packages declare under the entry-point groups
``chase.controllers`` and ``chase.behaviours`` (an ``Entry``, or a
``(params, build)`` pair), loaded when a scenario first names them.

Reading a scenario imports only the parameter dataclasses: a component's own
module (CasADi, the solvers) is imported when the closed loop is built
(:func:`deferred`).
"""
from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator, Mapping, MutableMapping
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any

import numpy as np

from chase.models.params import AgileTargetParams, FixedWingParams, GroundTargetParams
from chase.scenarios.evaders import ENTRIES as EVADER_ENTRIES
from chase.scenarios.evaders.intruder import Intruder, IntruderParams
from chase.scenarios.evaders.params import SmartEvaderParams
from chase.scenarios.evaders.swarm import (
    ROSTER_KEY,
    BreakawayMember,
    BreakawayParams,
    SwarmBehaviourParams,
    SwarmMember,
    SwarmRoster,
)
from chase.scenarios.pursuers.params import (
    CooperativePursuerParams,
    GradientPursuerParams,
    MinMaxPursuerParams,
    NMPCPursuerParams,
    ProportionalNavigationParams,
    PurePursuitParams,
    RandomShootingPursuerParams,
)
from chase.scenarios.sim.agents import DoubleIntegratorAgent
from chase.scenarios.sim.behaviours import ConstantVelocity, ConstantVelocityParams
from chase.scenarios.sim.params import JSBSimUavParams, QuadrotorTargetParams
from chase.solvers.adaptive import HeuristicAdaptiveParams, PDAdaptiveParams


def deferred(path: str) -> Callable[..., Any]:
    """A callable standing for ``module:attribute``, imported at its first call and then called."""
    module, _, name = path.partition(":")
    target: list[Callable[..., Any]] = []

    def call(*args: Any, **kwargs: Any) -> Any:
        if not target:
            target.append(getattr(importlib.import_module(module), name))
        return target[0](*args, **kwargs)

    call.__qualname__ = call.__name__ = name
    call.__doc__ = f"``{path}``, imported at first use."
    return call


@dataclass(frozen=True)
class BuildContext:
    """What a factory may use besides its parameters.

    Attributes
    ----------
    index : int
        The agent's index in its team.
    model : object
        The agent's built model (e.g. :class:`chase.models.FixedWing`).
    dt_ctrl : float
        Control update interval, s.
    rng : numpy.random.Generator
        The component's own seeded stream.
    shared : dict
        One per closed loop, the same for every component: what cooperating
        components share, each under its own key (the team layer under
        ``"team"`` when the scenario has a ``[team]`` table, the swarm's roster).
    """

    index: int
    model: Any
    dt_ctrl: float
    rng: np.random.Generator
    shared: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Entry:
    """A controller or behaviour: its parameter dataclass and ``build(params, ctx)``."""

    params: type
    build: Callable[[Any, BuildContext], Any]


class Registry(MutableMapping[str, Any]):
    """One table of names (controllers, behaviours, ...): built-in entries, run-time additions, plugins.

    Parameters
    ----------
    kind : str
        What the names are, for messages (``"controller"``).
    group : str or None
        The entry-point group whose installed plugins the table offers; each is
        loaded the first time its name is looked up.
    entries : dict
        The built-in entries.
    """

    def __init__(self, kind: str, group: str | None, entries: dict[str, Any]) -> None:
        self.kind, self.group = kind, group
        self._entries = dict(entries)
        self._plugins: dict[str, metadata.EntryPoint] | None = None

    def _available(self) -> dict[str, metadata.EntryPoint]:
        if self._plugins is None:
            found = metadata.entry_points(group=self.group) if self.group else ()
            self._plugins = {ep.name: ep for ep in found}
        return self._plugins

    def __getitem__(self, name: str) -> Any:
        if name in self._entries:
            return self._entries[name]
        ep = self._available().get(name)
        if ep is None:
            raise KeyError(name)
        loaded = ep.load()
        entry = loaded if isinstance(loaded, (Entry, ModelEntry)) else Entry(*loaded)
        if not isinstance(entry.params, type) or not callable(entry.build):
            raise ValueError(f"{self.kind} {name!r}: plugin {ep.value} is not a (params dataclass, build) entry")
        self._entries[name] = entry
        return entry

    def __setitem__(self, name: str, entry: Any) -> None:
        self._entries[name] = entry

    def __delitem__(self, name: str) -> None:
        del self._entries[name]

    def __iter__(self) -> Iterator[str]:
        yield from self._entries
        yield from (n for n in self._available() if n not in self._entries)

    def __len__(self) -> int:
        return len(set(self._entries) | set(self._available()))

    def __contains__(self, name: object) -> bool:
        return name in self._entries or name in self._available()


@dataclass(frozen=True)
class ModelEntry:
    """A vehicle model: its parameter dataclass, its class, the plant's state projection and the plant.

    ``agent(name, model, pos, vel, project)`` builds the simulated vehicle: the
    double integrator for every point-mass model, the rigid body for the quadrotor.
    ``defaults(table)`` gives parameter values that depend on the agent's own table (a JSBSim
    aircraft's limits, :func:`chase.scenarios.sim.airframe.planner_defaults`); the table's keys win.
    """

    params: type
    build: Callable[[Any], Any]
    project: Callable[[Any], Callable[[np.ndarray], np.ndarray] | None] = lambda model: None
    agent: Callable[..., Any] = DoubleIntegratorAgent
    defaults: Callable[[Mapping[str, Any]], dict[str, Any]] = lambda table: {}


def _tracker_band(ctx: BuildContext) -> tuple[float, float, float]:
    """The airframe's ``v_min, v_max, r_min`` (m/s, m): an adapter's initial values (1 m without a curvature limit)."""
    air = ctx.model.params
    return air.v_min, air.v_max, air.r_min if air.r_min is not None else 1.0


def _reset(behaviour: Any, ctx: BuildContext) -> Any:
    """Seed a behaviour that draws at reset (e.g. the sampling backend's interior samples)."""
    behaviour.reset(ctx.rng)
    return behaviour


def _roster(ctx: BuildContext) -> Any:
    """The closed loop's swarm roster (who belongs to the swarm when), created by the first member."""
    return ctx.shared.setdefault(ROSTER_KEY, SwarmRoster())


_PURSUERS, _EVADERS, _SIM = "chase.scenarios.pursuers", "chase.scenarios.evaders", "chase.scenarios.sim"
_HORIZON = f"{_PURSUERS}.horizon"

UAV_MODELS = Registry("UAV model", None, {
    "fixed_wing": ModelEntry(FixedWingParams, deferred("chase.models.fixed_wing:FixedWing")),
    # The planners predict with the point mass of the table; the aircraft flies their commands.
    "jsbsim": ModelEntry(JSBSimUavParams, deferred("chase.models.fixed_wing:FixedWing"),
                         agent=deferred(f"{_SIM}.jsbsim_plant:JSBSimAgent"),
                         defaults=deferred(f"{_SIM}.airframe:planner_defaults")),
})

TARGET_MODELS = Registry("target model", None, {
    "ground": ModelEntry(GroundTargetParams, deferred("chase.models.ground_target:GroundTarget"),
                         lambda model: model.follow_terrain),
    "agile": ModelEntry(AgileTargetParams, deferred("chase.models.agile_target:AgileTarget")),
    "quadrotor": ModelEntry(QuadrotorTargetParams, deferred(f"{_SIM}.quadrotor_plant:QuadrotorTarget"),
                            agent=deferred(f"{_SIM}.quadrotor_plant:QuadrotorAgent")),
})

ADAPTERS = Registry("adaptive layer", None, {
    "heuristic": Entry(HeuristicAdaptiveParams,
                       lambda p, ctx: deferred("chase.solvers.adaptive:HeuristicAdaptive")(p, *_tracker_band(ctx))),
    "pd": Entry(PDAdaptiveParams, lambda p, ctx: deferred("chase.solvers.adaptive:PDAdaptive")(p, *_tracker_band(ctx))),
})
"""Table ``[uav.adaptive]``, thesis 5.6: what sets the tracker's bounds before each solve."""

BOUNDED_CONTROLLERS = frozenset({"minmax"})
"""Controllers whose ``solve`` takes an adapter's ``bounds`` (so may carry ``[uav.adaptive]``)."""

CONTROLLERS = Registry("controller", "chase.controllers", {
    "pure_pursuit": Entry(PurePursuitParams,
                          lambda p, ctx: deferred(f"{_PURSUERS}.baselines:PurePursuit")(p, ctx.model, ctx.dt_ctrl)),
    "pn": Entry(ProportionalNavigationParams,
                lambda p, ctx: deferred(f"{_PURSUERS}.baselines:ProportionalNavigation")(p, ctx.model, ctx.dt_ctrl)),
    "nmpc": Entry(NMPCPursuerParams, lambda p, ctx: deferred(f"{_HORIZON}:NMPCPursuer")(p, ctx.model)),
    "gradient": Entry(GradientPursuerParams, lambda p, ctx: deferred(f"{_HORIZON}:GradientPursuer")(p, ctx.model)),
    "random_shooting": Entry(RandomShootingPursuerParams,
                             lambda p, ctx: deferred(f"{_HORIZON}:RandomShootingPursuer")(p, ctx.model, ctx.rng)),
    "minmax": Entry(MinMaxPursuerParams,
                    lambda p, ctx: deferred(f"{_PURSUERS}.minmax:MinMaxPursuer")(p, ctx.model, ctx.dt_ctrl)),
    "cooperative": Entry(CooperativePursuerParams,
                         lambda p, ctx: deferred(f"{_PURSUERS}.cooperative:CooperativePursuer")(
                             p, ctx.model, ctx.index, ctx.shared.get("team"))),
})

BEHAVIOURS = Registry("behaviour", "chase.behaviours", {
    "constant_velocity": Entry(ConstantVelocityParams, lambda p, ctx: ConstantVelocity(p)),
    "intruder": Entry(IntruderParams, lambda p, ctx: Intruder(p)),
    **{name: Entry(*entry) for name, entry in EVADER_ENTRIES.items()},
    "smart_evader": Entry(SmartEvaderParams,
                          lambda p, ctx: _reset(deferred(f"{_EVADERS}.smart:SmartEvader")(p, ctx.model.params), ctx)),
    "swarm": Entry(SwarmBehaviourParams, lambda p, ctx: SwarmMember(p, _roster(ctx))),
    "breakaway": Entry(BreakawayParams, lambda p, ctx: BreakawayMember(p, _roster(ctx), ctx.index)),
})
