"""An outside client: PI^BB on an env through the plain Gymnasium API, nothing of the CLI.

Two worker processes (``gymnasium.make_vec(..., vectorization="async")``: every vector step is a
whole episode in each env), the project's PI^BB started at the env's own ``recommended_sigma`` with
bounds (-1, 1), popsize 8, 40 updates. Prints the cost of the mean before and after, and whether
both goals are reached at the end.

    python examples/gym_pibb_client.py [--env MTOF-Configuration-v2] [--updates 40] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys

import gymnasium as gym
import numpy as np

import mtof_gym  # noqa: F401  (registers the envs)
import optimizers


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--env", default="MTOF-Configuration-v2")
    p.add_argument("--updates", type=int, default=40)
    p.add_argument("--popsize", type=int, default=8)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true", help="print one JSON object at the end")
    args = p.parse_args(argv)

    probe = gym.make(args.env)
    sigma = probe.unwrapped.recommended_sigma
    dim = probe.action_space.shape[0]
    vec = gym.make_vec(args.env, num_envs=args.workers, vectorization="async")
    vec.reset(seed=args.seed)

    def evaluate(actions: np.ndarray) -> tuple[np.ndarray, list[dict]]:
        costs, infos = [], []
        for start in range(0, len(actions), args.workers):
            batch = actions[start : start + args.workers]
            pad = args.workers - len(batch)
            full = np.concatenate([batch, np.zeros((pad, dim))]) if pad else batch
            _, reward, _, _, info = vec.step(full)
            # Same-step autoreset: each sub-env's episode info is under "final_info".
            info = info["final_info"]
            costs += list(-reward[: len(batch)])
            infos += [
                {
                    "goals_reached": {
                        k: bool(v[i])
                        for k, v in info["goals_reached"].items()
                        if not k.startswith("_")  # Gymnasium's "is set" masks
                    },
                    "final_errors": {
                        k: float(v[i])
                        for k, v in info["final_errors"].items()
                        if not k.startswith("_")
                    },
                    "termination_reason": info["termination_reason"][i],
                }
                for i in range(len(batch))
            ]
        return np.asarray(costs), infos

    opt = optimizers.make(
        "pibb",
        mean=np.zeros(dim),
        sigma=sigma,
        popsize=args.popsize,
        seed=args.seed,
        bounds=(-1.0, 1.0),
    )
    (start_cost,), (start_info,) = evaluate(opt.mean[None])
    for update in range(args.updates):
        samples = opt.ask()
        costs, _ = evaluate(samples)
        opt.tell(samples, costs)
        if not args.json and (update + 1) % 10 == 0:
            print(f"update {update + 1:3d}: best of population {costs.min():.4f}", flush=True)
    (end_cost,), (end_info,) = evaluate(opt.mean[None])
    vec.close()
    out = {
        "env": args.env,
        "recommended_sigma": sigma,
        "popsize": args.popsize,
        "updates": args.updates,
        "rollouts": 2 + args.popsize * args.updates,
        "cost_of_mean_before": float(start_cost),
        "cost_of_mean_after": float(end_cost),
        "goals_reached_before": start_info["goals_reached"],
        "goals_reached_after": end_info["goals_reached"],
        "final_errors_after": end_info["final_errors"],  # [m]
        "termination_reason_after": end_info["termination_reason"],
    }
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        print(
            f"cost of the mean {start_cost:.4f} -> {end_cost:.4f}; goals reached before "
            f"{start_info['goals_reached']}, after {end_info['goals_reached']}"
        )
    lowered = end_cost < start_cost
    return 0 if lowered and all(end_info["goals_reached"].values()) else 1


if __name__ == "__main__":
    sys.exit(main())
