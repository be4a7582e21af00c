"""Difficulty of every scenario: the start scale by one rule, and how often random actions succeed.

THE RULES (written and committed before this script first ran; never changed after):

- Start scale. For each scenario, 50 seeded Gaussian actions around 0 (clipped to the action box)
  at each sigma of 0.025, 0.05, 0.1, 0.2. The recommended sigma is the largest of them at which at
  least 45 of the 50 episodes complete (no fall, no failed QP, no non-finite state); 0.025 if none
  does. Success plays no part in it.
- Difficulty. At the recommended sigma, 500 seeded Gaussian actions (the rule's 50 first): the
  fraction that meets the scenario's success rule, ``p``, with its 95 % Wilson score interval.
- Tier (for the benchmark's per-tier summaries): "tutorial" when action 0 already succeeds;
  otherwise "easy" (p >= 10 %), "medium" (0.5 % <= p < 10 %) or "hard" (p < 0.5 %).

The actions of scenario ``id``: action ``i`` at sigma ``s`` is ``clip(s * z_i, -1, 1)`` with
``z_i`` the ``i``-th draw of ``numpy.random.default_rng([crc32(id), i])``, the same draws at every
sigma. Every episode's outcome is kept in ``benchmarks/results/difficulty/episodes.csv`` as it is
computed, so an interrupted run resumes where it stopped.

Writes ``benchmarks/results/difficulty/difficulty.json`` (per scenario: the completion rates per
sigma, ``sigma``, ``n``, ``successes``, ``p``, ``ci95``, ``tier``, action 0's outcome).

    python benchmarks/difficulty.py [--scenarios ID ...] [--n 500] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import zlib
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "difficulty"
SIGMAS = (0.025, 0.05, 0.1, 0.2)
RULE_SAMPLES, RULE_COMPLETE = 50, 45
TIERS = ((0.10, "easy"), (0.005, "medium"), (0.0, "hard"))

_ENVS: dict = {}


def action(env_id: str, i: int, sigma: float, dim: int) -> np.ndarray:
    """Action ``i`` of scenario ``env_id`` at ``sigma`` (THE RULES)."""
    z = np.random.default_rng([zlib.crc32(env_id.encode()), i]).normal(size=dim)
    return np.clip(sigma * z, -1.0, 1.0)


def _episode(job: tuple[str, int, float]) -> dict:
    """One episode (env cached per worker process); ``i = -1`` is action 0."""
    import gymnasium as gym

    import mtof_gym  # noqa: F401

    env_id, i, sigma = job
    env = _ENVS.get(env_id)
    if env is None:
        env = _ENVS[env_id] = gym.make(env_id, compatibility=False)
        env.reset(seed=0)
    dim = env.action_space.shape[0]
    a = np.zeros(dim) if i < 0 else action(env_id, i, sigma, dim)
    _, _, _, _, info = env.step(a)
    return {
        "scenario": env_id,
        "i": i,
        "sigma": sigma,
        "complete": info["termination_reason"] is None,
        "ending": info["termination_reason"] or "complete",
        "success": bool(info["success"]),
        "cost": info["cost"],
    }


def wilson(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The 95 % Wilson score interval of a binomial proportion."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def recommended(rows: pd.DataFrame) -> tuple[float, dict[str, float]]:
    """THE RULES' start scale from the rule's episodes of one scenario."""
    rates = {}
    chosen = SIGMAS[0]
    for sigma in SIGMAS:
        sel = rows[(rows.sigma == sigma) & (rows.i >= 0) & (rows.i < RULE_SAMPLES)]
        rates[f"{sigma:g}"] = float(sel.complete.mean()) if len(sel) else float("nan")
        if len(sel) == RULE_SAMPLES and sel.complete.sum() >= RULE_COMPLETE:
            chosen = sigma
    return chosen, rates


def tier(action0_success: bool, p: float) -> str:
    if action0_success:
        return "tutorial"
    return next(name for floor, name in TIERS if p >= floor)


def summarise(rows: pd.DataFrame, ids, n_of: dict[str, int]) -> dict:
    """difficulty.json from the episodes on record: every id of ``ids`` that has episodes, its
    difficulty from its first ``n_of[id]`` episodes at its recommended sigma (every one it has
    for an id not in ``n_of``, so a run for a few scenarios keeps the others' figures)."""
    out: dict = {"rules": __doc__.split("THE RULES")[1].split("The actions of")[0].strip()}
    for s in [i for i in ids if i in set(rows.scenario)]:
        mine = rows[rows.scenario == s]
        sigma, rates = recommended(mine)
        upto = n_of.get(s, len(mine))
        sel = mine[(mine.sigma == sigma) & (mine.i >= 0) & (mine.i < upto)]
        zero = mine[mine.i < 0].iloc[0]
        successes, n = int(sel.success.sum()), len(sel)
        p = successes / n if n else float("nan")
        out[s] = {
            "completion_by_sigma": rates,
            "sigma": sigma,
            "n": n,
            "successes": successes,
            "p": p,
            "ci95": list(wilson(successes, n)),
            "complete": float(sel.complete.mean()) if n else float("nan"),
            "action0": {"success": bool(zero.success), "ending": zero.ending, "cost": zero.cost},
            "tier": tier(bool(zero.success), p),
        }
    return out


class Store:
    """Episodes on disk, appended as they come (resumable)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.rows = pd.read_csv(path) if path.is_file() else pd.DataFrame()

    def done(self) -> set[tuple[str, int, float]]:
        if self.rows.empty:
            return set()
        return set(zip(self.rows.scenario, self.rows.i, self.rows.sigma, strict=True))

    def add(self, row: dict) -> None:
        frame = pd.DataFrame([row])
        frame.to_csv(self.path, mode="a", header=not self.path.is_file(), index=False)
        self.rows = pd.concat([self.rows, frame], ignore_index=True)


def _run(store: Store, jobs: list, workers: int) -> None:
    todo = [j for j in jobs if j not in store.done()]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for k, row in enumerate(pool.map(_episode, todo, chunksize=4), 1):
            store.add(row)
            if k % 50 == 0:
                print(f"{k}/{len(todo)} episodes", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    import mtof_gym

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenarios", nargs="*", default=list(mtof_gym.CURRENT_IDS))
    parser.add_argument("--n", type=int, default=500, help="episodes at the recommended sigma")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    store = Store(args.out / "episodes.csv")
    # Pass 1: action 0 and the start-scale rule of every scenario, then pass 2: difficulty.
    jobs = [(s, -1, 0.0) for s in args.scenarios]
    jobs += [(s, i, sg) for s in args.scenarios for sg in SIGMAS for i in range(RULE_SAMPLES)]
    _run(store, jobs, args.workers)
    sigma_of = {}
    for s in args.scenarios:
        sigma_of[s], _ = recommended(store.rows[store.rows.scenario == s])
    _run(store, [(s, i, sigma_of[s]) for s in args.scenarios for i in range(args.n)], args.workers)
    out = summarise(store.rows, mtof_gym.CURRENT_IDS, {s: args.n for s in args.scenarios})
    reported = [s for s in out if s != "rules"]
    (args.out / "difficulty.json").write_text(json.dumps(out, indent=1) + "\n")
    for s in reported:
        r = out[s]
        print(
            f"{s}: sigma {r['sigma']:g}, {r['successes']}/{r['n']} succeed "
            f"(p {r['p']:.3f}, 95 % {r['ci95'][0]:.3f}-{r['ci95'][1]:.3f}), {r['tier']}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
