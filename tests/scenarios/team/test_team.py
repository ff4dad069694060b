"""The chapter 6 team layer: broadcasts, cluster, sticky task assignment, the filter's released pair,
the swarm roster, and the [team] table's load-time checks."""
from __future__ import annotations

import math

import numpy as np
import pytest
import tomllib

from chase.models import FixedWingParams
from chase.scenarios.config.scenario import data_dir, scenario_from_table
from chase.scenarios.evaders.flocking import SwarmParams, swarm_accelerations
from chase.scenarios.evaders.swarm import (
    BreakawayMember,
    BreakawayParams,
    SwarmBehaviourParams,
    SwarmMember,
    SwarmRoster,
)
from chase.scenarios.pursuers.params import CooperativePursuerParams
from chase.scenarios.team.cluster import cluster_geometry
from chase.scenarios.team.coordinator import TeamCoordinator
from chase.scenarios.team.spec import SafetyFilterSpec, TaskAssignmentParams, TeamSpec
from chase.scenarios.team.task_assignment import suitability
from chase.solvers.observation import Observation

UAV = FixedWingParams(dim=3, v_min=5.0, v_max=20.0, ux=(-3.5, 3.5), uy=(-3.5, 3.5), uz=(-0.7, 0.7), r_min=10.0)
FACILITY = (0.0, 500.0, 0.0)


def _obs(t, index, uav_pos, uav_vel, target_pos, target_vel, active=None):
    active = np.ones(len(target_pos), bool) if active is None else active
    return Observation(t, index, uav_pos, uav_vel, target_pos, target_vel, active)


def test_teammates_are_predicted_from_the_previous_broadcast_whatever_the_order():
    team = TeamCoordinator(TeamSpec(safety_filter=None), 3, 1, UAV, 0.2, 10)
    pos = np.array([[0.0, 0.0, 50.0], [40.0, 0.0, 50.0], [0.0, 40.0, 55.0]])
    vel = np.array([[10.0, 0.0, 0.0], [0.0, 12.0, 0.0], [-8.0, 3.0, 0.5]])
    target = (np.zeros((1, 3)), np.zeros((1, 3)))
    H = 2.0
    # Before any broadcast: the current state at constant velocity.
    p0, v0 = team.teammates(_obs(0.0, 0, pos, vel, *target), H)
    assert np.allclose(p0, pos[1:] + vel[1:] * H) and np.allclose(v0, vel[1:])
    u = np.array([[1.0, -2.0, 0.1], [0.5, 0.5, 0.0], [-3.0, 1.0, -0.2]])
    flown = team.commands(0, 0.0, pos, vel, *target, np.ones(1, bool), u, [])
    assert np.allclose(flown, u)  # no filter: flown as commanded
    # 0.2 s later, the real states have moved on; the teammates still fly the broadcast plans.
    later = pos + vel * 0.2
    tau, h = 0.2 + H, H
    expected = pos + vel * h + 0.5 * u * h**2 + (vel + u * h) * (tau - h)
    for i in (2, 0, 1):
        mates = [j for j in range(3) if j != i]
        p, v = team.teammates(_obs(0.2, i, later, vel, *target), H)
        assert np.allclose(p, expected[mates]) and np.allclose(v, (vel + u * h)[mates])


def _swarm():
    """A 6-target ring around (0, 0, 20) and target 6 far out, heading for the facility."""
    ring = [[10 * math.cos(a), 10 * math.sin(a), 20.0] for a in np.linspace(0, 2 * np.pi, 6, endpoint=False)]
    pos = np.array(ring + [[0.0, 150.0, 20.0]])
    vel = np.tile([1.0, 0.0, 0.0], (7, 1))
    vel[6] = [0.0, 6.0, 0.0]
    return pos, vel


def test_assignment_goes_to_the_most_suitable_uav_and_holds_until_the_target_is_out():
    params = TaskAssignmentParams(facility=FACILITY)
    team = TeamCoordinator(TeamSpec(safety_filter=None, assignment=params), 3, 7, UAV, 0.2, 10)
    q, w = _swarm()
    uav_pos = np.array([[0.0, 0.0, 80.0], [0.0, -300.0, 80.0], [60.0, 60.0, 80.0]])
    uav_vel = np.array([[0.0, 18.0, 0.0], [0.0, 20.0, 0.0], [-10.0, -10.0, 0.0]])
    a = team.assignment(_obs(0.0, 0, uav_pos, uav_vel, q, w))
    assert a is not None and a.target == 6
    assert a.uav == int(np.argmax(suitability(uav_pos, uav_vel, q[6], params))) == 0
    cluster = team.cluster(_obs(0.0, 1, uav_pos, uav_vel, q, w))
    geometry = cluster_geometry(q[:6])
    assert list(cluster.members) == [0, 1, 2, 3, 4, 5]
    assert np.allclose(cluster.centre, [*geometry.centroid, 20.0]) and np.allclose(cluster.velocity, [1, 0, 0])
    # It rejoins the cluster: the assignment holds (no chattering between pursuer and trackers).
    q2 = q.copy()
    q2[6] = [5.0, 5.0, 20.0]
    assert team.assignment(_obs(0.2, 2, uav_pos, uav_vel, q2, w)).uav == 0
    # Neutralised: released, and the cluster is what is left.
    active = np.ones(7, bool)
    active[6] = False
    assert team.assignment(_obs(0.4, 0, uav_pos, uav_vel, q2, w, active)) is None
    assert len(team.cluster(_obs(0.4, 0, uav_pos, uav_vel, q2, w, active)).members) == 6


def test_the_filter_releases_only_the_pursuer_and_its_target():
    params = TaskAssignmentParams(facility=FACILITY)
    spec = TeamSpec(safety_filter=SafetyFilterSpec(steps=5), assignment=params)
    team = TeamCoordinator(spec, 2, 7, UAV, 0.2, 10)
    q, w = _swarm()
    # UAV 0 is the most suitable (close and flying at target 6); UAV 1 sits 6 m from target 0 of the cluster.
    uav_pos = np.array([q[6] + [0.0, -6.0, 0.0], q[0] + [0.0, -6.0, 0.0]])
    uav_vel = np.array([[0.0, 10.0, 0.0], [0.0, 10.0, 0.0]])
    team.assignment(_obs(0.0, 0, uav_pos, uav_vel, q, w))
    u = team.commands(0, 0.0, uav_pos, uav_vel, q, w, np.ones(7, bool), np.zeros((2, 3)), [])
    assert np.allclose(u[0], 0.0, atol=1e-7)  # allowed to close on the target it intercepts
    assert np.linalg.norm(u[1]) > 1.0  # pushed away from a cluster member
    log = team.log(1, np.array([True]))
    assert (log.pursuer[0], log.pursued[0]) == (0, 6) and log.filter_active[0] > 0


def test_a_break_away_member_leaves_the_flock_at_its_time():
    roster = SwarmRoster()
    gains = SwarmBehaviourParams()
    members = [SwarmMember(gains, roster) for _ in range(3)]
    leaver = BreakawayMember(BreakawayParams(t_break=10.0, facility=FACILITY, v_break=6.0), roster, 3)
    q = np.array([[0.0, 0.0, 20.0], [5.0, 0.0, 20.0], [0.0, 5.0, 21.0], [3.0, 3.0, 19.0]])
    w = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.5, 0.5, 0.0], [0.0, 0.0, 0.3]])
    uavs = np.array([[60.0, 0.0, 80.0]])
    before = np.array([m.command(_obs(5.0, j, q, w, uavs, np.zeros((1, 3)))) for j, m in enumerate(members)])
    assert np.allclose(before, swarm_accelerations(q, w, uavs, gains)[:3])
    after = np.array([m.command(_obs(10.0, j, q, w, uavs, np.zeros((1, 3)))) for j, m in enumerate(members)])
    assert np.allclose(after, swarm_accelerations(q[:3], w[:3], uavs, gains))
    dash = leaver.command(_obs(10.0, 3, q, w, uavs, np.zeros((1, 3))))
    heading = (np.array(FACILITY) - q[3]) / np.linalg.norm(np.array(FACILITY) - q[3])
    assert np.allclose(dash, 1.0 * (6.0 * heading - w[3]))
    assert isinstance(leaver.params, SwarmParams)


def _coop_table() -> dict:
    with (data_dir() / "ch6-coop-single.toml").open("rb") as fh:
        return tomllib.load(fh)


@pytest.mark.parametrize("overrides, match", [
    (["uav.controller.w1=0.6"], r"uav\[0\]\.controller\.w1: w1 \+ w2 \+ w3 must equal 1"),
    (["team.safety_filter.d_min_uav=-6.0"], r"team\.safety_filter\.d_min_uav: must be > 0"),
    (["uav[1].controller.d_min_target=-1.0"], r"uav\[1\]\.controller\.d_min_target: must be > 0"),
    (["team.focal_lengths=[0.05, 0.06]"], r"team\.focal_lengths: must have one entry per UAV \(3\), got 2"),
    (["team.focal_lengths=[0.05, -0.06, 0.07]"], r"team\.focal_lengths\[1\]: must be > 0"),
    (["uav[2].r_min=20.0"], r"uav\[2\]: the safety filter needs every UAV on the airframe of uav\[0\]"),
    (["team.assignment.k=0.01"], r"team\.assignment: a break-away needs a cluster of at least 2 targets"),
    (["uav.controller.pursue_band=[3.0, 1.0]"], r"pursue_band: must satisfy lo <= hi"),
])
def test_bad_cooperative_inputs_rejected_at_load_with_one_line(overrides, match):
    with pytest.raises(ValueError, match=match) as err:
        scenario_from_table(_coop_table(), overrides)
    assert "\n" not in str(err.value)


def test_cooperative_controllers_need_a_team_table():
    table = _coop_table()
    del table["team"]
    with pytest.raises(ValueError, match=r"team: uav\[0\] has a cooperative controller, which needs a \[team\]"):
        scenario_from_table(table)


def test_pursuit_weights_validated():
    with pytest.raises(ValueError, match="pursue_w1"):
        CooperativePursuerParams(pursue_w1=0.8, pursue_w3=0.3)
