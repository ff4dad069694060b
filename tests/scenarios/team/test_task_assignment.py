"""Break-away task assignment (6.32-6.33, Algorithm 4 corrected) on hand-made engagements."""
from __future__ import annotations

import math

import numpy as np
import pytest

from chase.scenarios.team.spec import TaskAssignmentParams
from chase.scenarios.team.task_assignment import (
    assign_pursuit,
    breakaway_assignment,
    detect_breakaway,
    risk,
    suitability,
)

FACILITY = (0.0, 500.0, 0.0)


def _swarm():
    """A tight 6-target cluster around (0, 0, 20) and target 6 on its way to the facility."""
    ring = [[10 * math.cos(a), 10 * math.sin(a), 20.0] for a in np.linspace(0, 2 * np.pi, 6, endpoint=False)]
    pos = np.array(ring + [[0.0, 150.0, 20.0]])
    vel = np.tile([1.0, 0.0, 0.0], (7, 1))
    vel[6] = [0.0, 6.0, 0.0]
    return pos, vel


def test_risk_is_exponential_in_facility_distance():
    p = TaskAssignmentParams(facility=FACILITY, k=0.01)
    r = risk([[0.0, 500.0, 0.0], [0.0, 400.0, 0.0], [300.0, 900.0, 0.0]], p)
    assert np.allclose(r, [1.0, math.exp(-1.0), math.exp(-5.0)])


def test_highest_risk_target_chosen_not_the_lowest():
    pos, _ = _swarm()
    uavs = np.array([[0.0, -100.0, 80.0], [50.0, 0.0, 80.0]])
    a = assign_pursuit(uavs, np.tile([15.0, 0.0, 0.0], (2, 1)), pos, TaskAssignmentParams(facility=FACILITY))
    assert a.target == 6 == int(np.argmax(a.risk))
    assert a.target != int(np.argsort(a.risk)[0])  # Algorithm 4 as printed


def test_most_suitable_uav_pursues():
    p = TaskAssignmentParams(facility=FACILITY)
    target = np.array([0.0, 150.0, 20.0])
    uav_pos = np.array([[0.0, 0.0, 80.0],      # close, flying at the target, fast
                        [0.0, -400.0, 80.0],   # far
                        [0.0, 100.0, 80.0]])   # closest, but flying away slowly
    uav_vel = np.array([[0.0, 18.0, 0.0], [0.0, 20.0, 0.0], [0.0, -6.0, 0.0]])
    s = suitability(uav_pos, uav_vel, target, p)
    by_hand = []
    for x, v in zip(uav_pos, uav_vel):
        los = target - x
        d = np.linalg.norm(los)
        f_int = 0.5 * (1 + los @ v / (d * np.linalg.norm(v)))
        by_hand.append(0.5 * math.exp(-d / 200) + 0.2 * min(1, np.linalg.norm(v) / 20) + 0.3 * f_int)
    assert np.allclose(s, by_hand)
    a = assign_pursuit(uav_pos, uav_vel, [target], p)
    assert (a.target, a.uav, a.trackers) == (0, 0, (1, 2))
    # Only proximity counts: the closest UAV goes, whatever its heading.
    proximity_only = TaskAssignmentParams(facility=FACILITY, w_pos=1, w_vel=0, w_int=0)
    near = assign_pursuit(uav_pos, uav_vel, [target], proximity_only)
    assert near.uav == 2


def test_detection_and_assignment():
    pos, vel = _swarm()
    p = TaskAssignmentParams(facility=FACILITY)
    assert detect_breakaway(pos, vel, p).tolist() == [6]
    uavs = np.array([[0.0, -50.0, 80.0], [0.0, 100.0, 80.0], [200.0, 0.0, 80.0]])
    uav_vel = np.array([[15.0, 0.0, 0.0], [0.0, 15.0, 0.0], [-15.0, 0.0, 0.0]])
    a = breakaway_assignment(uavs, uav_vel, pos, vel, p)
    assert a is not None and (a.target, a.uav) == (6, 1)
    # Same distance from the cluster but flying away from the facility: not a break-away.
    vel[6] = [0.0, -6.0, 0.0]
    assert detect_breakaway(pos, vel, p).size == 0
    assert breakaway_assignment(uavs, uav_vel, pos, vel, p) is None
    # Heading for the facility but still inside the cluster: not a break-away either.
    pos[6], vel[6] = [0.0, 15.0, 20.0], [0.0, 6.0, 0.0]
    assert detect_breakaway(pos, vel, p).size == 0
    assert detect_breakaway(pos[:1], vel[:1], p).size == 0


@pytest.mark.parametrize("kwargs, match", [
    (dict(w_pos=0.5, w_vel=0.5, w_int=0.5), "must equal 1"),
    (dict(w_pos=-0.2, w_vel=0.9, w_int=0.3), "w_pos"),
    (dict(k=0.0), "k"),
    (dict(facility=(0.0, 1.0)), "facility"),
])
def test_bad_params_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        TaskAssignmentParams(**kwargs)


def test_bad_candidates_rejected():
    pos, _ = _swarm()
    with pytest.raises(ValueError, match="candidates"):
        assign_pursuit(pos[:1], np.ones((1, 3)), pos, TaskAssignmentParams(), candidates=[])
