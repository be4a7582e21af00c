"""Undo the optimised changes the cost does not need: the smallest modification of the tasks.

Eq. 10 can be flat along whole tasks. In test case 2 without deactivation, for example, the
right hand's timing barely moves the cost once the left hand holds back, so an optimiser's
random walk slows the right reach down: the optimised mean costs 0.0990 and its right palm
attains its goal at 4.1 s instead of at its end time (3 s); with the right task put back to its
fitted reach, the cost is still 0.0990 and the right palm is 1.0 cm from its goal at 3 s.

:func:`restore_unneeded` makes that tie-break explicit. Greedily, it tries putting each
optimised task back to its fitted parameters (action 0 on that task's slice), evaluates all
candidates as one batch, and keeps the cheapest if the episode completes and its cost stays
within ``1 + tolerance`` of the optimised cost; it repeats with the remaining tasks. The cost is
still eq. 10: the step only chooses, among solutions the cost cannot tell apart, the one that
changes fewer of the user's tasks. It never replaces the optimiser's result on disk
(``mtof restore`` writes ``restored.json`` next to it).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mtof_gym.defaults import DEFAULT_TOLERANCE
from mtof_gym.errors import InvalidArgument, OptimizationError

__all__ = [
    "DEFAULT_TOLERANCE",
    "RESTORED",
    "Restoration",
    "load_or_restore",
    "restore_run",
    "restore_unneeded",
    "task_slices",
]

#: File written by :func:`restore_run` in the run directory (loadable by ``load_params``).
RESTORED = "restored.json"


Evaluate = Callable[[Sequence[np.ndarray]], list[dict[str, Any]]]


@dataclass(frozen=True)
class Restoration:
    """The outcome of :func:`restore_unneeded`.

    Attributes:
        action: the optimised action with the restored tasks' slices set to 0  # (dim,)
        record: the evaluation record of ``action``.
        initial_record: the evaluation record of the optimised action.
        restored: names of the tasks put back to their fitted parameters, in order.
        trials: one row per candidate tried: ``round``, ``task``, ``cost``, ``complete``,
            ``accepted``.
        tolerance: the relative cost increase allowed.
    """

    action: np.ndarray
    record: dict[str, Any]
    initial_record: dict[str, Any]
    restored: tuple[str, ...]
    trials: tuple[dict[str, Any], ...]
    tolerance: float

    @property
    def cost(self) -> float:
        return float(self.record["cost"])

    @property
    def initial_cost(self) -> float:
        return float(self.initial_record["cost"])


def task_slices(env) -> dict[str, slice]:
    """Optimised task name -> its slice of the action vector, for an MTOF env (wrapped or not)."""
    env = env.unwrapped
    names = [t.name for t in env.scenario.optimised_tasks]
    out, start = {}, 0
    for name, size in zip(names, env.parameters.sizes, strict=True):
        out[name] = slice(start, start + size)
        start += size
    return out


def _complete(record: Mapping[str, Any]) -> bool:
    return record.get("termination_reason") is None and np.isfinite(record["cost"])


def restore_unneeded(
    evaluate: Evaluate,
    action: np.ndarray,
    slices: Mapping[str, slice],
    *,
    tolerance: float = DEFAULT_TOLERANCE,
    initial_record: dict[str, Any] | None = None,
) -> Restoration:
    """Put back to their fitted reaches the optimised tasks whose changes the cost does not need.

    Args:
        evaluate: actions -> one record per action with at least ``cost`` and
            ``termination_reason`` (e.g. :meth:`mtof_gym.run.evaluators.Evaluator.map`).
        action: the optimised action  # (dim,)
        slices: task name -> its slice of ``action`` (:func:`task_slices`).
        tolerance: largest relative cost increase over the optimised cost that counts as "not
            needed" (>= 0).
        initial_record: the record of ``action`` if already evaluated (saves one episode).

    Returns:
        The restored action, its record and every trial.

    Raises:
        ValueError: a negative or non-finite tolerance, or slices outside the action.
    """
    action = np.asarray(action, dtype=float).copy()
    if not (np.isfinite(tolerance) and tolerance >= 0):
        raise InvalidArgument(f"tolerance={tolerance!r}: expected a finite number >= 0")
    for name, sl in slices.items():
        if not (0 <= sl.start < sl.stop <= action.size):
            raise InvalidArgument(
                f"task {name!r}: slice {sl} outside an action of size {action.size}"
            )
    if initial_record is None:
        initial_record = evaluate([action])[0]
    best, record = action, initial_record
    limit = float(initial_record["cost"]) * (1.0 + tolerance)
    restored: list[str] = []
    trials: list[dict[str, Any]] = []
    # Only complete episodes are accepted: nothing is restored into a fall or a failed QP.
    remaining = [n for n, sl in slices.items() if np.any(action[sl] != 0.0)]
    for round_ in range(len(remaining)):
        candidates = []
        for name in remaining:
            cand = best.copy()
            cand[slices[name]] = 0.0
            candidates.append(cand)
        records = evaluate(candidates)
        order = sorted(range(len(remaining)), key=lambda i: float(records[i]["cost"]))
        pick = next(
            (i for i in order if _complete(records[i]) and records[i]["cost"] <= limit), None
        )
        for i, name in enumerate(remaining):
            trials.append(
                {
                    "round": round_,
                    "task": name,
                    "cost": float(records[i]["cost"]),
                    "complete": _complete(records[i]),
                    "accepted": i == pick,
                }
            )
        if pick is None:
            break
        best, record = candidates[pick], records[pick]
        restored.append(remaining.pop(pick))
    return Restoration(
        action=best,
        record=record,
        initial_record=initial_record,
        restored=tuple(restored),
        trials=tuple(trials),
        tolerance=float(tolerance),
    )


def restore_run(
    run: str | os.PathLike,
    *,
    tolerance: float = DEFAULT_TOLERANCE,
    backend: str = "serial",
    workers: int | None = None,
    out: str | os.PathLike | None = None,
) -> tuple[Restoration, Path]:
    """:func:`restore_unneeded` on a run's parameters, written to ``<run>/restored.json``.

    Args:
        run: a run directory, its ``checkpoint.json`` or ``params.json``.
        tolerance: see :func:`restore_unneeded`.
        backend: evaluator backend ("serial", "process" or "ray").
        workers: parallel envs (None or 1 for "serial").
        out: output JSON file (default ``restored.json`` next to the run's files).

    Returns:
        The restoration and the file written: ``env_id``, ``env_kwargs``, ``update``, ``cost``,
        ``action``, ``scenario_content``, ``versions`` (as ``params.json``, so
        ``mtof evaluate --params`` and ``mtof render`` read it), plus ``initial_cost``,
        ``optimised_action``, ``restored``, ``tolerance``, ``trials`` and ``record`` (the
        evaluation record of the restored action).

    Raises:
        OptimizationError: unreadable parameters, parameters that do not name their env, or
            whose scenario changed since the run (see :func:`~mtof_gym.run.readers.load_params`).
    """
    from mtof_gym.run.backends import make_evaluator
    from mtof_gym.run.evaluators import EnvSpec
    from mtof_gym.run.provenance import scenario_source, versions
    from mtof_gym.run.readers import load_params
    from mtof_gym.run.rundir import write_json_atomic
    from mtof_gym.run.settings import check_env_kwargs
    from mtof_gym.scenarios.files import scenario_data

    action, meta = load_params(run)
    if "env_id" not in meta:
        raise OptimizationError(f"{run}: the parameters do not say which env they are for")
    spec = EnvSpec(meta["env_id"], check_env_kwargs(meta.get("env_kwargs", {})))
    env = spec.make()
    slices = task_slices(env)
    if backend != "serial":  # the workers build their own
        env.close()
        env = None
    evaluator = make_evaluator(backend, spec, workers=workers, env=env)
    with evaluator:
        result = restore_unneeded(evaluator.map, action, slices, tolerance=tolerance)
    base = Path(run) if Path(run).is_dir() else Path(run).parent
    path = Path(out) if out is not None else base / RESTORED
    write_json_atomic(
        path,
        {
            "env_id": meta["env_id"],
            "env_kwargs": meta.get("env_kwargs", {}),
            "update": meta.get("update"),
            "cost": result.cost,
            "action": result.action.tolist(),
            "initial_cost": result.initial_cost,
            "optimised_action": np.asarray(action).tolist(),
            "restored": list(result.restored),
            "tolerance": result.tolerance,
            "trials": list(result.trials),
            "record": result.record,
            "scenario_content": scenario_data(scenario_source(spec.env_id, spec.kwargs)),
            "versions": versions(),
        },
    )
    return result, path


def load_or_restore(
    run: str | os.PathLike,
    *,
    tolerance: float = DEFAULT_TOLERANCE,
    backend: str = "serial",
    workers: int | None = None,
) -> dict[str, Any]:
    """The run's ``restored.json``, computed by :func:`restore_run` unless it is up to date.

    Up to date: made from the run's current parameters with the same tolerance (so a resumed
    run that went on optimising gets a new one).

    Returns:
        The file's contents (see :func:`restore_run`).
    """
    from mtof_gym.run.readers import load_params

    action, _ = load_params(run)
    base = Path(run) if Path(run).is_dir() else Path(run).parent
    file = base / RESTORED
    if file.is_file():
        saved = json.loads(file.read_text())
        same = np.array_equal(np.asarray(saved.get("optimised_action", [])), action)
        if same and saved.get("tolerance") == tolerance:
            return saved
    _, path = restore_run(run, tolerance=tolerance, backend=backend, workers=workers)
    return json.loads(path.read_text())
