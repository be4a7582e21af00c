"""Fuzz the envs: random actions in [-1, 1] never crash nor return a non-finite reward.

Samples actions uniformly in the box (seeded), steps every registered scenario, and counts the
outcomes (complete, fell, QP failure, non-finite state); any exception or non-finite reward is a
failure of the script (exit code 1). About 1 s of CPU per episode.

    python benchmarks/fuzz_env.py --episodes 1000 --workers 2
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import multiprocessing as mp
import sys
import traceback
from pathlib import Path

import numpy as np

_ENVS: dict = {}


def _one(job: tuple[str, int]) -> dict:
    """One seeded uniform action on one env (cached per process): its outcome or traceback."""
    env_id, seed = job
    import gymnasium as gym

    import mtof_gym  # noqa: F401

    if env_id not in _ENVS:
        _ENVS[env_id] = gym.make(env_id)
    env = _ENVS[env_id]
    rng = np.random.default_rng(seed)
    action = rng.uniform(-1.0, 1.0, env.action_space.shape)
    try:
        env.reset(seed=seed)
        _, reward, _, _, info = env.step(action)
    except Exception:
        return {"env": env_id, "seed": seed, "error": traceback.format_exc()}
    return {
        "env": env_id,
        "seed": seed,
        "reward": float(reward),
        "finite": math.isfinite(reward),
        "reason": info["termination_reason"],
        "error": None,
    }


def main(argv: list[str] | None = None) -> int:
    """Fuzz; print the outcome counts; exit 1 on any exception or non-finite reward."""
    from mtof_gym import ENV_IDS

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--episodes", type=int, default=1000, help="episodes in total, over the ids")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=None, help="write the per-episode rows as JSON")
    args = p.parse_args(argv)
    jobs = [(ENV_IDS[i % len(ENV_IDS)], args.seed + i) for i in range(args.episodes)]
    with mp.get_context("spawn").Pool(args.workers) as pool:
        rows = pool.map(_one, jobs, chunksize=4)
    errors = [r for r in rows if r["error"]]
    nonfinite = [r for r in rows if not r["error"] and not r["finite"]]
    counts = collections.Counter((r["env"], r.get("reason")) for r in rows if not r["error"])
    for (env_id, reason), n in sorted(counts.items(), key=str):
        print(f"{env_id:32s} {reason or 'complete':12s} {n}")
    print(f"{len(rows)} episodes: {len(errors)} exceptions, {len(nonfinite)} non-finite rewards")
    for r in errors[:3]:
        print(r["error"])
    if args.out:
        args.out.write_text(json.dumps(rows, indent=1))
    return 1 if errors or nonfinite else 0


if __name__ == "__main__":
    sys.exit(main())
