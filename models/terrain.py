"""Smooth terrain of Gaussian hills, ``z = h(x, y)``, for the 3D ground-target scenarios."""
from __future__ import annotations

from collections.abc import Sequence

import casadi as ca

from chase.models.params import Hill, Terrain


def smooth_hills(centres: Sequence[tuple[float, float]], height: float, width: float) -> Terrain:
    """A terrain of equal hills at ``centres`` (a convenience for scenario files)."""
    return Terrain(hills=tuple(Hill(c, height, width) for c in centres))  # Hill makes each centre a float pair


def terrain_function(terrain: Terrain) -> ca.Function:
    """``terrain(xy) -> (h, grad)``: the height (m) of ``terrain`` and its horizontal gradient."""
    xy = ca.SX.sym("xy", 2)
    h = terrain.base + sum(
        (hill.height * ca.exp(-ca.sumsqr(xy - ca.DM(hill.centre)) / (2 * hill.width**2)) for hill in terrain.hills),
        ca.SX(0),
    )
    return ca.Function("terrain", [xy], [h, ca.gradient(h, xy)], ["xy"], ["h", "grad"])
