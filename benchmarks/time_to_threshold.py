"""How long a full optimisation of test case 1 takes to reach its compatibility threshold.

The target: a PI^BB optimisation of the configuration scenario reaches its compatibility
threshold (``mtof_gym.run.optimize.compatibility_threshold``) in under 10 minutes on 2 cores
(``--budget-s``). Each optimiser runs ``--updates`` updates of ``--popsize``
(stopping early at the "auto" threshold), resumably, into ``<out>/<optimizer>/``; the summary
gives, from the runs' checkpoints, the wall time and rollouts at which the cost of the mean first
falls under k times the threshold (k = 1, 2, 4, 8, 16), the cost reached within the time budget,
and the final cost split into its trajectory and goal parts.

    python benchmarks/time_to_threshold.py [--optimizers pibb cmaes] [--updates 100]
        [--popsize 10] [--workers 2] [--budget-s 600]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import mtof_gym  # noqa: F401  (registers the envs)

ROOT = Path(__file__).resolve().parents[1]

ENV_ID = "MTOF-Configuration-v1"
FACTORS = (1, 2, 4, 8, 16)


def run(optimizer: str, args: argparse.Namespace) -> Path:
    """Run (or resume) one optimiser to the "auto" threshold into ``<out>/<optimizer>/``."""
    from mtof_gym.run.optimize import run_optimization

    out = args.out / optimizer
    run_optimization(
        ENV_ID,
        optimizer=optimizer,
        updates=args.updates,
        popsize=args.popsize,
        seed=args.seed,
        workers=args.workers,
        backend="process" if args.workers > 1 else "serial",
        out=out,
        resume=(out / "checkpoint.json").exists(),
        threshold="auto",
        progress=False,
    )
    return out


def summarise(run_dir: Path, budget_s: float) -> dict:
    """Time and rollouts to k x threshold, and the cost within the budget, from a checkpoint."""
    from mtof_gym.run.optimize import load_checkpoint

    ck = load_checkpoint(run_dir / "checkpoint.json")
    threshold = float(ck["threshold"]["value"])
    history = ck["history"]
    first = {}
    for k in FACTORS:
        hit = next((h for h in history if h["cost_of_mean"] <= k * threshold), None)
        first[f"{k}x"] = (
            None if hit is None else {"elapsed_s": hit["elapsed"], "rollouts": hit["evaluations"]}
        )
    within = [h for h in history if h["elapsed"] <= budget_s]
    last = history[-1]
    return {
        "optimizer": ck["settings"]["optimizer"],
        "threshold": threshold,
        "alone_costs": ck["threshold"]["alone_costs"],
        "first_under": first,
        "budget_s": budget_s,
        "cost_within_budget": min(h["cost_of_mean"] for h in within) if within else None,
        "updates": last["update"],
        "rollouts": last["evaluations"],
        "elapsed_s": last["elapsed"],
        "final": {
            k: last[k]
            for k in (
                "cost_of_mean",
                "trajectory_cost_of_mean",
                "goal_cost_of_mean",
                "final_errors.left_hand",
                "final_errors.right_hand",
                "sigma_mean",
            )
            if k in last
        },
    }


def main(argv: list[str] | None = None) -> int:
    """Run each optimiser; write ``summary.json`` and print the figures."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--optimizers", nargs="+", default=["pibb", "cmaes"])
    p.add_argument("--updates", type=int, default=100)
    p.add_argument("--popsize", type=int, default=10)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--budget-s", type=float, default=600.0)
    p.add_argument(
        "--out", type=Path, default=ROOT / "benchmarks" / "results" / "time_to_threshold"
    )
    args = p.parse_args(argv)
    rows = [summarise(run(opt, args), args.budget_s) for opt in args.optimizers]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps(rows, indent=1))
    for r in rows:
        hits = ", ".join(
            f"{k}: " + ("never" if v is None else f"{v['elapsed_s']:.0f} s / {v['rollouts']}")
            for k, v in r["first_under"].items()
        )
        f = r["final"]
        print(
            f"{r['optimizer']}: threshold {r['threshold']:.3g}; first under k x threshold: {hits}; "
            f"best cost within {r['budget_s']:.0f} s: {r['cost_within_budget']:.4g}; after "
            f"{r['rollouts']} rollouts ({r['elapsed_s']:.0f} s): {f['cost_of_mean']:.4g} = "
            f"trajectory {f['trajectory_cost_of_mean']:.2g} + goal {f['goal_cost_of_mean']:.2g}"
        )
    print(json.dumps({"json": str(args.out / "summary.json")}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
