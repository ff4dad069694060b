"""Symbolic CasADi models of the pursuers and targets (``docs/models.md``, "Vehicles").

Every model is a set of named ``casadi.Function`` objects built once from a
frozen, validated parameter dataclass; see ``models/README.md``.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from chase._lazy import lazy_attributes

_EXPORTS = {
    "AccelerationGuidance": "chase.models.fixed_wing_autopilot",
    "AgileTarget": "chase.models.agile_target",
    "AgileTargetParams": "chase.models.params",
    "allocate_durations": "chase.models.min_snap",
    "allocation_matrix": "chase.models.quadrotor",
    "AutopilotGains": "chase.models.params",
    "CascadeGains": "chase.models.params",
    "circle": "chase.models.min_snap",
    "coloured_noise": "chase.models.wind",
    "Constraint": "chase.models.constraint",
    "desired_attitude": "chase.models.quadrotor_control",
    "diamond": "chase.models.min_snap",
    "double_integrator": "chase.models.discretise",
    "EngagementResult": "chase.models.projectile",
    "euler": "chase.models.discretise",
    "euler_matrices": "chase.models.discretise",
    "euler_rates": "chase.models.quadrotor",
    "FixedWing": "chase.models.fixed_wing",
    "FixedWingAutopilot": "chase.models.fixed_wing_autopilot",
    "FixedWingParams": "chase.models.params",
    "GroundTarget": "chase.models.ground_target",
    "GroundTargetParams": "chase.models.params",
    "gust_velocity": "chase.models.wind",
    "GustParams": "chase.models.params",
    "helix": "chase.models.min_snap",
    "Hill": "chase.models.params",
    "launch": "chase.models.projectile",
    "line": "chase.models.min_snap",
    "min_snap": "chase.models.min_snap",
    "pn_guidance": "chase.models.projectile",
    "projectile_step": "chase.models.projectile",
    "ProjectileParams": "chase.models.params",
    "Quadrotor": "chase.models.quadrotor",
    "QuadrotorController": "chase.models.quadrotor_control",
    "QuadrotorParams": "chase.models.params",
    "rectangle": "chase.models.min_snap",
    "rk4": "chase.models.discretise",
    "rotation_matrix": "chase.models.quadrotor",
    "simulate_engagement": "chase.models.projectile",
    "smooth_hills": "chase.models.terrain",
    "Terrain": "chase.models.params",
    "terrain_function": "chase.models.terrain",
    "Trajectory": "chase.models.min_snap",
    "zoh": "chase.models.discretise",
    "zoh_matrices": "chase.models.discretise",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_attributes(globals(), _EXPORTS)

if TYPE_CHECKING:
    from chase.models.agile_target import AgileTarget
    from chase.models.constraint import Constraint
    from chase.models.discretise import double_integrator, euler, euler_matrices, rk4, zoh, zoh_matrices
    from chase.models.fixed_wing import FixedWing
    from chase.models.fixed_wing_autopilot import AccelerationGuidance, FixedWingAutopilot
    from chase.models.ground_target import GroundTarget
    from chase.models.min_snap import Trajectory, allocate_durations, circle, diamond, helix, line, min_snap, rectangle
    from chase.models.params import (
        AgileTargetParams,
        AutopilotGains,
        CascadeGains,
        FixedWingParams,
        GroundTargetParams,
        GustParams,
        Hill,
        ProjectileParams,
        QuadrotorParams,
        Terrain,
    )
    from chase.models.projectile import EngagementResult, launch, pn_guidance, projectile_step, simulate_engagement
    from chase.models.quadrotor import Quadrotor, allocation_matrix, euler_rates, rotation_matrix
    from chase.models.quadrotor_control import QuadrotorController, desired_attitude
    from chase.models.terrain import smooth_hills, terrain_function
    from chase.models.wind import coloured_noise, gust_velocity
