"""Symbolic CasADi models of the pursuers and targets (SPEC section 2).

Every model is a set of named ``casadi.Function`` objects built once from a
frozen, validated parameter dataclass; see ``models/README.md``.
"""
from chase.models.agile_target import AgileTarget, AgileTargetParams
from chase.models.constraint import Constraint
from chase.models.discretise import double_integrator, euler, euler_matrices, rk4, zoh, zoh_matrices
from chase.models.fixed_wing import FixedWing, FixedWingParams
from chase.models.ground_target import GroundTarget, GroundTargetParams
from chase.models.min_snap import Trajectory, allocate_durations, circle, diamond, helix, line, min_snap, rectangle
from chase.models.projectile import (
    EngagementResult,
    ProjectileParams,
    launch,
    pn_guidance,
    projectile_step,
    simulate_engagement,
)
from chase.models.quadrotor import Quadrotor, QuadrotorParams, allocation_matrix, euler_rates, rotation_matrix
from chase.models.quadrotor_control import CascadeGains, QuadrotorController, desired_attitude
from chase.models.terrain import Hill, Terrain, smooth_hills
from chase.models.wind import GustParams, coloured_noise, gust_velocity

__all__ = [
    "AgileTarget",
    "AgileTargetParams",
    "CascadeGains",
    "Constraint",
    "EngagementResult",
    "FixedWing",
    "FixedWingParams",
    "GroundTarget",
    "GroundTargetParams",
    "GustParams",
    "Hill",
    "ProjectileParams",
    "Quadrotor",
    "QuadrotorController",
    "QuadrotorParams",
    "Terrain",
    "Trajectory",
    "allocate_durations",
    "allocation_matrix",
    "circle",
    "coloured_noise",
    "desired_attitude",
    "diamond",
    "double_integrator",
    "euler",
    "euler_matrices",
    "euler_rates",
    "gust_velocity",
    "helix",
    "launch",
    "line",
    "min_snap",
    "pn_guidance",
    "projectile_step",
    "rectangle",
    "rk4",
    "rotation_matrix",
    "simulate_engagement",
    "smooth_hills",
    "zoh",
    "zoh_matrices",
]
