"""How often do random DMP actions around 0 reach both goals? The basin test of goal pairs.

A holdable pair (``benchmarks/probes/joint_reach.py``) has a posture in which the controller keeps
both palms on their goals, but an optimiser only finds it if some actions near the fitted
reaches lead there. For the ``--top`` holdable pairs of a ``joint_reach.py`` result (ranked by their
smallest margin: single hands under 2 cm, the pair over 5 cm, the hold under 2 cm), this draws
``--samples`` seeded Gaussian actions N(0, sigma^2 I) per sigma, steps the pair's scenario once
for each and counts the episodes that complete and those that reach both goals.

    python benchmarks/probes/basin_probe.py \\
        benchmarks/probes/results/joint_reach_configuration_v3.json \\
        --top 6 --sigmas 0.05 0.1 --samples 30 --out benchmarks/probes/results/basin_probe.json
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from analysis import NOT_REACHED

from mtof_gym.episode import REACHED
from mtof_gym.run.rundir import write_json_atomic
from mtof_gym.scenarios.files import load_scenario

_ENVS: dict = {}


def margin(pair: dict) -> float:
    """The smallest of a holdable pair's margins [m] (positive when all three hold)."""
    hold = pair["pelvis_held"]["hold_final_errors"]
    return float(
        min(REACHED - max(pair["alone"]), max(pair["together"]) - NOT_REACHED, REACHED - max(hold))
    )


def _env(base: str, left: list[float], right: list[float]):
    """The base scenario's env with the pair's goals (cached per process)."""
    key = (base, tuple(left), tuple(right))
    if key not in _ENVS:
        import gymnasium as gym

        import mtof_gym  # noqa: F401  (registers the ids)

        sc = load_scenario(base).with_goals(
            {"left_hand": np.asarray(left), "right_hand": np.asarray(right)}
        )
        _ENVS[key] = gym.make("MTOF-Scenario-v0", scenario=sc)
        _ENVS[key].reset(seed=0)
    return _ENVS[key]


def _episode(args: tuple[str, list[float], list[float], np.ndarray]) -> dict:
    base, left, right, action = args
    _, _, _, _, info = _env(base, left, right).step(action)
    return {
        "reason": info["termination_reason"],
        "final_errors": info["final_errors"],
        "success": bool(info["success"]),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("joint_reach", type=Path, help="a joint_reach.py result file")
    p.add_argument("--top", type=int, default=6)
    p.add_argument("--sigmas", nargs="+", type=float, default=[0.05, 0.1])
    p.add_argument("--samples", type=int, default=30)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--base", default="MTOF-Configuration-v0")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    pairs = [
        r
        for r in json.loads(args.joint_reach.read_text())["pairs"]
        if "alone" in r and r["pelvis_held"]["holdable"]
    ]
    pairs = sorted(pairs, key=lambda r: -margin(r))[: args.top]
    print(f"probing {len(pairs)} holdable pairs", flush=True)
    rows = []
    with ProcessPoolExecutor(args.workers) as pool:
        for k, pair in enumerate(pairs):
            goals = (pair["left_goal"], pair["right_goal"])
            row = {
                "left_goal": pair["left_goal"],
                "right_goal": pair["right_goal"],
                "margin": margin(pair),
                "alone": pair["alone"],
                "together": pair["together"],
                "hold": pair["pelvis_held"]["hold_final_errors"],
                "sigmas": {},
            }
            dim = _env(args.base, *goals).action_space.shape[0]
            for j, sigma in enumerate(args.sigmas):
                rng = np.random.default_rng([args.seed, j])
                actions = np.clip(rng.normal(0.0, sigma, (args.samples, dim)), -1.0, 1.0)
                res = list(pool.map(_episode, [(args.base, *goals, a) for a in actions]))
                done = [r for r in res if r["reason"] is None]
                row["sigmas"][str(sigma)] = {
                    "samples": len(res),
                    "completed": len(done),
                    "succeeded": sum(r["success"] for r in res),
                    "best_final_errors": min(
                        (
                            [r["final_errors"]["left_hand"], r["final_errors"]["right_hand"]]
                            for r in done
                        ),
                        key=max,
                        default=None,
                    ),
                }
                c = row["sigmas"][str(sigma)]
                print(
                    f"{k} {pair['left_goal']} {pair['right_goal']} sigma {sigma}: completed "
                    f"{c['completed']}/{c['samples']}, both goals {c['succeeded']}",
                    flush=True,
                )
            rows.append(row)
            write_json_atomic(
                args.out,
                {"source": args.joint_reach.name, "seed": args.seed, "pairs": rows},
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
