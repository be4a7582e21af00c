"""The "ray" backend: one Ray actor per env, on this machine or a cluster (the ``ray`` extra)."""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections import deque
from collections.abc import Iterator, Sequence
from typing import Any

from mtof_gym.errors import BackendUnavailable
from mtof_gym.run.evaluators import (
    EnvSpec,
    EnvWorker,
    Episode,
    Job,
    WorkerPoolEvaluator,
    evaluate_action,
)

__all__ = ["RayEvaluator"]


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


class RayEvaluator(WorkerPoolEvaluator):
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
        super().__init__(spec, workers, episode, max_restarts)
        self._actor_class = ray.remote(num_cpus=1, max_restarts=0)(EnvWorker)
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
                    self._replacing(restarts, "Ray actors", len(jobs), len(todo) + len(running) + 1)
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
