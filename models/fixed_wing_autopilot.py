"""From a world-frame acceleration command to the control surfaces of a fixed-wing aircraft.

The planners command the point mass of :mod:`chase.models.fixed_wing`, a world-frame
acceleration ``a`` (East-North-Up, m/s^2). An aircraft flies it through two layers, both
plain numpy (one state at a time, no flight-dynamics library):

Guidance (:class:`AccelerationGuidance`), in the heading frame of the velocity ``v`` when the
command is given (unit tangent ``t = v_xy / |v_xy|``, left normal ``n = (-t_y, t_x)``); the
components are held until the next command, as the point mass's body-frame box (3.9b-c) reads
them. A world-frame vector held through a turn would swing its along-track part by
``a_n dpsi`` (1.6 m/s^2 over a 0.5 s update in a 45 deg turn of the J3Cub), which the throttle
would chase within every update.

* lateral ``a_n = a . n`` becomes the coordinated-turn bank ``phi = -atan(a_n / g)``,
  clipped to ``+-bank_max`` (ENU ``a_n > 0`` turns left, a negative bank);
* along-track ``a_t = a . t`` and vertical ``a_z`` drive a reference speed and height,
  ``dV_ref/dt = a_t``, ``d2h_ref/dt2 = a_z``; a command does not carry them past a leash of
  the aircraft's own speed and height, so that one the airframe cannot fly does not wind them
  up, but the leash never drags them after the aircraft (a height held through a steep turn
  stays the height to hold).

Autopilot (:class:`FixedWingAutopilot`), the speed and height laws of a total-energy
controller and the inner attitude loops:

* demands ``dV/dt_d = dV_ref/dt + (V_ref - V) / tau_speed`` and
  ``dh/dt_d = dh_ref/dt + (h_ref - h) / tau_height`` (clipped), ``gamma_d = dh/dt_d / V``;
* specific energy rate ``E' = dV/dt / g + gamma`` and balance ``B' = gamma - dV/dt / g``;
  ``throttle = PI(E'_d - E')`` about the trim throttle, ``theta_c = PI(B'_d - B')``
  about the trim pitch (integrators frozen while their output saturates);
* ``aileron = k_phi (phi_c - phi) - k_p p``,
  ``elevator = -(k_theta (theta_c - theta) - k_q (q - g sin(phi) tan(phi) / V))``
  (JSBSim: a positive elevator pitches down), and the yaw damper with turn coordination
  ``rudder = k_r (r - g sin(phi) / V) - k_beta beta`` (a positive rudder yaws left). Both dampers
  act on the body rates beyond those of a level coordinated turn at the flown bank
  (``q = psi' sin(phi)``, ``r = psi' cos(phi)``, ``psi' = g tan(phi) / V``, the pitch taken as
  zero): a pitch damper on ``q`` itself would push the nose down against every steady turn, and
  the aircraft would sink through it (48 m in the 45 deg turns of the ch3-zigzag twin).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from chase.models.params import AutopilotGains

BANK_LIMIT = 1.4  # rad: the turn rate of the dampers' reference is taken at no steeper bank (tan grows without bound)


def _clip(x: float, lo: float, hi: float) -> float:
    """``x`` limited to ``[lo, hi]`` (``hi`` wins when they cross): on a float, ``np.clip``'s array machinery
    took a quarter of a JSBSim closed loop's time, at a dozen calls per JSBSim step."""
    return min(max(x, lo), hi)


def _leashed(ref: float, step: float, centre: float, leash: float) -> float:
    """``ref + step``, but a step never carries the reference past ``centre +- leash``.

    A reference already past it (the aircraft fell behind, a turn's drag bleeding its energy) stays where it is:
    the leash stops a command the airframe cannot follow from winding the reference up, and must not drag a
    held height or speed after the aircraft.
    """
    new = ref + step
    if step > 0.0:
        return min(new, max(ref, centre + leash))
    if step < 0.0:
        return max(new, min(ref, centre - leash))
    return ref


@dataclass(frozen=True)
class FlightState:
    """What the autopilot measures of the aircraft.

    Attributes
    ----------
    speed, speed_rate : float
        True airspeed (m/s) and its rate (m/s^2).
    height, climb_rate : float
        Height in the scenario frame (m) and its rate (m/s).
    roll, pitch : float
        Euler angles, rad.
    p, q, r : float
        Body rates, rad/s.
    beta : float
        Sideslip, rad.
    """

    speed: float
    speed_rate: float
    height: float
    climb_rate: float
    roll: float
    pitch: float
    p: float
    q: float
    r: float
    beta: float


@dataclass(frozen=True)
class Setpoint:
    """What the autopilot holds: bank (rad), speed (m/s), height (m) and their feed-forward rates."""

    bank: float
    speed: float
    height: float
    speed_rate: float = 0.0  # m/s^2
    climb_rate: float = 0.0  # m/s


@dataclass(frozen=True)
class Surfaces:
    """JSBSim's normalised commands: aileron, elevator, rudder in ``[-1, 1]``, throttle in ``[0, 1]``."""

    aileron: float
    elevator: float
    rudder: float
    throttle: float


class FixedWingAutopilot:
    """Total-energy speed and height laws over attitude loops on aileron, elevator and rudder.

    Parameters
    ----------
    gains : AutopilotGains
    trim : Surfaces
        The commands of the trimmed start: each law's output is added to them, and the throttle
        integrator starts at the trim throttle.
    pitch_trim : float
        Pitch of the trimmed start, rad: the pitch integrator's initial value.
    """

    def __init__(self, gains: AutopilotGains, trim: Surfaces, pitch_trim: float) -> None:
        self.gains, self.trim = gains, trim
        self._throttle = float(trim.throttle)
        self._pitch = float(pitch_trim)

    def surfaces(self, s: FlightState, sp: Setpoint, dt: float) -> Surfaces:
        """The surface commands for state ``s`` and setpoint ``sp``, advancing the integrators by ``dt`` s."""
        k = self.gains
        speed = max(s.speed, 1.0)  # the laws divide by the speed; a stalled start is not flown
        v_dot_d = _clip(sp.speed_rate + (sp.speed - s.speed) / k.tau_speed, -k.speed_rate_max, k.speed_rate_max)
        h_dot_d = _clip(sp.climb_rate + (sp.height - s.height) / k.tau_height, -k.climb_max, k.climb_max)
        gamma_d, gamma = h_dot_d / speed, s.climb_rate / speed
        energy = (v_dot_d - s.speed_rate) / k.g + (gamma_d - gamma)
        balance = (gamma_d - gamma) - (v_dot_d - s.speed_rate) / k.g
        throttle = self._throttle + k.k_thr * energy
        if 0.0 < throttle < 1.0 or (throttle >= 1.0) == (energy < 0.0):
            self._throttle += k.k_thr_i * energy * dt
        pitch = self._pitch + k.k_pitch * balance
        if abs(pitch) < k.pitch_max or (pitch > 0) == (balance < 0):
            self._pitch += k.k_pitch_i * balance * dt
        pitch_c = _clip(pitch, -k.pitch_max, k.pitch_max)
        aileron = self.trim.aileron + k.k_phi * (sp.bank - s.roll) - k.k_p * s.p
        # psi' of the level coordinated turn at the flown bank: the dampers' reference.
        turn_rate = k.g * math.tan(_clip(s.roll, -BANK_LIMIT, BANK_LIMIT)) / speed
        elevator = self.trim.elevator - (k.k_theta * (pitch_c - s.pitch) - k.k_q * (s.q - turn_rate * math.sin(s.roll)))
        rudder = self.trim.rudder + k.k_r * (s.r - turn_rate * math.cos(s.roll)) - k.k_beta * s.beta
        return Surfaces(_clip(aileron, -1.0, 1.0), _clip(elevator, -1.0, 1.0), _clip(rudder, -1.0, 1.0),
                        _clip(throttle, 0.0, 1.0))


class AccelerationGuidance:
    """Turns a world-frame acceleration command into the autopilot's setpoint (module docstring).

    Parameters
    ----------
    gains : AutopilotGains
        Its ``climb_max``, ``leash_speed``, ``leash_height`` and ``g``.
    bank_max : float
        Bank limit, rad.
    v_min, v_max : float
        The reference speed's band, m/s.
    speed, height : float
        The start's speed (m/s) and height (m): the first references.
    """

    def __init__(self, gains: AutopilotGains, bank_max: float, v_min: float, v_max: float, speed: float,
                 height: float) -> None:
        self.gains, self.bank_max, self.v_min, self.v_max = gains, bank_max, v_min, v_max
        self.speed, self.height, self.climb_rate = float(speed), float(height), 0.0
        self.command = (0.0, 0.0, 0.0)  # held along-track, left-normal, vertical acceleration, m/s^2

    def hold(self, acc: Sequence[float], vel: Sequence[float]) -> tuple[float, float, float]:
        """Take a new command ``acc`` (m/s^2, ENU) at velocity ``vel`` (m/s, ENU): its along-track, left-normal and
        vertical components, held by :meth:`setpoint` until the next command, and returned."""
        a_x, a_y, a_z = (float(c) for c in acc)
        s = max(math.hypot(vel[0], vel[1]), 1e-6)
        t_x, t_y = vel[0] / s, vel[1] / s
        self.command = (a_x * t_x + a_y * t_y, -a_x * t_y + a_y * t_x, a_z)
        return self.command

    def setpoint(self, height: float, speed: float, dt: float) -> Setpoint:
        """Advance the references by ``dt`` s under the held command.

        ``height`` (m) and ``speed`` (m/s) are the aircraft's, the leash's centre.
        """
        k = self.gains
        a_t, a_n, a_z = self.command
        bank = _clip(-math.atan2(a_n, k.g), -self.bank_max, self.bank_max)
        self.speed = _clip(_leashed(self.speed, a_t * dt, speed, k.leash_speed), self.v_min, self.v_max)
        self.climb_rate = _clip(self.climb_rate + a_z * dt, -k.climb_max, k.climb_max)
        self.height = _leashed(self.height, self.climb_rate * dt, height, k.leash_height)
        rate = a_t if self.v_min < self.speed < self.v_max else 0.0
        return Setpoint(bank, self.speed, self.height, rate, self.climb_rate)
