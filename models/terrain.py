"""Smooth terrain of Gaussian hills, ``z = h(x, y)``, for the 3D ground-target scenarios."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca

from chase.models import _validate as val


@dataclass(frozen=True)
class Hill:
    """One Gaussian hill ``height * exp(-|p_xy - centre|^2 / (2 width^2))``."""

    centre: tuple[float, float]  # m, East-North
    height: float  # m, may be negative (a valley)
    width: float  # m, standard deviation of the bump

    def __post_init__(self) -> None:
        c = val.vector("terrain.hill.centre", self.centre, 2)
        object.__setattr__(self, "centre", (float(c[0]), float(c[1])))
        val.finite("terrain.hill.height", self.height)
        val.positive("terrain.hill.width", self.width)


@dataclass(frozen=True)
class Terrain:
    """Terrain height ``h(x, y) = base + sum of hills`` (m above the datum)."""

    hills: tuple[Hill, ...] = ()
    base: float = 0.0  # m

    def __post_init__(self) -> None:
        object.__setattr__(self, "hills", tuple(h if isinstance(h, Hill) else Hill(**h) for h in self.hills))
        val.finite("terrain.base", self.base)

    def function(self) -> ca.Function:
        """``terrain(xy) -> (h, grad)``: height and its horizontal gradient."""
        xy = ca.SX.sym("xy", 2)
        h = self.base + sum(
            (hill.height * ca.exp(-ca.sumsqr(xy - ca.DM(hill.centre)) / (2 * hill.width**2)) for hill in self.hills),
            ca.SX(0),
        )
        return ca.Function("terrain", [xy], [h, ca.gradient(h, xy)], ["xy"], ["h", "grad"])


def smooth_hills(centres: Sequence[tuple[float, float]], height: float, width: float) -> Terrain:
    """A terrain of equal hills at ``centres`` (a convenience for scenario files)."""
    return Terrain(hills=tuple(Hill(tuple(c), height, width) for c in centres))
