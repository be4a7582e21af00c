"""The whole-body controller: it holds the idle robot still, explains its failures, avoids the
torso's stops only near them, and rejects bad options with the valid choices. The tests that
take ``each_robot`` run for every shipped robot (the same controller, options and gains)."""

from __future__ import annotations

import numpy as np
import pytest

from mtof_gym.control.controller import (
    CONSTRAINT_FAMILIES,
    ControllerConfig,
    WholeBodyController,
)
from mtof_gym.episode import AT_STOP, torso_margins
from mtof_gym.sim.recording import Recording
from mtof_gym.sim.simulator import SimulationConfig, Simulator

NO_SETTLE = SimulationConfig(settle=0.0)


def _hold(sim: Simulator, duration: float) -> Recording:
    n = sim.n_ticks(duration)
    refs = np.zeros((len(sim.tasks), n, 3, 3))
    refs[:, :, 0, :] = sim.task_start[:, None, :]
    return sim.rollout(refs)


@pytest.fixture(scope="module")
def idle_recs(each_robot) -> dict[str, Recording]:
    """10 s standing alone and 10 s with both palms held where they start, no settle."""
    return {
        "standing": _hold(Simulator(each_robot, tasks=(), config=NO_SETTLE), 10.0),
        "held": _hold(
            Simulator(each_robot, tasks=("left_hand", "right_hand"), config=NO_SETTLE), 10.0
        ),
    }


@pytest.mark.parametrize("case", ["standing", "held"])
def test_idle_robot_holds_its_posture_10s(case, idle_recs):
    """No task asks for motion: no fall, torso within 0.1 rad, waist within 1 cm, slip < 5 mm."""
    rec = idle_recs[case]
    assert rec.termination_reason is None and not rec.fell
    assert np.abs(rec.torso - rec.torso[0]).max() < 0.1
    assert np.abs(rec.waist[:, 2] - rec.waist[0, 2]).max() < 0.01
    assert np.linalg.norm(rec.feet[:, :, :2] - rec.feet[:, :1, :2], axis=2).max() < 5e-3
    assert rec.joint_limit_relaxations == 0


def test_held_palms_stay_where_they_start(idle_recs):
    held = idle_recs["held"]
    start = held.position[:, 0]
    assert np.linalg.norm(held.position[:, -1] - start, axis=1).max() < 5e-3


def test_standing_pose_puts_the_com_over_the_middle_of_the_feet(each_robot):
    from mtof_gym.robots.assets import build_placo_robot

    robot = build_placo_robot(each_robot.urdf)
    robot.state.q = each_robot.q0
    robot.update_kinematics()
    feet = [robot.get_T_world_frame(c.frame)[:3, 3] for c in each_robot.contacts.values()]
    np.testing.assert_allclose(robot.com_world()[:2], np.mean(feet, axis=0)[:2], atol=1e-4)
    for foot in feet:
        assert abs(foot[2]) < 1e-4  # the iCub URDF's two soles differ in height by 27 um


def test_failed_qp_is_explained(robot_assets, min_jerk_references):
    """An impossible reach ends in a failed QP whose cause names constraint families."""
    sim = Simulator(robot_assets, tasks=("left_hand",), config=SimulationConfig(settle=0.2))
    refs = min_jerk_references(sim, [[1.5, 0.0, 0.6]], [0.5], 1.0)
    rec = sim.rollout(refs)
    assert rec.termination_reason in ("qp_failure", "fall")
    if rec.termination_reason == "qp_failure":
        assert rec.qp_failure_detail
        valid = (*CONSTRAINT_FAMILIES, "combined", "unknown")
        assert set(rec.qp_failure_detail) <= set(valid)
        assert "joint_limits" not in rec.qp_failure_detail  # that one is relaxed, not a failure
    # The next episode on the same simulator is not affected by the failed one.
    near = min_jerk_references(sim, [[0.26, 0.20, 0.70]], [0.5], 0.6)
    first = sim.rollout(near)
    sim.rollout(refs)
    again = sim.rollout(near)
    np.testing.assert_array_equal(again.position, first.position)
    assert first.termination_reason is None


def test_diagnosis_of_a_feasible_qp_names_every_family(robot_assets):
    """Relaxing any family of a feasible QP leaves it feasible (the diagnosis is a re-solve)."""
    ctrl = WholeBodyController(robot_assets, ControllerConfig(), ("left_hand",), 2e-3)
    q, v = robot_assets.q0.copy(), np.zeros(ctrl.robot.model.nv)
    ctrl.reset(q, v)
    assert ctrl.diagnose_failure() == CONSTRAINT_FAMILIES
    assert ctrl.solve(q, v) is not None  # and the relaxations were put back


def test_limit_avoidance_is_silent_away_from_the_stops(each_robot):
    ctrl = WholeBodyController(each_robot, ControllerConfig(), (), 2e-3)
    # By default the avoidance acts on the robot file's torso-like joints.
    assert [e[0] for e in ctrl._limits.entries] == list(each_robot.torso_joints)
    q = each_robot.q0.copy()
    ctrl.reset(q, np.zeros(ctrl.robot.model.nv))
    ctrl._limits.update(q)
    assert [e[5] for e in ctrl._limits.entries] == [0.0, 0.0, 0.0]
    _, iq, _, hi, _, _ = ctrl._limits.entries[2]  # torso yaw
    band = ctrl.config.limit_band
    q[iq] = hi - band / 2
    ctrl._limits.update(q)
    assert ctrl._limits.entries[2][5] == pytest.approx(ctrl.config.limit_weight / 4)
    q[iq] = hi + 0.01
    ctrl._limits.update(q)
    assert ctrl._limits.entries[2][5] == pytest.approx(ctrl.config.limit_weight)


def test_limit_avoidance_falls_silent_again_when_the_joint_leaves_the_band(robot_assets):
    ctrl = WholeBodyController(robot_assets, ControllerConfig(), (), 2e-3)
    q = robot_assets.q0.copy()
    ctrl.reset(q, np.zeros(ctrl.robot.model.nv))
    _, iq, lo, _, _, _ = ctrl._limits.entries[0]
    q[iq] = lo + ctrl.config.limit_band / 2
    ctrl._limits.update(q)
    assert ctrl._limits.entries[0][5] == pytest.approx(ctrl.config.limit_weight / 4)
    q[iq] = lo + 2 * ctrl.config.limit_band
    ctrl._limits.update(q)
    assert ctrl._limits.entries[0][5] == 0.0


@pytest.mark.parametrize("tasks", [(), ("left_hand", "right_hand")])
def test_the_previous_qp_settings_solve_the_same_problem(robot_assets, tasks):
    """Dropping the contact regularisation that doubled placo's own, and passing the
    equalities to qpmad instead of eliminating them, change the torques by round-off and by the
    1e-8 regularisation alone: within 1e-3 N m of each other at the standing pose, with a
    reach's references set (placo's problem: ``rewrite_equalities`` as asked)."""
    from mtof_gym.defaults import PREVIOUS_QP_SETTINGS

    torques = []
    configs = (ControllerConfig(), ControllerConfig(**PREVIOUS_QP_SETTINGS))
    for config in (*configs, ControllerConfig(eliminate_equalities=False)):
        ctrl = WholeBodyController(robot_assets, config, tasks, 2e-3)
        assert ctrl.solver.problem.rewrite_equalities is config.eliminate_equalities
        q, v = robot_assets.q0.copy(), np.zeros(ctrl.robot.model.nv)
        ctrl.reset(q, v)
        if tasks:  # each palm's reference 1 cm ahead, moving and accelerating
            ahead = np.array([0.01, 0.0, 0.0])
            refs = [[ctrl.task_position(k) + ahead, [0.1, 0, 0], [1.0, 0.5, 0]] for k in tasks]
            ctrl.set_references(np.array(refs))
        tau = ctrl.solve(q, v)
        assert tau is not None
        torques.append(tau)
    assert np.abs(torques[0]).max() > 1.0  # gravity is held: a real solve, not zeros
    np.testing.assert_allclose(torques[0], torques[1], atol=1e-3)
    np.testing.assert_allclose(torques[0], torques[2], atol=1e-3)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"torque_reference": "gravity"}, r"torque_reference='gravity'.*\['zero', 'previous'\]"),
        ({"limit_joints": ("torso_twist",)}, r"limit_joints: unknown joint 'torso_twist'"),
        ({"contact_regularisation": -1.0}, r"contact_regularisation=-1.0 must be >= 0"),
    ],
)
def test_bad_controller_options_raise(robot_assets, options, match):
    with pytest.raises(ValueError, match=match):
        WholeBodyController(robot_assets, ControllerConfig(**options), (), 2e-3)


def test_torso_margins_of_a_known_recording():
    t = np.arange(0.0, 3.0, 0.5)  # 6 ticks
    torso = np.zeros((6, 3))
    torso[:, 2] = [0.0, 0.1, 0.86, 0.86, 0.80, 0.75]  # yaw reaches its stop (0.8727), comes back
    rec = Recording(
        t=t,
        tasks=(),
        position=np.zeros((0, 6, 3)),
        reference=np.zeros((0, 6, 3)),
        active=np.zeros((0, 6), bool),
        deactivated_at={},
        torso=torso,
        com=np.zeros((6, 3)),
        waist=np.zeros((6, 3)),
        feet=np.zeros((2, 6, 3)),
        contact_force=np.zeros((6, 2)),
        qpos=np.zeros((6, 1)),
        torso_range=np.array([[-0.35, 1.22], [-0.52, 0.52], [-0.8727, 0.8727]]),
    )
    m = torso_margins(rec, hold=1.0)
    assert m["torso_limit_fraction"] == pytest.approx(2 / 6)  # within AT_STOP of the stop
    assert 0.8727 - 0.86 < AT_STOP
    assert m["torso_end_margin"] == pytest.approx(0.8727 - 0.75)
    assert m["hold_drift"] == pytest.approx(0.86 - 0.75)  # last 1 s: ticks at 1.5, 2.0, 2.5 s
