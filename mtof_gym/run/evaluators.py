"""Evaluation backends of the MTOF loop: one env per worker, populations mapped over them.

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

import contextlib
import multiprocessing
import os
import signal
import sys
import threading
import time
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mtof_gym.defaults import BACKENDS
from mtof_gym.errors import BackendUnavailable, OptimizationError, WorkerError

__all__ = [
    "BACKENDS",
    "BackendUnavailable",
    "EnvSpec",
    "Evaluator",
    "OptimizationError",
    "ProcessEvaluator",
    "RayEvaluator",
    "SerialEvaluator",
    "WorkerError",
    "available_cores",
    "evaluate_action",
    "make_evaluator",
]


_START_METHODS = ("spawn", "forkserver")
#: Thread-count variables of the math libraries, read when a worker process loads them.
_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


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
        self._cache = _EnvCache()
        if env is not None:
            self._cache.put(spec, env)

    def run(self, jobs: Sequence[Job]) -> list[dict[str, Any]]:
        return [_run_job(self._cache, self.spec, self.episode, job) for job in jobs]

    def close(self) -> None:
        self._cache.close()


# Per worker process: its envs, default spec and episode function (set by the initializer).
_WORKER: dict[str, Any] = {}


def _exit_with(parent: int) -> None:
    """Exit once ``parent`` is gone: a worker outlives no parent killed without clean-up."""
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(1)


def _worker_init(spec: EnvSpec, episode: Episode, barrier) -> None:
    # The parent owns the interrupt (a terminal's Ctrl-C reaches the whole process group).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with, args=(os.getppid(),), daemon=True).start()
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
        self._batch: list = []  # the futures of the batch under way
        self.pids: list[int] = []
        try:
            self._start()
        except BaseException:  # interrupted while the workers start: none is left behind
            self.terminate()
            raise

    def _start(self) -> None:
        # One math-library thread per worker: with the default (one per core) the workers'
        # BLAS / OpenMP pools oversubscribe the cores (benchmarks/speed.py --throughput
        # measures a population's speed-up over serial). A user's choice stands.
        for var in _THREAD_VARS:
            os.environ.setdefault(var, "1")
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
            self._batch = list(futures)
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
        self._batch = []
        return results  # type: ignore[return-value]

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def terminate(self) -> None:
        """Cancel the queued evaluations and end every worker now (SIGTERM, then SIGKILL)."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        # An interrupt inside concurrent.futures' own code (as_completed takes every future's
        # lock in a Python loop) can leave this thread holding some of those locks; the
        # executor's manager thread, which takes them to cancel or complete the futures, would
        # then wait forever, and so would the interpreter's exit, which joins that thread.
        for future in self._batch:
            while future._condition._is_owned():
                future._condition.release()
        self._batch = []
        # This pool's live workers, as child processes of this one (never a pid reused since):
        # those that reported, and those the executor started (its private table of them, for
        # a pool interrupted before its workers reported).
        pids = {*self.pids, *(getattr(pool, "_processes", None) or {})}
        processes = [p for p in multiprocessing.active_children() if p.pid in pids]
        # shutdown(wait=False) forgets the executor's manager thread, so a later shutdown(wait=True)
        # joins nothing: keep it to join here. Left running, it closes its wake-up pipe while the
        # interpreter's exit hook writes to it ("OSError: [Errno 9] Bad file descriptor").
        manager = getattr(pool, "_executor_manager_thread", None)
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.terminate()
        for process in processes:
            process.join(timeout=5.0)
            if process.exitcode is None:
                process.kill()
                process.join()
        if manager is not None:  # it ends once it sees its workers gone
            manager.join(timeout=30.0)


def _import_ray():
    try:
        import ray
    except ImportError:
        raise BackendUnavailable(
            "the ray backend needs Ray, which is not installed: pip install mtof-gym[ray]"
        ) from None
    return ray


@contextlib.contextmanager
def _keeping_sigterm_handler() -> Iterator[None]:
    """Put back a SIGTERM handler of the caller's that the block replaced (``ray.init`` sets one
    that exits with status 15), so that ``mtof``'s way out (status 143) stays the one taken."""
    main = threading.current_thread() is threading.main_thread()
    previous = signal.getsignal(signal.SIGTERM) if main else None
    try:
        yield
    finally:
        if callable(previous) and signal.getsignal(signal.SIGTERM) is not previous:
            signal.signal(signal.SIGTERM, previous)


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
            with _keeping_sigterm_handler():
                if address is None:
                    # A local instance: the actors see this process's import path, as spawned
                    # process workers do, so an episode function from the caller's modules loads.
                    path = os.pathsep.join(p for p in sys.path if p)
                    ray.init(
                        include_dashboard=False,
                        log_to_driver=False,
                        runtime_env={"env_vars": {"PYTHONPATH": path}},
                    )
                else:
                    ray.init(address=address, log_to_driver=False)
        if workers is None:
            workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        super().__init__(spec, _check_workers(workers), episode)
        self.max_restarts = int(max_restarts)
        self._actor_class = ray.remote(num_cpus=1, max_restarts=0)(_RayWorker)
        self._actors: list[Any] = []
        try:
            for _ in range(self.workers):
                self._actors.append(self._new_actor())
        except BaseException:  # interrupted while the actors start: none is left behind
            self.close()
            raise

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
        """Kill the actors (evaluations under way end with them) and shut down the Ray this
        evaluator started; also what :meth:`terminate` does."""
        actors, self._actors = self._actors, []
        try:
            for actor in actors:
                try:
                    self._ray.kill(actor)
                except Exception:  # already dead, or Ray going down
                    pass
        finally:
            if self._owns_ray and self._ray.is_initialized():
                self._ray.shutdown()


def _unknown_backend(backend: Any) -> str:
    return f"unknown backend {backend!r}; valid backends: {', '.join(BACKENDS)}"


def _check_workers(workers: int | None) -> int:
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
