"""The scenario suite: every optimiser on every scenario, several seeds, one rollout budget.

Each (scenario, optimiser, seed) is one resumable run of ``mtof_gym.run.optimize.run_optimization``
(popsize 8, the scenario's recommended sigma, no threshold, no restore step) in
``<out>/runs/<id>-<optimizer>-s<seed>/``; an interrupted suite continues where it stopped, and a
finished run is only read. The budget is in rollouts: update 0 (the initial mean) plus
``(budget - 1) // (popsize + 1)`` updates of ``popsize`` samples and one mean each.

Success is the scenario's own criterion (its ``[success]`` table: which goals, and whether after
the hold or at each task's end time), read from every evaluation's record (``success`` in
``results.csv``). Written to ``<out>``:

- ``suite.csv``: one flat row per evaluation of a mean (scenario, optimizer, seed, update,
  rollouts so far, cost, success) plus, per run, the rollouts to its first successful
  evaluation (sample or mean); a suite run on some scenarios (``--scenarios``), optimisers or
  seeds replaces those runs' rows and keeps the others';
- ``summary.csv`` and ``summary.md``: per scenario and optimiser, in the manner of COCO and
  nevergrad: success rate of the final mean, success rate of any evaluation within the budget,
  median rollouts to the first success (over the seeds that succeed), median final cost; and for
  random search whether its first population already holds a success;
- ``suite.png``: per scenario, the median (and inter-quartile range over seeds) of the cost of
  the mean against rollouts, one line per optimiser.

    python benchmarks/suite.py [--budget 46] [--seeds 0 1 2 3 4] [--workers 2] [--backend process]
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

import mtof_gym
from mtof_gym.run.optimize import CHECKPOINT, load_checkpoint, run_optimization

ROOT = Path(__file__).resolve().parents[1]
OPTIMIZERS = ("pibb", "cmaes", "random")
POPSIZE = 8


def _truthy(column: pd.Series) -> pd.Series:
    return column.astype(str).str.lower().isin(("true", "1"))


def run_one(env_id: str, optimizer: str, seed: int, args: argparse.Namespace) -> pd.DataFrame:
    """One resumable run; returns its ``results.csv`` rows."""
    out = args.out / "runs" / f"{env_id}-{optimizer}-s{seed}"
    updates = max((args.budget - 1) // (POPSIZE + 1), 0)
    if (out / CHECKPOINT).is_file() and load_checkpoint(out)["update"] >= updates:
        return pd.read_csv(out / "results.csv")  # finished: read it, build nothing
    run_optimization(
        env_id,
        optimizer=optimizer,
        updates=updates,
        popsize=POPSIZE,
        seed=seed,
        workers=args.workers,
        backend=args.backend,
        out=out,
        resume=True,
        env_kwargs=args.env_kwargs,
        progress=False,
    )
    return pd.read_csv(out / "results.csv")


def flatten(env_id: str, optimizer: str, seed: int, df: pd.DataFrame) -> list[dict]:
    """The rows of ``suite.csv`` for one run."""
    success = _truthy(df["success"])
    first = int(df.loc[success, "evaluation"].min()) if success.any() else None
    first_population = bool(success[df["update"] == 1].any())
    rows = []
    for _, r in df[_truthy(df["is_mean"])].iterrows():
        rows.append(
            {
                "scenario": env_id,
                "optimizer": optimizer,
                "seed": seed,
                "update": int(r["update"]),
                "rollouts": int(r["evaluation"]),
                "cost_of_mean": float(r["cost"]),
                "mean_success": str(r["success"]).lower() == "true",
                "first_success_rollouts": first,
                "first_population_success": first_population,
            }
        )
    return rows


def merge(new: pd.DataFrame, path: Path) -> pd.DataFrame:
    """``new`` with the rows of the runs it does not hold kept from an earlier ``suite.csv``.

    A suite run on some scenarios, optimisers or seeds replaces their rows only; the rows are
    ordered as the registered scenarios and ``OPTIMIZERS``.
    """
    if path.is_file():
        old = pd.read_csv(path)
        runs = ["scenario", "optimizer", "seed"]
        done = set(map(tuple, new[runs].drop_duplicates().itertuples(index=False)))
        keep = [tuple(r) not in done for r in old[runs].itertuples(index=False)]
        new = pd.concat([old[keep], new], ignore_index=True)
    order = {sid: i for i, sid in enumerate(mtof_gym.SCENARIO_IDS)}
    new = new.assign(
        _s=new["scenario"].map(order).fillna(len(order)),
        _o=new["optimizer"].map({o: i for i, o in enumerate(OPTIMIZERS)}),
    )
    new = new.sort_values(["_s", "_o", "seed", "update"], kind="stable")
    return new.drop(columns=["_s", "_o"]).reset_index(drop=True)


def summarise(suite: pd.DataFrame) -> pd.DataFrame:
    """Per scenario and optimiser: success rates, rollouts to first success, final cost."""
    rows = []
    for (env_id, opt), g in suite.groupby(["scenario", "optimizer"], sort=False):
        final = g.sort_values("update").groupby("seed").tail(1)
        first = final["first_success_rollouts"].dropna()
        rows.append(
            {
                "scenario": env_id,
                "optimizer": opt,
                "seeds": len(final),
                "budget": int(final["rollouts"].max()),
                "success_rate_final_mean": float(final["mean_success"].mean()),
                "success_rate_any": float(final["first_success_rollouts"].notna().mean()),
                "median_rollouts_to_first_success": float(first.median()) if len(first) else None,
                "median_final_cost": float(final["cost_of_mean"].median()),
                "first_population_success_rate": float(final["first_population_success"].mean()),
            }
        )
    return pd.DataFrame(rows)


def markdown(summary: pd.DataFrame) -> str:
    """The summary as a Markdown table."""
    lines = [
        "| scenario | optimiser | success (final mean) | success (any, in budget) | "
        "median rollouts to 1st success | median final cost |",
        "|---|---|---|---|---|---|",
    ]
    for _, r in summary.iterrows():
        med = r["median_rollouts_to_first_success"]
        lines.append(
            f"| {r['scenario']} | {r['optimizer']} | {r['success_rate_final_mean']:.0%} | "
            f"{r['success_rate_any']:.0%} | {'-' if pd.isna(med) else f'{med:.0f}'} | "
            f"{r['median_final_cost']:.4g} |"
        )
    return "\n".join(lines) + "\n"


def plot(suite: pd.DataFrame, png: Path) -> None:
    """Median and inter-quartile range of the cost of the mean vs rollouts, per scenario."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenarios = list(dict.fromkeys(suite["scenario"]))
    cols = min(3, len(scenarios))
    rows = -(-len(scenarios) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax, env_id in zip(axes.flat, scenarios, strict=False):
        for opt, g in suite[suite["scenario"] == env_id].groupby("optimizer", sort=False):
            q = g.groupby("rollouts")["cost_of_mean"].quantile([0.25, 0.5, 0.75]).unstack()
            ax.plot(q.index, q[0.5], label=opt)
            ax.fill_between(q.index, q[0.25], q[0.75], alpha=0.2)
        ax.set(title=env_id, xlabel="rollouts", ylabel="cost of the mean")
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(scenarios) :]:
        ax.set_axis_off()
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenarios", nargs="+", default=list(mtof_gym.SCENARIO_IDS))
    parser.add_argument("--optimizers", nargs="+", choices=OPTIMIZERS, default=list(OPTIMIZERS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    parser.add_argument("--budget", type=int, default=46, help="rollouts per run (46 = 5 updates)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--backend", choices=("serial", "process", "ray"), default="process")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "suite")
    parser.add_argument(
        "--env", dest="env_kwargs", type=json.loads, default={}, help="extra env options (JSON)"
    )
    args = parser.parse_args(argv)
    unknown = sorted(set(args.scenarios) - set(mtof_gym.SCENARIO_IDS) - {"MTOF-Scenario-v0"})
    if unknown:
        parser.error(f"unknown scenario(s) {unknown}; valid: {', '.join(mtof_gym.SCENARIO_IDS)}")
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for env_id in args.scenarios:
        for opt in args.optimizers:
            for seed in args.seeds:
                df = run_one(env_id, opt, seed, args)
                rows += flatten(env_id, opt, seed, df)
                last = rows[-1]
                print(
                    f"{env_id} {opt} s{seed}: cost {last['cost_of_mean']:.4g}, success "
                    f"{last['mean_success']}, first success at "
                    f"{last['first_success_rollouts']} rollouts",
                    file=sys.stderr,
                    flush=True,
                )
    suite = merge(pd.DataFrame(rows), args.out / "suite.csv")
    suite.to_csv(args.out / "suite.csv", index=False)
    summary = summarise(suite)
    summary.to_csv(args.out / "summary.csv", index=False)
    (args.out / "summary.md").write_text(markdown(summary))
    plot(suite, args.out / "suite.png")
    print(markdown(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
