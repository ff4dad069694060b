"""The cluster trackers' watch orbit during a break-away (thesis 6.5; the cooperative pursuer and the team layer).

Geometry of the orbit aim, the team's common turning sense, and a short
closed loop of ch6-breakaway in which the trackers loiter over the hovering
cluster and keep every member inside a camera footprint.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import tomllib

from chase.models import FixedWingParams
from chase.scenarios.analysis.ch6.metrics import cluster_members, in_camera_view, team_metrics
from chase.scenarios.analysis.metrics import compute_metrics
from chase.scenarios.config.build import run_scenario
from chase.scenarios.config.scenario import data_dir, scenario_from_table
from chase.scenarios.pursuers.cooperative import orbit_aim
from chase.scenarios.pursuers.params import CooperativePursuerParams
from chase.scenarios.team.coordinator import TeamCoordinator
from chase.scenarios.team.spec import TaskAssignmentParams, TeamSpec
from chase.solvers.observation import Observation

UAV = FixedWingParams(dim=3, v_min=5.0, v_max=20.0, ux=(-3.5, 3.5), uy=(-3.5, 3.5), uz=(-0.7, 0.7), r_min=10.0)


@pytest.mark.parametrize("sense", [1.0, -1.0])
def test_from_outside_the_orbit_point_is_the_tangent_point_plus_the_lead(sense):
    centre, centre_vel = np.array([10.0, -5.0, 4.0]), np.array([0.5, -0.2, 0.0])
    p = centre + np.array([0.0, 40.0, 70.0])
    phi, aim, aim_vel = orbit_aim(p, centre, centre_vel, 15.0, 5.0, 0.0, sense)
    radial = aim - centre
    assert np.isclose(np.linalg.norm(radial[:2]), 15.0) and np.isclose(aim[2], centre[2])
    # Tangent point: the line of sight from the UAV touches the circle there.
    assert abs(np.dot((aim - p)[:2], radial[:2])) < 1e-9
    assert np.isclose(phi, math.pi / 2 + sense * math.acos(15.0 / 40.0))
    along = aim_vel - centre_vel
    assert np.isclose(np.linalg.norm(along), 5.0) and abs(np.dot(along, radial)) < 1e-9
    assert np.sign(radial[0] * along[1] - radial[1] * along[0]) == sense
    # The lead advances the point along the circle in the turning sense.
    phi_lead, _, _ = orbit_aim(p, centre, centre_vel, 15.0, 5.0, 0.4, sense)
    assert np.isclose(phi_lead - phi, sense * 0.4)


def test_inside_the_orbit_the_point_leads_the_uav_bearing():
    phi, aim, _ = orbit_aim(np.array([3.0, 0.0, 60.0]), np.zeros(3), np.zeros(3), 15.0, 5.0, 0.5, -1.0)
    assert np.isclose(phi, -0.5) and np.allclose(aim, [15 * math.cos(0.5), -15 * math.sin(0.5), 0.0])


def test_the_team_fixes_the_turning_sense_of_the_tracker_nearest_the_cluster():
    team = TeamCoordinator(TeamSpec(safety_filter=None, assignment=TaskAssignmentParams(facility=(0.0, 500.0, 0.0))),
                           3, 4, UAV, 0.2, 10)
    q = np.array([[0.0, 0.0, 5.0], [6.0, 0.0, 5.0], [0.0, 6.0, 5.0], [0.0, 60.0, 5.0]])
    w = np.array([[0.0, 0.0, 0.0]] * 3 + [[0.0, 6.0, 0.0]])
    # UAV 0 near the runaway pursues; of the trackers, UAV 2 (30 m out, clockwise) is nearer than UAV 1.
    uav_pos = np.array([[0.0, 50.0, 60.0], [-80.0, 0.0, 60.0], [32.0, 2.0, 60.0]])
    uav_vel = np.array([[0.0, 15.0, 0.0], [0.0, 10.0, 0.0], [0.0, -8.0, 0.0]])
    obs = Observation(0.0, 1, uav_pos, uav_vel, q, w, np.ones(4, bool))
    assert team.assignment(obs).uav == 0
    watch = team.watch(obs)
    assert watch.trackers == (1, 2) and watch.sense == -1.0


def test_watch_settings_validated():
    with pytest.raises(ValueError, match="watch_band: must lie above the cluster"):
        CooperativePursuerParams(watch_band=(-5.0, 20.0))
    with pytest.raises(ValueError, match=r"watch_lead: must be in \[0, 1.5708\]"):
        CooperativePursuerParams(watch_lead=2.0)


def _late_view(overrides: list[str]) -> tuple[np.ndarray, np.ndarray, dict, float]:
    """A 45 s ch6-breakaway from above the swarm, q3 breaking away at once: from 20 s after the assignment on,
    whether a tracker sees every remaining member, the trackers' horizontal offsets from the members' centre (m),
    the metrics and the watch radius."""
    with (data_dir() / "ch6-breakaway.toml").open("rb") as fh:
        table = tomllib.load(fh)
    start = ["duration=45.0", "target[2].behaviour.t_break=0.5", "uav[0].pos=[10.0, 40.0, 60.0]",
             "uav[0].vel=[0.0, 12.0, 0.0]", "uav[1].pos=[-30.0, 0.0, 70.0]", "uav[1].vel=[0.0, -8.0, 0.0]",
             "uav[2].pos=[30.0, -10.0, 70.0]", "uav[2].vel=[0.0, 8.0, 0.0]"]
    scenario = scenario_from_table(table, start + overrides)
    result = run_scenario(scenario)
    metrics = {**compute_metrics(result, scenario.metrics), **team_metrics(result, scenario.metrics)}
    assert metrics["breakaway_detected"] == 1.0
    trackers = [i for i in range(3) if i != int(metrics["breakaway_uav"])]
    late = np.flatnonzero(result.t >= metrics["breakaway_t_assign"] + 20.0)
    members = cluster_members(result)[late]
    centre = np.array([result.target_pos[k, m].mean(axis=0) for k, m in zip(late, members)])
    offset = np.linalg.norm(result.uav_pos[late][:, trackers, :2] - centre[:, None, :2], axis=2)
    seen = np.all(in_camera_view(result)[late][:, trackers, :].any(axis=1) | ~members, axis=1)
    return seen, offset, metrics, scenario.uav[1].controller.params.watch_radius


def test_watching_trackers_keep_a_hovering_cluster_in_a_footprint():
    """On the watch orbit every remaining member stays in a camera cone; aimed at the centre, the passes lose it."""
    seen, offset, metrics, radius = _late_view([])
    assert radius == 12.0
    assert np.all(seen)
    # One tracker is always nearer the centre than a U-turn's width (2 r_min = 20 m) beyond it.
    assert np.all(offset.min(axis=1) < 20.0)
    assert metrics["min_sep_uav_uav"] >= 6.0 and metrics["min_sep_uav_target_kept"] >= 10.0
    seen_centre, offset_centre, _, _ = _late_view(["uav.controller.watch_radius=none",
                                                    "uav.controller.watch_band=none"])
    assert np.mean(seen_centre) < 0.9 and offset_centre.min(axis=1).max() > 20.0
