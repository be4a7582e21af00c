"""Targets on the cost, as COCO's: a fixed ladder of cost targets for every graded v2 scenario.

THE LADDERS (written and committed before any suite run on the v2 ids, and before this script
first ran):

- Per graded v2 scenario, on its instance 1: ``f0``, the v2 cost of action 0 (the fitted
  reaches); ``f_success``, the v2 cost of its witness (``envs/witnesses/<id>.json``, replayed
  here): the cost of a known action that meets the success rule with margin; ``f_compat``, the
  paper's "auto" compatibility threshold under the v2 cost (each optimised task alone with the
  fitted reaches, the sum of their costs times 1 + the default margin, as ``mtof optimize
  --threshold auto`` computes it).
- The ladder: ``N_LOG`` costs log-spaced from ``f0`` down to half the lower of ``f_success``
  and ``f_compat`` (both ends included), with ``f_success`` and ``f_compat`` inserted and
  marked ("success", "compatibility"); sorted from the highest. A run reaches a target when
  one of its evaluated actions costs at most it; the suite's runtime ECDF counts (run, target)
  pairs over the whole ladder, and shows the two marked targets apart. The success rule itself
  (an evaluated action meets it) is the suite's binary success, beside the ladder.
- The paper's compatibility target is kept as it is defined, not redefined: where no known
  action meets it (the witness costs more), the file says so (``compat_met_by_witness``), and
  the suite reports how many runs reach it.

    python benchmarks/targets.py [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "targets"
N_LOG = 30


def ladder(f0: float, f_success: float, f_compat: float, n: int = N_LOG) -> list[dict]:
    """THE LADDERS: ``n`` log-spaced costs from ``f0`` to half the lowest marked target, the
    two marked targets inserted; from the highest cost down."""
    low = 0.5 * min(f_success, f_compat)
    if not (f0 > low > 0):
        raise ValueError(f"f0 = {f0!r} must exceed half the lowest marked target, {low!r}")
    rungs = [{"cost": float(c), "mark": None} for c in np.geomspace(f0, low, n)]
    rungs += [{"cost": float(f_success), "mark": "success"}]
    rungs += [{"cost": float(f_compat), "mark": "compatibility"}]
    return sorted(rungs, key=lambda r: -r["cost"])


def measure(env_id: str) -> dict:
    """``f0``, ``f_success`` and ``f_compat`` of a graded scenario (its instance 1)."""
    import gymnasium as gym

    import mtof_gym  # noqa: F401
    from mtof_gym.scenarios.witness import load_witness

    env = gym.make(env_id)
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape)
    _, _, _, _, info0 = env.step(zero)
    witness = load_witness(env_id)
    _, _, _, _, infow = env.step(np.asarray(witness["action"], dtype=float))
    f_compat, alone = env.unwrapped.compatibility_threshold()
    env.close()
    if not infow["success"]:
        raise RuntimeError(f"{env_id}: its witness no longer succeeds: {infow['rule_errors']}")
    f0, fs = float(info0["cost"]), float(infow["cost"])
    return {
        "f0": f0,
        "f_success": fs,
        "f_compat": float(f_compat),
        "alone": {k: float(v) for k, v in alone.items()},
        "compat_met_by_witness": bool(fs <= f_compat),
        "targets": ladder(f0, fs, float(f_compat)),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    if args.workers < 1:
        parser.error(f"--workers {args.workers}: expected an integer >= 1")
    from concurrent.futures import ProcessPoolExecutor

    import mtof_gym
    from mtof_gym.run.provenance import versions
    from mtof_gym.scenarios.witness import status

    graded = [i for i in mtof_gym.CURRENT_IDS if status(i) == "graded"]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        measured = dict(zip(graded, pool.map(measure, graded), strict=True))
    rule = __doc__.split("THE LADDERS")[1].split("    python")[0].strip()
    result = {"rule": rule, "versions": versions(), "scenarios": measured}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "targets.json").write_text(json.dumps(result, indent=1) + "\n")
    for env_id, m in measured.items():
        print(
            f"{env_id}: {len(m['targets'])} targets, f0 {m['f0']:.4g}, success {m['f_success']:.4g}"
            f", compatibility {m['f_compat']:.4g} (met by the witness: "
            f"{m['compat_met_by_witness']})"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
