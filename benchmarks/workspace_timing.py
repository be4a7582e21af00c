"""Test case 2 without deactivation: when does the right palm attain its goal, and does eq. 10 care?

The paper's outcome is "lower cost, and the right goal attained (at its end time, 3 s) but not
both". Two measurements explain why an optimiser alone does not deliver the "at 3 s" part here:

1. **Hand-made sequences.** The right hand keeps its fitted 3 s reach; the left hand rests for
   ``delay`` seconds and then reaches its goal by minimum jerk within its 4 s (a DMP fitted to
   that). For each delay: the cost and its parts, the right palm's error at 3 s, and the largest
   |action| the sequence needs (the env's box is [-1, 1]).
2. **Flatness along the right task.** For every optimised run given (default: the workspace runs
   of ``reproduce_paper.py``, ``main_job.py`` and the suite), the final mean is evaluated as it is,
   with the right task put back to its fitted reach and with the left task put back, recording
   the cost, the right palm's error at 3 s and its closest approach to the goal (distance and time).

    python benchmarks/workspace_timing.py [--runs DIR ...] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

import mtof_gym  # noqa: F401  (registers the envs)
from mtof_gym.episode import EpisodeResult

ROOT = Path(__file__).resolve().parents[1]

ENV_ID = "MTOF-Workspace-v1"
DELAYS = (0.0, 1.0, 2.0, 2.5, 3.0)  # [s]
DEFAULT_RUNS = (ROOT / "benchmarks" / "results" / "paper",)


def summarise(env: Any, result: EpisodeResult) -> dict:
    """Cost parts and the right palm's timing of an episode of the workspace env.

    Args:
        env: the unwrapped ``MTOF-Workspace-v1`` env the episode ran on.
        result: the episode.
    """
    record = result.to_record()
    rec = result.recording
    i = _index(env, "right_hand")
    dist = np.linalg.norm(rec.position[i] - env.runner.goals[i], axis=1)
    k = int(np.argmin(np.where(rec.t >= 0, dist, np.inf)))  # closest approach during the motion
    return {
        **{key: record[key] for key in ("cost", "trajectory_cost", "goal_cost")},
        "termination_reason": record["termination_reason"],
        "right_error_at_3s_cm": 100 * record["errors_at_end_time"]["right_hand"],
        "left_error_at_4s_cm": 100 * record["errors_at_end_time"]["left_hand"],
        "right_closest_cm": 100 * float(dist[k]),
        "right_closest_at_s": float(rec.t[k]),
        "final_errors_cm": {n: 100 * v for n, v in record["final_errors"].items()},
    }


def _index(env: Any, name: str) -> int:
    """The index of a task of the env's scenario."""
    return [t.name for t in env.scenario.tasks].index(name)


def _slice(env: Any, name: str) -> slice:
    """The parameters of a task in the env's parameter vector."""
    from mtof_gym.run.restore import task_slices

    return task_slices(env)[name]


def sequences(env: Any, delays: Sequence[float] = DELAYS) -> list[dict]:
    """Left hand rests ``delay`` s, then reaches by minimum jerk; the right keeps its fit."""
    from mtof_gym.tasks.dmp import DMP
    from mtof_gym.tasks.minimum_jerk import minimum_jerk

    runner = env.runner
    i = _index(env, "left_hand")
    tau = env.scenario.tasks[i].duration
    ts = np.arange(round(tau / 1e-3) + 1) * 1e-3
    rows = []
    for delay in delays:
        pos, vel, acc = minimum_jerk(runner.starts[i], runner.goals[i], tau - delay, ts - delay)
        dmp = DMP.fit(ts, pos, n_basis=runner.n_basis, yds=vel, ydds=acc)
        theta = env.fitted_params
        sl = _slice(env, "left_hand")
        theta[sl] = dmp.get_params(env.param_groups)
        action = env.params_to_action(theta)
        rows.append(
            {
                "left_delay_s": delay,
                "max_abs_action": float(np.abs(action).max()),
                "in_box": bool(np.abs(action).max() <= 1.0),
                # Run from the raw parameters: step() would clip the actions that the box
                # cannot express, and those sequences are measured too.
                **summarise(env, env.runner.run(env.parameters.dmps_from_raw(theta))),
            }
        )
    return rows


def flatness(env: Any, run_dirs: Sequence[Path]) -> list[dict]:
    """Each run's mean as is, with the right task restored, and with the left task restored."""
    from mtof_gym.run.readers import load_params

    rows = []
    for run in run_dirs:
        action, meta = load_params(run)
        if meta.get("env_id") != ENV_ID or meta.get("env_kwargs"):
            continue
        for variant in ("optimised", "right restored", "left restored"):
            a = action.copy()
            if variant != "optimised":
                a[_slice(env, variant.split()[0] + "_hand")] = 0.0
            env.step(a)
            rows.append(
                {"run": Path(run).name, "variant": variant, **summarise(env, env.last_result)}
            )
    return rows


def find_runs(roots: Sequence[Path]) -> list[Path]:
    """Every run directory (one with a ``checkpoint.json``) under the roots."""
    runs = []
    for root in roots:
        root = Path(root)
        for ck in sorted(root.glob("**/checkpoint.json")):
            runs.append(ck.parent)
    return runs


def main(argv: list[str] | None = None) -> int:
    """Measure both; write ``--out`` and print the tables."""
    import gymnasium as gym

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--runs", nargs="*", type=Path, default=list(DEFAULT_RUNS))
    p.add_argument("--delays", nargs="+", type=float, default=list(DELAYS))
    p.add_argument(
        "--out",
        type=Path,
        default=ROOT / "benchmarks" / "results" / "workspace_timing" / "workspace_timing.json",
    )
    args = p.parse_args(argv)
    env = gym.make(ENV_ID, record=True).unwrapped
    env.reset(seed=0)
    result = {
        "sequences": sequences(env, args.delays),
        "flatness": flatness(env, find_runs(args.runs)),
    }
    env.close()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    print("left delay [s] | max |action| | cost | trajectory | goal | right at 3 s [cm]")
    for r in result["sequences"]:
        print(
            f"{r['left_delay_s']:>5.1f} | {r['max_abs_action']:5.2f} | {r['cost']:.4f} | "
            f"{r['trajectory_cost']:.4f} | {r['goal_cost']:.4f} | {r['right_error_at_3s_cm']:.1f}"
        )
    print("run | variant | cost | right at 3 s [cm] | right closest [cm] at [s]")
    for r in result["flatness"]:
        print(
            f"{r['run']} | {r['variant']} | {r['cost']:.4f} | {r['right_error_at_3s_cm']:.1f} | "
            f"{r['right_closest_cm']:.1f} @ {r['right_closest_at_s']:.2f}"
        )
    print(json.dumps({"json": str(args.out)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
