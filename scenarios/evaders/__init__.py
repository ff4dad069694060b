"""Evader behaviours: rules that output a desired acceleration (thesis 3.5, 5.4, 5.8).

Every behaviour is a :class:`~chase.scenarios.evaders.base.BehaviourBase`:
``reset(rng)``, then ``behaviour(t, own_pos, own_vel, pursuers_pos,
pursuers_vel) -> (3,)`` or, on the engine's observation, ``command(obs)``.
:data:`ENTRIES` lists them for :data:`chase.scenarios.config.registry.BEHAVIOURS`.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Any

from chase.scenarios.evaders.base import BehaviourBase, limit_speed, nearest
from chase.scenarios.evaders.heuristic import PHASES, HeuristicEvasion, HeuristicEvasionParams
from chase.scenarios.evaders.path import SHAPES, PathFollowing, PathGains, PathParams, predefined_path
from chase.scenarios.evaders.velocity_hold import ClimbParams, ConstantVelocityParams, VelocityHold
from chase.scenarios.evaders.zigzag import ZigZag, ZigZagParams
from chase.scenarios.evaders.zmanoeuvre import HoverChain, ZManoeuvreParams, z_manoeuvre


def _seeded(factory: Callable[[Any], BehaviourBase]) -> Callable[[Any, Any], BehaviourBase]:
    """``build(params, ctx)`` of the registry: construct, then reset with the context's own stream."""
    def build(params: Any, ctx: Any) -> BehaviourBase:
        behaviour = factory(params)
        behaviour.reset(ctx.rng)
        return behaviour
    return build


ENTRIES: Mapping[str, tuple[type, Callable[[Any, Any], BehaviourBase]]] = MappingProxyType({
    "heuristic_evasion": (HeuristicEvasionParams, _seeded(HeuristicEvasion)),
    "velocity_hold": (ConstantVelocityParams, _seeded(VelocityHold)),
    "climb": (ClimbParams, _seeded(VelocityHold)),
    "predefined_path": (PathParams, _seeded(predefined_path)),
    "z_manoeuvre": (ZManoeuvreParams, _seeded(z_manoeuvre)),
    "zigzag": (ZigZagParams, _seeded(ZigZag)),
})
"""Behaviour type -> (parameter dataclass, ``build(params, ctx)``); ``ctx`` needs only ``rng``."""

__all__ = [
    "ENTRIES",
    "PHASES",
    "SHAPES",
    "BehaviourBase",
    "ClimbParams",
    "ConstantVelocityParams",
    "HeuristicEvasion",
    "HeuristicEvasionParams",
    "HoverChain",
    "PathFollowing",
    "PathGains",
    "PathParams",
    "VelocityHold",
    "ZManoeuvreParams",
    "ZigZag",
    "ZigZagParams",
    "limit_speed",
    "nearest",
    "predefined_path",
    "z_manoeuvre",
]
