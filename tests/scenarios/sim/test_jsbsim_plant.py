"""The JSBSim plant and its autopilot against textbook answers (issue #19).

Real JSBSim (1.3.3, its J3Cub), no mock. The independent answers: a trimmed aircraft is in
equilibrium (lift = weight, thrust = drag, so it holds its height and speed), a coordinated level
turn at bank ``phi`` has the radius ``v^2 / (g tan phi)``, and a lateral acceleration ``a_n`` flown as
a turn has the radius ``v^2 / a_n``. Step responses are judged by the settle times and overshoots
that ``docs/models.md`` states for the autopilot.
"""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from chase.models.fixed_wing import FixedWing
from chase.models.fixed_wing_autopilot import Setpoint
from chase.scenarios.config.build import run_scenario
from chase.scenarios.config.scenario import load_scenario, scenario_from_table, scenario_table
from chase.scenarios.sim.jsbsim_plant import FT, JSBSimAgent, JSBSimUavParams, flight_state

HEIGHT = 300.0  # m, every test's start height
DT_SIM = 0.1  # s, the engine step the tests fly through (12 JSBSim steps of 1/120 s)


def _agent(speed: float = 30.0, **params: object) -> JSBSimAgent:
    """A trimmed aircraft heading east at ``speed`` (m/s) and :data:`HEIGHT`."""
    return JSBSimAgent("uav", FixedWing(JSBSimUavParams(**params)), [0.0, 0.0, HEIGHT], [speed, 0.0, 0.0])


def _hold(agent: JSBSimAgent, setpoint: Setpoint, duration: float) -> np.ndarray:
    """Fly ``setpoint`` for ``duration`` s; rows ``t, roll, speed, height`` at every JSBSim step."""
    n = int(round(duration / agent.params.fdm_dt))
    out = np.empty((n, 4))
    for i in range(n):
        agent.fly(setpoint)
        s = flight_state(agent.fdm)
        out[i] = ((i + 1) * agent.params.fdm_dt, s.roll, s.speed, s.height)
    return out


def _settle_time(t: np.ndarray, y: np.ndarray, target: float, band: float) -> float:
    """The time after which ``y`` stays within ``band`` of ``target``."""
    outside = np.nonzero(np.abs(y - target) > band)[0]
    return 0.0 if outside.size == 0 else float(t[outside[-1]])


def _circle_radius(xy: np.ndarray) -> float:
    """Least-squares (Kasa) circle through the points ``xy`` (m)."""
    x, y = xy[:, 0], xy[:, 1]
    c = np.linalg.lstsq(np.c_[x, y, np.ones_like(x)], x**2 + y**2, rcond=None)[0]
    return float(math.sqrt(c[2] + c[0] ** 2 / 4 + c[1] ** 2 / 4))


# --- trim and level flight ------------------------------------------------------------------------


@pytest.mark.parametrize("speed", [25.0, 30.0, 35.0])  # m/s: the J3Cub's band of the table, v_min 24, v_max 36
def test_trims_across_the_band_and_holds_level_flight_for_60_s(speed):
    agent = _agent(speed)
    fdm = agent.fdm
    # Trimmed: lift carries the weight and thrust balances drag (the thrust line tilts by the pitch, 1-2 deg).
    assert fdm["forces/fwz-aero-lbs"] == pytest.approx(fdm["inertia/weight-lbs"], rel=0.01)
    assert fdm["forces/fwx-aero-lbs"] == pytest.approx(fdm["propulsion/engine/thrust-lbs"], rel=0.01)
    assert np.linalg.norm(agent.velocity - [speed, 0, 0]) < 1e-3 and agent.position[2] == pytest.approx(HEIGHT)
    # 60 s without commands, through the engine's interface: height within 2 m, speed within 1 m/s.
    heights, speeds = [], []
    for _ in range(int(60 / DT_SIM)):
        agent.step(np.zeros(3), DT_SIM)
        heights.append(agent.position[2])
        speeds.append(np.linalg.norm(agent.velocity))
    assert np.max(np.abs(np.array(heights) - HEIGHT)) < 2.0
    assert np.max(np.abs(np.array(speeds) - speed)) < 1.0


def test_trim_throttle_rises_and_pitch_falls_with_speed():
    """Above the minimum-power speed drag rises with speed; the lift coefficient, so the attitude, falls as 1/V^2."""
    trims = [(a.trim.throttle, flight_state(a.fdm).pitch) for a in (_agent(v) for v in (25.0, 30.0, 35.0))]
    throttles, pitches = zip(*trims)
    assert np.all(np.diff(throttles) > 0) and np.all(np.diff(pitches) < 0)


def test_any_shipped_aircraft_flies_with_its_band():
    agent = _agent(45.0, aircraft="c172p", v_min=30.0, v_max=60.0)
    for _ in range(int(20 / DT_SIM)):
        agent.step(np.zeros(3), DT_SIM)
    assert abs(agent.position[2] - HEIGHT) < 2.0 and abs(np.linalg.norm(agent.velocity) - 45.0) < 1.0


# --- the autopilot's steps ------------------------------------------------------------------------
# Stated in docs/models.md ("Fixed-wing autopilot"), measured on the J3Cub at 30 m/s in brackets:
# bank 0 -> 30 deg: within 2 deg after 3 s (2.0 s), overshoot at most 2 deg (0.7 deg);
# speed +3 m/s: within 0.3 m/s after 12 s (9.6 s), overshoot at most 0.3 m/s (0.02);
# height +10 m: within 1 m after 12 s (8.5 s), overshoot at most 1 m (0.5 m).


def test_bank_step_settles_in_3_s_with_at_most_2_deg_overshoot():
    agent = _agent()
    bank = math.radians(30.0)
    r = _hold(agent, Setpoint(bank, 30.0, HEIGHT), 20.0)
    assert _settle_time(r[:, 0], r[:, 1], bank, math.radians(2.0)) < 3.0
    assert r[:, 1].max() - bank < math.radians(2.0)
    # The speed and height laws hold through the roll-in (the pitch loop feels the lost lift first).
    assert np.abs(r[:, 2] - 30.0).max() < 1.0 and np.abs(r[:, 3] - HEIGHT).max() < 4.0


def test_speed_step_settles_in_12_s_with_at_most_0_3_m_s_overshoot():
    agent = _agent()
    r = _hold(agent, Setpoint(0.0, 33.0, HEIGHT), 40.0)
    assert _settle_time(r[:, 0], r[:, 2], 33.0, 0.3) < 12.0
    assert r[:, 2].max() - 33.0 < 0.3
    assert np.abs(r[:, 3] - HEIGHT).max() < 2.0  # the energy balance: speed from throttle, not from height


def test_height_step_settles_in_12_s_with_at_most_1_m_overshoot():
    agent = _agent()
    r = _hold(agent, Setpoint(0.0, 30.0, HEIGHT + 10.0), 40.0)
    assert _settle_time(r[:, 0], r[:, 3], HEIGHT + 10.0, 1.0) < 12.0
    assert r[:, 3].max() - (HEIGHT + 10.0) < 1.0
    assert np.abs(r[:, 2] - 30.0).max() < 0.5


# --- turns ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("bank_deg", [20.0, 30.0])
def test_steady_coordinated_turn_has_the_textbook_radius(bank_deg):
    agent = _agent()
    bank = math.radians(bank_deg)
    setpoint = Setpoint(bank, 30.0, HEIGHT)
    _hold(agent, setpoint, 15.0)  # roll in and settle
    xy, rolls, speeds, betas, heights = [], [], [], [], []
    for _ in range(int(30 / agent.params.fdm_dt)):
        agent.fly(setpoint)
        s = flight_state(agent.fdm)
        xy.append(agent.position[:2]), rolls.append(s.roll), betas.append(s.beta), heights.append(agent.position[2])
        speeds.append(float(np.hypot(*agent.velocity[:2])))
    radius = _circle_radius(np.array(xy))
    g = agent.fdm["accelerations/gravity-ft_sec2"] * FT  # JSBSim's gravity at the equator, 9.81 nominal
    v, phi = float(np.mean(speeds)), float(np.mean(rolls))
    assert radius == pytest.approx(v**2 / (g * math.tan(phi)), rel=0.05)
    assert radius == pytest.approx(v**2 / (g * math.tan(bank)), rel=0.05)  # the commanded bank too
    assert np.max(np.abs(betas)) < math.radians(1.0)  # coordinated: the yaw damper keeps the slip out
    # Level: the height law holds the height through the steady turn.
    assert np.max(np.abs(np.array(heights) - HEIGHT)) < 2.0


def test_lateral_acceleration_flies_the_turn_it_asks_for():
    """A left normal acceleration ``a_n`` (ENU) turns left with the radius ``v^2 / a_n``."""
    agent = _agent()
    a_n = 3.0  # m/s^2, bank atan(3 / 9.81) = 17 deg
    xy = []
    for _ in range(int(60 / DT_SIM)):
        v = agent.velocity
        s = math.hypot(v[0], v[1])
        agent.step(a_n * np.array([-v[1] / s, v[0] / s, 0.0]), DT_SIM)
        xy.append(agent.position[:2])
    xy = np.array(xy[200:])  # after 20 s of roll-in and settling
    speed = float(np.hypot(*agent.velocity[:2]))
    assert _circle_radius(xy) == pytest.approx(speed**2 / a_n, rel=0.05)
    assert flight_state(agent.fdm).roll < 0  # left: a negative bank
    assert abs(agent.position[2] - HEIGHT) < 2.0


# --- the closed loop ------------------------------------------------------------------------------

JSBSIM_DEMO = ["uav.model=jsbsim", "uav.vel=[30, 0, 0]", "uav.v_min=24", "uav.v_max=36", "uav.ux=[-0.5, 0.3]",
               "duration=20"]


def test_flies_a_closed_loop_with_a_controller_and_the_same_seed_gives_the_same_log():
    scenario = load_scenario("demo-pursuit", JSBSIM_DEMO)
    first, second = run_scenario(scenario), run_scenario(scenario)
    a, b = first.arrays(), second.arrays()
    assert a.keys() == b.keys()
    for name in a:
        if name != "solve_time":  # CPU time, not the physics
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    dist = np.linalg.norm(first.uav_pos[:, 0] - first.target_pos[:, 0], axis=1)
    assert dist[-1] < dist[0] - 300  # the PN pursuer closes in on the car at 30 m/s
    assert first.stats[0].fallbacks == 0 and first.stats[0].solves == 200


def test_a_planar_planner_flies_it_too():
    """ch5-evasive's min-max tracker plans in 2D (its FixedWing has dim 2); the aircraft flies the planar command."""
    scenario = load_scenario("ch5-evasive", ["uav.model=jsbsim", "uav.vel=[30, 0, 0]", "uav.v_min=24",
                                             "uav.v_max=36", "uav.ux=[-0.5, 0.3]", "uav.pos=[20, 30, 60]",
                                             "duration=10"])
    result = run_scenario(scenario)
    speed = np.linalg.norm(result.uav_vel[:, 0], axis=1)
    assert result.stats[0].fallbacks == 0 and result.stats[0].solves == 100
    assert np.all((speed > 24.0 - 1.0) & (speed < 36.0 + 1.0))  # inside the band the planner was given


# --- the table ------------------------------------------------------------------------------------


@pytest.mark.parametrize("override, message", [
    ("uav.autopilot.k_phi=-1", "uav.autopilot.k_phi: must be > 0, got -1.0"),
    ("uav.autopilot.pitch_max=1", "uav.autopilot.pitch_max: must be in (0, 0.785398], got 1.0"),
    ("uav.autopilot.gain=1", "uav.autopilot.gain: unknown key (allowed: climb_max, g, k_beta,"),
    ("uav.aircraft='nope'", "uav.aircraft: 'nope' is not one of JSBSim's (737, "),
    ("uav.aircraft='../J3Cub'", "uav.aircraft: must be the name of a folder of JSBSim's aircraft/, got '../J3Cub'"),
    ("uav.fdm_dt=0.1", "uav.fdm_dt: must be in (0, 0.0166667], got 0.1"),
    ("uav.bank_max='none'", "uav.bank_max: the autopilot needs a bank limit, got none"),
    ("uav.pos=[0, 0, 1]", "uav.pos: a JSBSim aircraft starts in flight, z must be >= 5 m (the ground is at z = 0)"),
    ("uav.vel=[15, 0, 0]", "uav.vel: a JSBSim aircraft starts trimmed inside its band [v_min, v_max] = [24, 36]"),
    ("wind.duration=5", "wind: not flown by a JSBSim UAV yet"),
    ("uav.fdm_dt=1e-7", "uav[0].fdm_dt: 1e-07 s is 2e+05 inner steps per plant step of 0.02 s"),
])
def test_bad_values_are_one_line_naming_the_key(override, message):
    with pytest.raises(ValueError) as info:
        load_scenario("demo-pursuit", [*JSBSIM_DEMO, override])
    assert str(info.value).startswith(message) and "\n" not in str(info.value)


def test_the_autopilot_table_loads_and_writes_back():
    scenario = load_scenario("demo-pursuit", [*JSBSIM_DEMO, "uav.autopilot.k_phi=2", "uav.aircraft='c172p'"])
    params = scenario.uav[0].params
    assert isinstance(params, JSBSimUavParams) and params.autopilot.k_phi == 2.0 and params.aircraft == "c172p"
    assert scenario_from_table(scenario_table(scenario)) == scenario


@pytest.mark.parametrize("overrides, message", [
    # An aircraft that trims nowhere: its limits cannot be derived.
    (("uav.aircraft='c310'", "uav.vel=[35, 0, 0]"),
     "uav.aircraft: c310 trims in level flight at none of 10, 15, 20, 30, 45, 70, 100, 150, 220, 300 m/s at 100 m"),
    # A start inside the band that the aircraft cannot hold: a 9.5 deg climb, beyond the J3Cub's 5.8 at full throttle.
    (("uav.vel=[30, 0, 5]",), "vel: J3Cub cannot be trimmed at 30.4138 m/s, flight path 9.46 deg, 120 m"),
])
def test_an_aircraft_that_does_not_trim_is_one_line_exit_2(tmp_path, overrides, message):
    proc = subprocess.run([sys.executable, "-m", "chase", "run", "demo-pursuit", *(f"--set={o}" for o in JSBSIM_DEMO),
                           *(f"--set={o}" for o in overrides), "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip() == f"chase: error: {message}"
    assert proc.stdout == ""  # JSBSim's own C++ line about the failed trim is silenced
    assert not (tmp_path / "out").exists()


# The real command line in a Python where `import jsbsim` fails, as it does when it is not installed.
WITHOUT_JSBSIM = "import sys; sys.modules['jsbsim'] = None; from chase.cli import main; sys.exit(main())"


def test_without_jsbsim_a_jsbsim_scenario_is_one_line_naming_the_extra(tmp_path):
    proc = subprocess.run([sys.executable, "-c", WITHOUT_JSBSIM, "run", "demo-pursuit", "--set", "uav.model=jsbsim",
                           "--out", str(tmp_path / "out")], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr == ("chase: error: uav.aircraft: model 'jsbsim' needs the jsbsim package, install the [fdm] "
                           "extra (pip install 'chase-uav[fdm]')\n")
    assert proc.stdout == "" and sorted(p.name for p in tmp_path.iterdir()) == []
