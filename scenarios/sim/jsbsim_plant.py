"""A JSBSim aircraft as a UAV plant of the closed loop (``[uav]`` with ``model = "jsbsim"``).

The planners keep commanding the point mass of :class:`chase.models.FixedWing` built from the
table; the aircraft flies their world-frame acceleration through the guidance and autopilot of
:mod:`chase.models.fixed_wing_autopilot`, which run at JSBSim's own rate: one engine step of
``dt_sim`` is ``n = ceil(dt_sim / fdm_dt)`` JSBSim steps of ``dt_sim / n``, the autopilot
closing its loops before each.

Frame. The scenario's ENU frame is the local level frame at a fixed origin, latitude 0, longitude
0, sea level (JSBSim's ground, so ``z`` is the height above it), mapped flat:
``x = a lon``, ``y = a (1 - e^2) lat``, ``z = h`` with WGS84's ``a`` and ``e`` (the radii of
curvature at the equator, so the map is exact to first order there), and the velocity is JSBSim's
local North-East-Down one turned to East-North-Up. Within the 10 km of an arena the velocity's
axes and the map's differ by at most ``d / R``, 1.6 mrad at 10 km. JSBSim's own
``position/distance-from-start-*`` are not used: they measure from the start of each aircraft,
not from one origin, and without the ``cos(lat)`` of a longitude.

The aircraft starts trimmed (``simulation/do_simple_trim``) at its start's speed, heading and
flight-path angle, engines running. ``jsbsim`` is imported here only, on the first plant built:
chase runs without it, and a scenario that needs it says to install the ``[fdm]`` extra.
"""
from __future__ import annotations

import contextlib
import logging
import math
import os
import sys
from collections.abc import Iterator
from types import ModuleType
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike

from chase.models import _validate as val
from chase.models.fixed_wing_autopilot import (
    AccelerationGuidance,
    FixedWingAutopilot,
    FlightState,
    Setpoint,
    Surfaces,
)
from chase.scenarios.sim.agents import PositionVelocityState
from chase.scenarios.sim.params import MISSING_JSBSIM, JSBSimUavParams

if TYPE_CHECKING:  # the planners' model (CasADi): deriving an aircraft's limits while a scenario loads needs none
    from chase.models.fixed_wing import FixedWing

__all__ = ["JSBSimAgent", "JSBSimUavParams", "new_fdm", "start_fdm", "trim"]

logger = logging.getLogger(__name__)

FT = 0.3048  # m per ft
WGS84_A = 6378137.0  # m, semi-major axis
WGS84_E2 = 6.69437999014e-3  # first eccentricity squared
EAST_PER_RAD = WGS84_A  # m per rad of longitude at the origin
NORTH_PER_RAD = WGS84_A * (1.0 - WGS84_E2)  # m per rad of latitude at the origin (meridian radius)


def _jsbsim() -> ModuleType:
    """The jsbsim module, its console output off (one line naming the extra when it is missing)."""
    try:
        import jsbsim  # an optional dependency, imported on first use
    except ImportError:
        raise ValueError(MISSING_JSBSIM) from None
    jsbsim.FGJSBBase().debug_lvl = 0  # the process-wide level: silences the banner of every later FGFDMExec
    return jsbsim


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Send file descriptor 1 to the null device: JSBSim's trim prints its failures there from C++ ("udot doesn't
    appear to be trimmable"), past Python's ``sys.stdout``, and a failed trim is an answer here, not news."""
    sys.stdout.flush()
    saved = os.dup(1)
    with open(os.devnull, "wb") as null:
        os.dup2(null.fileno(), 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def new_fdm(aircraft: str, dt: float) -> Any:
    """An ``FGFDMExec`` with ``aircraft`` loaded, stepping ``dt`` s (``ValueError``: jsbsim or the aircraft is
    missing)."""
    jsbsim = _jsbsim()
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir(), None)
    fdm.set_debug_level(0)
    if not fdm.load_model(aircraft):
        raise ValueError(f"aircraft: JSBSim could not load {aircraft!r}")
    fdm.set_dt(dt)
    return fdm


def trim(fdm: Any, pos: ArrayLike, vel: ArrayLike) -> bool:
    """Re-initialise ``fdm`` at ``pos`` (m) with velocity ``vel`` (m/s), ENU, engines running, and trim it there.

    The full trim of ``simulation/do_simple_trim``: throttle, pitch trim and attitude for steady flight along
    ``vel``. Returns whether it trimmed; the same ``fdm`` may be trimmed again at another state.
    """
    pos, vel = [float(c) for c in np.ravel(pos)], [float(c) for c in np.ravel(vel)]
    speed = math.sqrt(sum(c * c for c in vel))
    ic = {"ic/lat-geod-rad": pos[1] / NORTH_PER_RAD, "ic/long-gc-rad": pos[0] / EAST_PER_RAD, "ic/h-sl-ft": pos[2] / FT,
          "ic/vt-fps": speed / FT, "ic/psi-true-rad": math.atan2(vel[0], vel[1]) % (2 * math.pi),
          "ic/gamma-rad": math.atan2(vel[2], math.hypot(vel[0], vel[1]))}
    for key, value in ic.items():
        fdm[key] = value
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1  # every engine
    try:
        with _quiet_stdout():
            fdm["simulation/do_simple_trim"] = 1
    except RuntimeError:  # jsbsim.TrimFailureError derives from it
        return False
    return True


def start_fdm(params: JSBSimUavParams, pos: ArrayLike, vel: ArrayLike, dt: float) -> Any:
    """A trimmed ``FGFDMExec`` of ``params.aircraft`` at ``pos`` (m) with velocity ``vel`` (m/s), ENU.

    Raises
    ------
    ValueError
        jsbsim is missing, the start is refused by :meth:`JSBSimUavParams.check_start`, or the aircraft
        cannot be trimmed there.
    """
    p, v = val.vector("pos", pos, 3), val.vector("vel", vel, 3)
    params.check_start((p[0], p[1], p[2]), (v[0], v[1], v[2]))
    fdm = new_fdm(params.aircraft, dt)
    if not trim(fdm, p, v):
        raise ValueError(f"vel: {params.aircraft} cannot be trimmed at {float(np.linalg.norm(v)):g} m/s, flight path "
                         f"{math.degrees(math.atan2(v[2], math.hypot(v[0], v[1]))):.3g} deg, {p[2]:g} m")
    return fdm


def flight_state(fdm: Any) -> FlightState:
    """The autopilot's measurements of JSBSim's state (SI, rad)."""
    u, v, w = fdm["velocities/u-fps"], fdm["velocities/v-fps"], fdm["velocities/w-fps"]
    speed = max(math.sqrt(u * u + v * v + w * w), 1e-6)
    # |V|' = V . V' / |V| in any frame: the body frame's rotation does not change a vector's length.
    speed_rate = (u * fdm["accelerations/udot-ft_sec2"] + v * fdm["accelerations/vdot-ft_sec2"]
                  + w * fdm["accelerations/wdot-ft_sec2"]) / speed
    return FlightState(speed=speed * FT, speed_rate=speed_rate * FT,
                       height=fdm["position/h-sl-meters"], climb_rate=-fdm["velocities/v-down-fps"] * FT,
                       roll=fdm["attitude/phi-rad"], pitch=fdm["attitude/theta-rad"],
                       p=fdm["velocities/p-rad_sec"], q=fdm["velocities/q-rad_sec"], r=fdm["velocities/r-rad_sec"],
                       beta=fdm["aero/beta-rad"])


def position(fdm: Any) -> np.ndarray:
    """ENU position, m (module docstring: the flat map about the origin)."""
    return np.array([fdm["position/long-gc-rad"] * EAST_PER_RAD, fdm["position/lat-geod-rad"] * NORTH_PER_RAD,
                     fdm["position/h-sl-meters"]])


def velocity(fdm: Any) -> np.ndarray:
    """ENU velocity, m/s: JSBSim's local North-East-Down velocity, reordered."""
    return np.array([fdm["velocities/v-east-fps"], fdm["velocities/v-north-fps"],
                     -fdm["velocities/v-down-fps"]]) * FT


def trim_surfaces(fdm: Any) -> Surfaces:
    """The trimmed commands: the autopilot's zero."""
    return Surfaces(fdm["fcs/aileron-cmd-norm"], fdm["fcs/elevator-cmd-norm"], fdm["fcs/rudder-cmd-norm"],
                    fdm["fcs/throttle-cmd-norm"])


class JSBSimAgent(PositionVelocityState):
    """The JSBSim plant: the :class:`~chase.scenarios.sim.agents.Agent` of a ``model = "jsbsim"`` UAV.

    Parameters
    ----------
    name : str
    model : chase.models.FixedWing
        Built from a :class:`JSBSimUavParams`: the planners' model, whose ``params`` name the aircraft.
    pos, vel : array_like
        Start position (m) and velocity (m/s), ENU; the aircraft is trimmed there.
    project : None
        An aircraft does not follow terrain; anything else is an error.

    Attributes
    ----------
    fdm : jsbsim.FGFDMExec
    guidance : AccelerationGuidance
    autopilot : FixedWingAutopilot
    setpoint : Setpoint or None
        What the autopilot held at the last JSBSim step (None before the first).
    """

    def __init__(self, name: str, model: FixedWing, pos: ArrayLike, vel: ArrayLike, project: None = None) -> None:
        if project is not None:
            raise ValueError("model: a JSBSim aircraft has no terrain projection")
        params = model.params
        if not isinstance(params, JSBSimUavParams):
            raise ValueError(f"model: a JSBSim plant needs JSBSimUavParams, got {type(params).__name__}")
        self.name, self.model, self.params = name, model, params
        self._dt = params.fdm_dt
        self.fdm = start_fdm(params, pos, vel, self._dt)
        s = flight_state(self.fdm)
        self.trim = trim_surfaces(self.fdm)
        self.autopilot = FixedWingAutopilot(params.autopilot, self.trim, s.pitch)
        self.guidance = AccelerationGuidance(params.autopilot, cast(float, params.bank_max), params.v_min, params.v_max,
                                             s.speed, s.height)
        self.setpoint: Setpoint | None = None
        self._command: np.ndarray | None = None  # the command the guidance holds (a new one is decomposed anew)
        self.state = np.concatenate([position(self.fdm), velocity(self.fdm)])
        logger.info("%s: %s trimmed at %.3g m/s, throttle %.3g, pitch %.3g rad", name, params.aircraft, s.speed,
                    self.trim.throttle, s.pitch)

    def fly(self, setpoint: Setpoint) -> None:
        """One JSBSim step holding ``setpoint`` (the autopilot's own interface: steps and trims test it)."""
        self._fly(flight_state(self.fdm), setpoint)

    def _fly(self, state: FlightState, setpoint: Setpoint) -> None:
        surfaces = self.autopilot.surfaces(state, setpoint, self._dt)
        self.fdm["fcs/aileron-cmd-norm"] = surfaces.aileron
        self.fdm["fcs/elevator-cmd-norm"] = surfaces.elevator
        self.fdm["fcs/rudder-cmd-norm"] = surfaces.rudder
        self.fdm["fcs/throttle-cmd-norm"] = surfaces.throttle
        self.setpoint = setpoint
        self.fdm.run()
        self.state = np.concatenate([position(self.fdm), velocity(self.fdm)])

    def step(self, u: np.ndarray, dt: float) -> np.ndarray:
        """Fly the world-frame acceleration ``u`` (m/s^2) for ``dt`` s; returns the mean acceleration achieved.

        A ``u`` that differs from the last step's is a new command: the guidance takes its components in the
        heading frame of this moment and holds them (:meth:`AccelerationGuidance.hold`) while ``u`` repeats.
        """
        n = max(1, math.ceil(dt / self.params.fdm_dt - 1e-9))
        if not math.isclose(dt / n, self._dt, rel_tol=1e-12):
            self._dt = dt / n
            self.fdm.set_dt(self._dt)
        v0 = self.state[3:6].copy()
        if self._command is None or not np.array_equal(u, self._command):
            self._command = np.array(u, dtype=float)
            self.guidance.hold(self._command.tolist(), v0.tolist())
        for _ in range(n):
            s = flight_state(self.fdm)
            self._fly(s, self.guidance.setpoint(s.height, s.speed, self._dt))
        return (self.state[3:6] - v0) / dt
