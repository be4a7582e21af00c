"""A ``dm_env.Environment`` face on the Gymnasium envs, for dm_env-based agents (Acme, ...).

:func:`to_dm_env` builds ``gymnasium.make(env_id, **kwargs)`` and wraps it in a
:class:`DmEnvFace`; the agent then sees the dm_env interface and nothing else::

    import mtof_gym

    env = mtof_gym.to_dm_env("MTOF-Configuration-v2", seed=0)
    timestep = env.reset()  # StepType.FIRST, reward and discount None
    timestep = env.step(env.action_spec().generate_value())  # StepType.LAST
    timestep.reward  # = the Gym reward, -J
    env.last_info  # the Gym info of that step (the episode record)

Every MTOF episode is one Gym step, so a dm_env episode is two time steps: FIRST (from
``reset``) then LAST (from ``step``, ``discount=0.0``). A ``step`` after a LAST one, or on a fresh
face, starts a new episode, ignores its action and returns FIRST, as the ``dm_env.Environment``
contract requires. See ``docs/dm_env.md``.
"""

from __future__ import annotations

from typing import Any

import dm_env
import gymnasium as gym
import numpy as np
from dm_env import specs

__all__ = ["DmEnvFace", "to_dm_env"]


def _box_spec(space: gym.Space, name: str) -> specs.Array:
    """The dm_env spec of a Box: ``BoundedArray`` unless no element has any finite bound.

    Args:
        space: a :class:`gymnasium.spaces.Box`, of any shape.
        name: the spec's name.

    Returns:
        ``BoundedArray(shape, dtype, low, high, name)`` (infinite bounds kept as such), or
        ``Array(shape, dtype, name)`` for a Box unbounded everywhere.

    Raises:
        TypeError: ``space`` is not a Box.
    """
    if not isinstance(space, gym.spaces.Box):
        raise TypeError(f"the {name} space is {space!r}; the dm_env face supports Box spaces only")
    if not (np.any(space.bounded_below) or np.any(space.bounded_above)):
        return specs.Array(shape=space.shape, dtype=space.dtype, name=name)
    return specs.BoundedArray(
        shape=space.shape,
        dtype=space.dtype,
        minimum=np.array(space.low, copy=True),
        maximum=np.array(space.high, copy=True),
        name=name,
    )


class DmEnvFace(dm_env.Environment):
    """A Gymnasium env behind the ``dm_env.Environment`` interface.

    ``reset()`` is ``dm_env.restart(observation)``. ``step(action)`` passes the action to the Gym
    env unchanged (no clipping: the reward is exactly the Gym reward for that action) and
    returns ``dm_env.termination(reward, observation)`` when the Gym env terminates,
    ``dm_env.truncation`` when it is truncated, ``dm_env.transition`` otherwise; the MTOF envs
    always terminate after one step. On a fresh face, and after a LAST time step, ``step``
    resets instead and ignores its action.

    Args:
        env: a Gymnasium env with Box observation and action spaces (it is owned by the face:
            :meth:`close` closes it).
        seed: seed of the first Gym reset (by :meth:`reset` or by a :meth:`step` that starts
            the first episode); later resets pass no seed, so the env's RNG carries on and a
            seeded face replays the same sequence of episodes. None: the Gym env's own
            seeding.

    Attributes:
        gym_env: the wrapped Gym env, as given (with any Gymnasium wrappers).
        last_info: the info dict of the latest Gym ``step`` (for the MTOF envs: the episode
            record, cost terms, failure flags, ...), None before the first step. A reset
            leaves it alone.
        last_reset_info: the info dict of the latest Gym ``reset``, None before the first.

    Raises:
        TypeError: an observation or action space that is not a Box.
    """

    def __init__(self, env: gym.Env, *, seed: int | None = None) -> None:
        self.gym_env = env
        self.seed = seed
        self._observation_spec = _box_spec(env.observation_space, "observation")
        self._action_spec = _box_spec(env.action_space, "action")
        self._action_dtype = env.action_space.dtype
        self._obs_dtype = env.observation_space.dtype
        self._seed_used = False
        self._episode_over = True  # fresh: the next step() starts an episode
        self.last_info: dict[str, Any] | None = None
        self.last_reset_info: dict[str, Any] | None = None

    @property
    def unwrapped(self) -> gym.Env:
        """The innermost Gym env (for the MTOF ids, the :class:`~mtof_gym.env.MultiTaskEnv`)."""
        return self.gym_env.unwrapped

    def _observation(self, observation: Any) -> np.ndarray:
        return np.asarray(observation, dtype=self._obs_dtype)

    # ------------------------------------------------------------------ dm_env API
    def reset(self) -> dm_env.TimeStep:
        """Starts an episode: Gym ``reset`` (seeded the first time, see ``seed``).

        Returns:
            ``TimeStep(FIRST, reward=None, discount=None, observation)``, the observation of
            shape ``observation_spec().shape``.
        """
        seed = None if self._seed_used else self.seed
        self._seed_used = True
        observation, info = self.gym_env.reset(seed=seed)
        self.last_reset_info = info
        self._episode_over = False
        return dm_env.restart(self._observation(observation))

    def step(self, action: Any) -> dm_env.TimeStep:
        """Applies ``action`` with one Gym ``step``, or starts an episode (see the class).

        Args:
            action: array of ``action_spec().shape`` (cast to its dtype, not clipped; the Gym
                env validates it). Ignored when this call starts an episode.

        Returns:
            FIRST when an episode starts (as :meth:`reset`); else a LAST time step whose
            reward is the Gym reward (a float) and whose discount is 0.0 on termination, 1.0
            on truncation (a MID time step, discount 1.0, if the Gym env goes on).
        """
        if self._episode_over:
            return self.reset()
        observation, reward, terminated, truncated, info = self.gym_env.step(
            np.asarray(action, dtype=self._action_dtype)
        )
        self.last_info = info
        observation, reward = self._observation(observation), float(reward)
        if terminated:
            self._episode_over = True
            return dm_env.termination(reward, observation)
        if truncated:
            self._episode_over = True
            return dm_env.truncation(reward, observation)
        return dm_env.transition(reward, observation)

    def observation_spec(self) -> specs.Array:
        """The observation space as a spec named "observation" (shape, dtype, bounds)."""
        return self._observation_spec

    def action_spec(self) -> specs.BoundedArray:
        """The action space as a spec named "action"; the MTOF envs: [-1, 1]^dim, float64."""
        return self._action_spec

    def reward_spec(self) -> specs.Array:
        """A float64 scalar named "reward" (the MTOF envs: -J, so <= 0, not enforced)."""
        return specs.Array(shape=(), dtype=np.float64, name="reward")

    def discount_spec(self) -> specs.BoundedArray:
        """A float64 scalar in [0, 1] named "discount"."""
        return specs.BoundedArray(
            shape=(), dtype=np.float64, minimum=0.0, maximum=1.0, name="discount"
        )

    def close(self) -> None:
        """Closes the Gym env (its renderer, if any)."""
        self.gym_env.close()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.gym_env!r}, seed={self.seed!r})"


def to_dm_env(env_id: str, *, seed: int | None = None, **kwargs: Any) -> DmEnvFace:
    """``gymnasium.make(env_id, **kwargs)`` behind a :class:`DmEnvFace`.

    Args:
        env_id: a registered id, e.g. "MTOF-Configuration-v2", "MTOF-Workspace-v2",
            "MTOF-WorkspaceDeactivation-v2" or "MTOF-Scenario-v1" (with ``scenario=...``).
        seed: seed of the first Gym reset (see :class:`DmEnvFace`); None: unseeded.
        **kwargs: the env's keyword arguments (e.g. ``scenario``, ``goal_noise``,
            ``param_groups``), passed to ``gymnasium.make``.

    Returns:
        The dm_env face of the new env.

    Raises:
        ValueError: ``env_id`` is not registered (the message lists the valid MTOF ids).
        TypeError: the env's spaces are not Boxes.
    """
    from mtof_gym.run.settings import check_env_id

    check_env_id(env_id)
    return DmEnvFace(gym.make(env_id, **kwargs), seed=seed)
