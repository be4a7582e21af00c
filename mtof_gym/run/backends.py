"""The evaluator of a backend by name: "serial", "process" or "ray" (:data:`BACKENDS`)."""

from __future__ import annotations

from mtof_gym.defaults import BACKENDS
from mtof_gym.errors import OptimizationError
from mtof_gym.run.evaluators import EnvSpec, Episode, Evaluator, SerialEvaluator, evaluate_action
from mtof_gym.run.process_backend import ProcessEvaluator
from mtof_gym.run.ray_backend import RayEvaluator

__all__ = ["make_evaluator"]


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
