"""Reproduce the paper's section IV: MTOF with PI^BB on the three scenarios, Figs. 4 to 7, a table.

One command, seeded and resumable (each optimisation continues from its checkpoint):

    python benchmarks/reproduce_paper.py [--updates 30] [--popsize 10] [--workers 2] [--seed 0]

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

from mtof_gym import ENV_IDS  # importing mtof_gym sets MUJOCO_GL before mujoco is imported

ROOT = Path(__file__).resolve().parents[1]

SHORT = {
    "MTOF-Configuration-v1": "configuration",
    "MTOF-Workspace-v1": "workspace",
    "MTOF-WorkspaceDeactivation-v1": "workspace_deactivation",
}
HANDS = ("left_hand", "right_hand")


def optimise(env_id: str, out: Path, args: argparse.Namespace) -> dict:
    """Run (or resume) PI^BB on a scenario into ``<out>/<short name>/``; its final mean."""
    from mtof_gym.run.optimize import run_optimization

    run_dir = out / SHORT[env_id]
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
    )
    return {"run_dir": str(run_dir), "mean": result.mean.tolist()}


def restore(run_dir: Path, args: argparse.Namespace) -> dict:
    """The restore step on a run's mean (reused from ``restored.json`` if up to date)."""
    from mtof_gym.run.restore import load_or_restore

    backend = "process" if args.workers > 1 else "serial"
    return load_or_restore(run_dir, backend=backend, workers=args.workers)


def replay(
    env_id: str, action: np.ndarray, case: str, out: Path, tasks: list[str] | None = None
) -> dict:
    """Run one episode with recording on; write its per-tick CSV; return its summary."""
    import gymnasium as gym

    from mtof_gym.env import MultiTaskEnv

    if tasks is None:
        env = gym.make(env_id, record=True).unwrapped
    else:
        base = gym.make(env_id).unwrapped.base_scenario
        env = MultiTaskEnv(base.with_tasks(tasks), record=True)
    env.reset(seed=0)
    _, _, _, _, info = env.step(action)
    rec = info["recording"]
    df = rec.to_dataframe()
    path = out / "trajectories" / f"{SHORT[env_id]}__{case}.csv"
    path.parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(path, index=False)
    summary = {
        k: info[k]
        for k in (
            "cost",
            "final_errors",
            "errors_at_end_time",
            "goals_reached",
            "fell",
            "deactivated",
        )
    }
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

    fig, ax = plt.subplots(figsize=(6.4, 4), dpi=110)
    for env_id, short in SHORT.items():
        csv = out / short / "results.csv"
        if not csv.exists():
            continue
        df = pd.read_csv(csv)
        mean = df[df.is_mean.astype(str).str.lower() == "true"].groupby("update")["cost"].last()
        ax.plot(mean.index, mean.values, "o-", ms=3, label=env_id)
    ax.set(
        yscale="log",
        xlabel="update",
        ylabel="cost of the mean J (eq. 10)",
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
    from mtof_gym.scenarios.scenario import load_scenario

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
    from mtof_gym.run.render import render_run

    written = []
    for short in SHORT.values():
        try:
            files = render_run(
                out / short, figdir / f"fig6_{short}.png", frames=5, size=(240, 200), video=False
            )
            written += [str(f) for f in files]
            restored = out / short / "restored.json"
            if restored.is_file() and json.loads(restored.read_text())["restored"]:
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


def table(out: Path, summaries: dict, figdir: Path) -> Path:
    """One row per scenario and case; "attained" = within 2 cm at the task's own end time."""
    rows = []
    for env_id, short in SHORT.items():
        df = pd.read_csv(out / short / "results.csv")
        for case, label in CASES.items():
            s = summaries[env_id].get(case)
            if s is None:
                continue
            cm = lambda d: {k: round(v * 100, 2) for k, v in d.items()}  # noqa: E731
            rows.append(
                {
                    "scenario": env_id,
                    "case": label,
                    "cost": s["cost"],
                    "final_errors_cm": cm(s["final_errors"]),
                    "reached": s["goals_reached"],
                    "errors_at_end_time_cm": cm(s["errors_at_end_time"]),
                    "attained_at_end_time": {
                        k: bool(v < 0.02) for k, v in s["errors_at_end_time"].items()
                    },
                    "deactivated": s["deactivated"],
                    "restored": s.get("restored_tasks"),
                    "rollouts": int(df["evaluation"].max()) if case != "fitted" else 1,
                    "cpu_time_s": float(df["wall_time"].sum()) if case != "fitted" else None,
                }
            )
    (figdir / "table.json").write_text(json.dumps(rows, indent=1))
    lines = [
        "| scenario | case | cost | final errors [cm] | reached | errors at own end time [cm] "
        "| attained at end time | rollouts | CPU time [s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    yn = lambda d: ", ".join(f"{k.split('_')[0]} {'yes' if v else 'no'}" for k, v in d.items())  # noqa: E731
    num = lambda d: ", ".join(f"{k.split('_')[0]} {v}" for k, v in d.items())  # noqa: E731
    for r in rows:
        case = r["case"]
        if r["restored"] is not None:
            case += f" ({', '.join(r['restored']) or 'nothing'} restored)"
        cpu = "" if r["cpu_time_s"] is None else f"{r['cpu_time_s']:.0f}"
        lines.append(
            f"| {r['scenario'].replace('MTOF-', '')} | {case} | {r['cost']:.4f} | "
            f"{num(r['final_errors_cm'])} | {yn(r['reached'])} | {num(r['errors_at_end_time_cm'])} "
            f"| {yn(r['attained_at_end_time'])} | {r['rollouts']} | {cpu} |"
        )
    path = figdir / "table.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def main(argv: list[str] | None = None) -> int:
    """Run the stages (or, with ``--figures-only``, redraw from the files)."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--updates", type=int, default=30)
    p.add_argument("--popsize", type=int, default=10)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "paper")
    p.add_argument("--figures", type=Path, default=ROOT / "docs" / "figures")
    p.add_argument("--scenarios", nargs="+", default=list(ENV_IDS), choices=list(ENV_IDS))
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
    if args.figures_only:
        summaries = json.loads((args.out / "summaries.json").read_text())
    for env_id in [] if args.figures_only else args.scenarios:
        run = optimise(env_id, args.out, args)
        mean = np.array(run["mean"])
        restored = restore(Path(run["run_dir"]), args)
        summaries[env_id] = {
            "fitted": replay(env_id, np.zeros_like(mean), "fitted", args.out),
            "optimised": replay(env_id, mean, "optimised", args.out),
            "restored": replay(env_id, np.array(restored["action"]), "restored", args.out),
        }
        summaries[env_id]["restored"]["restored_tasks"] = restored["restored"]
        for task in HANDS:
            hand = task.split("_")[0]
            one = np.zeros(mean.size // 2)
            summaries[env_id][f"{hand}_alone"] = replay(
                env_id, one, f"{hand}_alone", args.out, tasks=[task]
            )
        print(env_id, json.dumps({k: v["final_errors"] for k, v in summaries[env_id].items()}))
    if not args.figures_only:
        (args.out / "summaries.json").write_text(json.dumps(summaries, indent=1, default=str))
    if set(args.scenarios) == set(ENV_IDS):
        print("wrote", fig4(args.out, args.figures), fig5(args.out, args.figures))
        path, span = fig7(args.out, args.figures)
        print("wrote", path, f"(maximal hand span {span:.3f} m)")
        print("wrote", table(args.out, summaries, args.figures))
        print("wrote", fig6(args.out, args.figures))
    return 0


if __name__ == "__main__":
    sys.exit(main())
