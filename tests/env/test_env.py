"""Tests of mtof_gym.env over every registered id: Gymnasium conformance, determinism, the action
map, input validation, vector envs, goal randomisation and rendering.

The shipped scenarios have 5.5 s episodes (about 1 s of CPU each); most step tests use a short
scenario file through "MTOF-Scenario-v1" (0.1 s settle, 0.8 s of motion) and the full-length
episodes of the shipped ids are marked slow, except one.
"""

from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence

import mtof_gym
from mtof_gym.env import MultiTaskEnv
from mtof_gym.render import RenderUnavailable
from mtof_gym.sim.recording import Recording
from mtof_gym.tasks.dmp import DMP
from mtof_gym.tasks.minimum_jerk import minimum_jerk

SHIPPED = ("MTOF-Configuration-v3", "MTOF-Workspace-v3", "MTOF-WorkspaceDeactivation-v2")
ALL_IDS = (*SHIPPED, "MTOF-Scenario-v1")
INFO_FLOATS = ("cost", "trajectory_cost", "goal_cost")
TASKS = ("left_hand", "right_hand")


@pytest.fixture(scope="module")
def short_kwargs(short_scenario_file) -> dict:
    return {"scenario": str(short_scenario_file), "settle": 0.1}


def make(env_id: str, short_kwargs: dict, **kwargs):
    """gym.make of a registered id; "MTOF-Scenario-v1" gets the short scenario file."""
    if env_id == "MTOF-Scenario-v1":
        kwargs = {**short_kwargs, **kwargs}
    return gym.make(env_id, **kwargs)


@pytest.fixture(scope="module")
def envs(short_kwargs):
    """One unwrapped env per registered id, built once."""
    built = {env_id: make(env_id, short_kwargs).unwrapped for env_id in ALL_IDS}
    yield built
    for env in built.values():
        env.close()


@pytest.fixture(scope="module")
def short_env(envs) -> MultiTaskEnv:
    return envs["MTOF-Scenario-v1"]


def small_action(env, seed: int, scale: float = 0.05) -> np.ndarray:
    return scale * np.random.default_rng(seed).uniform(-1.0, 1.0, env.action_space.shape)


class NoSimulation:
    """Replaces a simulator's rollout: any call is a test failure."""

    def __call__(self, *args, **kwargs):
        raise AssertionError("simulated although the input was invalid")


# ---------------------------------------------------------------------- conformance
def test_every_id_registered():
    for env_id in ALL_IDS:
        spec = gym.spec(env_id)
        assert spec.max_episode_steps is None  # one step is one episode; no TimeLimit
    for env_id in SHIPPED:
        assert gym.spec(env_id).entry_point == "mtof_gym.env:shipped_env"
        assert gym.spec(env_id).kwargs == {"env_id": env_id}
    assert gym.spec("MTOF-Scenario-v1").entry_point == "mtof_gym.env:scenario_env"
    assert tuple(mtof_gym.ENV_IDS) == SHIPPED


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_check_env_without_warnings(env_id, short_kwargs):
    env = make(env_id, short_kwargs)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env.unwrapped)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_spaces_and_observation(env_id, envs):
    env = envs[env_id]
    sc = env.scenario
    n_tasks = len(sc.optimised_tasks)
    assert env.observation_space.shape == (7 * n_tasks,)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (env.parameters.dim,), np.float64)
    assert env.parameters.dim == n_tasks * 3 * 4 * env.runner.n_basis
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float64 and obs in env.observation_space
    assert info == {"scenario": sc.id, "instance": 1}
    for i, task in enumerate(sc.tasks):
        start, goal, duration = obs[7 * i : 7 * i + 3], obs[7 * i + 3 : 7 * i + 6], obs[7 * i + 6]
        np.testing.assert_array_equal(goal, task.goal)
        assert duration == task.duration
        np.testing.assert_array_equal(start, env.runner.simulator.task_start[i])
    obs2, _ = env.reset(seed=0)
    assert obs2 is not obs and np.array_equal(obs2, obs)


def test_step_contract_and_info(short_env):
    env = short_env
    obs, _ = env.reset(seed=0)
    obs2, reward, terminated, truncated, info = env.step(small_action(env, 0))
    assert terminated is True and truncated is False
    assert obs2 in env.observation_space and np.array_equal(obs2, obs)
    assert isinstance(reward, float) and reward == -info["cost"]
    for key in INFO_FLOATS:
        assert isinstance(info[key], float) and np.isfinite(info[key]), key
    assert info["cost"] == pytest.approx(
        info["trajectory_cost"] + info["goal_cost"] + info["penalty"], rel=1e-12
    )
    for key in ("final_errors", "errors_at_end_time", "mean_tracking_errors"):
        assert set(info[key]) == set(TASKS)
        assert all(isinstance(v, float) and v >= 0 for v in info[key].values()), key
    assert set(info["goals_reached"]) == set(TASKS)
    assert all(isinstance(v, bool) for v in info["goals_reached"].values())
    assert info["goals_reached"] == {k: v < 0.02 for k, v in info["final_errors"].items()}
    assert isinstance(info["fell"], bool) and isinstance(info["qp_failures"], int)
    assert info["termination_reason"] is None and info["penalty"] == 0.0
    assert info["action_clipped"] is False
    assert "recording" not in info and "wall_time" not in info
    assert env.last_wall_time > 0


def test_record_option_adds_recording(short_kwargs):
    env = gym.make("MTOF-Scenario-v1", **short_kwargs, record=True).unwrapped
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.zeros(env.action_space.shape))
    rec = info["recording"]
    assert isinstance(rec, Recording)
    assert rec.n_ticks == len(env.runner.ticks)
    assert rec.tasks == ("left_hand", "right_hand")
    assert info["wall_time"] > 0
    # The straight-line reaches of the short scenario are easy: both goals reached, no failure.
    assert info["goals_reached"] == {"left_hand": True, "right_hand": True}
    assert reward > -1e-3


# ---------------------------------------------------------------------- determinism
def test_same_seed_same_action_identical(short_env):
    env = short_env
    action = small_action(env, 1)
    results = []
    for _ in range(2):
        obs, _ = env.reset(seed=7)
        results.append((obs, *env.step(action)))
    assert data_equivalence(results[0], results[1], exact=True)
    other = env.step(small_action(env, 2))
    assert other[1] != results[0][2]  # a different action gives a different reward


def test_same_action_identical_on_second_env(short_env, short_kwargs):
    action = small_action(short_env, 3)
    short_env.reset(seed=0)
    first = short_env.step(action)
    other = gym.make("MTOF-Scenario-v1", **short_kwargs).unwrapped
    other.reset(seed=0)
    assert data_equivalence(first, other.step(action), exact=True)


@pytest.mark.slow
@pytest.mark.parametrize("env_id", SHIPPED)
def test_same_seed_same_action_identical_shipped(env_id, envs):
    env = envs[env_id]
    action = small_action(env, 4, scale=0.02)
    results = []
    for _ in range(2):
        env.reset(seed=11)
        results.append(env.step(action))
    assert data_equivalence(results[0], results[1], exact=True)
    assert results[0][4]["termination_reason"] is None


def test_fitted_reaches_of_a_shipped_scenario(envs):
    """One full-length episode in the default run: the fitted reaches run to the end."""
    env = envs["MTOF-WorkspaceDeactivation-v2"]
    env.reset(seed=0)
    _, reward, terminated, _, info = env.step(np.zeros(env.action_space.shape))
    assert terminated and np.isfinite(reward)
    assert info["termination_reason"] is None and not info["fell"] and info["qp_failures"] == 0
    # Deactivation: the right hand (3 s) leaves before the left one (4 s).
    right, left = info["deactivated"]["right_hand"], info["deactivated"]["left_hand"]
    if right is not None:
        assert right >= 3.0 - 1e-9
    if left is not None:
        assert left >= 4.0 - 1e-9
    for name, reached in info["goals_reached"].items():
        assert reached == (info["final_errors"][name] < 0.02)


@pytest.mark.slow
@pytest.mark.parametrize("env_id", SHIPPED)
def test_fitted_reaches_run_to_the_end(env_id, envs):
    env = envs[env_id]
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.zeros(env.action_space.shape))
    assert info["termination_reason"] is None and np.isfinite(reward)
    assert max(info["final_errors"].values()) < 0.1


# ---------------------------------------------------------------------- action validation
@pytest.mark.parametrize("shape", [(), (1,), (119,), (121,), (1, 120), (120, 1), (2, 60)], ids=str)
def test_wrong_action_shape_raises_before_simulating(shape, envs, monkeypatch):
    env = envs["MTOF-Workspace-v3"]
    assert env.action_space.shape == (120,)
    monkeypatch.setattr(env.runner.simulator, "rollout", NoSimulation())
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape .* expected \(120,\)"):
        env.step(np.zeros(shape))
    with pytest.raises(ValueError, match=r"expected \(120,\)"):
        env.action_to_params(np.zeros(shape))
    with pytest.raises(ValueError, match=r"theta has shape .* expected \(120,\)"):
        env.params_to_action(np.zeros(shape))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_raises_before_simulating(bad, short_env, monkeypatch):
    env = short_env
    monkeypatch.setattr(env.runner.simulator, "rollout", NoSimulation())
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape)
    action[[3, 17]] = bad
    with pytest.raises(ValueError, match=r"finite.*\[3, 17\]"):
        env.step(action)
    with pytest.raises(ValueError, match="finite"):
        env.action_to_params(action)


def test_non_numeric_action_raises(short_env, monkeypatch):
    monkeypatch.setattr(short_env.runner.simulator, "rollout", NoSimulation())
    with pytest.raises(ValueError):
        short_env.step(["a"] * short_env.action_space.shape[0])


def test_out_of_range_action_clipped_and_flagged(short_env):
    env = short_env
    inside = small_action(env, 5)
    outside = inside.copy()
    outside[[0, 7, 30]] = (3.0, -1.5, 1.0 + 1e-9)
    clipped = np.clip(outside, -1.0, 1.0)
    env.reset(seed=0)
    _, r_out, _, _, info_out = env.step(outside)
    env.reset(seed=0)
    _, r_clip, _, _, info_clip = env.step(clipped)
    assert info_out["action_clipped"] is True and info_clip["action_clipped"] is False
    assert r_out == r_clip
    info_out.pop("action_clipped"), info_clip.pop("action_clipped")
    assert data_equivalence(info_out, info_clip, exact=True)
    np.testing.assert_array_equal(env.action_to_params(outside), env.action_to_params(clipped))
    assert np.array_equal(clipped, outside) is False  # the clip did change the action


def test_extreme_action_gives_finite_penalised_reward(short_env):
    """A corner of the box makes wild references: the episode may fail, but never raises."""
    env = short_env
    env.reset(seed=0)
    _, reward, terminated, _, info = env.step(np.ones(env.action_space.shape))
    assert terminated and np.isfinite(reward) and reward == -info["cost"]
    assert info["termination_reason"] in (None, "fall", "qp_failure", "non_finite")
    if info["termination_reason"] is not None:
        assert info["penalty"] > 0 and reward < -info["penalty"] + 1e-12
        assert not any(info["goals_reached"].values())


# ---------------------------------------------------------------------- action map
@pytest.mark.parametrize("env_id", ALL_IDS)
def test_action_zero_is_fitted_params(env_id, envs):
    env = envs[env_id]
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape)
    np.testing.assert_array_equal(env.action_to_params(zero), env.fitted_params)
    np.testing.assert_array_equal(env.params_to_action(env.fitted_params), zero)
    fitted = np.concatenate([d.params for d in env.runner.dmps])
    np.testing.assert_array_equal(env.fitted_params, fitted)
    env.fitted_params[0] += 1.0  # a copy: the env's own stays put
    np.testing.assert_array_equal(env.action_to_params(zero), fitted)


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_params_to_action_inverts_action_to_params(env_id, envs):
    env = envs[env_id]
    labels = env.parameters.labels
    fitted = env.fitted_params
    c = labels == "c"
    # The edge kernels sit at phase 0 and 1: moving them outwards clips (a dead zone of the
    # map), so the round trip is exact for actions that move them inwards.
    low, high = c & (fitted <= 0.0), c & (fitted >= 1.0)
    assert low.any() and high.any()
    for seed in range(5):
        action = small_action(env, seed, scale=0.4)
        action[low], action[high] = np.abs(action[low]), -np.abs(action[high])
        theta = env.action_to_params(action)
        np.testing.assert_allclose(env.params_to_action(theta), action, atol=1e-12)
        # Outwards, the centre stays at the edge of the phase range.
        outwards = action.copy()
        outwards[low], outwards[high] = -outwards[low], -outwards[high]
        theta_out = env.action_to_params(outwards)
        assert np.all(theta_out[low] == 0.0) and np.all(theta_out[high] == 1.0)
        assert not np.allclose(theta, env.fitted_params)
        # Each group moves: slopes/offsets by the forcing scale, centres by the kernel spacing.
        for group in ("a", "b", "c", "sigma2"):
            assert np.any(theta[labels == group] != env.fitted_params[labels == group]), group


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_action_box_keeps_kernels_valid(env_id, envs):
    env = envs[env_id]
    labels = env.parameters.labels
    fitted = env.fitted_params
    for action in (np.ones(env.action_space.shape), -np.ones(env.action_space.shape)):
        theta = env.action_to_params(action)
        c, s2 = labels == "c", labels == "sigma2"
        assert np.all((theta[c] >= 0.0) & (theta[c] <= 1.0))
        assert np.all(theta[s2] > 0.0)
        assert np.all(theta[s2] >= 0.1 * fitted[s2] - 1e-15)
        env.parameters.dmps_from_raw(theta)  # valid DMPs: no error


def test_param_groups_subset(short_kwargs):
    env = gym.make("MTOF-Scenario-v1", **short_kwargs, param_groups=("b", "a")).unwrapped
    assert env.param_groups == ("b", "a")
    assert env.parameters.groups == ("a", "b")  # canonical order
    assert env.action_space.shape == (2 * 3 * 2 * 5,)
    assert set(env.parameters.labels) == {"a", "b"}
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.zeros(env.action_space.shape))
    assert info["termination_reason"] is None and np.isfinite(reward)


@pytest.mark.parametrize("env_id", ["MTOF-Workspace-v3", "MTOF-WorkspaceDeactivation-v2"])
def test_box_expresses_a_left_hand_that_waits(env_id, envs):
    """Test case 2's sequential solution needs the left hand to wait tau/2 before reaching."""
    env = envs[env_id]
    env.reset(seed=0)
    runner = env.runner
    i = [t.name for t in env.scenario.tasks].index("left_hand")
    tau = env.scenario.tasks[i].duration
    y0, goal = runner.starts[i], runner.goals[i]
    ts = np.arange(round(tau / 1e-3) + 1) * 1e-3
    pos, vel, acc = minimum_jerk(y0, goal, tau / 2, ts - tau / 2)  # rest, then reach
    delayed = DMP.fit(ts, pos, n_basis=runner.n_basis, yds=vel, ydds=acc)
    theta = env.fitted_params
    sizes = env.parameters.sizes
    start = sum(sizes[:i])
    theta[start : start + sizes[i]] = delayed.get_params(env.param_groups)
    action = env.params_to_action(theta)
    assert np.abs(action).max() <= 1.0
    np.testing.assert_allclose(action[:start], 0.0, atol=1e-12)
    np.testing.assert_allclose(action[start + sizes[i] :], 0.0, atol=1e-12)
    dmps = env.parameters.dmps_from_raw(env.action_to_params(action))
    ref, _, _ = dmps[i].rollout(ts)
    amplitude = np.linalg.norm(goal - y0)
    first_half = ts <= tau / 2
    assert np.linalg.norm(ref[first_half] - y0, axis=1).max() <= 0.1 * amplitude
    assert np.linalg.norm(ref[-1] - goal) <= 0.1 * amplitude  # and then it does reach
    # The fitted straight line does not wait: the check above can fail.
    straight, _, _ = runner.dmps[i].rollout(ts)
    assert np.linalg.norm(straight[first_half] - y0, axis=1).max() > 0.3 * amplitude


# ---------------------------------------------------------------------- vector envs
def vector_matches_single(env_id: str, kwargs: dict, actions: np.ndarray, seed: int = 0):
    single = gym.make(env_id, **kwargs).unwrapped
    expected = []
    for i, action in enumerate(actions):
        obs, _ = single.reset(seed=seed + i)
        expected.append((obs, *single.step(action)))
    venv = gym.make_vec(
        env_id,
        num_envs=len(actions),
        vectorization_mode="async",
        vector_kwargs={"autoreset_mode": gym.vector.AutoresetMode.SAME_STEP},
        **kwargs,
    )
    try:
        obs, _ = venv.reset(seed=seed)
        for i, (obs_i, *_rest) in enumerate(expected):
            np.testing.assert_array_equal(obs[i], obs_i)
        for _ in range(2):  # SAME_STEP: every vector step is a whole episode per sub-env
            obs, reward, terminated, truncated, info = venv.step(actions)
            assert terminated.all() and not truncated.any()
            final = info["final_info"]
            for i, (_, _, r_i, _, _, info_i) in enumerate(expected):
                assert reward[i] == r_i
                assert final["cost"][i] == info_i["cost"]
                assert final["termination_reason"][i] == info_i["termination_reason"]
                for name in TASKS:
                    assert final["final_errors"][name][i] == info_i["final_errors"][name]
            assert obs.shape == (len(actions), *single.observation_space.shape)
    finally:
        venv.close()
        single.close()
    return [e[2] for e in expected]


def test_vector_env_matches_single_env(short_kwargs, short_env):
    actions = np.stack([small_action(short_env, 8), small_action(short_env, 9)])
    rewards = vector_matches_single("MTOF-Scenario-v1", short_kwargs, actions)
    assert rewards[0] != rewards[1]


@pytest.mark.slow
@pytest.mark.parametrize("env_id", SHIPPED)
def test_vector_env_matches_single_env_shipped(env_id, envs):
    env = envs[env_id]
    actions = np.stack([small_action(env, 10, 0.02), small_action(env, 11, 0.02)])
    rewards = vector_matches_single(env_id, {}, actions)
    assert rewards[0] != rewards[1]


# ---------------------------------------------------------------------- goal randomisation
def test_goal_noise_reproducible_with_seed(short_kwargs):
    noise = 0.03
    env = gym.make("MTOF-Scenario-v1", **short_kwargs, goal_noise=noise).unwrapped
    base = env.base_scenario
    a, _ = env.reset(seed=5)
    fitted_a = env.fitted_params
    b, _ = env.reset(seed=5)
    c, _ = env.reset(seed=6)
    d, _ = env.reset()  # continues the seeded RNG
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(
        env.action_to_params(np.zeros(env.action_space.shape)), env.fitted_params
    )
    assert not np.array_equal(a, c) and not np.array_equal(c, d)
    for obs in (a, c, d):
        assert obs in env.observation_space
        for i, task in enumerate(base.tasks):
            goal = obs[7 * i + 3 : 7 * i + 6]
            assert np.all(np.abs(goal - task.goal) <= noise)
            assert not np.array_equal(goal, task.goal)
            np.testing.assert_array_equal(
                obs[7 * i : 7 * i + 3], env.runner.simulator.task_start[i]
            )
            assert obs[7 * i + 6] == task.duration
    # The episode uses the sampled goals: the DMPs are refitted to them.
    env.reset(seed=5)
    np.testing.assert_array_equal(env.fitted_params, fitted_a)
    np.testing.assert_allclose([d.goal for d in env.runner.dmps], a.reshape(2, 7)[:, 3:6])
    assert env.scenario.task("left_hand").goal == tuple(a[3:6])
    # A second env with the same seed samples the same goals, and the same episode.
    other = gym.make("MTOF-Scenario-v1", **short_kwargs, goal_noise=noise).unwrapped
    np.testing.assert_array_equal(other.reset(seed=5)[0], a)
    action = small_action(env, 12)
    assert data_equivalence(env.step(action), other.step(action), exact=True)


def test_no_goal_noise_keeps_goals(short_env):
    env = short_env
    a, _ = env.reset(seed=1)
    b, _ = env.reset(seed=2)
    np.testing.assert_array_equal(a, b)


def test_reset_goals_option(short_env):
    env = short_env
    goal = np.array([0.25, 0.22, 0.72])
    obs, _ = env.reset(seed=0, options={"goals": {"left_hand": goal}})
    np.testing.assert_array_equal(obs[3:6], goal)
    np.testing.assert_array_equal(env.runner.dmps[0].goal, goal)
    obs, _ = env.reset(seed=0)  # back to the scenario's goals
    np.testing.assert_array_equal(obs[3:6], env.base_scenario.tasks[0].goal)
    np.testing.assert_array_equal(env.runner.dmps[0].goal, env.base_scenario.tasks[0].goal)


def test_unknown_reset_option_raises(short_env):
    with pytest.raises(ValueError, match=r"unknown reset option.*'goal'.*\['goals'\]"):
        short_env.reset(seed=0, options={"goal": {}})


# ---------------------------------------------------------------------- constructor
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"render_mode": "human"}, "render_mode='human'.*rgb_array"),
        ({"goal_noise": -0.1}, "goal_noise"),
        ({"goal_noise": np.nan}, "goal_noise"),
        ({"regularisation": "none"}, r"regularisation='none'.*\['damping', 'posture', 'torque'\]"),
        ({"controller_options": {"hand_kpp": 1.0}}, r"hand_kpp.*valid options"),
        ({"param_groups": ("a", "z")}, r"param_groups.*\['a', 'b', 'c', 'sigma2'\]"),
        ({"param_groups": ()}, "param_groups"),
        ({"control_period": 1.5e-3}, "control_period"),
    ],
)
def test_bad_constructor_arguments_raise(kwargs, match, short_kwargs):
    with pytest.raises(ValueError, match=match):
        MultiTaskEnv(**{**short_kwargs, **kwargs})


def test_unknown_scenario_raises():
    with pytest.raises(mtof_gym.ScenarioError, match="MTOF-Configuration-v2"):
        gym.make("MTOF-Scenario-v1", scenario="MTOF-Nowhere-v0")


def test_deactivation_override(short_kwargs):
    env = gym.make(
        "MTOF-Scenario-v1", **short_kwargs, deactivation=True, deactivation_margin=0.03
    ).unwrapped
    assert env.scenario.deactivation and env.scenario.deactivation_margin == 0.03
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(env.action_space.shape))
    assert info["deactivated"]["right_hand"] is not None
    assert info["deactivated"]["right_hand"] >= 0.4 - 1e-9


# ---------------------------------------------------------------------- render
def test_render_rgb_array(short_kwargs):
    env = gym.make(
        "MTOF-Scenario-v1", **short_kwargs, render_mode="rgb_array", render_size=(96, 64)
    )
    try:
        env.reset(seed=0)
        try:
            frame = env.render()
        except RenderUnavailable as exc:
            pytest.skip(f"no offscreen OpenGL on this machine: {exc}")
        assert isinstance(frame, np.ndarray)
        assert frame.shape == (64, 96, 3) and frame.dtype == np.uint8
        assert frame.std() > 1.0  # not a blank image
        env.step(np.zeros(env.action_space.shape))
        after = env.render()  # the episode's end: the robot moved
        assert after.shape == frame.shape and not np.array_equal(after, frame)
    finally:
        env.close()
        env.close()  # closing twice is allowed


def test_no_render_mode_renders_nothing(short_env):
    assert short_env.render_mode is None
    assert short_env.render() is None


def test_render_works_when_mujoco_imported_first(tmp_path):
    script = (
        "import os; os.environ.pop('MUJOCO_GL', None)\n"
        "import mujoco\n"
        "import mtof_gym\n"
        "from mtof_gym.render import Renderer\n"
        "from mtof_gym.robots.assets import assets\n"
        "from mtof_gym.sim.simulator import Simulator\n"
        "frame = Renderer(Simulator(assets(), ('left_hand',)), 32, 24).frame()\n"
        "assert frame.shape == (24, 32, 3), frame.shape\n"
    )
    env = {k: v for k, v in __import__("os").environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    result = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=120
    )
    assert result.returncode == 0, result.stderr[-2000:]


def test_render_large_frame(short_kwargs):
    env = gym.make(
        "MTOF-Scenario-v1", **short_kwargs, render_mode="rgb_array", render_size=(800, 600)
    )
    try:
        env.reset(seed=0)
        assert env.render().shape == (600, 800, 3)
    finally:
        env.close()


# --- the cost's named terms ------------------------------------------------------------------


def test_default_cost_is_eq10_alone_to_the_last_bit():
    """Without a [cost] table (test case 2's v1 files), the cost is eq. 10."""
    from mtof_gym.cost import compatibility_cost

    with pytest.warns(mtof_gym.OutdatedScenarioWarning):
        env = gym.make("MTOF-Workspace-v1", record=True)
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.zeros(env.action_space.shape))
    names = {t.key: t.name for t in env.unwrapped.scenario.tasks}
    eq10 = compatibility_cost(info["recording"], names)
    assert abs(info["cost"] - eq10.total) <= 1e-12 and reward == -info["cost"]
    assert info["cost_terms"] == {"eq10": eq10.trajectory + eq10.goal}
    env.close()


def test_cost_kwarg_adds_terms(short_kwargs):
    env = gym.make("MTOF-Scenario-v1", **short_kwargs, cost={"eq10": 1.0, "punctuality": 2.0})
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.zeros(env.action_space.shape))
    terms = info["cost_terms"]
    assert set(terms) == {"eq10", "punctuality"} and terms["punctuality"] > 0
    assert info["cost"] == pytest.approx(
        terms["eq10"] + 2.0 * terms["punctuality"] + info["penalty"]
    )
    assert reward == -info["cost"]
    env.close()


@pytest.mark.parametrize(
    ("cost", "match"),
    [
        ({"nonsense": 1}, "unknown term 'nonsense'; valid terms: eq10, punctuality, energy"),
        ({"energy": -1}, r"cost\.energy must be a finite number >= 0, got -1.*"),
    ],
)
def test_bad_cost_raises_at_construction(cost, match):
    with pytest.raises(ValueError, match=match):
        gym.make("MTOF-Configuration-v2", cost=cost)


def test_scenario_cost_table_and_the_kwarg_wins(tmp_path, short_scenario):
    from helpers import scenario_toml

    from mtof_gym.errors import ScenarioError
    from mtof_gym.scenarios.files import load_scenario

    path = tmp_path / "costed.toml"
    path.write_text(scenario_toml(short_scenario) + "\n[cost]\neq10 = 1.0\nenergy = 0.5\n")
    assert load_scenario(path).cost_weights == {"eq10": 1.0, "energy": 0.5}
    env = MultiTaskEnv(str(path), settle=0.1)
    assert env.scenario.cost_weights == {"eq10": 1.0, "energy": 0.5}
    env = MultiTaskEnv(str(path), settle=0.1, cost={"balance": 1.0})
    assert env.scenario.cost_weights == {"balance": 1.0}
    path.write_text(scenario_toml(short_scenario) + "\n[cost]\nspeed = 1.0\n")
    with pytest.raises(ScenarioError, match=r"costed.toml: \[cost\]: unknown term 'speed'"):
        load_scenario(path)


def test_info_success_follows_the_scenario_criterion(short_kwargs):
    env = gym.make("MTOF-Scenario-v1", **short_kwargs)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(env.action_space.shape))
    assert info["success"] == all(info["goals_reached"].values())
    env.close()


# ---------------------------------------------------------------------- a second robot
G1_ID = "MTOF-G1-Reach-v2"


@pytest.fixture(scope="module")
def g1_env(g1_robot):
    env = gym.make(G1_ID)
    yield env
    env.close()


def test_g1_scenario_passes_the_env_checker(g1_env):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(g1_env.unwrapped)


def test_g1_scenario_fitted_reaches_succeed(g1_env):
    """Action 0 (the straight-line reaches): the G1 stands and both palms end within 2 cm; so
    does each palm alone (the scenario's goals are reachable one by one)."""
    g1_env.reset(seed=0)
    _, reward, terminated, truncated, info = g1_env.step(np.zeros(g1_env.action_space.shape))
    assert terminated and not truncated and np.isfinite(reward)
    assert info["termination_reason"] is None and not info["fell"] and info["success"]
    assert max(info["final_errors"].values()) < 0.02
    assert info["foot_slip"] < 5e-3
    scenario = g1_env.unwrapped.scenario
    for name in TASKS:
        alone = MultiTaskEnv(scenario.with_tasks([name]))
        alone.reset(seed=0)
        *_, info = alone.step(np.zeros(alone.action_space.shape))
        assert info["termination_reason"] is None and info["final_errors"][name] < 0.02, name


def test_g1_renders_with_its_meshes(g1_robot):
    """The visual model resolves the G1's package:// meshes (example-robot-data's STL files)."""
    from mtof_gym.render import _visual_model

    model = _visual_model("g1", ())
    assert np.count_nonzero(model.geom_type == mujoco.mjtGeom.mjGEOM_MESH) > 20
    env = gym.make(G1_ID, render_mode="rgb_array", render_size=(96, 64))
    try:
        env.reset(seed=0)
        try:
            frame = env.render()
        except RenderUnavailable as exc:
            pytest.skip(f"no offscreen OpenGL on this machine: {exc}")
        assert frame.shape == (64, 96, 3) and frame.std() > 1.0
    finally:
        env.close()


@pytest.mark.slow
@pytest.mark.parametrize("env_id", mtof_gym.SCENARIO_IDS)
def test_every_listed_scenario_passes_check_env_and_stands_at_action_0(env_id):
    """Every id ``mtof list`` shows, on its own settings (slow: whole shipped episodes)."""
    from helpers import robot_or_skip

    robot_or_skip(mtof_gym.load_scenario(env_id).robot)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mtof_gym.OutdatedScenarioWarning)  # tested on its own
        env = gym.make(env_id)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            warnings.simplefilter("ignore", mtof_gym.OutdatedScenarioWarning)
            check_env(env.unwrapped)
        env.reset(seed=0)
        _, reward, terminated, _, info = env.step(np.zeros(env.action_space.shape))
        assert terminated and np.isfinite(reward) and not info["fell"], info["termination_reason"]
        assert info["termination_reason"] is None
    finally:
        env.close()


G1_CONFIGURATION_ID = "MTOF-G1-Configuration-v2"


def test_g1_configuration_scenario_checks_and_interferes(g1_robot):
    """The G1's test case 1 (envs/g1_configuration.toml): it passes the env checker, and action 0
    (the straight-line reaches) completes without a fall with one palm > 5 cm off its goal."""
    env = gym.make(G1_CONFIGURATION_ID)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env.unwrapped)
        assert env.unwrapped.scenario.robot == "g1"
        env.reset(seed=0)
        _, reward, terminated, _, info = env.step(np.zeros(env.action_space.shape))
        assert terminated and np.isfinite(reward)
        assert info["termination_reason"] is None and not info["fell"]
        assert max(info["final_errors"].values()) > 0.05 and not info["success"]
    finally:
        env.close()


def test_ids_cannot_lie():
    """A shipped id runs its own scenario only; the generic id needs one."""
    with pytest.raises(ValueError, match=r"runs its own scenario and takes no scenario="):
        gym.make("MTOF-Workspace-v2", scenario="short.toml")
    with pytest.raises(ValueError, match=r"MTOF-Scenario-v1 needs scenario="):
        gym.make("MTOF-Scenario-v1")


@pytest.mark.parametrize("env_id", mtof_gym.LEGACY_IDS)
def test_a_legacy_id_still_works_and_names_its_current_version(env_id):
    current = mtof_gym.registration.latest_version(env_id)
    assert current in mtof_gym.CURRENT_IDS
    with pytest.warns(mtof_gym.OutdatedScenarioWarning, match=current):
        env = gym.make(env_id)
    assert env.unwrapped.scenario.id == env_id
    env.close()


def test_instances_are_seeded_by_their_number_alone():
    base = mtof_gym.load_scenario("MTOF-Configuration-v2")
    assert base.instance(1) is base
    two, again, three = base.instance(2), base.instance(2), base.instance(3)
    for task, moved, same, other in zip(
        base.tasks, two.tasks, again.tasks, three.tasks, strict=True
    ):
        shift = np.linalg.norm(np.subtract(moved.goal, task.goal))
        assert 0 < shift <= base.instance_radius
        assert moved.goal == same.goal and moved.goal != other.goal
    with pytest.raises(mtof_gym.ScenarioError, match="instance 0: expected an integer >= 1"):
        base.instance(0)
    with pytest.raises(ValueError, match=r"instance=1\.5"):
        gym.make("MTOF-Configuration-v2", instance=1.5)


def test_vector_envs_step_a_whole_episode_in_every_env(short_kwargs):
    """gym.make_vec(id, n): every vector step is n whole episodes, sync and async alike."""
    for mode in ("sync", "async"):
        vec = gym.make_vec(
            "MTOF-Scenario-v1", num_envs=2, vectorization=mode, compatibility=False, **short_kwargs
        )
        vec.reset(seed=0)
        for _ in range(2):
            _, reward, terminated, truncated, info = vec.step(np.zeros(vec.action_space.shape))
            assert terminated.all() and not truncated.any() and np.all(reward < 0), mode
            assert list(info["final_info"]["is_success"]) == [True, True]
        vec.close()


def test_stable_baselines3_monitor_reports_is_success(tmp_path, short_kwargs):
    """SB3's Monitor logs the key its callbacks read (``EvalCallback`` counts successes by it)."""
    pytest.importorskip("stable_baselines3", reason="the rl extra: pip install mtof-gym[rl]")
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(
        gym.make("MTOF-Scenario-v1", compatibility=False, **short_kwargs),
        str(tmp_path / "run"),
        info_keywords=("is_success",),
    )
    env.reset(seed=0)
    *_, info = env.step(np.zeros(env.action_space.shape))
    env.close()
    assert info["episode"]["l"] == 1 and info["is_success"] is True
    import pandas as pd

    logged = pd.read_csv(tmp_path / "run.monitor.csv", skiprows=1)
    assert list(logged["is_success"]) == [True]
