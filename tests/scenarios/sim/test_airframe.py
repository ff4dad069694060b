"""The planners' limits derived from a JSBSim aircraft: against the aircraft's handbook and textbook performance."""
import math

import pytest

pytest.importorskip("jsbsim")

from chase.scenarios.sim.airframe import STALL_MARGIN, TOP_SPEED_FRACTION, airframe_limits, planner_defaults
from chase.scenarios.sim.jsbsim_plant import new_fdm, trim
from chase.scenarios.sim.params import JSBSimUavParams

G = 9.81


@pytest.mark.parametrize("aircraft, handbook", [
    ("J3Cub", 38 * 0.44704),  # Piper J-3 Cub: stall 38 mph
    ("c172p", 48 * 0.514444),  # Cessna 172P handbook: 48 KCAS, flaps up, most forward centre of gravity
])
def test_the_stall_speed_is_the_handbooks_within_ten_percent(aircraft, handbook):
    assert airframe_limits(aircraft, 300.0).v_stall == pytest.approx(handbook, rel=0.10)


def test_each_limit_is_the_edge_of_what_jsbsim_trims():
    lim = airframe_limits("J3Cub", 300.0)
    fdm = new_fdm("J3Cub", 1.0 / 120.0)

    def trims(speed, gamma=0.0):
        return trim(fdm, (0.0, 0.0, 300.0), (0.0, speed * math.cos(gamma), speed * math.sin(gamma)))

    assert trims(lim.v_stall) and not trims(lim.v_stall - 0.1)
    assert trims(lim.v_level_max) and not trims(lim.v_level_max + 0.1)
    assert trims(lim.v_mid, lim.gamma_climb) and not trims(lim.v_mid, lim.gamma_climb + 2e-3)
    assert trims(lim.v_mid, lim.gamma_glide)
    assert fdm["fcs/throttle-cmd-norm"] == pytest.approx(0.0, abs=0.02)  # the steepest steady descent is at idle
    assert not trims(lim.v_mid, lim.gamma_glide - 2e-3)


def test_the_planners_limits_follow_from_the_performance_by_textbook_rules():
    lim = airframe_limits("J3Cub", 300.0, math.radians(30.0))
    f = lim.planner_fields()
    assert f["v_min"] == pytest.approx(STALL_MARGIN * lim.v_stall)
    assert f["v_max"] == pytest.approx(TOP_SPEED_FRACTION * lim.v_level_max)
    assert f["uy"][1] == pytest.approx(G * math.tan(math.radians(30.0)))  # the coordinated turn at the bank limit
    assert f["r_min"] == pytest.approx(f["v_min"] ** 2 / f["uy"][1])  # r = v^2 / (g tan phi)
    assert f["ux"] == pytest.approx((G * math.sin(lim.gamma_glide), G * math.sin(lim.gamma_climb)))
    assert lim.v_stall_turn == pytest.approx(lim.v_stall / math.sqrt(math.cos(math.radians(30.0))))
    assert lim.v_stall_turn < f["v_min"]


def test_the_python_defaults_are_the_j3cubs_derived_limits():
    derived, defaults = airframe_limits("J3Cub", 300.0).planner_fields(), JSBSimUavParams()
    for key, value in derived.items():
        assert getattr(defaults, key) == pytest.approx(value, rel=0.01), key


def test_a_table_keeps_its_own_keys_and_a_bad_aircraft_is_left_to_the_tables_check():
    derived = planner_defaults({"pos": [0.0, 0.0, 480.0], "v_min": 25.0, "uy": [-3.0, 3.0]})
    assert "v_min" not in derived and "uy" not in derived
    assert derived["v_max"] == pytest.approx(airframe_limits("J3Cub", 500.0).v_max)  # 480 m trims on the 100 m grid
    assert planner_defaults({"aircraft": "nope"}) == {} and planner_defaults({"aircraft": "../J3Cub"}) == {}


def test_a_bank_that_stalls_the_aircraft_at_its_slowest_speed_is_refused():
    # At 1.3 v_stall the turn stalls where cos(phi) = 1 / 1.3^2: 53.7 deg.
    with pytest.raises(ValueError, match=r"^bank_max: J3Cub stalls at .* must be below 53.7 deg$"):
        airframe_limits("J3Cub", 300.0, math.radians(60.0))
