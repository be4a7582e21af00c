"""The MTOF loop: optimise the tasks' DMPs on an env, with populations evaluated in parallel.

An *evaluation* is one whole episode in the env's normalised action space (action 0 = the fitted
straight-line tasks), run by a backend of :mod:`mtof_gym.run.evaluators` ("serial", "process" or
"ray"); it is a pure function of the action, so results do not depend on the backend.

:func:`run_optimization` is the ask/evaluate/tell loop of :func:`optimizers.drive` with the run's
side jobs as callbacks: the history, the run directory's rows and checkpoint
(:mod:`mtof_gym.run.rundir`), the run's result (:mod:`mtof_gym.run.outcome`), the progress bar,
the stop rules and the user's callback. It evaluates the initial mean (update 0), then per
update a population and the new mean. It stops as soon as an evaluated action meets the
scenario's success rule (``stop_on_success``), or costs at most a ``target``, or when the cost
of the mean is at or below the compatibility ``threshold`` (:mod:`mtof_gym.run.compatibility`),
when the optimiser stops itself, or before it would exceed its budget (``budget`` rollouts or
``updates`` updates). Its result is the best action it evaluated: a success before a failure,
then the lower cost (``params.json``); the final mean is kept beside it (``mean.json``). A
resumed run continues bit-identically to an uninterrupted one.

Example:
    >>> result = run_optimization("MTOF-Configuration-v2", updates=15, popsize=8,
    ...                           out=Path("runs/demo"))  # doctest: +SKIP
    >>> result.cost_of_mean < result.initial_cost  # doctest: +SKIP
    True
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import optimizers
from mtof_gym.defaults import DEFAULT_MARGIN, DEFAULT_OPTIMIZER
from mtof_gym.errors import OptimizationError, UncheckedScenarioWarning
from mtof_gym.run.backends import make_evaluator
from mtof_gym.run.compatibility import compatibility_threshold
from mtof_gym.run.evaluators import EnvSpec, Episode, Evaluator, available_cores, evaluate_action
from mtof_gym.run.outcome import BestEvaluated, StopAtRollouts, StopAtSuccess, StopAtTarget
from mtof_gym.run.progress import ProgressBar, mean_columns
from mtof_gym.run.provenance import check_scenario_unchanged, scenario_source
from mtof_gym.run.readers import load_checkpoint
from mtof_gym.run.rundir import CHECKPOINT, FORMAT_VERSION, RESULTS, RunDirectory, RunRecorder
from mtof_gym.run.settings import (
    check_same_settings,
    default_out,
    default_popsize,
    new_optimizer,
    run_settings,
    sigma_vector,
)
from mtof_gym.scenarios.files import scenario_data
from optimizers import Callback, History, Optimizer, Step, StopAtCost, StopByCallback

__all__ = ["RunResult", "run_optimization"]


@dataclass
class RunResult:
    """Outcome of :func:`run_optimization`.

    Attributes:
        out: the run directory (``results.csv``, ``checkpoint.json``, ``params.json`` (the
            result), ``mean.json`` (the final mean)).
        mean: the final mean  # (dim,)
        cost_of_mean: its cost (the scenario's).
        initial_cost: the cost of action 0 (the fitted tasks).
        mean_record: the record of the final mean's evaluation (see :func:`evaluate_action`).
        best: the best sample told (``optimizers.Best``) or None before the first update.
        updates: updates done (across resumes).
        evaluations: episodes run in the loop (samples and means, across resumes; an action the
            run had evaluated is answered from its cache and is none: see ``results.csv``'s
            ``repeated``).
        stop_reason: "success", "target", "threshold", "optimizer", "budget" or "callback".
        threshold: the compatibility threshold, or None.
        history: one row per update (update 0 = the initial mean).
        worker_restarts: workers replaced after dying, in this call.
        result: the run's result, the best evaluated action (see
            :class:`~mtof_gym.run.outcome.BestEvaluated`: ``x``, ``cost``, ``success``,
            ``evaluation``, ``update``, ``is_mean``, ``record``); the final mean for a run
            resumed from a checkpoint older than results.
        target: the target cost the run stopped at, or None.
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
    result: dict[str, Any] | None = None
    target: float | None = None

    @property
    def action(self) -> np.ndarray:
        """The run's result: its best evaluated action  # (dim,)"""
        return np.asarray(self.result["x"], dtype=float)

    @property
    def success(self) -> bool:
        """Whether the run's result meets the scenario's success rule."""
        return bool(self.result["success"])

    @property
    def results_path(self) -> Path:
        return self.out / RESULTS

    @property
    def checkpoint_path(self) -> Path:
        return self.out / CHECKPOINT


def run_optimization(
    env_id: str,
    *,
    optimizer: str = DEFAULT_OPTIMIZER,
    updates: int = 15,
    popsize: int | None = None,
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
    stop_on_success: bool = True,
    budget: int | None = None,
    target: str | float | None = None,
) -> RunResult:
    """Optimise the tasks of an env into a :class:`RunResult` (docs/model.md, "The MTOF loop").

    The optimiser gets ``bounds=(-1, 1)``, the action box: PI^BB and random search clip their
    samples into it, CMA-ES uses pycma's boundary handling, so the evaluated action is the one
    told. ``out`` is held by one process at a time (else :class:`RunDirectoryBusy`).

    Args:
        env_id: a registered id, e.g. "MTOF-Configuration-v2" ("MTOF-Scenario-v1" with
            ``env_kwargs={"scenario": "file.toml"}``).
        optimizer: "pibb", "cmaes" or "random" (see :mod:`optimizers`), or an outside one
            ("cma:...", "ng:..."); the default is :data:`~mtof_gym.defaults.DEFAULT_OPTIMIZER`.
        updates: update budget (total, across resumes).
        budget: rollout budget (total, across resumes; None: only ``updates``): the run stops
            before an update would exceed it.
        popsize: samples per update (None: :func:`~mtof_gym.run.settings.default_popsize`,
            the package's default for the optimiser).
        seed: the optimiser's seed (its generator is the only RNG of the run).
        workers: parallel envs (None: one per core, at most ``popsize``).
        backend: "serial", "process" or "ray".
        out: run directory (None: :func:`default_out`); one with a checkpoint needs ``resume``.
        resume: continue ``out`` from its checkpoint (or start it): the settings must equal the
            checkpoint's, but for ``updates``, ``workers``, ``backend``, ``progress``, ..., and
            the scenario's content the one the checkpoint recorded (a checkpoint of format 2,
            which recorded none, resumes with an :class:`UncheckedScenarioWarning`).
        threshold: None (run the budget), a cost, or "auto" (:func:`compatibility_threshold`);
            the run stops once the cost of the mean is <= the threshold.
        threshold_margin: margin of the "auto" threshold.
        sigma: initial std in action units (:func:`sigma_vector`; None: ``recommended_sigma``).
        env_kwargs: options of :class:`~mtof_gym.env.MultiTaskEnv` (JSON data).
        optimizer_options: further options of the optimiser (e.g. ``{"covariance": "adapt"}`` for
            PI^BB); ``mean``, ``sigma``, ``popsize``, ``seed`` and ``bounds`` are set by the loop.
        progress: show a tqdm bar (update, best cost, cost of the mean, rollouts/s, ETA).
        ray_address: Ray cluster address for the "ray" backend (None: local Ray).
        callback: ``callback(summary)`` after each update (and update 0) is checkpointed, with the
            history row of that update; returning True stops the run (resumable).
        episode: ``(env, action) -> record``, one evaluation (picklable; :func:`evaluate_action`).
        stop_on_success: stop (reason "success") after the first update in which an evaluation
            (a sample or the mean) meets the scenario's success rule (the default: the
            paper's loop "iterated until some compatibility criterion threshold is met"; the
            runtime to success is what a benchmark measures).
        target: stop (reason "target") once an evaluated action costs at most this, or
            "auto" (the compatibility threshold, :func:`compatibility_threshold`).

    Raises:
        OptimizationError: bad settings (the message names the valid choices) or run directory;
            its subclasses BackendUnavailable ("ray" without Ray) and RunDirectoryBusy.
        WorkerError: workers kept dying on one batch.
    """
    settings = run_settings(
        env_id, optimizer, updates, popsize, seed, threshold, threshold_margin, sigma,
        env_kwargs, optimizer_options, budget, target,
    )  # fmt: skip
    spec = EnvSpec(env_id, settings["env_kwargs"])
    env = spec.make()
    base = env.unwrapped
    popsize = settings["popsize"] = default_popsize(optimizer, popsize, int(base.parameters.dim))
    # Named after the scenario's own id: two files run through MTOF-Scenario-v1 never collide.
    scenario_id = base.base_scenario.id
    out = (
        Path(out) if out is not None else default_out(scenario_id, optimizer, int(seed))
    ).resolve()
    # The default start scale is the env's own, the same for every entry (docs/controller.md).
    start_sigma = base.recommended_sigma if sigma is None else sigma
    sigma_vec = sigma_vector(base.parameters.labels, start_sigma)
    source = scenario_source(env_id, settings["env_kwargs"])
    run = RunDirectory(out, settings, base.base_scenario.id, scenario_data(source))
    run.acquire()
    try:
        checkpoint = _checkpoint_to_resume(run, resume)
        opt = _optimizer(settings, checkpoint, sigma_vec, int(base.parameters.dim), out)
        if backend != "serial":  # the workers build their own envs
            env.close()
            env = None
            workers = min(available_cores(), int(popsize)) if workers is None else workers
        evaluator = make_evaluator(
            backend, spec, workers=workers, episode=episode, ray_address=ray_address, env=env
        )
        with evaluator:
            outcome, rows, state = _optimise(
                run, opt, evaluator, checkpoint, base.base_scenario, int(updates), progress,
                callback, stop_on_success, budget,
            )  # fmt: skip
        mean_record = dict(outcome.last.mean_result)
        result = state.get("result") or _mean_as_result(opt, outcome.last)
        run.write_params(env_id, settings["env_kwargs"], opt, float(mean_record["cost"]), result)
    finally:
        run.release()
    return RunResult(
        out, opt.mean, float(mean_record["cost"]), float(state["initial_cost"]), mean_record,
        opt.best, opt.n_updates, int(outcome.evaluations), outcome.reason, run.threshold,
        pd.DataFrame(rows).astype({"update": int}), evaluator.restarts, result,
        (state.get("target") or {}).get("value"),
    )  # fmt: skip


def _mean_as_result(opt, step: Step) -> dict[str, Any]:
    """The final mean as the result of a run resumed from a checkpoint older than results."""
    from mtof_gym.run.outcome import RESULT_KEYS

    record = step.mean_result
    return {
        "x": [float(v) for v in opt.mean], "cost": float(record["cost"]),
        "success": bool(record.get("success")), "evaluation": int(step.evaluations),
        "update": int(step.update), "is_mean": True,
        "record": {k: record.get(k) for k in RESULT_KEYS if k in record},
    }  # fmt: skip


def _optimise(
    run: RunDirectory,
    opt: Optimizer,
    evaluator: Evaluator,
    checkpoint: dict | None,
    scenario,
    updates: int,
    progress: bool,
    callback: Callable[[dict[str, Any]], bool | None] | None,
    stop_on_success: bool = True,
    budget: int | None = None,
) -> tuple[optimizers.DriveResult, list[dict[str, Any]], dict[str, Any]]:
    """The loop with the run's side jobs; returns its outcome, history rows and constants."""
    start, state = _start(run, checkpoint, evaluator, scenario)
    tasks = [t.name for t in scenario.tasks]
    history = History(mean_columns(tasks), list(checkpoint["history"]) if checkpoint else [])
    # The result first: the checkpoint RunRecorder writes holds it.
    callbacks: list[Callback] = [
        BestEvaluated(state),
        history,
        RunRecorder(run, history.rows, state),
    ]
    per_update = int(opt.popsize) + 1
    total = updates if budget is None else min(updates, max(0, (budget - 1) // per_update))
    with ProgressBar(total, opt, scenario.id, progress, state) as bar:
        callbacks.append(bar)
        if callback is not None:
            callbacks.append(StopByCallback(lambda opt, row, fn=callback: fn(row), history))
        if stop_on_success:
            callbacks.append(StopAtSuccess(state))
        if (state.get("target") or {}).get("value") is not None:
            callbacks.append(StopAtTarget(state, state["target"]["value"]))
        if run.threshold is not None:
            callbacks.append(StopAtCost(run.threshold))
        if budget is not None:
            callbacks.append(StopAtRollouts(int(budget), per_update))
        outcome = optimizers.drive(
            opt, evaluator.map, updates, callbacks=callbacks,
            initial_mean=checkpoint is None, start=start,
        )  # fmt: skip
    return outcome, history.rows, state


def _checkpoint_to_resume(run: RunDirectory, resume: bool) -> dict[str, Any] | None:
    """The checkpoint of a held run directory to continue from, or None for a new run."""
    if not run.checkpoint.is_file():
        return None
    if not resume:
        raise OptimizationError(
            f"{run.out} already holds a run; pass resume=True (--resume) to continue it, or "
            "choose another output directory"
        )
    checkpoint = load_checkpoint(run.out)
    check_same_settings(checkpoint["settings"], run.settings, run.out)
    if checkpoint["version"] < FORMAT_VERSION:
        # The benchmarks resume their committed (finished) runs to read them: an old run goes
        # on, and its checkpoint records the scenario's content from its next update on.
        warnings.warn(
            f"{run.out}: its checkpoint is version {checkpoint['version']}, from before "
            f"checkpoints kept the scenario's content (version {FORMAT_VERSION}): resumed "
            "without checking that the scenario is the one it started with",
            UncheckedScenarioWarning,
            stacklevel=3,
        )
        run.earlier_versions = [{"format": checkpoint["version"]}]  # what ran it is unknown
        return checkpoint
    source = scenario_source(run.settings["env_id"], run.settings["env_kwargs"])
    check_scenario_unchanged(checkpoint["scenario_content"], source, f"cannot resume {run.out}")
    # The versions of the processes that ran it before, where they differ from this one's.
    for seen in [*checkpoint["earlier_versions"], checkpoint["versions"]]:
        if seen != run.versions and seen not in run.earlier_versions:
            run.earlier_versions.append(seen)
    return checkpoint


def _optimizer(settings: dict, checkpoint: dict | None, sigma: np.ndarray, dim: int, out: Path):
    if checkpoint is not None:
        opt = optimizers.from_state_dict(checkpoint["optimizer"])
        if opt.dim != dim:
            raise OptimizationError(f"{out}: checkpoint has dim {opt.dim}, the env has {dim}")
        return opt
    return new_optimizer(
        settings["optimizer"], sigma, popsize=settings["popsize"], seed=settings["seed"],
        updates=settings["updates"], options=settings["optimizer_options"],
    )  # fmt: skip


def _start(
    run: RunDirectory, checkpoint: dict | None, evaluator: Evaluator, scenario
) -> tuple[Step | None, dict[str, Any]]:
    """The step a resumed run continues from and the run's constants; a new run gets its
    threshold (the "auto" one needs the tasks alone) and an empty ``results.csv``."""
    if checkpoint is not None:
        run.truncate_results(int(checkpoint["results_bytes"]))
        run.threshold = checkpoint["threshold"]["value"]
        start = Step(
            checkpoint["update"],
            checkpoint["evaluations"],
            None,
            None,
            checkpoint["mean_record"],
            checkpoint["elapsed"],
        )
        keys = ("threshold", "initial_cost", "target", "result")
        return start, {k: checkpoint.get(k) for k in keys}
    threshold, margin = run.settings["threshold"], run.settings["threshold_margin"]
    target = run.settings.get("target")
    value, alone = None, None
    if "auto" in (threshold, target):
        auto, alone = compatibility_threshold(evaluator, scenario, margin)
    if threshold is not None:
        value = auto if threshold == "auto" else float(threshold)
    run.threshold = value
    run.results.unlink(missing_ok=True)
    goal = None if target is None else (auto if target == "auto" else float(target))
    return None, {
        "threshold": {"value": value, "alone_costs": alone},
        "initial_cost": None,
        "target": {"value": goal},
        "result": None,
    }
