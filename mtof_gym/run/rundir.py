"""A run directory: ``results.csv``, ``checkpoint.json``, ``params.json`` and the lock.

- ``results.csv``: one flat row per evaluation (:func:`~mtof_gym.episode.flatten_record` of its
  record, after the run columns), appended and synced after every update.
- ``checkpoint.json``: rewritten atomically (temp file + ``os.replace``) after the rows of an
  update; it records the size of ``results.csv`` it covers, so a resume cuts the rows of a
  half-finished update off and continues bit-identically to an uninterrupted run.
- ``params.json``: the final mean, written when a run stops.

Both JSON files hold the scenario's full content (``scenario_content``) and the ``versions`` of
the software and machine that wrote them (:mod:`mtof_gym.run.provenance`); reading a run's
parameters (:func:`load_params`) refuses a scenario whose content changed since.
- ``.lock``: held (``flock``) by the one process that runs or resumes the directory; the kernel
  drops it when that process ends, however it ends, so a killed run never blocks a resume.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mtof_gym.episode import flatten_record
from mtof_gym.errors import OptimizationError, RunDirectoryBusy
from mtof_gym.run.provenance import versions
from optimizers import Callback, Optimizer, Step

__all__ = [
    "CHECKPOINT",
    "FORMAT",
    "FORMAT_VERSION",
    "LOCK",
    "MEAN",
    "PARAMS",
    "READABLE_VERSIONS",
    "RESULTS",
    "RUN_COLUMNS",
    "SOLUTIONS",
    "RunDirectory",
    "RunRecorder",
    "plain_json",
    "write_json_atomic",
]

RESULTS = "results.csv"
CHECKPOINT = "checkpoint.json"
PARAMS = "params.json"
#: A run's final mean, beside its result (``params.json``).
MEAN = "mean.json"
#: What :func:`load_params` loads of a run.
SOLUTIONS = ("result", "mean", "best")
LOCK = ".lock"
FORMAT = "mtof-gym-run"
FORMAT_VERSION = 3
"""The checkpoint format this version writes.

- 2: ``results.csv`` columns are the flattened episode record (``final_errors.<task>``).
- 3: ``scenario_content`` (the scenario's full content) and ``versions`` (software and machine),
  and ``earlier_versions`` (those of the processes that ran the run before, if they differ;
  ``{"format": 2}`` for a part run by a version 2 checkpoint's, which are unknown);
  a resume checks that the scenario's content is the recorded one. A version 2 checkpoint is
  still read and resumed (with a warning: nothing to check against), and written as version 3
  at its next update.
"""
READABLE_VERSIONS = (2, 3)
"""The checkpoint versions :func:`load_checkpoint` reads; a resume needs :data:`FORMAT_VERSION`."""

RUN_COLUMNS = (
    "scenario",
    "optimizer",
    "seed",
    "settings",
    "threshold",
    "update",
    "evaluation",
    "sample",
    "is_mean",
    "repeated",
)
"""The columns of ``results.csv`` before the episode record's. ``evaluation`` is the row's number
among the run's rollouts; a ``repeated`` row is an action the run had evaluated before, answered
from its cache with the first evaluation's number and record (no rollout)."""


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON data")


def plain_json(value: Any) -> Any:
    """``value`` as it reads back from JSON (tuples become lists, numpy scalars numbers)."""
    return json.loads(json.dumps(value, default=_json_default))


def _finite(value: Any) -> Any:
    """``value`` with every non-finite number as None: strict JSON has no inf or NaN, and an
    episode record may hold one (``support_margin`` is -inf where the feet give no polygon)."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if isinstance(value, np.ndarray):
        return _finite(value.tolist())
    if isinstance(value, float | np.floating) and not math.isfinite(value):
        return None
    return value


def write_json_atomic(path: Path, data: Any) -> None:
    """Write JSON to ``path`` through a synced temp file and ``os.replace`` (never half written);
    a non-finite number is written as null."""
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w") as fh:
        json.dump(_finite(data), fh, indent=1, allow_nan=False, default=_json_default)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _cell(value: Any) -> Any:
    """A CSV cell: None is empty, lists are JSON."""
    if value is None:
        return ""
    if isinstance(value, list | tuple):
        return json.dumps(list(value))
    return value


class RunDirectory:
    """One run directory, held by this process from :meth:`acquire` to :meth:`release`.

    Args:
        out: the directory (created by :meth:`acquire`).
        settings: the run's settings (JSON data), recorded in the checkpoint and in every row.
        scenario_id: the scenario's id, first column of every row.
        scenario_content: the scenario's full content
            (:func:`~mtof_gym.scenarios.files.scenario_data`), kept in the checkpoint and
            ``params.json`` with the :func:`~mtof_gym.run.provenance.versions` of this process.

    Attributes:
        earlier_versions: the versions of the processes that ran the run before this one, when
            they differ from this one's (set by a resume).
    """

    def __init__(
        self,
        out: Path,
        settings: dict[str, Any],
        scenario_id: str,
        scenario_content: Mapping[str, Any] | None = None,
    ) -> None:
        self.out = out
        self.settings = settings
        self.scenario_id = scenario_id
        self.scenario_content = dict(scenario_content or {})
        self.versions = versions()
        self.earlier_versions: list[dict[str, Any]] = []
        self.settings_json = json.dumps(
            {k: v for k, v in settings.items() if k != "updates"}, sort_keys=True
        )
        self.results = out / RESULTS
        self.checkpoint = out / CHECKPOINT
        self.threshold: float | None = None
        self._lock_fd: int | None = None

    # --- the lock -------------------------------------------------------------------------------

    def acquire(self) -> None:
        """Create the directory and take its lock.

        Raises:
            RunDirectoryBusy: another process holds it (nothing in the directory was touched).
        """
        import fcntl

        self.out.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.out / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 64).decode(errors="replace").strip() or "another process"
            os.close(fd)
            raise RunDirectoryBusy(
                f"{self.out} is in use by {holder} (a run or a resume in progress); wait for it "
                "to end or choose another output directory"
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()}".encode())
        self._lock_fd = fd

    def release(self) -> None:
        """Drop the lock (the lock file stays; it is free once no process holds it)."""
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    # --- results.csv ----------------------------------------------------------------------------

    def truncate_results(self, size: int) -> None:
        """Cut ``results.csv`` to the ``size`` bytes a checkpoint covers."""
        if not self.results.is_file() or self.results.stat().st_size < size:
            raise OptimizationError(
                f"{self.results} is missing or shorter than its checkpoint says ({size} bytes): "
                "the run directory is damaged; start a new run"
            )
        os.truncate(self.results, size)

    def append(
        self,
        update: int,
        numbers: Sequence[int],
        records: Sequence[Mapping],
        *,
        mean: bool,
        repeated: Sequence[bool] | None = None,
    ) -> None:
        """Append one row per record, numbered ``numbers`` (a new file gets the header of the
        first record's keys; a file written before the ``repeated`` column gets none)."""
        repeated = [False] * len(records) if repeated is None else list(repeated)
        rows = [flatten_record(dict(r)) for r in records]
        new = not self.results.is_file() or self.results.stat().st_size == 0
        if new:
            columns = [*RUN_COLUMNS, *rows[0]]
        else:
            with open(self.results, newline="") as fh:
                columns = next(csv.reader(fh))
        with open(self.results, "a", newline="") as fh:
            writer = csv.DictWriter(fh, columns, extrasaction="raise")
            if new:
                writer.writeheader()
            for k, row in enumerate(rows):
                writer.writerow(
                    {
                        "scenario": self.scenario_id,
                        "optimizer": self.settings["optimizer"],
                        "seed": self.settings["seed"],
                        "settings": self.settings_json,
                        "threshold": "" if self.threshold is None else self.threshold,
                        "update": update,
                        "evaluation": numbers[k],
                        "sample": -1 if mean else k,
                        "is_mean": mean,
                        **({"repeated": repeated[k]} if "repeated" in columns else {}),
                        **{key: _cell(v) for key, v in row.items()},
                    }
                )
            fh.flush()
            os.fsync(fh.fileno())

    # --- checkpoint.json and params.json --------------------------------------------------------

    def write_checkpoint(
        self, optimizer: Optimizer, step: Step, history: list, state: Mapping[str, Any]
    ) -> None:
        """Checkpoint after ``step`` (whose rows are already in ``results.csv``)."""
        state_dict = optimizer.state_dict()
        write_json_atomic(
            self.checkpoint,
            {
                "format": FORMAT,
                "version": FORMAT_VERSION,
                "settings": self.settings,
                "scenario": self.scenario_id,
                "scenario_content": self.scenario_content,
                "versions": self.versions,
                "earlier_versions": self.earlier_versions,
                "update": optimizer.n_updates,
                "evaluations": step.evaluations,
                "results_bytes": self.results.stat().st_size,
                "threshold": state["threshold"],
                "initial_cost": state["initial_cost"],
                "target": state.get("target"),
                # The run's result so far: its best evaluated action (mtof_gym.run.outcome).
                "result": state.get("result"),
                "elapsed": step.elapsed,
                "mean": optimizer.mean.tolist(),
                "mean_record": step.mean_result,
                "optimizer": state_dict,
                # The optimiser's generator is the only RNG of a run (evaluations are
                # deterministic); it is inside "optimizer" and repeated here for readers.
                "rng": state_dict["rng"],
                "history": history,
            },
        )

    def write_params(
        self,
        env_id: str,
        env_kwargs: Mapping,
        optimizer: Optimizer,
        cost: float,
        result: Mapping[str, Any] | None = None,
    ):
        """``params.json``: the run's result (its best evaluated action: ``solution`` "result",
        with its cost, success, evaluation and record), and ``mean.json``: the final mean and
        its cost (``solution`` "mean"); each with the scenario's content and the versions (this
        process's and those of earlier ones, as in the checkpoint). Without ``result`` (an
        older caller), ``params.json`` holds the mean."""
        common = {
            "env_id": env_id,
            "env_kwargs": dict(env_kwargs),
            "update": optimizer.n_updates,
            "scenario_content": self.scenario_content,
            "versions": self.versions,
            "earlier_versions": self.earlier_versions,
        }
        mean = {
            **common,
            "solution": "mean",
            "cost": cost if math.isfinite(cost) else None,
            "action": optimizer.mean.tolist(),
        }
        write_json_atomic(self.out / MEAN, mean)
        if result is None:
            write_json_atomic(self.out / PARAMS, {k: v for k, v in mean.items() if k != "solution"})
            return
        write_json_atomic(
            self.out / PARAMS,
            {
                **common,
                "solution": "result",
                "cost": result["cost"] if math.isfinite(result["cost"]) else None,
                "success": result["success"],
                "evaluation": result["evaluation"],
                "found_at_update": result["update"],
                "is_mean": result["is_mean"],
                "action": list(result["x"]),
                "record": result["record"],
            },
        )


class RunRecorder(Callback):
    """The driver's side job for a run directory: rows, then checkpoint, after every step.

    Args:
        run: the (acquired) run directory.
        history: the run's history rows (the :class:`~optimizers.History` callback's list, which
            must run before this one).
        state: the run's constants kept in the checkpoint (``threshold``, ``initial_cost``).
    """

    def __init__(self, run: RunDirectory, history: list, state: dict[str, Any]) -> None:
        self.run, self.history, self.state = run, history, state

    def on_step(self, optimizer: Optimizer, step: Step) -> None:
        if self.state.get("initial_cost") is None:  # update 0: the cost of the initial mean
            self.state["initial_cost"] = float(step.mean_result["cost"])
        numbers, repeated = step.evaluation_numbers(), step.repeated_flags()
        n = len(step.results or ())
        if step.results is not None:
            self.run.append(step.update, numbers[:n], step.results, mean=False, repeated=repeated)
        if step.mean_result is not None:
            self.run.append(
                step.update, numbers[n:], [step.mean_result], mean=True, repeated=repeated[n:]
            )
        self.run.write_checkpoint(optimizer, step, self.history, self.state)
