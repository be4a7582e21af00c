"""PI^BB vs CMA-ES vs random search on the scenarios, same rollout budget, several seeds.

Each (scenario, optimiser, seed) is one resumable run of ``mtof_gym.run.optimize.run_optimization``
(popsize 10 for all three, so a rollout budget is the same number of updates for each). The runs'
``results.csv`` are gathered into one flat file, ``compare_optimizers.csv`` (one row per update:
scenario, optimiser, seed, update, rollouts, cost of the mean and its goal errors), from which the
plot (median and inter-quartile range of the cost of the mean vs rollouts) and the summary table
(median final cost, rollouts to reach the compatibility threshold, success rate) are drawn.

Success = every goal the scenario allows is reached by the final mean (``ALLOWED``): both hands
for the configuration and the deactivation scenarios (final errors under 2 cm), the right hand for
the workspace scenario without deactivation, which must *attain* its goal, i.e. be within 2 cm of
it at its own end time, 3 s (the paper's outcome for that scenario: one goal attained, not both).
Each final mean then goes through the restore step (``mtof_gym.run.restore``: tasks whose optimised
changes buy less than 1 % of the cost go back to their fitted reaches), written to the run's
``restored.json`` and to ``restore.csv``; the summary reports the success rate before and after
it. The threshold is ``mtof_gym.run.optimize.compatibility_threshold`` (each optimised task alone
with the standing task, the costs summed, times 1.1), computed once per scenario.

    python benchmarks/compare_optimizers.py [--budget 110] [--seeds 0 1 2 3 4] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from mtof_gym import ENV_IDS
from mtof_gym.episode import REACHED  # (2 cm)

ROOT = Path(__file__).resolve().parents[1]

OPTIMIZERS = ("pibb", "cmaes", "random")
HANDS = ("left_hand", "right_hand")
#: Goals each scenario allows (paper section IV) -> the error that says it is reached: after the
#: hold (or at deactivation), or at the task's own end time for a goal that is later lost.
ALLOWED = {
    "MTOF-Configuration-v1": {"left_hand": "final_error", "right_hand": "final_error"},
    "MTOF-Workspace-v1": {"right_hand": "error_at_end"},
    "MTOF-WorkspaceDeactivation-v1": {"left_hand": "final_error", "right_hand": "final_error"},
}


#: This script's columns -> the episode record's keys (flattened as ``<key>.<task>``).
RECORD_KEYS = {"final_error": "final_errors", "error_at_end": "errors_at_end_time"}


def success(row: Mapping[str, float], env_id: str) -> bool:
    """Whether a row (with ``final_error_<task>`` and ``error_at_end_<task>``) reaches every goal
    the scenario allows."""
    return all(row[f"{kind}_{task}"] < REACHED for task, kind in ALLOWED[env_id].items())


def thresholds(env_ids: Sequence[str]) -> dict[str, float]:
    """Each scenario's compatibility threshold (``mtof_gym.run.compatibility_threshold``)."""
    import gymnasium as gym

    from mtof_gym.run.optimize import EnvSpec, compatibility_threshold, make_evaluator

    out = {}
    for env_id in env_ids:
        scenario = gym.make(env_id).unwrapped.base_scenario
        with make_evaluator("serial", EnvSpec(env_id, {})) as ev:
            out[env_id] = float(compatibility_threshold(ev, scenario)[0])
    return out


def run_all(args: argparse.Namespace) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Run (or resume) every (scenario, optimiser, seed) and the restore step on its final mean.

    Returns:
        One row per update of each run (the cost of the mean and its goal errors) and one row
        per run after the restore step.
    """
    from mtof_gym.run.optimize import run_optimization

    popsize = 10
    updates = max(1, args.budget // (popsize + 1))
    rows, restored = [], []
    for env_id in args.scenarios:
        for opt in args.optimizers:
            for seed in args.seeds:
                run_dir = args.out / "runs" / f"{env_id}-{opt}-s{seed}"
                resume = (run_dir / "checkpoint.json").exists()
                run_optimization(
                    env_id,
                    optimizer=opt,
                    updates=updates,
                    popsize=popsize,
                    seed=seed,
                    workers=args.workers,
                    backend="process" if args.workers > 1 else "serial",
                    out=run_dir,
                    resume=resume,
                    progress=False,
                )
                df = pd.read_csv(run_dir / "results.csv")
                means = df[df.is_mean.astype(str).str.lower() == "true"]
                for _, r in means.iterrows():
                    rows.append(
                        {
                            "scenario": env_id,
                            "optimizer": opt,
                            "seed": seed,
                            "update": int(r["update"]),
                            "rollouts": int(r["evaluation"]),
                            "cost_of_mean": float(r["cost"]),
                            **{
                                f"{kind}_{t}": float(r[f"{RECORD_KEYS[kind]}.{t}"])
                                for kind in ("final_error", "error_at_end")
                                for t in HANDS
                            },
                            "fell": bool(r["fell"]),
                            "wall_time": float(df[df["update"] <= r["update"]]["wall_time"].sum()),
                        }
                    )
                restored.append(restore(env_id, opt, seed, run_dir, args.workers))
                print(
                    f"{env_id} {opt} seed {seed}: cost {means.cost.iloc[0]:.4f} -> "
                    f"{means.cost.iloc[-1]:.4f}, restored {restored[-1]['restored'] or 'none'} "
                    f"-> {restored[-1]['cost']:.4f}",
                    flush=True,
                )
    return pd.DataFrame(rows), pd.DataFrame(restored)


def restore(env_id: str, opt: str, seed: int, run_dir: Path, workers: int) -> dict:
    """The restore step on a run's final mean (reused from ``restored.json`` if up to date)."""
    from mtof_gym.run.restore import load_or_restore

    saved = load_or_restore(
        run_dir, backend="process" if workers > 1 else "serial", workers=workers
    )
    record = saved["record"]
    return {
        "scenario": env_id,
        "optimizer": opt,
        "seed": seed,
        "update": saved["update"],
        "cost_before": saved["initial_cost"],
        "cost": record["cost"],
        "restored": ";".join(saved["restored"]),
        **{f"{k}_{t}": record[RECORD_KEYS[k]][t] for k in RECORD_KEYS for t in HANDS},
        "fell": record["fell"],
    }


def summarise(df: pd.DataFrame, restored: pd.DataFrame, thr: dict[str, float]) -> pd.DataFrame:
    """One row per scenario and optimiser: final costs, rollouts to threshold, success rates."""
    rows = []
    for (env_id, opt), g in df.groupby(["scenario", "optimizer"], sort=False):
        finals, to_thr, ok = [], [], []
        for _, run in g.groupby("seed"):
            run = run.sort_values("update")
            last = run.iloc[-1]
            finals.append(last.cost_of_mean)
            hit = run[run.cost_of_mean <= thr[env_id]]
            to_thr.append(int(hit.rollouts.iloc[0]) if len(hit) else np.nan)
            ok.append(success(last, env_id))
        r = restored[(restored.scenario == env_id) & (restored.optimizer == opt)]
        rows.append(
            {
                "scenario": env_id,
                "optimizer": opt,
                "seeds": len(finals),
                "median_final_cost": float(np.median(finals)),
                "threshold": thr[env_id],
                "median_rollouts_to_threshold": float(np.nanmedian(to_thr))
                if np.isfinite(to_thr).any()
                else None,
                "runs_reaching_threshold": int(np.isfinite(to_thr).sum()),
                "success_rate": float(np.mean(ok)),
                "runs_restored": int((r.restored.fillna("") != "").sum()),
                "median_cost_after_restore": float(r.cost.median()),
                "success_rate_after_restore": float(
                    np.mean([success(row, env_id) for _, row in r.iterrows()])
                ),
            }
        )
    return pd.DataFrame(rows)


def plot(df: pd.DataFrame, path: Path) -> None:
    """Cost of the mean vs rollouts, median and inter-quartile range, one panel per scenario."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenarios = list(dict.fromkeys(df.scenario))
    fig, axes = plt.subplots(
        1, len(scenarios), figsize=(4.2 * len(scenarios), 3.6), dpi=110, squeeze=False
    )
    for ax, env_id in zip(axes[0], scenarios, strict=True):
        for opt, g in df[df.scenario == env_id].groupby("optimizer", sort=False):
            q = g.groupby("update").agg(
                rollouts=("rollouts", "median"),
                med=("cost_of_mean", "median"),
                lo=("cost_of_mean", lambda c: c.quantile(0.25)),
                hi=("cost_of_mean", lambda c: c.quantile(0.75)),
            )
            ax.plot(q.rollouts, q.med, label=opt)
            ax.fill_between(q.rollouts, q.lo, q.hi, alpha=0.25)
        ax.set(yscale="log", xlabel="rollouts", title=env_id.replace("MTOF-", ""))
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("cost of the mean (median, IQR)")
    axes[0][0].legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Run the comparison; write the CSVs, the summary table and the figure."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--budget", type=int, default=110, help="rollouts per run (incl. the means)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    p.add_argument("--optimizers", nargs="+", default=list(OPTIMIZERS), choices=OPTIMIZERS)
    p.add_argument("--scenarios", nargs="+", default=list(ENV_IDS), choices=list(ENV_IDS))
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "compare")
    p.add_argument("--figures", type=Path, default=ROOT / "docs" / "figures")
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    args.figures.mkdir(parents=True, exist_ok=True)
    df, restored = run_all(args)
    df.to_csv(args.out / "compare_optimizers.csv", index=False)
    restored.to_csv(args.out / "restore.csv", index=False)
    thr = thresholds(args.scenarios)
    summary = summarise(df, restored, thr)
    summary.to_csv(args.out / "summary.csv", index=False)
    (args.out / "summary.md").write_text(markdown(summary))
    plot(df, args.figures / "compare_optimizers.png")
    print(summary.to_string(index=False))
    print(json.dumps({"csv": str(args.out / "compare_optimizers.csv")}))
    return 0


def markdown(df: pd.DataFrame) -> str:
    """A GitHub markdown table of a small frame (4 significant digits)."""
    cell = lambda v: f"{v:.4g}" if isinstance(v, float) else str(v)  # noqa: E731
    lines = ["| " + " | ".join(df.columns) + " |", "|" + "---|" * len(df.columns)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
