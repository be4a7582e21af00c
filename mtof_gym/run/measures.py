"""Anytime measures of optimisation runs on a ladder of cost targets, in the manner of COCO.

A run *reaches* a target when one of its evaluated actions costs at most it; its *runtime* to the
target is the number of rollouts up to and including the first such evaluation (a repeated
action, answered from the run's cache, is no rollout and changes nothing). From the runtimes:

- :func:`ecdf`: the fraction of (run, target) pairs reached within each budget of a grid (COCO's
  runtime ECDF; with one target, the fraction of runs);
- :func:`auc`: its area on a log axis from 1 to a budget, in [0, 1];
- :func:`ert`: the expected running time to a target (rollouts of every run, an unreached one at
  what it spent, over the runs that reached it), with a bootstrap interval over the runs;
- :func:`holm`: Holm's step-down adjustment of a family of p-values.

Only numpy and pandas; the inputs are the package's own files read back
(:func:`mtof_gym.run.readers.read_results`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

from mtof_gym.errors import InvalidArgument

__all__ = ["auc", "ecdf", "ert", "holm", "rollout_rows", "target_runtimes"]


def target_runtimes(results: pd.DataFrame, targets: Sequence[float]) -> pd.DataFrame:
    """One run's runtime to each target.

    Args:
        results: the run's evaluations (``results.csv`` read back): ``evaluation`` (the
            rollout's number), ``cost`` and, optionally, ``repeated``.
        targets: the ladder's costs.

    Returns:
        One row per target: ``target``, ``runtime`` (rollouts, NaN when unreached) and
        ``rollouts`` (what the run spent).

    Raises:
        InvalidArgument: no evaluation, or a column missing.
    """
    missing = sorted({"evaluation", "cost"} - set(results.columns))
    if missing or results.empty:
        raise InvalidArgument(
            f"results: expected a run's evaluations with columns 'evaluation' and 'cost', got "
            f"{'no rows' if results.empty else f'none of {missing}'}"
        )
    rows = rollout_rows(results).sort_values("evaluation", kind="stable")
    best = np.minimum.accumulate(rows["cost"].to_numpy(dtype=float))
    numbers = rows["evaluation"].to_numpy(dtype=int)
    out = []
    for target in targets:
        hit = np.flatnonzero(best <= float(target))
        out.append(
            {
                "target": float(target),
                "runtime": float(numbers[hit[0]]) if hit.size else math.nan,
                "rollouts": int(numbers.max()),
            }
        )
    return pd.DataFrame(out)


def rollout_rows(results: pd.DataFrame) -> pd.DataFrame:
    """A run's rows that are rollouts: without those ``repeated`` (answered from its cache)."""
    if "repeated" not in results.columns:
        return results
    return results[~results["repeated"].astype(bool)]


def ecdf(runtimes: Sequence[float] | pd.Series, grid: Sequence[float]) -> np.ndarray:
    """Fraction of the runtimes (NaN: never) within each budget of ``grid``  # (len(grid),)"""
    values = np.nan_to_num(np.asarray(runtimes, dtype=float), nan=np.inf)
    if values.size == 0:
        raise InvalidArgument("runtimes: expected at least one (run, target) pair, got none")
    return np.array([float(np.mean(values <= b)) for b in grid])


def auc(runtimes: Sequence[float] | pd.Series, budget: int) -> float:
    """Area under the ECDF on a log axis from 1 to ``budget``, normalised to [0, 1]."""
    if budget < 1:
        raise InvalidArgument(f"budget={budget!r}: expected an integer >= 1")
    # Uniform on the log axis (a rounded, de-duplicated grid would weigh the small budgets
    # less than the large ones).
    grid = np.logspace(0, math.log10(budget), 200)
    return float(np.mean(ecdf(runtimes, grid)))


def ert(
    runtimes: Sequence[float],
    spent: Sequence[float],
    *,
    boot: int = 1000,
    level: float = 0.95,
    seed: int = 0,
) -> dict[str, float | int | None]:
    """Expected running time to one target over runs, with a bootstrap interval.

    Args:
        runtimes: each run's runtime to the target (NaN: unreached).
        spent: each run's rollouts (an unreached run counts all of them).
        boot: bootstrap resamples of the runs.
        level: the interval's coverage.
        seed: the resampling's seed.

    Returns:
        ``ert`` (None when no run reached it), ``low`` and ``high`` (percentile bootstrap; a
        resample without a success counts as infinite, so ``high`` may be None), ``runs`` and
        ``successes``.
    """
    rt = np.asarray(runtimes, dtype=float)
    used = np.asarray(spent, dtype=float)
    if rt.shape != used.shape or rt.size == 0:
        raise InvalidArgument(
            f"runtimes and spent: expected two equal, non-empty sequences, got {rt.size} and "
            f"{used.size}"
        )
    solved = ~np.isnan(rt)
    cost = np.where(solved, rt, used)

    def value(idx: np.ndarray) -> float:
        n = solved[idx].sum()
        return float(cost[idx].sum() / n) if n else math.inf

    point = value(np.arange(rt.size))
    rng = np.random.default_rng(seed)
    draws = np.array([value(rng.integers(0, rt.size, rt.size)) for _ in range(boot)])
    # Quantiles that are values of the resamples (an infinite one stays infinite).
    low, high = np.quantile(draws, [(1 - level) / 2, (1 + level) / 2], method="inverted_cdf")
    finite = lambda v: None if math.isinf(v) else float(v)  # noqa: E731
    return {
        "ert": finite(point),
        "low": finite(low),
        "high": finite(high),
        "runs": int(rt.size),
        "successes": int(solved.sum()),
    }


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values (family-wise error over the given tests)."""
    p = list(pvalues)
    m, order = len(p), np.argsort(p, kind="stable")
    adjusted, running = [0.0] * m, 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        adjusted[i] = running
    return adjusted
