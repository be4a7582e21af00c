"""Whether goals can be held at once (``mtof_gym.sim.holding``): known answers.

- the upper-body joints are the torso, arms and neck, never a leg joint;
- started at the standing pose with the references on the palms' own positions, the
  controller holds them (the robot standing still);
- an IK that lets the pelvis turn reaches the first releases' test-case-1 goals by turning it
  far (about 1.2 rad), a posture the controller does not keep; with the pelvis held the IK
  misses them by centimetres;
- a start configuration of the wrong shape is refused before anything is simulated;
- the static IK reaches reachable goals, settles short of one out of reach, and keeps the torso
  off its stops when asked.
"""

from __future__ import annotations

import numpy as np
import pytest

from mtof_gym.episode import REACHED
from mtof_gym.robots.assets import assets
from mtof_gym.sim.holding import (
    hold_configuration,
    holdable,
    joint_ik,
    pelvis_turn,
    static_ik,
    upper_body_joints,
)
from mtof_gym.sim.simulator import Simulator

#: The goals of test case 1 up to this release: jointly reachable only with the pelvis turned.
OLD_LEFT, OLD_RIGHT = [0.33, -0.20, 0.90], [-0.02, -0.15, 0.82]


def test_upper_body_joints_are_torso_arms_and_neck():
    names = upper_body_joints()
    assert {"torso_pitch", "torso_roll", "torso_yaw", "l_elbow", "r_shoulder_pitch"} <= set(names)
    assert not any(k in n for n in names for k in ("hip", "knee", "ankle"))


def test_pelvis_turn_is_zero_at_the_standing_pose():
    assert pelvis_turn(assets().q0) == pytest.approx(0.0, abs=1e-9)


def test_the_controller_holds_the_standing_pose():
    sim = Simulator(assets(), ("left_hand", "right_hand"))
    goals = {"left_hand": sim.task_start[0], "right_hand": sim.task_start[1]}
    hold = hold_configuration(assets().q0, goals, duration=0.5)
    assert hold["termination_reason"] is None
    assert max(hold["final_errors"].values()) < 0.005
    assert holdable(hold)


def test_pelvis_free_ik_turns_the_pelvis_and_the_controller_does_not_keep_it():
    free = joint_ik(OLD_LEFT, OLD_RIGHT, starts=4, pelvis_weight=0.0)
    assert max(free["left"], free["right"]) < 0.01
    assert free["pelvis_turn"] > 0.5
    held = joint_ik(OLD_LEFT, OLD_RIGHT, starts=4, pelvis_weight=1.0)
    assert held["pelvis_turn"] < 0.05
    assert max(held["left"], held["right"]) > REACHED  # 3.6 cm from 4 starts


def test_joint_ik_rejects_bad_arguments():
    with pytest.raises(ValueError, match="starts=0"):
        joint_ik(OLD_LEFT, OLD_RIGHT, starts=0)
    with pytest.raises(ValueError, match=r"spread=1\.5"):
        joint_ik(OLD_LEFT, OLD_RIGHT, spread=1.5)


def test_a_start_of_the_wrong_shape_is_refused():
    sim = Simulator(assets(), ("left_hand",))
    with pytest.raises(ValueError, match=r"start has shape \(3,\)"):
        sim.reset(np.zeros(3))


def test_a_posture_that_is_a_fall_is_a_result():
    q = assets().q0.copy()
    q[2] -= 0.3  # the base 30 cm lower: below the fall height at the first tick
    hold = hold_configuration(q, {"left_hand": [0.3, 0.1, 0.7]}, duration=0.1)
    assert hold["termination_reason"] == "fall" and not holdable(hold)
    assert hold["final_errors"]["left_hand"] == float("inf")


def test_ik_holds_a_further_goal_and_is_judged_by_its_worst_error():
    """A head goal 5 cm below where the head stands pulls the IK down; the best start is the one
    whose largest error (palms and head) is smallest."""
    stand = static_ik(OLD_LEFT, OLD_RIGHT, iterations=1, others={})
    assert stand["others"] == {}
    sim = Simulator(assets(), ("head",))
    head = np.asarray(sim.task_start[0], float)
    res = joint_ik(OLD_LEFT, OLD_RIGHT, starts=2, pelvis_weight=1.0,
                   others={"head": head - [0.0, 0.0, 0.05]})  # fmt: skip
    assert set(res["others"]) == {"head"} and res["others"]["head"] < 0.05
    assert all(len(p) == 3 for p in res["per_start"])  # left, right, head
    best = max(res["left"], res["right"], res["others"]["head"])
    assert best == min(max(p) for p in res["per_start"])


#: A torso margin [rad] (the probes' END_MARGIN).
MARGIN = 0.05


def test_static_ik_reaches_reachable_goals():
    ik = static_ik(np.array([0.30, 0.15, 0.70]), np.array([0.30, -0.15, 0.70]), iterations=200)
    assert ik["qp_error"] is None and max(ik["left"], ik["right"]) < 1e-4
    assert max(ik["left"], ik["right"]) < 0.01  # jointly reachable
    assert ik["foot_drift"] < 1e-4 and ik["com_error_xy"] < 1e-4
    assert len(ik["torso"]) == 3


def test_static_ik_does_not_reach_a_goal_out_of_reach():
    ik = static_ik(np.array([1.0, 0.15, 0.70]), np.array([0.30, -0.15, 0.70]), iterations=100)
    # The damped IK settles on the compromise (the left palm 0.25 m short) instead of diverging.
    assert ik["left"] > 0.2


def test_static_ik_torso_margin_keeps_the_torso_off_its_stops():
    """A pair that the IK reaches only with the torso on its stops: with a margin the torso
    stays 0.05 rad inside them."""
    left, right = np.array([0.36, -0.20, 0.90]), np.array([-0.05, -0.15, 0.78])
    free = static_ik(left, right, iterations=200)
    kept = static_ik(left, right, iterations=200, torso_margin=MARGIN)
    limits = np.array([[-0.3491, 1.2217], [-0.5236, 0.5236], [-0.8727, 0.8727]])
    torso = np.array(kept["torso"])
    assert np.all(torso >= limits[:, 0] + MARGIN - 1e-6)
    assert np.all(torso <= limits[:, 1] - MARGIN + 1e-6)
    assert np.min(np.abs(np.array(free["torso"])[:, None] - limits)) < 1e-3  # free: on a stop
    assert kept["torso_margin"] == MARGIN
