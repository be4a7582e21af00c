"""What every evaluation backend of the MTOF loop shares, and the "serial" one: one env per
worker, populations mapped over them (``make_evaluator`` of :mod:`mtof_gym.run.backends` builds
one by name; the "process" and "ray" ones are :mod:`~mtof_gym.run.process_backend` and
:mod:`~mtof_gym.run.ray_backend`).

An *evaluation* is one whole episode, ``env.step(action)``, in the env's normalised action space
(action 0 = the fitted straight-line tasks); it is a pure function of the action (each env is reset
once, with seed 0, when it is built), so results do not depend on the backend or the worker count:

- ``"serial"``: one env in this process;
- ``"process"``: a local :class:`~concurrent.futures.ProcessPoolExecutor` (``spawn`` or
  ``forkserver`` context), one env per worker, built once by the pool's initializer;
- ``"ray"``: one Ray actor per env (optional extra: ``pip install mtof-gym[ray]``).

A worker that dies during an evaluation (killed, segfault) is replaced and the lost evaluations are
rerun, so no update is lost or counted twice.

An evaluator left by an exception (an interrupt: Ctrl-C, or the SIGTERM that ``mtof`` turns into
one) is terminated (:meth:`~Evaluator.terminate`): queued evaluations are cancelled and the
workers (processes or Ray actors) ended at once, so a stopped run leaves no worker behind.
Workers ignore SIGINT (a terminal sends it to the whole process group): the process that owns
them decides, and ends them. A process worker whose parent is gone (killed outright) exits by
itself within a second.
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mtof_gym.errors import OptimizationError, WorkerError

__all__ = [
    "EnvCache",
    "EnvSpec",
    "EnvWorker",
    "Episode",
    "Evaluator",
    "Job",
    "SerialEvaluator",
    "WorkerPoolEvaluator",
    "available_cores",
    "check_workers",
    "evaluate_action",
    "run_job",
]


# ------------------------------------------------------------------------------------------------
# envs and single evaluations


@dataclass(frozen=True)
class EnvSpec:
    """How to build an env: ``gymnasium.make(env_id, **kwargs)``, then ``reset(seed=0)``.

    Picklable, so that workers build their own env from it.

    Attributes:
        env_id: a registered id, e.g. "MTOF-Configuration-v2".
        kwargs: keyword arguments of :class:`~mtof_gym.env.MultiTaskEnv`.
    """

    env_id: str
    kwargs: Mapping[str, Any] = field(default_factory=dict)

    @property
    def key(self) -> str:
        """A string identifying the env (used to cache envs in a worker)."""
        return repr((self.env_id, sorted(self.kwargs.items())))

    def make(self):
        import gymnasium as gym

        import mtof_gym.registration  # noqa: F401 (registers the ids)

        env = gym.make(self.env_id, **self.kwargs)
        env.reset(seed=0)
        return env


class EnvCache:
    """Envs of one process (or actor), built on first use and kept."""

    def __init__(self) -> None:
        self._envs: dict[str, Any] = {}

    def get(self, spec: EnvSpec):
        env = self._envs.get(spec.key)
        if env is None:
            env = self._envs[spec.key] = spec.make()
        return env

    def put(self, spec: EnvSpec, env) -> None:
        self._envs[spec.key] = env

    def close(self) -> None:
        for env in self._envs.values():
            env.close()
        self._envs.clear()


Episode = Callable[[Any, np.ndarray], dict]
"""``episode(env, action) -> record``: one evaluation (default :func:`evaluate_action`)."""


def evaluate_action(env, action: np.ndarray) -> dict[str, Any]:
    """Run one episode; its record is the env's ``info`` plus the episode's wall time.

    Args:
        env: an MTOF env (wrapped or not), already reset.
        action: normalised action  # (dim,)

    Returns:
        The episode record (:meth:`~mtof_gym.episode.EpisodeResult.to_record`: ``cost`` and its
        parts, ``fell``, ``termination_reason``, per-task dicts ``final_errors``,
        ``goals_reached``, ...), ``action_clipped``, and ``wall_time`` [s] (the only entry that
        is not a pure function of the action).
    """
    _, _, _, _, info = env.step(np.asarray(action, dtype=float))
    record = {k: v for k, v in info.items() if k not in ("recording", "wall_time")}
    record["wall_time"] = float(env.unwrapped.last_wall_time)
    return record


Job = tuple[EnvSpec | None, np.ndarray | None]
"""An evaluation: (env spec or None for the evaluator's own env, action or None for zeros)."""


def run_job(cache: EnvCache, default: EnvSpec, episode: Episode, job: Job) -> dict[str, Any]:
    spec, action = job
    env = cache.get(default if spec is None else spec)
    if action is None:
        action = np.zeros(env.action_space.shape)
    return episode(env, action)


class EnvWorker:
    """What a worker (a process of a pool, a Ray actor) holds: its envs, the evaluator's default
    env built at once, and the episode function that runs each job."""

    def __init__(self, spec: EnvSpec, episode: Episode) -> None:
        self.cache = EnvCache()
        self.cache.get(spec)
        self.spec, self.episode = spec, episode

    def run(self, job: Job) -> dict[str, Any]:
        return run_job(self.cache, self.spec, self.episode, job)


# ------------------------------------------------------------------------------------------------
# evaluators


class Evaluator(ABC):
    """Evaluates batches of actions, in order, on one or more envs built from one spec.

    Attributes:
        spec: the env every action is evaluated on.
        workers: number of envs evaluating in parallel.
        restarts: workers replaced so far (after a worker died).
    """

    backend: str = ""

    def __init__(self, spec: EnvSpec, workers: int, episode: Episode) -> None:
        self.spec = spec
        self.workers = int(workers)
        self.episode = episode
        self.restarts = 0

    def map(self, actions: Sequence[np.ndarray] | np.ndarray) -> list[dict[str, Any]]:
        """Evaluate each action (dim,) on the evaluator's env; one record per action, in order."""
        return self.run([(None, np.asarray(a, dtype=float)) for a in actions])

    @abstractmethod
    def run(self, jobs: Sequence[Job]) -> list[dict[str, Any]]:
        """Evaluate jobs that may use other envs (e.g. the tasks alone); records in order."""

    def close(self) -> None:  # noqa: B027 (optional)
        """Release the workers (after the evaluations under way)."""

    def terminate(self) -> None:
        """End the workers now, evaluations under way or not (an interrupted run)."""
        self.close()

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        # Left by an exception (KeyboardInterrupt included): nothing waits for the evaluations.
        if exc_type is None:
            self.close()
        else:
            self.terminate()


class SerialEvaluator(Evaluator):
    """Evaluates in this process, on one env.

    Args:
        spec: the env.
        episode: the evaluation function.
        env: an already built env for ``spec`` to reuse (optional).
    """

    backend = "serial"

    def __init__(self, spec: EnvSpec, *, episode: Episode = evaluate_action, env=None) -> None:
        super().__init__(spec, 1, episode)
        self._cache = EnvCache()
        if env is not None:
            self._cache.put(spec, env)

    def run(self, jobs: Sequence[Job]) -> list[dict[str, Any]]:
        return [run_job(self._cache, self.spec, self.episode, job) for job in jobs]

    def close(self) -> None:
        self._cache.close()


class WorkerPoolEvaluator(Evaluator):
    """An evaluator on workers that may die (processes, Ray actors): a dead one is replaced and
    its evaluations run again, at most ``max_restarts`` times in one batch.

    Args:
        spec: the env.
        workers: number of workers (None: one per available core).
        episode: the evaluation function (picklable).
        max_restarts: how many workers one batch may replace before :class:`WorkerError`.
    """

    def __init__(
        self, spec: EnvSpec, workers: int | None, episode: Episode, max_restarts: int
    ) -> None:
        super().__init__(spec, check_workers(workers), episode)
        self.max_restarts = int(max_restarts)

    def _replacing(self, lost: int, what: str, batch: int, left: int) -> None:
        """Count a worker replaced in a batch that has lost ``lost``; past ``max_restarts``, give
        up with :class:`WorkerError` (``what`` names the workers, ``left`` the jobs not done)."""
        if lost > self.max_restarts:
            raise WorkerError(
                f"{what} died {lost} times while evaluating a batch of {batch} ({left} "
                "evaluations left); giving up"
            )
        self.restarts += 1


def check_workers(workers: int | None) -> int:
    if workers is None:
        return available_cores()
    if isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1:
        raise OptimizationError(f"workers must be a positive integer or None, got {workers!r}")
    return int(workers)


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity; the CPU count elsewhere)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1
