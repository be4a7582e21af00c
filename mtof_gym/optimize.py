"""The MTOF loop: optimise the tasks' DMPs on an env, with populations evaluated in parallel.

One *evaluation* is one whole episode, ``env.step(action)``, in the env's normalised action space
``[-1, 1]^dim`` (action 0 = the fitted straight-line tasks). An evaluation is a pure function of the
action (the env is reset once, with seed 0, when it is built), so results do not depend on the
backend or on the number of workers. Three backends run them:

- ``"serial"``: one env in this process;
- ``"process"``: a local :class:`~concurrent.futures.ProcessPoolExecutor` (``spawn`` or
  ``forkserver`` context), one env per worker, built once by the pool's initializer;
- ``"ray"``: one Ray actor per env (optional extra: ``pip install mtof-gym[ray]``).

A worker that dies during an evaluation (killed, segfault) is replaced and the lost evaluations are
rerun, so no update is lost or counted twice.

The loop (:func:`run_optimization`): evaluate the initial mean (update 0); then per update ask the
optimiser for a population, evaluate it, tell the costs, evaluate the new mean once; stop when the
cost of the mean is at or below the compatibility threshold (SPEC section 5), when the optimiser
stops itself, or at the update budget. After every update it appends one flat row per evaluation
to ``results.csv`` and then rewrites ``checkpoint.json`` atomically (temp file + ``os.replace``).
The checkpoint records the size of ``results.csv`` it covers, so ``resume=True`` cuts the rows of a
half-finished update off and continues bit-identically to an uninterrupted run.

Example:
    >>> result = run_optimization("MTOF-Configuration-v0", updates=15, popsize=8,
    ...                           out=Path("runs/demo"))  # doctest: +SKIP
    >>> result.cost_of_mean < result.initial_cost  # doctest: +SKIP
    True
"""

from __future__ import annotations

import csv
import inspect
import json
import math
import multiprocessing
import os
import signal
import threading
import time
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import optimizers

__all__ = [
    "BACKENDS",
    "CHECKPOINT",
    "DEFAULT_MARGIN",
    "DEFAULT_SIGMA",
    "PARAMS",
    "RESULTS",
    "BackendUnavailable",
    "EnvSpec",
    "Evaluator",
    "OptimizationError",
    "ProcessEvaluator",
    "RayEvaluator",
    "RunResult",
    "SerialEvaluator",
    "WorkerError",
    "compatibility_threshold",
    "default_out",
    "evaluate_action",
    "interference_table",
    "load_checkpoint",
    "load_params",
    "make_evaluator",
    "run_optimization",
    "sigma_vector",
]

BACKENDS = ("serial", "process", "ray")
"""Evaluation backends, see the module docstring."""

DEFAULT_SIGMA = {"a": 0.1, "b": 0.1, "c": 0.05, "sigma2": 0.05}
"""Initial standard deviation per DMP parameter group, in action units (the action box is [-1, 1]):
slopes and offsets of the forcing term 0.1 (10 % of their range), kernel centres 0.05 (5 % of the
kernel spacing) and widths 0.05 (4.5 % of the fitted width): the centres and widths shape where the
forcing acts rather than how much, and large steps in them mostly add noise."""

DEFAULT_MARGIN = 0.1
"""Margin of the "auto" compatibility threshold: sum of the tasks' costs alone times 1 + margin."""

RESULTS = "results.csv"
CHECKPOINT = "checkpoint.json"
PARAMS = "params.json"
_FORMAT = "mtof-gym-run"
_FORMAT_VERSION = 1
_START_METHODS = ("spawn", "forkserver")


class OptimizationError(ValueError):
    """An invalid setting, file or run directory; the message names the valid choices."""


class BackendUnavailable(OptimizationError):
    """A backend whose optional dependency is not installed (the message says what to install)."""


class WorkerError(RuntimeError):
    """Workers kept dying while evaluating the same batch (more than ``max_restarts`` times)."""


# ------------------------------------------------------------------------------------------------
# envs and single evaluations


@dataclass(frozen=True)
class EnvSpec:
    """How to build an env: ``gymnasium.make(env_id, **kwargs)``, then ``reset(seed=0)``.

    Picklable, so that workers build their own env from it.

    Attributes:
        env_id: a registered id, e.g. "MTOF-Configuration-v0".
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

        import mtof_gym  # noqa: F401 (registers the ids)

        env = gym.make(self.env_id, **self.kwargs)
        env.reset(seed=0)
        return env


class _EnvCache:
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
    """Run one episode and flatten its ``info`` into a record.

    Args:
        env: an MTOF env (wrapped or not), already reset.
        action: normalised action  # (dim,)

    Returns:
        ``cost``, ``trajectory_cost``, ``goal_cost``, ``penalty``, ``fell``, ``qp_failures``,
        ``termination_reason`` (None for a complete episode), ``action_clipped``, then per task
        ``reached_<task>`` (bool), ``final_error_<task>`` and ``error_at_end_<task>`` [m], and
        ``wall_time`` [s] (the only entry that is not a pure function of the action).
    """
    _, _, _, _, info = env.step(np.asarray(action, dtype=float))
    record: dict[str, Any] = {
        "cost": float(info["cost"]),
        "trajectory_cost": float(info["trajectory_cost"]),
        "goal_cost": float(info["goal_cost"]),
        "penalty": float(info.get("penalty", 0.0)),
        "fell": bool(info["fell"]),
        "qp_failures": int(info["qp_failures"]),
        "termination_reason": info["termination_reason"],
        "action_clipped": bool(info["action_clipped"]),
    }
    for name, reached in info["goals_reached"].items():
        record[f"reached_{name}"] = bool(reached)
    for name, error in info["final_errors"].items():
        record[f"final_error_{name}"] = float(error)
    for name, error in info["errors_at_end_time"].items():
        record[f"error_at_end_{name}"] = float(error)
    record["wall_time"] = float(env.unwrapped.last_wall_time)
    return record


class _KillWorkerOnce:
    """Test hook: an episode function that kills its own process once, mid-batch.

    The first call with a non-zero action anywhere (marked by creating ``marker`` atomically; the
    zero action of update 0 is spared so that the kill hits a population, with other
    evaluations in flight) sends SIGKILL to the calling process, as if the worker had crashed;
    every other call is :func:`evaluate_action`. Only for worker backends (it would kill a serial
    caller).
    """

    def __init__(self, marker: str | os.PathLike) -> None:
        self.marker = str(marker)

    def __call__(self, env, action: np.ndarray) -> dict[str, Any]:
        if not np.any(action):
            return evaluate_action(env, action)
        try:
            fd = os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            return evaluate_action(env, action)
        os.close(fd)
        os.kill(os.getpid(), signal.SIGKILL)
        raise AssertionError("unreachable")  # pragma: no cover


Job = tuple[EnvSpec | None, np.ndarray | None]
"""An evaluation: (env spec or None for the evaluator's own env, action or None for zeros)."""


def _run_job(cache: _EnvCache, default: EnvSpec, episode: Episode, job: Job) -> dict[str, Any]:
    spec, action = job
    env = cache.get(default if spec is None else spec)
    if action is None:
        action = np.zeros(env.action_space.shape)
    return episode(env, action)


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
        """Release the workers."""

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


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
        self._cache = _EnvCache()
        if env is not None:
            self._cache.put(spec, env)

    def run(self, jobs: Sequence[Job]) -> list[dict[str, Any]]:
        return [_run_job(self._cache, self.spec, self.episode, job) for job in jobs]

    def close(self) -> None:
        self._cache.close()


# Per worker process: its envs, default spec and episode function (set by the initializer).
_WORKER: dict[str, Any] = {}


def _worker_init(spec: EnvSpec, episode: Episode, barrier) -> None:
    cache = _EnvCache()
    cache.get(spec)
    _WORKER.update(cache=cache, spec=spec, episode=episode, barrier=barrier)


def _worker_ready() -> int:
    # Every worker blocks here until all have built their env, so each takes exactly one of the
    # warm-up tasks and the pool is fully started before the first batch.
    try:
        _WORKER["barrier"].wait(timeout=600)
    except threading.BrokenBarrierError:
        pass
    return os.getpid()


def _worker_job(job: Job) -> dict[str, Any]:
    return _run_job(_WORKER["cache"], _WORKER["spec"], _WORKER["episode"], job)


class ProcessEvaluator(Evaluator):
    """A local process pool, one env per worker, built once per worker by the pool's initializer.

    A dead worker breaks a :class:`~concurrent.futures.ProcessPoolExecutor` (every unfinished
    evaluation fails with ``BrokenProcessPool``): the evaluator then starts a new pool and reruns
    exactly the evaluations that have no result yet.

    Args:
        spec: the env.
        workers: number of worker processes (None: one per available core).
        episode: the evaluation function; must be picklable (a module-level function or class).
        start_method: "spawn" (default) or "forkserver"; "fork" is refused (MuJoCo and OpenGL state
            must not be forked).
        max_restarts: how many times one batch may restart the pool before :class:`WorkerError`.

    Attributes:
        pids: process ids of the current workers.
    """

    backend = "process"

    def __init__(
        self,
        spec: EnvSpec,
        workers: int | None = None,
        *,
        episode: Episode = evaluate_action,
        start_method: str = "spawn",
        max_restarts: int = 3,
    ) -> None:
        if start_method not in _START_METHODS:
            raise OptimizationError(
                f"start_method={start_method!r}; valid start methods: {', '.join(_START_METHODS)}"
            )
        super().__init__(spec, _check_workers(workers), episode)
        self.max_restarts = int(max_restarts)
        self._context = multiprocessing.get_context(start_method)
        self._pool: ProcessPoolExecutor | None = None
        self.pids: list[int] = []
        self._start()

    def _start(self) -> None:
        barrier = self._context.Barrier(self.workers)
        self._pool = ProcessPoolExecutor(
            self.workers,
            mp_context=self._context,
            initializer=_worker_init,
            initargs=(self.spec, self.episode, barrier),
        )
        # Submitting one task per worker spawns them all (the pool spawns on demand).
        futures = [self._pool.submit(_worker_ready) for _ in range(self.workers)]
        self.pids = [f.result() for f in futures]

    def _restart(self) -> None:
        self.restarts += 1
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
        self._start()

    def run(self, jobs: Sequence[Job]) -> list[dict[str, Any]]:
        results: list[dict[str, Any] | None] = [None] * len(jobs)
        todo = list(range(len(jobs)))
        restarts = 0
        while todo:
            broken = False
            try:
                futures = {self._pool.submit(_worker_job, jobs[i]): i for i in todo}
            except BrokenProcessPool:  # a worker died while the pool was idle
                futures, broken = {}, True
            for future in as_completed(futures):
                try:
                    results[futures[future]] = future.result()
                except BrokenProcessPool:
                    broken = True
            todo = [i for i in todo if results[i] is None]
            if broken:
                restarts += 1
                if restarts > self.max_restarts:
                    raise WorkerError(
                        f"worker processes died {restarts} times while evaluating a batch of "
                        f"{len(jobs)} ({len(todo)} evaluations left); giving up"
                    )
                self._restart()
        return results  # type: ignore[return-value]

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def _import_ray():
    try:
        import ray
    except ImportError:
        raise BackendUnavailable(
            "the ray backend needs Ray, which is not installed: pip install mtof-gym[ray]"
        ) from None
    return ray


class _RayWorker:
    """Body of a Ray actor: one env, built once."""

    def __init__(self, spec: EnvSpec, episode: Episode) -> None:
        self._cache = _EnvCache()
        self._cache.get(spec)
        self._spec = spec
        self._episode = episode

    def run(self, job: Job) -> dict[str, Any]:
        return _run_job(self._cache, self._spec, self._episode, job)


class RayEvaluator(Evaluator):
    """One Ray actor per env; each actor gets one evaluation at a time.

    An actor that dies (``RayActorError``) is replaced by a new one and its evaluation rerun.
    On a remote cluster every node needs mtof-gym installed (the actors import it).

    Args:
        spec: the env.
        workers: number of actors (None: the cluster's CPU count).
        episode: the evaluation function (picklable).
        address: Ray cluster address; None starts (or joins the already initialised) local Ray.
        max_restarts: how many actors one batch may replace before :class:`WorkerError`.

    Raises:
        BackendUnavailable: if Ray is not installed.
    """

    backend = "ray"

    def __init__(
        self,
        spec: EnvSpec,
        workers: int | None = None,
        *,
        episode: Episode = evaluate_action,
        address: str | None = None,
        max_restarts: int = 3,
    ) -> None:
        ray = _import_ray()
        self._ray = ray
        self._owns_ray = not ray.is_initialized()
        if self._owns_ray:
            if address is None:
                ray.init(include_dashboard=False, log_to_driver=False)
            else:
                ray.init(address=address, log_to_driver=False)
        if workers is None:
            workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        super().__init__(spec, _check_workers(workers), episode)
        self.max_restarts = int(max_restarts)
        self._actor_class = ray.remote(num_cpus=1, max_restarts=0)(_RayWorker)
        self._actors = [self._new_actor() for _ in range(self.workers)]

    def _new_actor(self):
        return self._actor_class.remote(self.spec, self.episode)

    def run(self, jobs: Sequence[Job]) -> list[dict[str, Any]]:
        ray = self._ray
        results: list[dict[str, Any] | None] = [None] * len(jobs)
        todo = deque(range(len(jobs)))
        idle = deque(range(len(self._actors)))
        running: dict[Any, tuple[int, int]] = {}  # object ref -> (actor, job)
        restarts = 0
        while todo or running:
            while todo and idle:
                actor, i = idle.popleft(), todo.popleft()
                running[self._actors[actor].run.remote(jobs[i])] = (actor, i)
            done, _ = ray.wait(list(running), num_returns=1)
            for ref in done:
                actor, i = running.pop(ref)
                try:
                    results[i] = ray.get(ref)
                except ray.exceptions.RayActorError:
                    restarts += 1
                    if restarts > self.max_restarts:
                        raise WorkerError(
                            f"Ray actors died {restarts} times while evaluating a batch of "
                            f"{len(jobs)}; giving up"
                        ) from None
                    self.restarts += 1
                    self._actors[actor] = self._new_actor()
                    todo.appendleft(i)
                idle.append(actor)
        return results  # type: ignore[return-value]

    def close(self) -> None:
        for actor in self._actors:
            self._ray.kill(actor)
        self._actors = []
        if self._owns_ray:
            self._ray.shutdown()


def _unknown_backend(backend: Any) -> str:
    return f"unknown backend {backend!r}; valid backends: {', '.join(BACKENDS)}"


def _check_workers(workers: int | None) -> int:
    if workers is None:
        return _cores()
    if isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1:
        raise OptimizationError(f"workers must be a positive integer or None, got {workers!r}")
    return int(workers)


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def make_evaluator(
    backend: str,
    spec: EnvSpec,
    *,
    workers: int | None = None,
    episode: Episode = evaluate_action,
    ray_address: str | None = None,
    env=None,
) -> Evaluator:
    """Build the evaluator of a backend (one of :data:`BACKENDS`).

    Args:
        backend: "serial", "process" or "ray".
        spec: the env.
        workers: parallel envs (None: one per core, or the Ray cluster's CPUs); must be None or 1
            for "serial".
        episode: the evaluation function (picklable for "process" and "ray").
        ray_address: Ray cluster address (only for "ray").
        env: an already built env of ``spec``, reused by "serial".

    Raises:
        OptimizationError: unknown backend or bad ``workers``.
        BackendUnavailable: "ray" without Ray installed.
    """
    if backend not in BACKENDS:
        raise OptimizationError(
            f"unknown backend {backend!r}; valid backends: {', '.join(BACKENDS)}"
        )
    if backend != "ray" and ray_address is not None:
        raise OptimizationError(f"ray_address only applies to the ray backend, not {backend!r}")
    if backend == "serial":
        if workers not in (None, 1):
            raise OptimizationError(
                f"the serial backend runs one env (workers=1), got workers={workers!r}; "
                "use backend 'process' or 'ray' for more"
            )
        return SerialEvaluator(spec, episode=episode, env=env)
    if backend == "process":
        return ProcessEvaluator(spec, workers, episode=episode)
    return RayEvaluator(spec, workers, episode=episode, address=ray_address)


# ------------------------------------------------------------------------------------------------
# settings


def sigma_vector(
    labels: Sequence[str], sigma: float | Mapping[str, float] | Sequence[float] | None = None
) -> np.ndarray:
    """The initial standard deviation of every action entry.

    Args:
        labels: parameter group of each action entry ("a", "b", "c" or "sigma2")  # (dim,)
        sigma: None for :data:`DEFAULT_SIGMA`; a number for every entry; a dict group -> value
            overriding some groups of :data:`DEFAULT_SIGMA`; or one value per entry  # (dim,)

    Returns:
        sigma  # (dim,), every entry finite and > 0

    Raises:
        OptimizationError: unknown group, wrong length or a non-positive value.
    """
    labels = np.asarray(labels)
    if sigma is None or isinstance(sigma, Mapping):
        unknown = sorted(set(sigma or {}) - set(DEFAULT_SIGMA))
        if unknown:
            raise OptimizationError(
                f"unknown sigma group(s) {unknown}; valid groups: {', '.join(DEFAULT_SIGMA)}"
            )
        groups = {**DEFAULT_SIGMA, **(sigma or {})}
        try:
            values = np.array([float(groups[str(g)]) for g in labels])
        except (TypeError, ValueError) as exc:
            raise OptimizationError(f"sigma values must be numbers, got {sigma!r}") from exc
    else:
        try:
            values = np.broadcast_to(np.asarray(sigma, dtype=float), labels.shape).copy()
        except (TypeError, ValueError) as exc:
            raise OptimizationError(
                f"sigma must be None, a number, a dict group -> number or {labels.size} numbers, "
                f"got {sigma!r}"
            ) from exc
    if not np.all(np.isfinite(values) & (values > 0)):
        raise OptimizationError(f"sigma must be finite and > 0 everywhere, got {sigma!r}")
    return values


def _check_env_kwargs(env_kwargs: Mapping[str, Any] | None) -> dict[str, Any]:
    from .env import MultiTaskEnv

    kwargs = dict(env_kwargs or {})
    valid = [p for p in inspect.signature(MultiTaskEnv.__init__).parameters if p != "self"]
    unknown = sorted(set(kwargs) - set(valid))
    if unknown:
        raise OptimizationError(
            f"unknown env option(s) {unknown}; valid options: {', '.join(valid)}"
        )
    scenario = kwargs.get("scenario")
    if isinstance(scenario, str | os.PathLike) and Path(scenario).is_file():
        # Recorded in the checkpoint: an absolute path resumes from any working directory.
        kwargs["scenario"] = str(Path(scenario).resolve())
    try:
        json.dumps(kwargs)
    except TypeError as exc:
        raise OptimizationError(
            f"env options must be JSON data (numbers, strings, lists, dicts) to be recorded in "
            f"the checkpoint: {exc}"
        ) from None
    return kwargs


def _check_env_id(env_id: str) -> None:
    import gymnasium as gym

    import mtof_gym

    if env_id not in gym.registry:
        valid = ", ".join((*mtof_gym.ENV_IDS, "MTOF-Scenario-v0"))
        raise OptimizationError(f"unknown env id {env_id!r}; valid ids: {valid}")


def _plain_json(value: Any) -> Any:
    """``value`` as it reads back from JSON (tuples become lists, numpy scalars numbers)."""
    return json.loads(json.dumps(value, default=_json_default))


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON data")


def _finite_or_none(value: float) -> float | None:
    return float(value) if value is not None and math.isfinite(value) else None


def default_out(env_id: str, optimizer: str, seed: int) -> Path:
    """The default run directory, ``runs/<ID>-<optimizer>-s<seed>`` under the working directory."""
    return Path.cwd() / "runs" / f"{env_id}-{optimizer}-s{seed}"


# ------------------------------------------------------------------------------------------------
# compatibility threshold and interference


def _alone_specs(spec: EnvSpec, scenario, names: Sequence[str]) -> EnvSpec:
    # The scenario restricted to some tasks (the standing task is always there).
    return EnvSpec(spec.env_id, {**spec.kwargs, "scenario": scenario.with_tasks(list(names))})


def compatibility_threshold(
    evaluator: Evaluator, scenario, margin: float = DEFAULT_MARGIN
) -> tuple[float, dict[str, float]]:
    """The "auto" threshold: each optimised task alone with the standing task, fitted DMPs.

    Args:
        evaluator: evaluates the single-task envs (in parallel on a worker backend).
        scenario: the full scenario (``env.unwrapped.base_scenario``).
        margin: the threshold is ``sum(costs alone) * (1 + margin)``.

    Returns:
        (threshold, cost of each task alone)
    """
    if not (math.isfinite(margin) and margin >= 0):
        raise OptimizationError(f"threshold margin must be a finite number >= 0, got {margin!r}")
    names = [t.name for t in scenario.optimised_tasks]
    records = evaluator.run([(_alone_specs(evaluator.spec, scenario, [n]), None) for n in names])
    alone = {n: r["cost"] for n, r in zip(names, records, strict=True)}
    return sum(alone.values()) * (1.0 + margin), alone


def interference_table(evaluator: Evaluator, scenario) -> pd.DataFrame:
    """Each optimised task alone and each pair, with the standing task, with the fitted DMPs.

    Returns:
        One row per combination (``tasks`` like "left_hand + right_hand"): ``cost``,
        ``trajectory_cost``, ``goal_cost``, ``fell``, ``sum_alone`` (the sum of the costs of its
        tasks alone), and per task ``final_error_<task>`` [m], ``reached_<task>`` (NaN where the
        task is not in the combination). A pair whose cost is well above its ``sum_alone`` marks
        interfering tasks.
    """
    names = [t.name for t in scenario.optimised_tasks]
    combos = [(n,) for n in names] + list(combinations(names, 2))
    records = evaluator.run([(_alone_specs(evaluator.spec, scenario, c), None) for c in combos])
    alone = {c[0]: r["cost"] for c, r in zip(combos, records, strict=True) if len(c) == 1}
    rows = []
    for combo, rec in zip(combos, records, strict=True):
        row: dict[str, Any] = {"tasks": " + ".join(combo)}
        for key in ("cost", "trajectory_cost", "goal_cost", "fell"):
            row[key] = rec[key]
        row["sum_alone"] = sum(alone[n] for n in combo)
        for n in names:
            row[f"final_error_{n}"] = rec.get(f"final_error_{n}", math.nan)
            row[f"reached_{n}"] = rec.get(f"reached_{n}", math.nan)
        rows.append(row)
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------------------------
# run directory: results.csv, checkpoint.json, params.json


def _atomic_write_json(path: Path, data: Any) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w") as fh:
        json.dump(data, fh, indent=1, allow_nan=False, default=_json_default)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """Read a run's checkpoint (``path`` is the run directory or the checkpoint file).

    Raises:
        OptimizationError: no checkpoint there, or not a checkpoint of this format.
    """
    path = Path(path)
    file = path / CHECKPOINT if path.is_dir() else path
    if not file.is_file():
        raise OptimizationError(
            f"{path}: no run checkpoint (expected a run directory or {CHECKPOINT})"
        )
    data = _read_json(file)
    if not isinstance(data, dict) or data.get("format") != _FORMAT:
        raise OptimizationError(f"{file}: not an mtof-gym run checkpoint")
    if data.get("version") != _FORMAT_VERSION:
        raise OptimizationError(
            f"{file}: checkpoint version {data.get('version')!r}, expected {_FORMAT_VERSION}"
        )
    return data


def _read_json(file: Path) -> Any:
    try:
        with open(file) as fh:
            return json.load(fh)
    except json.JSONDecodeError as exc:
        raise OptimizationError(f"{file}: not valid JSON ({exc})") from None
    except UnicodeDecodeError:
        raise OptimizationError(f"{file}: not a JSON text file") from None


def load_params(path: str | os.PathLike) -> tuple[np.ndarray, dict[str, Any]]:
    """The action of a run: ``path`` is a run directory, its ``checkpoint.json`` or ``params.json``
    (or any JSON file with an ``"action"`` list).

    Returns:
        (action (dim,), metadata: ``env_id`` and ``env_kwargs`` when the file has them, ``update``)

    Raises:
        OptimizationError: missing or unreadable file, no action in it.
    """
    path = Path(path)
    if path.is_dir():
        has_checkpoint = (path / CHECKPOINT).is_file()
        return load_params(path / (CHECKPOINT if has_checkpoint else PARAMS))
    if not path.is_file():
        raise OptimizationError(
            f"{path}: no such file or directory (expected a run directory, {CHECKPOINT} or "
            f"{PARAMS})"
        )
    data = _read_json(path)
    if isinstance(data, dict) and data.get("format") == _FORMAT:
        settings = data["settings"]
        meta = {"env_id": settings["env_id"], "env_kwargs": settings["env_kwargs"]}
        return np.asarray(data["mean"], dtype=float), {**meta, "update": data["update"]}
    if isinstance(data, dict) and isinstance(data.get("action"), list):
        meta = {k: data[k] for k in ("env_id", "env_kwargs", "update") if k in data}
        try:
            return np.asarray(data["action"], dtype=float), meta
        except (TypeError, ValueError):
            pass
    raise OptimizationError(
        f"{path}: no parameters in it (expected an mtof-gym {CHECKPOINT} or a JSON object with an "
        "'action' list of numbers)"
    )


# Columns of results.csv before the per-task and timing ones.
_RUN_COLUMNS = (
    "scenario",
    "optimizer",
    "seed",
    "settings",
    "threshold",
    "update",
    "evaluation",
    "sample",
    "is_mean",
)
_COST_COLUMNS = (
    "cost",
    "trajectory_cost",
    "goal_cost",
    "penalty",
    "fell",
    "qp_failures",
    "termination_reason",
    "action_clipped",
)


def _result_columns(task_names: Sequence[str]) -> list[str]:
    per_task = [f"{p}_{n}" for p in ("reached", "final_error", "error_at_end") for n in task_names]
    return [*_RUN_COLUMNS, *_COST_COLUMNS, *per_task, "wall_time"]


# ------------------------------------------------------------------------------------------------
# the loop


@dataclass
class RunResult:
    """Outcome of :func:`run_optimization`.

    Attributes:
        out: the run directory (``results.csv``, ``checkpoint.json``, ``params.json``).
        mean: the final mean, the optimised action  # (dim,)
        cost_of_mean: its cost (eq. 10).
        initial_cost: the cost of action 0 (the fitted tasks).
        mean_record: the record of the final mean's evaluation (see :func:`evaluate_action`).
        best: the best sample told (``optimizers.Best``) or None before the first update.
        updates: updates done (across resumes).
        evaluations: episodes run in the loop (samples and means, across resumes).
        stop_reason: "threshold", "optimizer", "budget" or "callback".
        threshold: the compatibility threshold, or None.
        history: one row per update (update 0 = the initial mean).
        worker_restarts: workers replaced after dying, in this call.
    """

    out: Path
    mean: np.ndarray
    cost_of_mean: float
    initial_cost: float
    mean_record: dict[str, Any]
    best: optimizers.Best | None
    updates: int
    evaluations: int
    stop_reason: str
    threshold: float | None
    history: pd.DataFrame
    worker_restarts: int = 0

    @property
    def results_path(self) -> Path:
        return self.out / RESULTS

    @property
    def checkpoint_path(self) -> Path:
        return self.out / CHECKPOINT


class _Run:
    """The state of one run directory: the writer of results.csv and checkpoint.json."""

    def __init__(self, out: Path, settings: dict, scenario_id: str, task_names: list[str]) -> None:
        self.out = out
        self.settings = settings
        self.scenario_id = scenario_id
        self.columns = _result_columns(task_names)
        self.settings_json = json.dumps(
            {k: v for k, v in settings.items() if k not in ("updates",)}, sort_keys=True
        )
        self.results = out / RESULTS
        self.checkpoint = out / CHECKPOINT
        self.threshold: float | None = None

    def start_results(self) -> None:
        with open(self.results, "w", newline="") as fh:
            csv.writer(fh).writerow(self.columns)

    def truncate_results(self, size: int) -> None:
        if not self.results.is_file() or self.results.stat().st_size < size:
            raise OptimizationError(
                f"{self.results} is missing or shorter than its checkpoint says ({size} bytes): "
                "the run directory is damaged; start a new run"
            )
        os.truncate(self.results, size)

    def append(self, update: int, first_evaluation: int, records: list[dict], *, mean: bool):
        with open(self.results, "a", newline="") as fh:
            writer = csv.DictWriter(fh, self.columns, extrasaction="raise")
            for k, rec in enumerate(records):
                writer.writerow(
                    {
                        "scenario": self.scenario_id,
                        "optimizer": self.settings["optimizer"],
                        "seed": self.settings["seed"],
                        "settings": self.settings_json,
                        "threshold": "" if self.threshold is None else self.threshold,
                        "update": update,
                        "evaluation": first_evaluation + k,
                        "sample": -1 if mean else k,
                        "is_mean": mean,
                        **{key: ("" if rec[key] is None else rec[key]) for key in rec},
                    }
                )
            fh.flush()
            os.fsync(fh.fileno())


def run_optimization(
    env_id: str,
    *,
    optimizer: str = "pibb",
    updates: int = 15,
    popsize: int = 8,
    seed: int = 0,
    workers: int | None = None,
    backend: str = "process",
    out: str | os.PathLike | None = None,
    resume: bool = False,
    threshold: str | float | None = None,
    threshold_margin: float = DEFAULT_MARGIN,
    sigma: float | Mapping[str, float] | Sequence[float] | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    optimizer_options: Mapping[str, Any] | None = None,
    progress: bool = True,
    ray_address: str | None = None,
    callback: Callable[[dict[str, Any]], bool | None] | None = None,
    episode: Episode = evaluate_action,
) -> RunResult:
    """Optimise the tasks of an env (the MTOF loop, SPEC section 1 step 6).

    Args:
        env_id: a registered id, e.g. "MTOF-Configuration-v0" ("MTOF-Scenario-v0" with
            ``env_kwargs={"scenario": "file.toml"}``).
        optimizer: "pibb", "cmaes" or "random" (see :mod:`optimizers`).
        updates: update budget (total, across resumes).
        popsize: samples per update.
        seed: the optimiser's seed (its generator is the only RNG of the run).
        workers: parallel envs (None: one per core, at most ``popsize``).
        backend: "serial", "process" or "ray".
        out: run directory (None: :func:`default_out`). Refused if it holds a checkpoint and
            ``resume`` is False.
        resume: continue the run in ``out`` from its checkpoint (or start it if there is none).
            The settings must equal the checkpoint's, except ``updates`` (the budget may grow),
            ``workers``, ``backend``, ``progress``, ``ray_address`` and ``callback``.
        threshold: None (run the budget), a cost, or "auto" (:func:`compatibility_threshold`);
            the run stops once the cost of the mean is <= the threshold.
        threshold_margin: margin of the "auto" threshold.
        sigma: initial standard deviation in action units (see :func:`sigma_vector`; None:
            :data:`DEFAULT_SIGMA`).
        env_kwargs: options of :class:`~mtof_gym.env.MultiTaskEnv` (JSON data).
        optimizer_options: further options of the optimiser (e.g. ``{"covariance": "adapt"}`` for
            PI^BB); ``mean``, ``sigma``, ``popsize``, ``seed`` and ``bounds`` are set by the loop.
        progress: show a tqdm bar (update, best cost, cost of the mean, rollouts/s, ETA).
        ray_address: Ray cluster address for the "ray" backend (None: local Ray).
        callback: ``callback(summary)`` after each update (and update 0) is checkpointed, with the
            history row of that update; returning True stops the run (resumable).
        episode: the evaluation function ``(env, action) -> record`` (picklable for worker
            backends; default :func:`evaluate_action`; tests pass fault-injecting ones).

    Returns:
        The :class:`RunResult`.

    Raises:
        OptimizationError: bad settings (the message names the valid choices), or a run directory
            that does not match.
        BackendUnavailable: "ray" without Ray.
        WorkerError: workers kept dying on one batch.
    """
    # --- settings --------------------------------------------------------------------------------
    if optimizer not in optimizers.names():
        raise OptimizationError(
            f"unknown optimizer {optimizer!r}; valid optimizers: {', '.join(optimizers.names())}"
        )
    if backend not in BACKENDS:
        raise OptimizationError(
            f"unknown backend {backend!r}; valid backends: {', '.join(BACKENDS)}"
        )
    for name, value, low in (("updates", updates, 0), ("popsize", popsize, 1), ("seed", seed, 0)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
            raise OptimizationError(f"{name} must be an integer >= {low}, got {value!r}")
    if not (threshold is None or threshold == "auto" or _is_number(threshold)):
        raise OptimizationError(f"threshold must be None, 'auto' or a number, got {threshold!r}")
    options = dict(optimizer_options or {})
    reserved = sorted(set(options) & {"mean", "sigma", "popsize", "seed", "bounds"})
    if reserved:
        raise OptimizationError(
            f"optimizer option(s) {reserved} are set by the loop; use the arguments of "
            "run_optimization (sigma, popsize, seed) instead"
        )
    _check_env_id(env_id)
    kwargs = _check_env_kwargs(env_kwargs)
    out = Path(out) if out is not None else default_out(env_id, optimizer, int(seed))
    out = out.resolve()
    settings = _plain_json(
        {
            "env_id": env_id,
            "env_kwargs": kwargs,
            "optimizer": optimizer,
            "optimizer_options": options,
            "popsize": int(popsize),
            "seed": int(seed),
            "sigma": sigma,
            "threshold": threshold,
            "threshold_margin": float(threshold_margin),
            "updates": int(updates),
        }
    )
    checkpoint = None
    if (out / CHECKPOINT).is_file():
        if not resume:
            raise OptimizationError(
                f"{out} already holds a run; pass resume=True (--resume) to continue it, or "
                "choose another output directory"
            )
        checkpoint = load_checkpoint(out)
        _check_same_settings(checkpoint["settings"], settings, out)

    # --- env, optimiser, evaluator ---------------------------------------------------------------
    spec = EnvSpec(env_id, kwargs)
    env = spec.make()
    base = env.unwrapped
    labels = base.parameters.labels
    dim = int(base.parameters.dim)
    sigma_vec = sigma_vector(labels, sigma)
    task_names = [t.name for t in base.base_scenario.tasks]
    run = _Run(out, settings, base.base_scenario.id, task_names)
    if checkpoint is None:
        opt = optimizers.make(
            optimizer,
            mean=np.zeros(dim),
            sigma=sigma_vec,
            popsize=int(popsize),
            seed=int(seed),
            bounds=(-1.0, 1.0),
            **options,
        )
    else:
        opt = optimizers.from_state_dict(checkpoint["optimizer"])
        if opt.dim != dim:
            raise OptimizationError(f"{out}: checkpoint has dim {opt.dim}, the env has {dim}")
    if backend != "serial" and workers is None:
        workers = min(_cores(), int(popsize))
    if backend != "serial":
        env.close()
        env = None
    evaluator = make_evaluator(
        backend, spec, workers=workers, episode=episode, ray_address=ray_address, env=env
    )

    bar = None
    try:
        out.mkdir(parents=True, exist_ok=True)
        # --- update 0 or resume ----------------------------------------------------------------
        if checkpoint is None:
            thr_value, alone = None, None
            if threshold == "auto":
                thr_value, alone = compatibility_threshold(
                    evaluator, base.base_scenario, float(threshold_margin)
                )
            elif threshold is not None:
                thr_value = float(threshold)
            run.threshold = thr_value
            run.start_results()
            record = evaluator.map([opt.mean])[0]
            run.append(0, 1, [record], mean=True)
            history = [_summary(opt, 0, 1, record, None, task_names, 0.0)]
            state = {
                "threshold": {"value": thr_value, "alone_costs": alone},
                "initial_cost": record["cost"],
                "evaluations": 1,
                "elapsed": 0.0,
            }
            mean_record = record
            _write_checkpoint(run, opt, history, state, mean_record)
            stopped = callback is not None and bool(callback(dict(history[-1])))
        else:
            stopped = False
            run.truncate_results(int(checkpoint["results_bytes"]))
            history = checkpoint["history"]
            state = {
                k: checkpoint[k] for k in ("threshold", "initial_cost", "evaluations", "elapsed")
            }
            mean_record = checkpoint["mean_record"]
        thr_value = run.threshold = state["threshold"]["value"]

        # --- updates ---------------------------------------------------------------------------
        from tqdm import tqdm

        bar = tqdm(
            total=int(updates),
            initial=min(opt.n_updates, int(updates)),
            unit="update",
            desc=base.base_scenario.id,
            disable=not progress,
            dynamic_ncols=True,
        )
        session_start, session_rollouts = time.perf_counter(), 0
        elapsed0 = float(state["elapsed"])
        stop_reason = "callback" if stopped else "budget"
        _set_postfix(bar, history[-1], 0.0)
        while not stopped:
            if thr_value is not None and mean_record["cost"] <= thr_value:
                stop_reason = "threshold"
                break
            if opt.stop():
                stop_reason = "optimizer"
                break
            if opt.n_updates >= updates:
                break
            samples = opt.ask()
            records = evaluator.map(samples)
            opt.tell(samples, [r["cost"] for r in records])
            mean_record = evaluator.map([opt.mean])[0]
            update, first = opt.n_updates, state["evaluations"] + 1
            run.append(update, first, records, mean=False)
            run.append(update, first + len(records), [mean_record], mean=True)
            state["evaluations"] += len(records) + 1
            session_rollouts += len(records) + 1
            now = time.perf_counter() - session_start
            state["elapsed"] = elapsed0 + now
            history.append(
                _summary(
                    opt,
                    update,
                    state["evaluations"],
                    mean_record,
                    records,
                    task_names,
                    state["elapsed"],
                )
            )
            _write_checkpoint(run, opt, history, state, mean_record)
            _set_postfix(bar, history[-1], session_rollouts / max(now, 1e-9))
            bar.update(1)
            if callback is not None and callback(dict(history[-1])):
                stop_reason = "callback"
                break
    finally:
        if bar is not None:
            bar.close()
        evaluator.close()

    _atomic_write_json(
        out / PARAMS,
        {
            "env_id": env_id,
            "env_kwargs": kwargs,
            "update": opt.n_updates,
            "cost": mean_record["cost"],
            "action": opt.mean.tolist(),
        },
    )
    return RunResult(
        out=out,
        mean=opt.mean,
        cost_of_mean=float(mean_record["cost"]),
        initial_cost=float(state["initial_cost"]),
        mean_record=dict(mean_record),
        best=opt.best,
        updates=opt.n_updates,
        evaluations=int(state["evaluations"]),
        stop_reason=stop_reason,
        threshold=thr_value,
        history=pd.DataFrame(history).astype({"update": int}),
        worker_restarts=evaluator.restarts,
    )


def _is_number(value: Any) -> bool:
    return (
        isinstance(value, int | float | np.number)
        and not isinstance(value, bool)
        and math.isfinite(value)
    )


def _check_same_settings(saved: dict, settings: dict, out: Path) -> None:
    for key in sorted(set(saved) | set(settings)):
        if key == "updates":
            continue
        if saved.get(key) != settings.get(key):
            raise OptimizationError(
                f"cannot resume {out}: {key}={settings.get(key)!r} differs from the "
                f"checkpoint's {saved.get(key)!r} (only the update budget may change)"
            )


def _summary(
    opt,
    update: int,
    evaluations: int,
    mean_record: dict,
    records: list | None,
    task_names: list[str],
    elapsed: float,
) -> dict[str, Any]:
    """One history row (JSON data: None for what does not exist yet)."""
    costs = None if records is None else np.array([r["cost"] for r in records])
    sigma = opt.sigma
    row: dict[str, Any] = {
        "update": update,
        "evaluations": evaluations,
        "cost_of_mean": mean_record["cost"],
        "trajectory_cost_of_mean": mean_record["trajectory_cost"],
        "goal_cost_of_mean": mean_record["goal_cost"],
        "cost_best_sample": None if costs is None else float(costs.min()),
        "cost_mean_sample": None if costs is None else float(costs.mean()),
        "cost_best": None if opt.best is None else _finite_or_none(opt.best.cost),
        "sigma_mean": float(np.mean(sigma)),
        "sigma_min": float(np.min(sigma)),
        "sigma_max": float(np.max(sigma)),
    }
    for name in task_names:
        row[f"reached_{name}"] = mean_record.get(f"reached_{name}")
        row[f"final_error_{name}"] = mean_record.get(f"final_error_{name}")
    row["elapsed"] = elapsed
    return row


def _set_postfix(bar, row: dict, rollouts_per_second: float) -> None:
    best = row["cost_best"]
    bar.set_postfix(
        {
            "best": "-" if best is None else f"{best:.4g}",
            "mean": f"{row['cost_of_mean']:.4g}",
            "rollouts/s": f"{rollouts_per_second:.2f}",
        },
        refresh=False,
    )


def _write_checkpoint(run: _Run, opt, history: list, state: dict, mean_record: dict) -> None:
    state_dict = opt.state_dict()
    _atomic_write_json(
        run.checkpoint,
        {
            "format": _FORMAT,
            "version": _FORMAT_VERSION,
            "settings": run.settings,
            "scenario": run.scenario_id,
            "update": opt.n_updates,
            "evaluations": state["evaluations"],
            "results_bytes": run.results.stat().st_size,
            "threshold": state["threshold"],
            "initial_cost": state["initial_cost"],
            "elapsed": state["elapsed"],
            "mean": opt.mean.tolist(),
            "mean_record": mean_record,
            "optimizer": state_dict,
            # The optimiser's generator is the only RNG of a run (evaluations are deterministic); it
            # is inside "optimizer" and repeated here for readers of the file.
            "rng": state_dict["rng"],
            "history": history,
        },
    )
