"""The tables of the plants that are not point masses: the rigid-body quadrotor target (``[target]`` with
``model = "quadrotor"``) and the JSBSim aircraft (``[uav]`` with ``model = "jsbsim"``).

Validated apart from the plants, whose models are CasADi and JSBSim, so that a scenario file is checked
without them; :mod:`chase.scenarios.sim.quadrotor_plant` and :mod:`chase.scenarios.sim.jsbsim_plant`
re-export them.
"""
from __future__ import annotations

import importlib.util
import math
from dataclasses import dataclass, field
from pathlib import Path

from chase.models import _validate as val
from chase.models.params import AutopilotGains, CascadeGains, FixedWingParams, QuadrotorParams

INNER_DT_MAX = 0.01  # s: the attitude loop's design rate is 100 Hz


@dataclass(frozen=True)
class QuadrotorTargetParams:
    """Table ``[target]`` with ``model = "quadrotor"``: vehicle, attitude loop and inner rate.

    The vehicle fields are :class:`chase.models.QuadrotorParams` (the 0.18 kg frame
    of the defaults; 5.2 prints no numbers), the loop fields
    :class:`chase.models.CascadeGains`' attitude part (its position gains are
    unused: the behaviour is the outer loop).
    ``compensate_tilt`` defaults to True here, unlike the thesis' ``u1 = m (g + a_z)``:
    a behaviour's acceleration command has no position loop behind it to
    correct the sag of ``g (1 - cos(tilt))``, 0.8 m/s^2 at 4 m/s^2 sideways.
    ``a_min`` / ``a_max`` optionally box the desired acceleration per world
    axis before the cascade (thesis 5.8.2 gives the target's limits that way);
    unset, the cascade's tilt and rotor limits are the only ones.
    """

    mass: float = 0.18  # kg
    arm: float = 0.086  # m
    inertia: tuple[float, float, float] = (2.5e-4, 2.32e-4, 3.738e-4)  # kg m^2
    drag_ratio: float = 0.01  # m
    f_max: float = 2.5  # N per rotor
    g: float = 9.81  # m/s^2
    kp_att: tuple[float, float, float] = (400.0, 400.0, 100.0)  # 1/s^2, roll, pitch, yaw
    kd_att: tuple[float, float, float] = (36.0, 36.0, 18.0)  # 1/s, roll, pitch, yaw
    tilt_max: float = 0.6  # rad, desired roll and pitch clip
    compensate_tilt: bool = True  # thrust / (cos(roll) cos(pitch)); False: the thesis' u1
    yaw: float = 0.0  # rad, held heading (the behaviours command only a translation)
    inner_dt: float = INNER_DT_MAX  # s, longest inner step of the cascade and RK4
    a_min: tuple[float, float, float] | None = None  # m/s^2, per world axis; None: no box
    a_max: tuple[float, float, float] | None = None  # m/s^2, per world axis; None: no box

    def __post_init__(self) -> None:
        self.vehicle()
        self.gains()
        val.finite("yaw", self.yaw)
        val.in_range("inner_dt", self.inner_dt, 0.0, INNER_DT_MAX, open_lo=True)
        if (self.a_min is None) != (self.a_max is None):
            raise ValueError("a_min: give both a_min and a_max, or neither")
        if self.a_min is not None and self.a_max is not None:
            lo, hi = val.vector("a_min", self.a_min, 3), val.vector("a_max", self.a_max, 3)
            for i, axis in enumerate("xyz"):
                val.interval(f"a[{axis}]", (lo[i], hi[i]), contains_zero=True)

    def vehicle(self) -> QuadrotorParams:
        """The physical parameters (validated by :class:`chase.models.QuadrotorParams`)."""
        return QuadrotorParams(mass=self.mass, arm=self.arm, inertia=self.inertia, drag_ratio=self.drag_ratio,
                               f_max=self.f_max, g=self.g)

    def gains(self) -> CascadeGains:
        """The attitude loop (validated by :class:`chase.models.CascadeGains`)."""
        return CascadeGains(kp_att=self.kp_att, kd_att=self.kd_att, tilt_max=self.tilt_max,
                            compensate_tilt=self.compensate_tilt)


MIN_START_HEIGHT = 5.0  # m: the aircraft starts in flight, above JSBSim's ground at sea level
FDM_DT_MAX = 1.0 / 60.0  # s: JSBSim's aircraft are written for 120 Hz; past 60 Hz their flight control systems lag


MISSING_JSBSIM = ("aircraft: model 'jsbsim' needs the jsbsim package, install the [fdm] extra "
                  "(pip install 'chase-uav[fdm]')")


def aircraft_dir() -> Path | None:
    """The folder of the aircraft the jsbsim package ships, found without importing it (None: not installed)."""
    spec = importlib.util.find_spec("jsbsim")
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(next(iter(spec.submodule_search_locations))) / "aircraft"


def ships(folder: Path, aircraft: str) -> bool:
    """Whether ``folder`` (:func:`aircraft_dir`) holds the aircraft ``aircraft``: its ``NAME/NAME.xml``."""
    return "/" not in aircraft and "\\" not in aircraft and (folder / aircraft / f"{aircraft}.xml").is_file()


@dataclass(frozen=True)
class JSBSimUavParams(FixedWingParams):
    """Table ``[uav]`` with ``model = "jsbsim"``: an aircraft of JSBSim flown by the autopilot.

    The fields of :class:`chase.models.FixedWingParams` are the planners' model of the airframe
    (their point mass). A scenario file's ``[uav]`` table takes the ones it does not set from the aircraft
    itself (:func:`chase.scenarios.sim.airframe.planner_defaults`, trimmed near its start height); the
    defaults here are those of the J3Cub at 300 m in JSBSim 1.3.3 (stall 17.5 m/s, level top speed
    46.3 m/s, at 29.9 m/s a 0.101 rad climb at full throttle and a 0.077 rad glide at idle), rounded, for
    the Python API. ``bank_max`` is the autopilot's bank limit too, so it must be set. ``aircraft`` names
    a folder of the jsbsim package's ``aircraft/``; ``fdm_dt`` is JSBSim's own step, shortened so a whole
    number of them fills ``dt_sim``.
    """

    dim: int = 3  # the planners' dimension; 2: planar planners, the aircraft holding its start height
    v_min: float = 22.8  # m/s, planar speed lower bound: 1.3 times the stall speed
    v_max: float = 37.0  # m/s, planar speed upper bound: 0.8 times the level top speed
    ux: tuple[float, float] = (-0.76, 0.99)  # m/s^2, tangential box: g sin of the idle glide and full-throttle climb
    uy: tuple[float, float] = (-5.66, 5.66)  # m/s^2, normal box: g tan(bank_max)
    uz: tuple[float, float] = (-0.5, 0.5)  # m/s^2, vertical box
    r_min: float | None = 91.8  # m, minimum turn radius: v_min^2 / (g tan(bank_max)); None: no curvature limit
    bank_max: float | None = math.pi / 6  # rad, bank-angle limit of the planners and of the autopilot
    sigma_max: float | None = 0.101  # rad, flight-path-angle limit: the full-throttle climb
    aircraft: str = "J3Cub"  # a folder of the jsbsim package's aircraft/
    fdm_dt: float = 1.0 / 120.0  # s, longest JSBSim step
    autopilot: AutopilotGains = field(default_factory=AutopilotGains)  # [uav.autopilot]: gains and limits

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.bank_max is None:
            raise ValueError("bank_max: the autopilot needs a bank limit, got none")
        val.in_range("fdm_dt", self.fdm_dt, 0.0, FDM_DT_MAX, open_lo=True)
        if not isinstance(self.aircraft, str) or not self.aircraft.replace("_", "").replace("-", "").isalnum():
            raise ValueError(f"aircraft: must be the name of a folder of JSBSim's aircraft/, got {self.aircraft!r}")
        folder = aircraft_dir()
        if folder is None:
            raise ValueError(MISSING_JSBSIM)
        if not ships(folder, self.aircraft):
            known = sorted(p.name for p in folder.iterdir() if (p / f"{p.name}.xml").is_file())
            raise ValueError(f"aircraft: {self.aircraft!r} is not one of JSBSim's ({', '.join(known)})")

    def check_start(self, pos: tuple[float, float, float], vel: tuple[float, float, float]) -> None:
        """Refuse a start the aircraft cannot be trimmed at: below the ground's clearance or outside the band.

        The band is the planners' ``[v_min, v_max]``; JSBSim's trim may still fail inside it (an aircraft
        whose band is set wrong), which the plant reports when it is built.
        """
        if pos[2] < MIN_START_HEIGHT:
            raise ValueError(f"pos: a JSBSim aircraft starts in flight, z must be >= {MIN_START_HEIGHT:g} m "
                             f"(the ground is at z = 0), got {pos[2]:g}")
        speed = math.sqrt(sum(c * c for c in vel))
        if not self.v_min <= speed <= self.v_max:
            raise ValueError(f"vel: a JSBSim aircraft starts trimmed inside its band [v_min, v_max] = "
                             f"[{self.v_min:g}, {self.v_max:g}] m/s, got speed {speed:g}")
