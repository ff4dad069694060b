"""The guidance and autopilot laws alone, without a flight-dynamics model: signs, limits and leashes."""
from __future__ import annotations

import math
import re

import pytest

from chase.models.fixed_wing_autopilot import AccelerationGuidance, FixedWingAutopilot, FlightState, Setpoint, Surfaces
from chase.models.params import AutopilotGains

GAINS = AutopilotGains()
LEVEL = FlightState(speed=30.0, speed_rate=0.0, height=100.0, climb_rate=0.0, roll=0.0, pitch=0.0, p=0.0, q=0.0,
                    r=0.0, beta=0.0)


def _held(g: AccelerationGuidance, acc: list[float], vel: list[float]) -> AccelerationGuidance:
    g.hold(acc, vel)
    return g


def _guidance() -> AccelerationGuidance:
    return AccelerationGuidance(GAINS, bank_max=math.pi / 4, v_min=24.0, v_max=36.0, speed=30.0, height=100.0)


@pytest.mark.parametrize("a_n, side", [(3.0, -1.0), (-3.0, 1.0)])
def test_a_left_acceleration_is_a_negative_bank_of_the_coordinated_turn(a_n, side):
    # Heading north: the left normal is west, -x.
    sp = _held(_guidance(), [-a_n, 0.0, 0.0], [0.0, 30.0, 0.0]).setpoint(100.0, 30.0, 0.01)
    assert sp.bank == pytest.approx(side * math.atan(3.0 / GAINS.g))


def test_the_bank_is_limited_and_the_references_stay_on_their_leash():
    g = _guidance()
    sp = _held(g, [0.0, 100.0, 50.0], [30.0, 0.0, 0.0]).setpoint(100.0, 30.0, 1.0)  # 100 m/s^2 to the left, 50 up
    assert sp.bank == pytest.approx(-math.pi / 4)
    for _ in range(100):
        sp = _held(g, [10.0, 0.0, 50.0], [30.0, 0.0, 0.0]).setpoint(100.0, 30.0, 1.0)
    assert sp.speed == 30.0 + GAINS.leash_speed and sp.speed_rate == 10.0  # inside the band: the rate feeds forward
    assert sp.climb_rate == GAINS.climb_max and sp.height == 100.0 + GAINS.leash_height
    for _ in range(100):
        sp = _held(g, [10.0, 0.0, 0.0], [30.0, 0.0, 0.0]).setpoint(100.0, 35.5, 1.0)
    assert sp.speed == 36.0 and sp.speed_rate == 0.0  # at the band's edge, no rate beyond it


def test_the_laws_push_each_surface_the_way_jsbsim_needs():
    trim = Surfaces(0.01, 0.0, 0.0, 0.5)
    pilot = FixedWingAutopilot(GAINS, trim, pitch_trim=0.0)
    right = pilot.surfaces(LEVEL, Setpoint(0.3, 30.0, 100.0), 0.01)
    assert right.aileron > trim.aileron  # a positive aileron rolls right
    climb = FixedWingAutopilot(GAINS, trim, 0.0).surfaces(LEVEL, Setpoint(0.0, 30.0, 110.0), 0.01)
    assert climb.elevator < 0 and climb.throttle > trim.throttle  # a negative elevator pitches up; energy is added
    faster = FixedWingAutopilot(GAINS, trim, 0.0).surfaces(LEVEL, Setpoint(0.0, 33.0, 100.0), 0.01)
    assert faster.throttle > trim.throttle and faster.elevator > 0  # speed from throttle, nose down to trade
    yawing = FixedWingAutopilot(GAINS, trim, 0.0).surfaces(
        FlightState(**{**vars(LEVEL), "r": 0.2}), Setpoint(0.0, 30.0, 100.0), 0.01)
    assert yawing.rudder > 0  # a positive rudder yaws left, against the yaw rate


@pytest.mark.parametrize("field, value, message", [
    ("k_phi", 0.0, "k_phi: must be > 0, got 0.0"),
    ("k_r", -1.0, "k_r: must be >= 0, got -1.0"),
    ("pitch_max", 1.0, "pitch_max: must be in (0, 0.785398], got 1.0"),
    ("tau_speed", math.nan, "tau_speed: must be finite, got nan"),
])
def test_bad_gains_are_one_line_naming_the_field(field, value, message):
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        AutopilotGains(**{field: value})


def test_a_command_is_held_in_the_heading_frame_it_was_given_in():
    # 3 m/s^2 to the left of a northbound track: after a quarter turn (westbound) it is still a left turn,
    # where a world-frame vector pointing west would have become a pure acceleration along the track.
    g = _guidance()
    assert g.hold([-3.0, 0.0, 0.5], [0.0, 30.0, 0.0]) == pytest.approx((0.0, 3.0, 0.5))
    sp = g.setpoint(100.0, 30.0, 0.01)
    assert sp.bank == pytest.approx(-math.atan(3.0 / GAINS.g)) and sp.speed_rate == 0.0
