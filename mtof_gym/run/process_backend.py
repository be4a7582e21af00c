"""The "process" backend: a local process pool, one env per worker, a dead worker replaced.

Workers ignore SIGINT (a terminal sends it to the whole process group): the process that owns
them decides, and ends them. A worker whose parent is gone (killed outright) exits by itself
within a second.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from mtof_gym.errors import OptimizationError
from mtof_gym.run.evaluators import (
    EnvSpec,
    EnvWorker,
    Episode,
    Job,
    WorkerPoolEvaluator,
    evaluate_action,
)

__all__ = ["ProcessEvaluator"]

_START_METHODS = ("spawn", "forkserver")
#: Thread-count variables of the math libraries, read when a worker process loads them.
_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")

# Per worker process: its EnvWorker and the start barrier (set by the initializer).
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
    _WORKER.update(worker=EnvWorker(spec, episode), barrier=barrier)


def _worker_ready() -> int:
    # Every worker blocks here until all have built their env, so each takes exactly one of the
    # warm-up tasks and the pool is fully started before the first batch.
    try:
        _WORKER["barrier"].wait(timeout=600)
    except threading.BrokenBarrierError:
        pass
    return os.getpid()


def _worker_job(job: Job) -> dict[str, Any]:
    return _WORKER["worker"].run(job)


class ProcessEvaluator(WorkerPoolEvaluator):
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
        super().__init__(spec, workers, episode, max_restarts)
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
                self._replacing(restarts, "worker processes", len(jobs), len(todo))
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
