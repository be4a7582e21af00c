"""The cost curve of a run, drawn from its ``results.csv`` alone."""

from __future__ import annotations

import os
from pathlib import Path

from mtof_gym.errors import OptimizationError
from mtof_gym.run.rundir import RESULTS

__all__ = ["plot_results"]


def plot_results(results: str | os.PathLike, png: str | os.PathLike | None = None) -> Path:
    """Plot the cost curve of a run from its ``results.csv`` alone.

    Draws, per update against the rollouts done, the cost of the mean, the best sample of the
    update and the best sample so far (log scale), and the threshold when the run had one.

    Args:
        results: the run directory or its ``results.csv``.
        png: output file (default: ``cost.png`` next to ``results.csv``).

    Returns:
        The PNG's path.

    Raises:
        OptimizationError: no results file, or not one written by :func:`run_optimization`.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mtof_gym.run.readers import read_results

    path = Path(results)
    csv_path = path / RESULTS if path.is_dir() else path
    df = read_results(path)
    if df.empty:
        raise OptimizationError(f"{csv_path}: no rows yet")
    is_mean = df["is_mean"].astype(bool)
    rollouts = df.groupby("update")["evaluation"].max()
    mean_cost = df[is_mean].groupby("update")["cost"].last()
    samples = df[~is_mean]
    best_sample = samples.groupby("update")["cost"].min()
    best_so_far = best_sample.cummin()

    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    ax.plot(rollouts[mean_cost.index], mean_cost, "o-", label="cost of the mean")
    if not best_sample.empty:
        ax.plot(rollouts[best_sample.index], best_sample, ".", alpha=0.6, label="best sample")
        ax.plot(rollouts[best_so_far.index], best_so_far, "-", label="best so far")
    if "threshold" in df.columns and df["threshold"].notna().any():
        ax.axhline(
            float(df["threshold"].dropna().iloc[0]), color="k", ls="--", lw=1, label="threshold"
        )
    if (df["cost"] > 0).all():
        ax.set_yscale("log")
    scenario = df["scenario"].iloc[0] if "scenario" in df.columns else ""
    optimizer = df["optimizer"].iloc[0] if "optimizer" in df.columns else ""
    ax.set(xlabel="rollouts", ylabel="cost J (eq. 10)", title=f"{scenario} {optimizer}".strip())
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    out = Path(png) if png is not None else csv_path.with_name("cost.png")
    fig.savefig(out)
    plt.close(fig)
    return out
