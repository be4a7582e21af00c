"""Tests of mtof_gym.dm_env_face: dm_env's own conformance checks, the time-step semantics
(FIRST / LAST, step after LAST), rewards and infos equal to the Gym env's, specs against the Gym
spaces, seeding, closing and the errors.

Episodes use the short scenario (0.1 s settle) except one reward check on a shipped id; the
file runs in under 10 s.
"""

from __future__ import annotations

import os
import subprocess
import sys
import unittest

import dm_env
import gymnasium as gym
import numpy as np
import pytest
from dm_env import specs, test_utils
from gymnasium.utils.env_checker import data_equivalence
from helpers import REPO_ROOT as REPO

import mtof_gym
from mtof_gym.dm_env_face import DmEnvFace, _box_spec, to_dm_env

ALL_IDS = (*mtof_gym.ENV_IDS, "MTOF-Scenario-v1")


@pytest.fixture(scope="module")
def short_kwargs(short_scenario_file) -> dict:
    return {"scenario": str(short_scenario_file), "settle": 0.1}


def kwargs_for(env_id: str, short_kwargs: dict) -> dict:
    """Env kwargs of an id: "MTOF-Scenario-v1" gets the short scenario file."""
    return dict(short_kwargs) if env_id == "MTOF-Scenario-v1" else {}


def small_action(shape: tuple[int, ...], seed: int = 0, scale: float = 0.05) -> np.ndarray:
    return scale * np.random.default_rng(seed).uniform(-1.0, 1.0, shape)


# ---------------------------------------------------------------------- dm_env's conformance
class TestDmEnvConformance(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """dm_env's own contract checks (``dm_env.test_utils.EnvironmentTestMixin``) on the face.

    The mixin builds a new face per test (``make_object_under_test``, in ``setUp``) and closes
    it in ``tearDown``. Its default action sequence is 20 steps, run twice; here it is three
    (LAST, then FIRST with the action ignored, then LAST), enough to check the end-of-episode
    contract at a few tenths of a second per episode.
    """

    @pytest.fixture(autouse=True)
    def _short_scenario(self, short_kwargs):
        # pytest fixtures run before unittest's setUp, so make_object_under_test can use this.
        self.env_kwargs = short_kwargs

    def make_object_under_test(self) -> DmEnvFace:
        return to_dm_env("MTOF-Scenario-v1", seed=0, **self.env_kwargs)

    def make_action_sequence(self):
        shape = self.environment.action_spec().shape
        for seed in range(3):
            yield small_action(shape, seed)

    def test_episode_is_first_then_last(self):
        first = self.reset_environment()
        last = self.step_environment(small_action(self.environment.action_spec().shape))
        self.assertTrue(first.first())
        self.assertTrue(last.last())
        self.assertEqual(last.discount, 0.0)


# ---------------------------------------------------------------------- time steps and rewards
@pytest.mark.parametrize(
    ("env_id", "extra"),
    [("MTOF-Configuration-v2", {}), ("MTOF-Scenario-v1", {"goal_noise": 0.03})],
)
def test_reset_first_step_last_with_the_gym_reward(env_id, extra, short_kwargs):
    kwargs = {**kwargs_for(env_id, short_kwargs), **extra}
    face = to_dm_env(env_id, seed=7, **kwargs)
    gym_env = gym.make(env_id, **kwargs)
    try:
        action = small_action(face.action_spec().shape, seed=1)
        gym_obs, _ = gym_env.reset(seed=7)
        first = face.reset()
        assert first.step_type is dm_env.StepType.FIRST
        assert first.reward is None and first.discount is None
        np.testing.assert_array_equal(first.observation, gym_obs)

        gym_obs, reward, terminated, truncated, info = gym_env.step(action)
        assert terminated and not truncated
        last = face.step(action)
        assert last.step_type is dm_env.StepType.LAST
        assert last.discount == 0.0
        assert isinstance(last.reward, float)
        assert last.reward == pytest.approx(reward, abs=1e-12)
        np.testing.assert_array_equal(last.observation, gym_obs)
        assert data_equivalence(face.last_info, info)
    finally:
        face.close()
        gym_env.close()


def test_step_after_last_starts_an_episode_without_simulating(short_kwargs):
    face = to_dm_env("MTOF-Scenario-v1", **short_kwargs)
    inner = face.unwrapped
    assert face.step(None).first()  # a fresh face: step resets, the action is ignored
    assert inner.last_result is None and face.last_info is None
    last = face.step(small_action(face.action_spec().shape))
    assert last.last()
    result, info = inner.last_result, face.last_info
    assert result is not None and info["cost"] == pytest.approx(-last.reward)

    again = face.step("not an action")  # after LAST: a new episode, the action ignored
    assert again.first() and again.reward is None and again.discount is None
    assert inner.last_result is result and face.last_info is info  # nothing simulated
    assert face.step(small_action(face.action_spec().shape, seed=2)).last()
    assert inner.last_result is not result
    face.close()


def test_reset_mid_episode_and_twice(short_kwargs):
    face = to_dm_env("MTOF-Scenario-v1", **short_kwargs)
    assert face.reset().first() and face.reset().first()
    assert face.last_reset_info == {"scenario": face.unwrapped.scenario.id, "instance": 1}
    face.close()


# ---------------------------------------------------------------------- specs
@pytest.mark.parametrize("env_id", ALL_IDS)
def test_specs_match_the_gym_spaces(env_id, short_kwargs):
    face = to_dm_env(env_id, **kwargs_for(env_id, short_kwargs))
    try:
        for spec, space, name in (
            (face.action_spec(), face.gym_env.action_space, "action"),
            (face.observation_spec(), face.gym_env.observation_space, "observation"),
        ):
            assert type(spec) is specs.BoundedArray
            assert spec.name == name
            assert spec.shape == space.shape and spec.dtype == space.dtype == np.float64
            np.testing.assert_array_equal(np.broadcast_to(spec.minimum, spec.shape), space.low)
            np.testing.assert_array_equal(np.broadcast_to(spec.maximum, spec.shape), space.high)
        assert np.all(face.action_spec().minimum == -1.0)
        assert np.all(face.action_spec().maximum == 1.0)
        assert face.reward_spec() == specs.Array((), np.float64, "reward")
        assert face.discount_spec().minimum == 0.0 and face.discount_spec().maximum == 1.0
        face.observation_spec().validate(face.reset().observation)
    finally:
        face.close()


def test_box_spec_bounds():
    unbounded = _box_spec(gym.spaces.Box(-np.inf, np.inf, (2, 3), np.float32), "observation")
    assert type(unbounded) is specs.Array
    assert unbounded.shape == (2, 3) and unbounded.dtype == np.float32
    half = _box_spec(
        gym.spaces.Box(np.array([0.0, -np.inf]), np.inf, dtype=np.float64), "observation"
    )
    assert type(half) is specs.BoundedArray
    np.testing.assert_array_equal(half.minimum, [0.0, -np.inf])
    np.testing.assert_array_equal(half.maximum, [np.inf, np.inf])


def test_non_box_space_raises():
    with pytest.raises(TypeError, match=r"action space is Discrete.*Box spaces only"):
        DmEnvFace(gym.make("CartPole-v1"))


# ---------------------------------------------------------------------- seeding, closing, ids
def test_seed_goes_to_the_first_reset_only(short_kwargs):
    kwargs = {**short_kwargs, "goal_noise": 0.05}  # the seed draws the goals
    gym_env = gym.make("MTOF-Scenario-v1", **kwargs)
    expected = [gym_env.reset(seed=3)[0], gym_env.reset()[0]]
    assert not np.array_equal(*expected)

    face = to_dm_env("MTOF-Scenario-v1", seed=3, **kwargs)
    got = [face.reset().observation, face.reset().observation]
    stepped = to_dm_env("MTOF-Scenario-v1", seed=3, **kwargs)  # first reset by a fresh step()
    got_by_step = [stepped.step(None).observation, stepped.reset().observation]
    for observations in (got, got_by_step):
        for obs, exp in zip(observations, expected, strict=True):
            np.testing.assert_array_equal(obs, exp)
    for env in (gym_env, face, stepped):
        env.close()


def test_close_and_context_manager(short_kwargs, monkeypatch):
    face = to_dm_env("MTOF-Scenario-v1", **short_kwargs)
    closed = []
    monkeypatch.setattr(face.unwrapped, "close", lambda: closed.append(True))
    with face as env:
        assert env is face and env.gym_env.unwrapped is env.unwrapped
    assert closed == [True]


def test_bad_env_id_names_it_and_the_valid_ids():
    with pytest.raises(ValueError, match="'MTOF-Nope-v0'") as err:
        to_dm_env("MTOF-Nope-v0")
    for env_id in ALL_IDS:
        assert env_id in str(err.value)


def test_kwargs_reach_the_env(short_kwargs):
    face = to_dm_env("MTOF-Scenario-v1", **short_kwargs, param_groups=("b",), n_basis=3)
    assert face.unwrapped.param_groups == ("b",)
    assert face.action_spec().shape == (face.unwrapped.parameters.dim,)
    face.close()


def test_exported_lazily():
    assert "to_dm_env" in mtof_gym.__all__ and mtof_gym.to_dm_env is to_dm_env
    code = "import sys, mtof_gym\nprint('dm_env' in sys.modules)\n"
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
    }
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env
    )
    assert out.stdout.strip() == "False"
