"""Reproduce the paper's section IV: MTOF with PI^BB on the three scenarios, Figs. 4 to 7, a table.

One command, seeded and resumable (each optimisation continues from its checkpoint):

    python benchmarks/reproduce_paper.py [--updates 30] [--popsize 10] [--workers 2] [--seed 0]

A run's result is its final mean (declared before the v1 re-runs, for every optimiser and every
table); the restore step is reported beside it as a tool, never as the path to a claim. Test
case 1 is run twice: as its v1 file declares it (eq. 10 + punctuality + 0.02 balance) and with
eq. 10 alone, as the paper optimises it (``configuration_eq10``).

Stages (each writes files; the figures are drawn from those files only):

1. optimise each scenario (``mtof_gym.run.optimize.run_optimization``) into ``<out>/<scenario>/``,
   then run the restore step on the optimised mean (``mtof_gym.run.restore``: a task whose optimised
   change buys less than 1 % of the cost goes back to its fitted reach) into its ``restored.json``;
2. replay the fitted tasks (action 0), the optimised mean, the restored mean, and each hand alone
   with the standing task, with recording on, into ``<out>/trajectories/<scenario>__<case>.csv``;
3. Fig. 4 (torso pitch / roll / yaw, each hand + standing, configuration scenario), Fig. 5 (cost
   of the mean vs update, the three optimisations), Fig. 6 (time-lapses before / after, offscreen
   MuJoCo), Fig. 7 (distance between the palms while both tasks are active, with the largest span
   seen in the single-hand runs), and ``table.md`` / ``table.json`` (per scenario and case: cost,
   errors after the hold and at each task's own end time, goals reached, rollouts, CPU time).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]

#: Run name -> (scenario id, env options).
RUNS = {
    "configuration": ("MTOF-Configuration-v1", {}),
    "configuration_eq10": ("MTOF-Configuration-v1", {"cost": {"eq10": 1.0}}),
    "workspace": ("MTOF-Workspace-v1", {}),
    "workspace_deactivation": ("MTOF-WorkspaceDeactivation-v1", {}),
}
HANDS = ("left_hand", "right_hand")
SUMMARY_KEYS = (
    "cost", "success", "compatible", "final_errors", "errors_at_end_time", "time_to_reach",
    "rule_errors", "goals_reached", "fell", "termination_reason", "deactivated",
    "support_margin",
)  # fmt: skip


def optimise(name: str, out: Path, args: argparse.Namespace) -> dict:
    """Run (or resume) PI^BB on a run of :data:`RUNS` into ``<out>/<name>/``; its final mean."""
    from mtof_gym.run.optimize import run_optimization

    env_id, kwargs = RUNS[name]
    run_dir = out / name
    resume = (run_dir / "checkpoint.json").exists()
    result = run_optimization(
        env_id,
        optimizer="pibb",
        updates=args.updates,
        popsize=args.popsize,
        seed=args.seed,
        workers=args.workers,
        backend="process" if args.workers > 1 else "serial",
        out=run_dir,
        resume=resume,
        progress=not args.quiet,
        env_kwargs=kwargs,
        stop_on_success=False,  # the paper's fixed number of updates
    )
    return {"run_dir": str(run_dir), "mean": result.mean.tolist()}


def restore(run_dir: Path, args: argparse.Namespace) -> dict:
    """The restore step on a run's mean (reused from ``restored.json`` if up to date)."""
    from mtof_gym.run.restore import load_or_restore

    backend = "process" if args.workers > 1 else "serial"
    return load_or_restore(run_dir, backend=backend, workers=args.workers)


def replay(
    name: str, action: np.ndarray, case: str, out: Path, tasks: list[str] | None = None
) -> dict:
    """Run one episode with recording on; write its per-tick CSV; return its summary."""
    import gymnasium as gym

    from mtof_gym.env import MultiTaskEnv

    env_id, kwargs = RUNS[name]
    if tasks is None:
        env = gym.make(env_id, record=True, **kwargs).unwrapped
    else:
        base = gym.make(env_id, **kwargs).unwrapped.base_scenario
        env = MultiTaskEnv(base.with_tasks(tasks), record=True)
    env.reset(seed=0)
    _, _, _, _, info = env.step(action)
    rec = info["recording"]
    path = out / "trajectories" / f"{name}__{case}.csv"
    path.parent.mkdir(parents=True, exist_ok=True)
    rec.to_dataframe().to_csv(path, index=False)
    summary = {k: info[k] for k in SUMMARY_KEYS}
    summary["torso_final"] = rec.torso[-1].tolist()
    summary["csv"] = str(path)
    return summary


def fig4(out: Path, figdir: Path) -> Path:
    """Torso pitch / roll / yaw of each hand alone and of the fitted pair (configuration)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(11, 3.2), dpi=110, sharex=True)
    for case, style in (("left_alone", "-"), ("right_alone", "--"), ("fitted", ":")):
        df = pd.read_csv(out / "trajectories" / f"configuration__{case}.csv")
        df = df[df.t >= 0]
        for ax, joint in zip(axes, ("torso_pitch", "torso_roll", "torso_yaw"), strict=True):
            ax.plot(df.t, df[joint], style, label=case.replace("_", " "))
            ax.set(title=joint, xlabel="t [s]")
    axes[0].set_ylabel("[rad]")
    axes[0].legend(fontsize=8)
    fig.suptitle("Fig. 4: torso DoFs, each hand + standing (configuration scenario)")
    fig.tight_layout()
    path = figdir / "fig4_torso.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def fig5(out: Path, figdir: Path) -> Path:
    """Cost of the mean vs update of the three optimisations."""
    import matplotlib.pyplot as plt

    from mtof_gym.run.readers import read_results

    fig, ax = plt.subplots(figsize=(6.4, 4), dpi=110)
    for name, (env_id, kwargs) in RUNS.items():
        csv = out / name / "results.csv"
        if not csv.exists():
            continue
        df = read_results(csv)
        mean = df[df["is_mean"].astype(bool)].groupby("update")["cost"].last()
        label = env_id + (" (eq. 10 alone)" if kwargs else "")
        ax.plot(mean.index, mean.values, "o-", ms=3, label=label)
    ax.set(
        yscale="log",
        xlabel="update",
        ylabel="cost of the mean (the scenario's)",
        title="Fig. 5: MTOF cost curves (PI^BB)",
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = figdir / "fig5_costs.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def _palm_distance(df: pd.DataFrame) -> pd.Series:
    """Palm-to-palm distance [m] vs motion time while both hand tasks are active."""
    left = df[["left_hand_x", "left_hand_y", "left_hand_z"]].to_numpy()
    right = df[["right_hand_x", "right_hand_y", "right_hand_z"]].to_numpy()
    both = df["left_hand_active"].astype(bool) & df["right_hand_active"].astype(bool) & (df.t >= 0)
    return pd.Series(np.linalg.norm(left - right, axis=1), index=df.t)[both.to_numpy()]


def fig7(out: Path, figdir: Path) -> tuple[Path, float]:
    """Distance between the palms in the workspace runs; the figure and the maximal span [m]."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4), dpi=110)
    cases = (
        ("workspace__fitted", "original"),
        ("workspace__optimised", "optimised, no deactivation"),
        ("workspace__restored", "optimised + restore, no deactivation"),
        ("workspace_deactivation__optimised", "optimised, with deactivation"),
    )
    for name, label in cases:
        path = out / "trajectories" / f"{name}.csv"
        if path.exists():
            d = _palm_distance(pd.read_csv(path))
            ax.plot(d.index, d.values, label=label, ls="--" if "restore" in name else "-")
    # The robot's maximal palm span: the largest palm-to-palm distance it holds when both hands
    # pull apart (the original tasks, both active to the end); the goals are farther apart.
    span = float(_palm_distance(pd.read_csv(out / "trajectories" / "workspace__fitted.csv")).max())
    ax.axhline(span, color="k", ls="--", lw=1, label=f"maximal hand span ({span:.2f} m)")
    from mtof_gym.scenarios.files import load_scenario

    goals = [np.array(t.goal) for t in load_scenario("MTOF-Workspace-v1").tasks]
    ax.axhline(
        float(np.linalg.norm(goals[0] - goals[1])),
        color="r",
        ls=":",
        lw=1,
        label="distance between the goals",
    )
    ax.set(
        xlabel="t [s]",
        ylabel="palm-to-palm distance [m]",
        title="Fig. 7: distance between the hand tasks while both are active",
    )
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = figdir / "fig7_distance.png"
    fig.savefig(path)
    plt.close(fig)
    return path, span


def fig6(out: Path, figdir: Path) -> list[str]:
    """Time-lapses before / after of each optimisation (offscreen MuJoCo); the files written."""
    from mtof_gym.render import RenderUnavailable
    from mtof_gym.run.readers import read_json
    from mtof_gym.run.render import render_run

    written = []
    for short in RUNS:
        try:
            files = render_run(
                out / short, figdir / f"fig6_{short}.png", frames=5, size=(240, 200), video=False
            )
            written += [str(f) for f in files]
            restored = out / short / "restored.json"
            if restored.is_file() and read_json(restored)["restored"]:
                files = render_run(
                    restored,
                    figdir / f"fig6_{short}_restored.png",
                    frames=5,
                    size=(240, 200),
                    video=False,
                    after_label="optimised + restore",
                )
                written += [str(f) for f in files]
        except RenderUnavailable as exc:
            print(f"fig6: {exc}")
            break
    return written


CASES = {"fitted": "fitted tasks", "optimised": "PI^BB mean", "restored": "PI^BB mean + restore"}


def _row(name: str, case: str, s: dict, df: pd.DataFrame) -> dict:
    cm = lambda d: {k: None if v is None else round(v * 100, 2) for k, v in d.items()}  # noqa: E731
    env_id, kwargs = RUNS[name]
    return {
        "run": name,
        "scenario": env_id,
        "cost": "scenario's" if not kwargs else kwargs["cost"],
        "case": CASES[case],
        "objective": s["cost"],
        "success": s["success"],
        "compatible": s["compatible"],
        "final_errors_cm": cm(s["final_errors"]),
        "errors_at_end_time_cm": cm(s["errors_at_end_time"]),
        "time_to_reach_s": s["time_to_reach"],
        "reached": s["goals_reached"],
        "deactivated": s["deactivated"],
        "restored": s.get("restored_tasks"),
        "rollouts": int(df["evaluation"].max()) if case != "fitted" else 1,
        "cpu_time_s": float(df["wall_time"].sum()) if case != "fitted" else None,
    }


def table(out: Path, summaries: dict, figdir: Path) -> Path:
    """One row per run and case; "reached" by the scenario's own rule."""
    from mtof_gym.run.readers import read_results

    rows = []
    for name in RUNS:
        df = read_results(out / name)
        for case in CASES:
            if case in summaries[name]:
                rows.append(_row(name, case, summaries[name][case], df))
    (figdir / "table.json").write_text(json.dumps(rows, indent=1))
    lines = [
        "| run | case | success | final errors [cm] | errors at own end time [cm] "
        "| time to reach [s] | reached | rollouts | CPU time [s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    yn = lambda d: ", ".join(f"{k.split('_')[0]} {'yes' if v else 'no'}" for k, v in d.items())  # noqa: E731
    num = lambda d: ", ".join(f"{k.split('_')[0]} {'-' if v is None else v}" for k, v in d.items())  # noqa: E731
    for r in rows:
        case = r["case"]
        if r["restored"] is not None:
            case += f" ({', '.join(r['restored']) or 'nothing'} restored)"
        cpu = "" if r["cpu_time_s"] is None else f"{r['cpu_time_s']:.0f}"
        ttr = {k: None if v is None else round(v, 2) for k, v in r["time_to_reach_s"].items()}
        lines.append(
            f"| {r['run']} | {case} | {'yes' if r['success'] else 'no'} | "
            f"{num(r['final_errors_cm'])} | {num(r['errors_at_end_time_cm'])} | {num(ttr)} | "
            f"{yn(r['reached'])} | {r['rollouts']} | {cpu} |"
        )
    path = figdir / "table.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _replays(name: str, args: argparse.Namespace) -> dict:
    """Optimise (or resume) one run, restore, and replay its cases and each hand alone."""
    run = optimise(name, args.out, args)
    mean = np.array(run["mean"])
    restored = restore(Path(run["run_dir"]), args)
    out = {
        "fitted": replay(name, np.zeros_like(mean), "fitted", args.out),
        "optimised": replay(name, mean, "optimised", args.out),
        "restored": replay(name, np.array(restored["action"]), "restored", args.out),
    }
    out["restored"]["restored_tasks"] = restored["restored"]
    for task in HANDS:
        hand = task.split("_")[0]
        one = np.zeros(mean.size // 2)
        out[f"{hand}_alone"] = replay(name, one, f"{hand}_alone", args.out, tasks=[task])
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the stages (or, with ``--figures-only``, redraw from the files)."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--updates", type=int, default=30)
    p.add_argument("--popsize", type=int, default=10)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "paper")
    p.add_argument("--figures", type=Path, default=ROOT / "docs" / "figures")
    p.add_argument("--runs", nargs="+", default=list(RUNS), choices=list(RUNS))
    p.add_argument("--quiet", action="store_true")
    p.add_argument(
        "--figures-only",
        action="store_true",
        help="redraw the figures and the table from the files of an earlier run",
    )
    args = p.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    args.out.mkdir(parents=True, exist_ok=True)
    args.figures.mkdir(parents=True, exist_ok=True)
    summaries = {}
    path = args.out / "summaries.json"
    if path.is_file():
        summaries = json.loads(path.read_text())
    for name in [] if args.figures_only else args.runs:
        summaries[name] = _replays(name, args)
        print(name, json.dumps({k: v["final_errors"] for k, v in summaries[name].items()}))
        path.write_text(json.dumps(summaries, indent=1, default=str))
    if set(summaries) == set(RUNS):
        print("wrote", fig4(args.out, args.figures), fig5(args.out, args.figures))
        path, span = fig7(args.out, args.figures)
        print("wrote", path, f"(maximal hand span {span:.3f} m)")
        print("wrote", table(args.out, summaries, args.figures))
        print("wrote", fig6(args.out, args.figures))
    return 0


if __name__ == "__main__":
    sys.exit(main())
