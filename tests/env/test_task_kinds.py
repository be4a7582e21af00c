"""Task kinds beyond the palms (docs/model.md, "Task kinds"): the position of any frame the robot
file names (the head) and the centre of mass, each a DMP optimised as the palms are; their
scenario keys and errors; the iCub's shipped results unchanged to the last bit."""

from __future__ import annotations

import copy
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from helpers import scenario_raises as raises

from mtof_gym.env import MultiTaskEnv
from mtof_gym.episode import REACHED, EpisodeRunner
from mtof_gym.robots.spec import COM_KEY
from mtof_gym.scenarios.files import load_scenario
from mtof_gym.scenarios.parser import parse_scenario
from mtof_gym.scenarios.scenario import TASK_KINDS

#: Three short position tasks on the iCub: both palms forward and the head 4 cm forward, 2 cm
#: down from where it stands (-0.001, 0, 0.853) [m].
HEAD_AND_PALMS = {
    "id": "MTOF-ShortHeadAndPalms-v0",
    "robot": "iCubGazeboV2_5",
    "hold": 0.5,
    "tasks": [
        {"name": "left_hand", "frame": "l_hand", "goal": [0.30, 0.15, 0.72], "duration": 1.0},
        {"name": "right_hand", "frame": "r_hand", "goal": [0.30, -0.15, 0.72], "duration": 1.0},
        {
            "name": "head",
            "kind": "position",
            "frame": "head",
            "goal": [0.04, 0.0, 0.83],
            "duration": 1.0,
        },
    ],
}

#: A short CoM task on the iCub: 2 cm forward and 2 cm to the left at its standing height
#: (0.547 m), well inside the support polygon.
COM_SHIFT = {
    "id": "MTOF-ShortCoMShift-v0",
    "robot": "iCubGazeboV2_5",
    "hold": 0.5,
    "tasks": [{"name": "com", "kind": "com", "goal": [0.02, 0.02, 0.547], "duration": 1.0}],
}


# ---------------------------------------------------------------------- scenario keys
def test_kinds_and_task_keys():
    sc = parse_scenario(HEAD_AND_PALMS)
    assert [t.kind for t in sc.tasks] == ["position"] * 3  # "position" is the default
    assert [t.key for t in sc.tasks] == ["left_hand", "right_hand", "head"]
    assert [t.hand for t in sc.tasks] == ["left", "right", None]
    com = parse_scenario(COM_SHIFT).tasks[0]
    assert (com.kind, com.frame, com.key, com.hand) == ("com", None, COM_KEY, None)
    assert TASK_KINDS == ("position", "com")


def test_unknown_kind_names_the_key_and_the_kinds():
    data = copy.deepcopy(HEAD_AND_PALMS)
    data["tasks"][2]["kind"] = "orientation"
    raises(data, "tasks[2].kind = 'orientation'", "valid kinds: ['position', 'com']")


def test_unknown_frame_lists_the_robot_files_frames():
    data = copy.deepcopy(HEAD_AND_PALMS)
    data["tasks"][2]["frame"] = "neck_2"
    raises(
        data,
        "tasks[2].frame = 'neck_2'",
        "robot 'iCubGazeboV2_5'",
        "valid frames: ['chest', 'head', 'l_hand', 'r_hand']",
    )


def test_a_com_task_names_no_frame():
    data = copy.deepcopy(COM_SHIFT)
    data["tasks"][0]["frame"] = "head"
    raises(data, "tasks[0].frame = 'head'", "'com' task", "names no frame", "'chest', 'head'")


def test_a_position_task_needs_a_frame():
    data = copy.deepcopy(HEAD_AND_PALMS)
    del data["tasks"][2]["frame"]
    raises(data, "tasks[2]", "missing key(s) ['frame']", "valid frames", "'head'")


def test_one_com_task_at_most():
    data = copy.deepcopy(COM_SHIFT)
    data["tasks"].append({**data["tasks"][0], "name": "com_again"})
    raises(data, "at most one 'com' task")


def test_the_g1_names_its_own_head():
    data = copy.deepcopy(HEAD_AND_PALMS)
    data["robot"] = "g1"
    raises(data, "tasks[0].frame = 'l_hand'", "robot 'g1'", "'head_link'", "'torso_link'")


# ---------------------------------------------------------------------- episodes
@pytest.fixture(scope="module")
def head_env():
    env = MultiTaskEnv(parse_scenario(HEAD_AND_PALMS))
    yield env
    env.close()


def test_three_tasks_step_with_action_zero(head_env):
    env = head_env
    assert env.action_space.shape == (180,)  # 3 tasks x 3 dimensions x 4 groups x 5 kernels
    assert env.observation_space.shape == (21,)
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs[14:17], env.runner.simulator.task_start[2])  # head start
    _, reward, terminated, _, info = env.step(np.zeros(180))
    assert terminated and np.isfinite(reward)
    assert info["termination_reason"] is None and not info["fell"]
    assert set(info["final_errors"]) == {"left_hand", "right_hand", "head"}
    assert max(info["final_errors"].values()) < REACHED and info["success"]
    rec = env.last_result.recording
    assert rec.tasks == ("left_hand", "right_hand", "head")
    head_site = env.runner.simulator.model.site("head").id
    assert env.runner.simulator._task_sites[2] == head_site
    assert "head_x" in rec.to_dataframe().columns


def test_a_com_task_moves_the_centre_of_mass():
    runner = EpisodeRunner(parse_scenario(COM_SHIFT))
    ctrl = runner.simulator.controller
    assert ctrl._standing.com is None  # the scenario's CoM task replaces the standing CoM x-y
    np.testing.assert_allclose(runner.starts[0], runner.simulator.task_start[0])
    result = runner.run()
    rec = result.recording
    assert rec.termination_reason is None and not rec.fell
    assert rec.tasks == (COM_KEY,)
    np.testing.assert_array_equal(rec.position[0], rec.com)  # the CoM task records the CoM
    assert result.final_errors["com"] < 0.01
    assert np.linalg.norm(rec.com[-1, :2] - rec.com[0, :2]) > 0.025  # it moved (2.8 cm)


def test_standing_keeps_its_com_target_without_a_com_task(robot_assets):
    from mtof_gym.control.controller import ControllerConfig, WholeBodyController

    ctrl = WholeBodyController(robot_assets, ControllerConfig(), ("head",), 2e-3)
    assert ctrl._standing.com is not None
    with pytest.raises(ValueError, match=r"unknown task 'nose'.*'head', 'com'\]"):
        WholeBodyController(robot_assets, ControllerConfig(), ("nose",), 2e-3)


def _checked_step(env_id: str) -> tuple[tuple[int, ...], dict]:
    """A shipped env through Gymnasium's checker (warnings as errors), then one step with action
    0: its action shape and the step's info."""
    env = gym.make(env_id)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env.unwrapped)
        env.reset(seed=0)
        *_, info = env.step(np.zeros(env.action_space.shape))
        return env.action_space.shape, info
    finally:
        env.close()


def test_head_and_palms_is_shipped_and_checked():
    sc = load_scenario("MTOF-HeadAndPalms-v2")
    assert [t.key for t in sc.tasks] == ["left_hand", "right_hand", "head"]
    assert sc.success_goals == ("left_hand", "right_hand", "head")
    shape, info = _checked_step("MTOF-HeadAndPalms-v2")
    assert shape == (180,)
    assert info["termination_reason"] is None and not info["fell"]


def test_g1_com_shift_is_shipped_and_checked(g1_robot):
    sc = load_scenario("MTOF-G1-CoMShift-v2")
    assert [t.key for t in sc.tasks] == [COM_KEY, "right_hand"]
    _, info = _checked_step("MTOF-G1-CoMShift-v2")
    assert info["termination_reason"] is None and not info["fell"] and info["success"]
    for name in ("com", "right_hand"):
        alone = MultiTaskEnv(sc.with_tasks([name]))
        alone.reset(seed=0)
        *_, info = alone.step(np.zeros(alone.action_space.shape))
        assert info["final_errors"][name] < REACHED, name
