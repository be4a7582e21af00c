"""The paper's section IV re-run on the v2 scenarios: PI^BB as the reproduction ran it, 5 seeds.

Declared before the runs (issue 31, point 5): the three test cases of the paper, as their v2 ids
judge them, each optimised by PI^BB with the reproduction's settings (``reproduce_paper.py``:
30 updates of 10 samples, the scenario's recommended sigma, no stop on success: the paper's fixed
number of updates) on seeds 0 to 4. Every run is reported twice, both judged by the scenario's
own success rule, whatever they show:

- the **final mean**, the paper's result;
- the **best evaluated action** (the package's result since v2: a success before a failure, then
  the lower cost), with the rollout at which the run first evaluated a success.

The scenarios' tasks are v1's (only the cost changed), so the paper's Fig. 4 (each hand alone,
action 0) is unchanged and not redrawn here. Drawn from the files: Fig. 5 (cost of the mean vs
update, every seed), Fig. 6 (time-lapses of seed 0's best action) and Fig. 7 (palm-to-palm
distance of seed 0's workspace results).

Files: ``<out>/<scenario>/seed<k>/`` (each run, resumable from its checkpoint) and
``<out>/paper_v2.json`` (every run's two results, per scenario the counts); figures in
``docs/figures/v2/``; the table is a section of ``docs/results.md`` (``benchmarks/report.py``).

    python benchmarks/reproduce_paper_v2.py [--seeds 0 1 2 3 4] [--workers 2] [--figures-only]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "paper_v2"
FIGURES = ROOT / "docs" / "figures" / "v2"

#: Run name -> scenario id.
RUNS = {
    "configuration": "MTOF-Configuration-v2",
    "workspace": "MTOF-Workspace-v2",
    "workspace_deactivation": "MTOF-WorkspaceDeactivation-v2",
}
SEEDS = (0, 1, 2, 3, 4)
#: The reproduction's settings (``reproduce_paper.py``'s defaults).
UPDATES, POPSIZE = 30, 10
KEYS = (
    "cost", "success", "compatible", "final_errors", "time_to_reach", "goals_reached",
    "termination_reason",
)  # fmt: skip


def run_dir(out: Path, name: str, seed: int) -> Path:
    return out / name / f"seed{seed}"


def _judged(record: dict[str, Any]) -> dict[str, Any]:
    """The fields of an evaluation record the table reports."""
    return {k: record.get(k) for k in KEYS}


def optimise(name: str, seed: int, out: Path, workers: int, quiet: bool) -> dict[str, Any]:
    """Run (or resume) one PI^BB optimisation; its final mean and best evaluated action, judged."""
    from mtof_gym.run.optimize import run_optimization
    from mtof_gym.run.readers import read_results

    directory = run_dir(out, name, seed)
    result = run_optimization(
        RUNS[name],
        optimizer="pibb",
        updates=UPDATES,
        popsize=POPSIZE,
        seed=seed,
        workers=workers,
        backend="process" if workers > 1 else "serial",
        out=directory,
        resume=(directory / "checkpoint.json").exists(),
        progress=not quiet,
        stop_on_success=False,
    )
    df = read_results(directory)
    won = df[df["success"].astype(bool)]
    return {
        "id": RUNS[name],
        "seed": seed,
        "rollouts": int(result.evaluations),
        "initial_cost": result.initial_cost,
        "first_success_rollout": int(won["evaluation"].min()) if len(won) else None,
        "successful_rollouts": len(won),
        "mean": _judged(result.mean_record),
        "best": {**_judged(result.result["record"]), "rollout": result.result["evaluation"]},
    }


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per scenario: how many final means and best actions succeed, of how many runs."""
    out = {}
    for name, env_id in RUNS.items():
        mine = [r for r in rows if r["id"] == env_id]
        first = [r["first_success_rollout"] for r in mine if r["first_success_rollout"]]
        out[name] = {
            "id": env_id,
            "runs": len(mine),
            "mean_successes": sum(bool(r["mean"]["success"]) for r in mine),
            "best_successes": sum(bool(r["best"]["success"]) for r in mine),
            "mean_compatible": sum(bool(r["mean"]["compatible"]) for r in mine),
            "median_first_success_rollout": float(np.median(first)) if first else None,
        }
    return out


def fig5(out: Path, figdir: Path) -> Path:
    """Cost of the mean vs update, one panel per scenario, one line per seed."""
    import matplotlib.pyplot as plt

    from mtof_gym.run.readers import read_results

    fig, axes = plt.subplots(1, len(RUNS), figsize=(12, 3.6), dpi=110, sharey=False)
    for ax, (name, env_id) in zip(axes, RUNS.items(), strict=True):
        for seed in SEEDS:
            path = run_dir(out, name, seed)
            if not (path / "results.csv").exists():
                continue
            df = read_results(path)
            mean = df[df["is_mean"].astype(bool)].groupby("update")["cost"].last()
            ax.plot(mean.index, mean.values, "-", lw=1.2, label=f"seed {seed}")
        ax.set(yscale="log", xlabel="update", title=env_id)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("cost of the mean (v2)")
    axes[0].legend(fontsize=7)
    fig.suptitle("Fig. 5 on v2: MTOF cost curves (PI^BB, 30 updates of 10)")
    fig.tight_layout()
    path = figdir / "fig5_costs.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def _palm_distance(env_id: str, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Palm-to-palm distance [m] vs motion time while both hand tasks are active."""
    import gymnasium as gym

    env = gym.make(env_id, record=True).unwrapped
    env.reset(seed=0)
    info = env.step(action)[-1]
    df = info["recording"].to_dataframe()
    env.close()
    left = df[["left_hand_x", "left_hand_y", "left_hand_z"]].to_numpy()
    right = df[["right_hand_x", "right_hand_y", "right_hand_z"]].to_numpy()
    both = df["left_hand_active"].astype(bool) & df["right_hand_active"].astype(bool) & (df.t >= 0)
    both = both.to_numpy()
    return df.t.to_numpy()[both], np.linalg.norm(left - right, axis=1)[both]


def fig7(out: Path, figdir: Path) -> Path:
    """Palm-to-palm distance of seed 0's workspace results (mean and best), and of action 0."""
    import matplotlib.pyplot as plt

    from mtof_gym.run.readers import load_params
    from mtof_gym.scenarios.files import load_scenario

    fig, ax = plt.subplots(figsize=(6.4, 4), dpi=110)
    cases = [("workspace", None, "original (action 0)")]
    for name in ("workspace", "workspace_deactivation"):
        cases += [
            (name, "mean", f"{name}: final mean"),
            (name, "result", f"{name}: best"),
        ]
    for name, solution, label in cases:
        action, _ = load_params(run_dir(out, name, 0), solution or "result")
        if solution is None:
            action = np.zeros_like(action)
        t, d = _palm_distance(RUNS[name], action)
        ax.plot(t, d, label=label, ls="--" if solution == "mean" else "-")
    goals = [np.array(task.goal) for task in load_scenario(RUNS["workspace"]).tasks]
    ax.axhline(float(np.linalg.norm(goals[0] - goals[1])), color="r", ls=":", lw=1,
               label="distance between the goals")  # fmt: skip
    ax.set(xlabel="t [s]", ylabel="palm-to-palm distance [m]",
           title="Fig. 7 on v2: the palms while both tasks are active (seed 0)")  # fmt: skip
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = figdir / "fig7_distance.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def fig6(out: Path, figdir: Path) -> list[str]:
    """Time-lapses before / after (seed 0's best action) of each scenario; the files written."""
    from mtof_gym.render import RenderUnavailable
    from mtof_gym.run.render import render_run

    written: list[str] = []
    for name in RUNS:
        try:
            png = figdir / f"fig6_{name}.png"
            files = render_run(run_dir(out, name, 0), png, frames=5, size=(240, 200), video=False)
        except RenderUnavailable as exc:
            print(f"fig6: {exc}")
            break
        written += [str(f) for f in files]
    return written


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS))
    p.add_argument("--runs", nargs="+", default=list(RUNS), choices=list(RUNS))
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", type=Path, default=OUT)
    p.add_argument("--figures", type=Path, default=FIGURES)
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--figures-only", action="store_true", help="redraw from the run files")
    args = p.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "paper_v2.json"
    rows = json.loads(path.read_text())["runs"] if path.is_file() else []
    for name in [] if args.figures_only else args.runs:
        for seed in args.seeds:
            row = optimise(name, seed, args.out, args.workers, args.quiet)
            rows = [r for r in rows if (r["id"], r["seed"]) != (row["id"], seed)] + [row]
            rows.sort(key=lambda r: (list(RUNS.values()).index(r["id"]), r["seed"]))
            settings = {"optimizer": "pibb", "updates": UPDATES, "popsize": POPSIZE}
            data = {"settings": settings, "summary": summarise(rows), "runs": rows}
            path.write_text(json.dumps(data, indent=1, default=str) + "\n")
            print(name, seed, json.dumps({"mean": row["mean"]["success"],
                                          "best": row["best"]["success"]}))  # fmt: skip
    if all((run_dir(args.out, n, 0) / "params.json").exists() for n in RUNS):
        args.figures.mkdir(parents=True, exist_ok=True)
        print("wrote", fig5(args.out, args.figures), fig7(args.out, args.figures))
        print("wrote", fig6(args.out, args.figures))
    return 0


if __name__ == "__main__":
    sys.exit(main())
