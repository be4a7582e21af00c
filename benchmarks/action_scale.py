"""The scale to start from: how often Gaussian actions around 0 still give a complete episode.

For every shipped scenario and each sigma, draws ``--samples`` seeded Gaussian actions
N(0, sigma^2 I), clipped to the action box, steps the env once for each, and counts the
episodes that complete (no fall, no failed QP, finite state) and those that meet the
scenario's success criterion (``info["success"]``). The recommended sigma of a scenario is the
sigma at which the most samples succeed, when some do: a scale too small to reach the solution
leaves an optimiser nothing to move towards (test case 1: none of 50 at sigma 0.05). When no
sample succeeds at any sigma, it is the largest sigma whose completed fraction is at least
``--target`` (0.9). It is what the scenario file declares as ``recommended_sigma`` and what
``mtof optimize`` starts with.

    python benchmarks/action_scale.py --json > benchmarks/results/action_scale.json
    python benchmarks/action_scale.py --variant torque_cost_stiff_feet   # the first controller
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import sys
from collections import Counter
from collections.abc import Sequence

import numpy as np

import mtof_gym

#: The controller measured: the shipped one (the probes' variants live in benchmarks/probes/).
CONTROLLER_VARIANTS: dict[str, dict] = {"torque_rate": {}}

SIGMAS = (0.05, 0.1, 0.2, 0.3, 0.5)
_ENVS: dict = {}


def _episode(args: tuple[str, str, np.ndarray]) -> dict:
    """Step one env (cached per process) once: how the episode ended, its QP failures, cost."""
    env_id, variant, action = args
    key = (env_id, variant)
    if key not in _ENVS:
        import gymnasium as gym

        options = CONTROLLER_VARIANTS[variant]
        _ENVS[key] = gym.make(env_id, **({"controller_options": options} if options else {}))
        _ENVS[key].reset(seed=0)
    _, reward, _, _, info = _ENVS[key].step(action)
    return {
        "reason": info["termination_reason"],
        "detail": info.get("qp_failure_detail", []),
        "relaxations": info.get("joint_limit_relaxations", 0),
        "cost": -reward,
        "success": bool(info.get("success", False)),
    }


def measure(
    env_ids: Sequence[str],
    variant: str,
    sigmas: Sequence[float],
    samples: int,
    seed: int,
    workers: int,
) -> dict:
    """Completed fractions of seeded Gaussian actions, per scenario and sigma.

    Args:
        env_ids: the scenarios.
        variant: a key of ``CONTROLLER_VARIANTS``.
        sigmas: the scales of the actions' Gaussian.
        samples: episodes per scenario and sigma.
        seed: seed of the actions.
        workers: worker processes.

    Returns:
        Scenario -> str(sigma) -> ``samples``, ``completed_fraction``, ``reasons`` (how the
        episodes ended), ``qp_failure_detail``, ``episodes_with_joint_limit_relaxation``,
        ``median_cost``, ``success_fraction``.
    """
    import gymnasium as gym

    jobs, index = [], []
    for env_id in env_ids:
        dim = gym.make(env_id).action_space.shape[0]
        for k, sigma in enumerate(sigmas):
            rng = np.random.default_rng([seed, k, len(jobs)])
            actions = np.clip(rng.normal(0.0, sigma, (samples, dim)), -1.0, 1.0)
            jobs += [(env_id, variant, a) for a in actions]
            index += [(env_id, sigma)] * samples
    with mp.get_context("spawn").Pool(workers) as pool:
        rows = pool.map(_episode, jobs, chunksize=4)
    out: dict = {}
    for (env_id, sigma), row in zip(index, rows, strict=True):
        cell = out.setdefault(env_id, {}).setdefault(str(sigma), [])
        cell.append(row)
    summary: dict = {}
    for env_id, by_sigma in out.items():
        summary[env_id] = {}
        for sigma, cell in by_sigma.items():
            reasons = Counter(r["reason"] or "complete" for r in cell)
            details = Counter("+".join(r["detail"]) for r in cell if r["detail"])
            summary[env_id][sigma] = {
                "samples": len(cell),
                "completed_fraction": reasons["complete"] / len(cell),
                "reasons": dict(reasons),
                "qp_failure_detail": dict(details),
                "episodes_with_joint_limit_relaxation": sum(r["relaxations"] > 0 for r in cell),
                "median_cost": float(np.median([r["cost"] for r in cell])),
                "success_fraction": sum(r.get("success", False) for r in cell) / len(cell),
            }
    return summary


def recommended(summary_env: dict, target: float) -> float | None:
    """A scenario's recommended sigma: where the most samples succeed (the smaller sigma on a
    tie), or, when none does, the largest sigma whose completed fraction is >= ``target``."""
    success = {float(s): c.get("success_fraction", 0.0) for s, c in summary_env.items()}
    if max(success.values(), default=0.0) > 0:
        best = max(success.values())
        return min(s for s, f in success.items() if f == best)
    ok = [float(s) for s, c in summary_env.items() if c["completed_fraction"] >= target]
    return max(ok) if ok else None


def main(argv: list[str] | None = None) -> int:
    """Measure; print a summary, or with ``--json`` the full results."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--scenarios", nargs="+", default=list(mtof_gym.ENV_IDS))
    p.add_argument("--variant", default="torque_rate", choices=list(CONTROLLER_VARIANTS))
    p.add_argument("--sigmas", nargs="+", type=float, default=list(SIGMAS))
    p.add_argument("--samples", type=int, default=50)
    p.add_argument("--target", type=float, default=0.9)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    summary = measure(
        args.scenarios, args.variant, args.sigmas, args.samples, args.seed, args.workers
    )
    out = {
        "variant": args.variant,
        "samples": args.samples,
        "seed": args.seed,
        "target": args.target,
        "scenarios": summary,
        "recommended_sigma": {e: recommended(s, args.target) for e, s in summary.items()},
    }
    if args.json:
        print(json.dumps(out, indent=1))
        return 0
    for env_id, by_sigma in summary.items():
        print(env_id, "recommended sigma", out["recommended_sigma"][env_id])
        for sigma, c in by_sigma.items():
            print(
                f"  sigma {float(sigma):4.2f}: completed {c['completed_fraction']:.2f} "
                f"{c['reasons']} {c['qp_failure_detail']}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
