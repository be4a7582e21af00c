"""The MTOF loop: optimise the tasks' DMPs on an env, with populations evaluated in parallel.

An *evaluation* is one whole episode in the env's normalised action space (action 0 = the fitted
straight-line tasks), run by a backend of :mod:`mtof_gym.evaluators` ("serial", "process" or
"ray"); it is a pure function of the action, so results do not depend on the backend.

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
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import optimizers

from .evaluators import (
    BACKENDS,
    BackendUnavailable,
    EnvSpec,
    Episode,
    Evaluator,
    OptimizationError,
    ProcessEvaluator,
    RayEvaluator,
    SerialEvaluator,
    WorkerError,
    _cores,
    evaluate_action,
    make_evaluator,
)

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
            the env's ``recommended_sigma`` for every entry).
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
    # The default start scale is the env's own (measured per scenario: the largest sigma at which
    # nine in ten Gaussian actions around 0 still complete), the same for every entry.
    sigma_vec = sigma_vector(labels, base.recommended_sigma if sigma is None else sigma)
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
