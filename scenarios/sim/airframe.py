"""The planners' point-mass limits derived from a JSBSim aircraft, so they ask for what the airframe can fly.

Each number is a steady trim of the aircraft (``simulation/do_simple_trim``) at the given height,
found by bisection on JSBSim itself:

* ``v_stall``: the slowest level trim (the wing's largest lift coefficient at 1 g), and
  ``v_level_max``: the fastest level trim within full throttle;
* ``gamma_climb`` and ``gamma_glide`` at the band's middle speed: the steepest steady climb within full
  throttle and the steepest steady descent above idle.

The planners' limits follow by textbook performance (the rules are module constants):

* speed band ``v_min = 1.3 v_stall`` (the customary approach margin over the stall) and
  ``v_max = 0.8 v_level_max`` (a fifth of the top speed left for the throttle to hold speed in turns);
* normal acceleration ``a_n = g tan(bank_max)``, the coordinated turn at the bank limit, so
  ``uy = [-a_n, a_n]`` and ``r_min = r_eff = v_min^2 / a_n``; the bank must keep the turn's stall speed
  ``v_stall / sqrt(cos(bank_max))`` below ``v_min``;
* tangential box from the excess specific power: a steady climb at ``gamma`` trades the same thrust minus
  drag as level acceleration at ``g sin(gamma)``, so ``ux = [g sin(gamma_glide), g sin(gamma_climb)]``
  (both at the middle speed);
* flight-path limit ``sigma_max = gamma_climb``, the steady climb the engine sustains.

:func:`planner_defaults` is the ``[uav]`` table's defaults for ``model = "jsbsim"``: every key the
table gives wins over the derived one.
"""
from __future__ import annotations

import functools
import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from chase.scenarios.sim.jsbsim_plant import new_fdm, trim
from chase.scenarios.sim.params import aircraft_dir, ships

__all__ = ["AirframeLimits", "airframe_limits", "planner_defaults"]

logger = logging.getLogger(__name__)

G = 9.81  # m/s^2, as FixedWingParams' g
STALL_MARGIN = 1.3  # v_min / v_stall
TOP_SPEED_FRACTION = 0.8  # v_max / v_level_max
# rad, default bank limit: the light-aircraft autopilot's 30 deg rather than (3.10a)'s pi/4. Measured on the J3Cub
# in the ch3-zigzag twin: in sustained 45 deg turns the aircraft sinks up to 31 m below the height it holds (the
# 1.41 g turn's drag takes the engine's excess power), at 30 deg 10 m.
BANK_MAX = math.pi / 6
PROBE_SPEEDS = (10.0, 15.0, 20.0, 30.0, 45.0, 70.0, 100.0, 150.0, 220.0, 300.0)  # m/s: where a trim is sought
SPEED_TOLERANCE = 0.05  # m/s, of the bisections on speed
ANGLE_TOLERANCE = 5e-4  # rad, of the bisections on the flight-path angle
HEIGHT_DEFAULT = 300.0  # m, when the table gives no start position
HEIGHT_GRID = 100.0  # m, the heights planner_defaults trims at


@dataclass(frozen=True)
class AirframeLimits:
    """An aircraft's measured steady performance and the point-mass limits it implies (module docstring).

    Attributes
    ----------
    aircraft : str
    height : float
        m, where it was trimmed.
    bank_max : float
        rad, the bank limit the turn limits assume.
    v_stall, v_level_max : float
        m/s, slowest and fastest level trims.
    v_mid : float
        m/s, the middle of the planners' band, where the climb and glide were trimmed.
    gamma_climb, gamma_glide : float
        rad, steepest steady climb (full throttle) and descent (idle) at ``v_mid``; ``gamma_glide < 0``.
    """

    aircraft: str
    height: float
    bank_max: float
    v_stall: float
    v_level_max: float
    v_mid: float
    gamma_climb: float
    gamma_glide: float

    @property
    def v_min(self) -> float:
        """m/s, the planners' slowest speed."""
        return STALL_MARGIN * self.v_stall

    @property
    def v_max(self) -> float:
        """m/s, the planners' fastest speed."""
        return TOP_SPEED_FRACTION * self.v_level_max

    @property
    def normal_accel(self) -> float:
        """m/s^2, the coordinated turn's lateral acceleration at ``bank_max``."""
        return G * math.tan(self.bank_max)

    @property
    def r_eff(self) -> float:
        """m, the tightest turn at ``v_min`` and ``bank_max``."""
        return self.v_min ** 2 / self.normal_accel

    @property
    def v_stall_turn(self) -> float:
        """m/s, the stall speed in the coordinated turn at ``bank_max`` (load factor ``1 / cos(bank_max)``)."""
        return self.v_stall / math.sqrt(math.cos(self.bank_max))

    def planner_fields(self) -> dict[str, Any]:
        """The :class:`chase.models.FixedWingParams` fields these limits set."""
        return {"v_min": self.v_min, "v_max": self.v_max, "bank_max": self.bank_max, "r_min": self.r_eff,
                "uy": (-self.normal_accel, self.normal_accel),
                "ux": (G * math.sin(self.gamma_glide), G * math.sin(self.gamma_climb)),
                "sigma_max": self.gamma_climb}


def _bisect(ok: Callable[[float], bool], good: float, bad: float, tol: float) -> float:
    """The boundary between ``good`` (``ok`` true) and ``bad`` (false), within ``tol``, on the ``good`` side."""
    while abs(bad - good) > tol:
        mid = 0.5 * (good + bad)
        good, bad = (mid, bad) if ok(mid) else (good, mid)
    return good


@functools.lru_cache(maxsize=32)
def airframe_limits(aircraft: str = "J3Cub", height: float = HEIGHT_DEFAULT, bank_max: float = BANK_MAX
                    ) -> AirframeLimits:
    """Trim ``aircraft`` at ``height`` (m) and derive its limits (module docstring); cached per process.

    Raises
    ------
    ValueError
        jsbsim or the aircraft is missing, no speed of :data:`PROBE_SPEEDS` trims, or ``bank_max`` (rad)
        would stall the aircraft in its turn at ``v_min``.
    """
    fdm = new_fdm(aircraft, 1.0 / 120.0)
    pos = (0.0, 0.0, float(height))

    def trims(speed: float, gamma: float = 0.0) -> bool:
        return trim(fdm, pos, (0.0, speed * math.cos(gamma), speed * math.sin(gamma)))

    cruise = next((v for v in PROBE_SPEEDS if trims(v)), None)
    if cruise is None:
        raise ValueError(f"aircraft: {aircraft} trims in level flight at none of "
                         f"{', '.join(f'{v:g}' for v in PROBE_SPEEDS)} m/s at {height:g} m")
    v_stall = _bisect(trims, cruise, 0.0, SPEED_TOLERANCE)
    v_level_max = _bisect(trims, cruise, 2.0 * PROBE_SPEEDS[-1], SPEED_TOLERANCE)
    v_mid = 0.5 * (STALL_MARGIN * v_stall + TOP_SPEED_FRACTION * v_level_max)
    if not trims(v_mid):
        raise ValueError(f"aircraft: {aircraft} does not trim level at {v_mid:.3g} m/s, the middle of its band")
    climb = _bisect(lambda g: trims(v_mid, g), 0.0, math.pi / 4, ANGLE_TOLERANCE)
    glide = _bisect(lambda g: trims(v_mid, g), 0.0, -math.pi / 4, ANGLE_TOLERANCE)
    limits = AirframeLimits(aircraft, float(height), float(bank_max), v_stall, v_level_max, v_mid, climb, glide)
    if limits.v_stall_turn >= limits.v_min:
        raise ValueError(f"bank_max: {aircraft} stalls at {limits.v_stall_turn:.3g} m/s in a "
                         f"{math.degrees(bank_max):.3g} deg turn, above its v_min {limits.v_min:.3g} m/s; "
                         f"must be below {math.degrees(math.acos((v_stall / limits.v_min) ** 2)):.3g} deg")
    logger.info("%s at %g m: stall %.3g m/s, level top speed %.3g m/s, climb %.3g rad and glide %.3g rad at %.3g m/s",
                aircraft, height, v_stall, v_level_max, climb, glide, v_mid)
    return limits


def planner_defaults(table: Mapping[str, Any]) -> dict[str, Any]:
    """The derived defaults of a ``[uav]`` table with ``model = "jsbsim"``: its aircraft, near its start's height.

    Keys the table sets itself are left out (the table wins); a table whose ``aircraft``, ``pos`` or
    ``bank_max`` is malformed gets no defaults, so the table's own validation names the field.
    """
    aircraft, pos, bank = table.get("aircraft", "J3Cub"), table.get("pos"), table.get("bank_max", BANK_MAX)
    folder = aircraft_dir()
    if folder is None or not isinstance(aircraft, str) or not ships(folder, aircraft):
        return {}  # JSBSimUavParams names what is wrong
    try:
        height = float(pos[2]) if pos is not None else HEIGHT_DEFAULT
        bank = float(bank)
    except (TypeError, ValueError, IndexError, KeyError):
        return {}
    if not 0.0 < bank < math.pi / 2 or not math.isfinite(height) or height < 0.0:
        return {}
    # Trimmed on a 100 m grid of heights: performance changes by well under 1 % per 100 m at these heights, and
    # randomised starts then share one derivation per process.
    height = max(HEIGHT_GRID, HEIGHT_GRID * round(height / HEIGHT_GRID))
    derived = airframe_limits(aircraft, height, bank).planner_fields()
    # As TOML gives them: a box is an array.
    return {k: list(v) if isinstance(v, tuple) else v for k, v in derived.items() if k not in table}
