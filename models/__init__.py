"""Symbolic CasADi models of the pursuers and targets (SPEC section 2).

Every model is a set of named ``casadi.Function`` objects built once from a
frozen, validated parameter dataclass; see ``models/README.md``.
"""
from .agile_target import AgileTarget, AgileTargetParams
from .constraint import Constraint
from .discretise import double_integrator, euler, euler_matrices, rk4, zoh, zoh_matrices
from .fixed_wing import FixedWing, FixedWingParams
from .ground_target import GroundTarget, GroundTargetParams
from .terrain import Hill, Terrain, smooth_hills

__all__ = [
    "AgileTarget",
    "AgileTargetParams",
    "Constraint",
    "FixedWing",
    "FixedWingParams",
    "GroundTarget",
    "GroundTargetParams",
    "Hill",
    "Terrain",
    "double_integrator",
    "euler",
    "euler_matrices",
    "rk4",
    "smooth_hills",
    "zoh",
    "zoh_matrices",
]
