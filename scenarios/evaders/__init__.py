"""Evader behaviours: rules that output a desired acceleration (SPEC 2.4, 3.4; thesis 3.5, 5.4, 5.8).

Every behaviour keeps the :class:`~scenarios.evaders.base.Behaviour`
contract, ``reset(rng)`` then ``behaviour(t, own_pos, own_vel, pursuers_pos,
pursuers_vel) -> (3,)``, and can be built by name from a scenario's options
with :func:`build_behaviour`.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Any

from .base import Behaviour, limit_speed, nearest
from .heuristic import PHASES, HeuristicEvasion, HeuristicEvasionParams
from .path import SHAPES, PathFollowing, PathGains, PathParams, predefined_path
from .velocity_hold import ClimbParams, ConstantVelocityParams, VelocityHold
from .zigzag import ZigZag, ZigZagParams
from .zmanoeuvre import HoverChain, ZManoeuvreParams, z_manoeuvre

BEHAVIOURS: Mapping[str, tuple[type, Callable[[Any], Behaviour]]] = MappingProxyType({
    "heuristic_evasion": (HeuristicEvasionParams, HeuristicEvasion),
    "constant_velocity": (ConstantVelocityParams, VelocityHold),
    "climb": (ClimbParams, VelocityHold),
    "predefined_path": (PathParams, predefined_path),
    "z_manoeuvre": (ZManoeuvreParams, z_manoeuvre),
    "zigzag": (ZigZagParams, ZigZag),
})
"""Behaviour name -> (parameter dataclass, factory taking an instance of it)."""


def build_behaviour(name: str, options: Mapping[str, Any] | None = None) -> Behaviour:
    """The behaviour ``name`` of :data:`BEHAVIOURS` with its parameters set from ``options``.

    Raises
    ------
    ValueError
        One line naming the unknown behaviour, the unknown option, or the
        out-of-range field.
    """
    if name not in BEHAVIOURS:
        raise ValueError(f"behaviour: must be one of {sorted(BEHAVIOURS)}, got {name!r}")
    params_cls, factory = BEHAVIOURS[name]
    options = dict(options or {})
    allowed = {f.name for f in dataclasses.fields(params_cls)}
    for key in options:
        if key not in allowed:
            raise ValueError(f"{name}.{key}: unknown option; allowed {sorted(allowed)}")
    return factory(params_cls(**options))


__all__ = [
    "BEHAVIOURS",
    "PHASES",
    "SHAPES",
    "Behaviour",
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
    "build_behaviour",
    "limit_speed",
    "nearest",
    "predefined_path",
    "z_manoeuvre",
]
