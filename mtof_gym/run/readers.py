"""Reading what a run directory holds: its checkpoint, its parameters (result, mean or best) and
its ``results.csv``, each through one reader (nothing else parses these files by hand).

Every error is an :class:`~mtof_gym.errors.OptimizationError` naming the file and what it
expected there.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mtof_gym.errors import OptimizationError
from mtof_gym.run.provenance import check_scenario_unchanged, scenario_source
from mtof_gym.run.rundir import (
    CHECKPOINT,
    FORMAT,
    MEAN,
    PARAMS,
    READABLE_VERSIONS,
    RESULTS,
    SOLUTIONS,
)

__all__ = ["load_checkpoint", "load_params", "read_json", "read_results"]


def read_json(file: Path) -> Any:
    """Read a JSON file; bad contents raise :class:`OptimizationError` naming the file."""
    try:
        with open(file) as fh:
            return json.load(fh)
    except json.JSONDecodeError as exc:
        raise OptimizationError(f"{file}: not valid JSON ({exc})") from None
    except UnicodeDecodeError:
        raise OptimizationError(f"{file}: not a JSON text file") from None


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """Read a run's checkpoint (``path`` is the run directory or the checkpoint file).

    Returns:
        The checkpoint's data, of any of :data:`READABLE_VERSIONS` (its ``version``).

    Raises:
        OptimizationError: no checkpoint there, or not a checkpoint of a readable format.
    """
    path = Path(path)
    file = path / CHECKPOINT if path.is_dir() else path
    if not file.is_file():
        raise OptimizationError(
            f"{path}: no run checkpoint (expected a run directory or {CHECKPOINT})"
        )
    data = read_json(file)
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise OptimizationError(f"{file}: not an mtof-gym run checkpoint")
    if data.get("version") not in READABLE_VERSIONS:
        readable = " or ".join(map(str, READABLE_VERSIONS))
        raise OptimizationError(
            f"{file}: checkpoint version {data.get('version')!r}, expected {readable} "
            "(written by another version of mtof-gym; start a new run)"
        )
    return data


def _check_recorded_scenario(path: Path, data: Any) -> None:
    """Refuse parameters whose scenario changed since a run recorded its content (files written
    before version 3, and hand-written ones, do not keep it: nothing to check)."""
    if not isinstance(data, dict) or "scenario_content" not in data:
        return
    where = data.get("settings", {}) if data.get("format") == FORMAT else data
    if "env_id" in where:
        source = scenario_source(where["env_id"], where.get("env_kwargs") or {})
        check_scenario_unchanged(data["scenario_content"], source, str(path))


def load_params(
    path: str | os.PathLike, solution: str = "result", *, check_scenario: bool = True
) -> tuple[np.ndarray, dict[str, Any]]:
    """The action of a run: ``path`` is a run directory, its ``checkpoint.json`` or ``params.json``
    (or any JSON file with an ``"action"`` list).

    Args:
        path: the run directory or file.
        solution: "result" (the run's result, its best evaluated action: a success before a
            failure, then the lower cost; for a run older than results, its final mean),
            "mean" (the final mean) or "best" (the best sample told, by the cost alone; only a
            checkpoint has it).
        check_scenario: refuse a file whose recorded scenario content (``scenario_content``)
            differs from the scenario's current content (same id or file).

    Returns:
        (action (dim,), metadata: ``env_id`` and ``env_kwargs`` when the file has them, ``update``;
        with "best", ``best_cost`` too)

    Raises:
        OptimizationError: missing or unreadable file, no action in it, an unknown ``solution``,
            "best" from a file without a best sample, or (``check_scenario``) a scenario whose
            content changed since the run (the message names the changes).
    """
    if solution not in SOLUTIONS:
        raise OptimizationError(
            f"solution={solution!r}: expected one of {', '.join(repr(s) for s in SOLUTIONS)}"
        )
    path = Path(path)
    if path.is_dir():
        has_checkpoint = (path / CHECKPOINT).is_file()
        file = path / (CHECKPOINT if has_checkpoint else PARAMS)
        return load_params(file, solution, check_scenario=check_scenario)
    if not path.is_file():
        raise OptimizationError(
            f"{path}: no such file or directory (expected a run directory, {CHECKPOINT} or "
            f"{PARAMS})"
        )
    data = read_json(path)
    if check_scenario:
        _check_recorded_scenario(path, data)
    if isinstance(data, dict) and data.get("format") == FORMAT:
        settings = data["settings"]
        meta = {"env_id": settings["env_id"], "env_kwargs": settings["env_kwargs"]}
        meta["update"] = data["update"]
        if solution == "result" and data.get("result"):
            result = data["result"]
            extra = {"cost": result["cost"], "success": result["success"]}
            return np.asarray(result["x"], dtype=float), {**meta, **extra}
        if solution in ("mean", "result"):  # a run older than results: its mean
            return np.asarray(data["mean"], dtype=float), meta
        best = (data.get("optimizer") or {}).get("best")
        if not best:
            raise OptimizationError(f"{path}: no best sample yet (the run has no update)")
        return np.asarray(best["x"], dtype=float), {**meta, "best_cost": float(best["cost"])}
    if solution == "best":
        raise OptimizationError(
            f"{path}: only a run's {CHECKPOINT} holds its best sample (solution='best')"
        )
    held = data.get("solution") if isinstance(data, dict) else None
    if held is not None and held != solution:
        other = MEAN if solution == "mean" else PARAMS
        raise OptimizationError(
            f"{path} holds the run's {held}, not its {solution}: load {other}, or the run directory"
        )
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


def read_results(path: str | os.PathLike) -> pd.DataFrame:
    """A run's ``results.csv`` (``path`` is the run directory or the file) as written: one row
    per evaluation, the run's columns then the flattened episode record, with its booleans as
    booleans (``is_mean``, ``success``, ...) and its list cells (JSON) as lists.

    Raises:
        OptimizationError: no such file, not a readable CSV, or not a run's results (missing
            ``update``, ``evaluation``, ``is_mean`` or ``cost``).
    """
    path = Path(path)
    file = path / RESULTS if path.is_dir() else path
    if not file.is_file():
        raise OptimizationError(f"{path}: no {RESULTS} (expected a run directory or the file)")
    try:
        df = pd.read_csv(file)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise OptimizationError(f"{file}: not a readable CSV file ({exc})") from None
    missing = sorted({"update", "evaluation", "is_mean", "cost"} - set(df.columns))
    if missing:
        raise OptimizationError(f"{file}: not an mtof results file (missing columns {missing})")
    for column in df.columns:
        values = df[column]
        if values.dtype != object:
            continue
        given = values.dropna()
        if len(given) and given.isin(("True", "False")).all():
            df[column] = values.map({"True": True, "False": False})
        elif len(given) and given.astype(str).str.startswith("[").all():
            df[column] = values.map(lambda v: json.loads(v) if isinstance(v, str) else v)
    return df
