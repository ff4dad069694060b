"""Names a scenario file may use: models, controllers and behaviours.

A scenario names a component by ``type`` (or ``model``); its other keys are the
fields of the entry's parameter dataclass, validated by that dataclass. A
chapter adds its controller or behaviour with one line in the tables below (or
at run time, ``CONTROLLERS["mine"] = Entry(MyParams, build)``).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from chase.models import AgileTarget, AgileTargetParams, FixedWing, FixedWingParams, GroundTarget, GroundTargetParams
from chase.scenarios.evaders import ENTRIES as EVADER_ENTRIES
from chase.scenarios.evaders.intruder import Intruder, IntruderParams
from chase.scenarios.evaders.smart import SmartEvader, SmartEvaderParams
from chase.scenarios.evaders.swarm import (
    ROSTER_KEY,
    BreakawayMember,
    BreakawayParams,
    SwarmBehaviourParams,
    SwarmMember,
    SwarmRoster,
)
from chase.scenarios.pursuers.baselines import (
    ProportionalNavigation,
    ProportionalNavigationParams,
    PurePursuit,
    PurePursuitParams,
)
from chase.scenarios.pursuers.cooperative import CooperativePursuer, CooperativePursuerParams
from chase.scenarios.pursuers.horizon import (
    GradientPursuer,
    GradientPursuerParams,
    NMPCPursuer,
    NMPCPursuerParams,
    RandomShootingPursuer,
    RandomShootingPursuerParams,
)
from chase.scenarios.pursuers.minmax import MinMaxPursuer, MinMaxPursuerParams
from chase.scenarios.sim.agents import DoubleIntegratorAgent
from chase.scenarios.sim.behaviours import ConstantVelocity, ConstantVelocityParams
from chase.scenarios.sim.quadrotor_plant import QuadrotorAgent, QuadrotorTarget, QuadrotorTargetParams
from chase.solvers.adaptive import HeuristicAdaptive, HeuristicAdaptiveParams, PDAdaptive, PDAdaptiveParams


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


@dataclass(frozen=True)
class ModelEntry:
    """A vehicle model: its parameter dataclass, its class, the plant's state projection and the plant.

    ``agent(name, model, pos, vel, project)`` builds the simulated vehicle: the
    double integrator for every point-mass model, the rigid body for the quadrotor.
    """

    params: type
    build: Callable[[Any], Any]
    project: Callable[[Any], Callable[[np.ndarray], np.ndarray] | None] = lambda model: None
    agent: Callable[..., Any] = DoubleIntegratorAgent


def _tracker_band(ctx: BuildContext) -> tuple[float, float, float]:
    """The airframe's ``v_min, v_max, r_min`` (m/s, m): an adapter's initial values (1 m without a curvature limit)."""
    air = ctx.model.params
    return air.v_min, air.v_max, air.r_min if air.r_min is not None else 1.0


def _reset(behaviour: Any, ctx: BuildContext) -> Any:
    """Seed a behaviour that draws at reset (e.g. the sampling backend's interior samples)."""
    behaviour.reset(ctx.rng)
    return behaviour


def _roster(ctx: BuildContext) -> SwarmRoster:
    """The closed loop's swarm roster (who belongs to the swarm when), created by the first member."""
    return ctx.shared.setdefault(ROSTER_KEY, SwarmRoster())


UAV_MODELS: dict[str, ModelEntry] = {
    "fixed_wing": ModelEntry(FixedWingParams, FixedWing),
}

TARGET_MODELS: dict[str, ModelEntry] = {
    "ground": ModelEntry(GroundTargetParams, GroundTarget, lambda model: model.follow_terrain),
    "agile": ModelEntry(AgileTargetParams, AgileTarget),
    "quadrotor": ModelEntry(QuadrotorTargetParams, QuadrotorTarget, agent=QuadrotorAgent),
}

ADAPTERS: dict[str, Entry] = {
    "heuristic": Entry(HeuristicAdaptiveParams, lambda p, ctx: HeuristicAdaptive(p, *_tracker_band(ctx))),
    "pd": Entry(PDAdaptiveParams, lambda p, ctx: PDAdaptive(p, *_tracker_band(ctx))),
}
"""Table ``[uav.adaptive]``, thesis 5.6: what sets the tracker's bounds before each solve."""

BOUNDED_CONTROLLERS = frozenset({"minmax"})
"""Controllers whose ``solve`` takes an adapter's ``bounds`` (so may carry ``[uav.adaptive]``)."""

CONTROLLERS: dict[str, Entry] = {
    "pure_pursuit": Entry(PurePursuitParams, lambda p, ctx: PurePursuit(p, ctx.model, ctx.dt_ctrl)),
    "pn": Entry(ProportionalNavigationParams, lambda p, ctx: ProportionalNavigation(p, ctx.model, ctx.dt_ctrl)),
    "nmpc": Entry(NMPCPursuerParams, lambda p, ctx: NMPCPursuer(p, ctx.model)),
    "gradient": Entry(GradientPursuerParams, lambda p, ctx: GradientPursuer(p, ctx.model)),
    "random_shooting": Entry(RandomShootingPursuerParams, lambda p, ctx: RandomShootingPursuer(p, ctx.model, ctx.rng)),
    "minmax": Entry(MinMaxPursuerParams, lambda p, ctx: MinMaxPursuer(p, ctx.model, ctx.dt_ctrl)),
    "cooperative": Entry(CooperativePursuerParams,
                         lambda p, ctx: CooperativePursuer(p, ctx.model, ctx.index, ctx.shared.get("team"))),
}

BEHAVIOURS: dict[str, Entry] = {
    "constant_velocity": Entry(ConstantVelocityParams, lambda p, ctx: ConstantVelocity(p)),
    "intruder": Entry(IntruderParams, lambda p, ctx: Intruder(p)),
    **{name: Entry(*entry) for name, entry in EVADER_ENTRIES.items()},
    "smart_evader": Entry(SmartEvaderParams, lambda p, ctx: _reset(SmartEvader(p, ctx.model.params), ctx)),
    "swarm": Entry(SwarmBehaviourParams, lambda p, ctx: SwarmMember(p, _roster(ctx))),
    "breakaway": Entry(BreakawayParams, lambda p, ctx: BreakawayMember(p, _roster(ctx), ctx.index)),
}
