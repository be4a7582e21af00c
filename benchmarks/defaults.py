"""Which optimiser, settings and budget ``mtof optimize`` uses by default: a rule, then a study.

THE DEFAULTS RULE (written and committed before any episode of the study ran):

- Candidates: PI^BB with popsize 8 (the paper's optimiser, the previous default) and CMA-ES
  (the package's ``cmaes``, pycma's default popsize, 18 for 120 parameters); both from action
  0 at the scenario's recommended sigma, every parameter group varied, the mean evaluated
  after each update (a rollout, counted), exactly as ``mtof optimize`` runs them
  (``run_optimization``, stop at the first success).
- The study set: the three iCub graded v2 scenarios (``MTOF-Configuration-v2``,
  ``MTOF-Workspace-v2``, ``MTOF-WorkspaceDeactivation-v2``, the paper's test cases, which the
  README's commands run) on their instances 4 and 5 (never instance 1, the shipped scenario;
  instances 2 and 3 chose the cost's weight, and instance 1 measured it), one run per
  (scenario, instance, candidate), seed ``crc32("<id>/<instance>/<candidate>") % 2**31``,
  a budget of ``BUDGET`` (300) rollouts.
- The optimiser: the candidate with the lowest expected running time to success pooled over
  the study (its rollouts in all its runs, successful or not, divided by its successes; COCO's
  ERT), PI^BB on a tie or if neither succeeds anywhere.
- The default budget: the smallest of 100, 150, ..., 300 rollouts within which at least 90 % of
  the winner's study runs succeeded; 300 if none, and the README then says plainly how often
  the default budget succeeds.
- Whatever it chooses, ``--optimizer pibb`` keeps the paper's optimiser.

``--run`` runs the study (resuming each run from its checkpoint, in ``runs/defaults/``);
``--choose`` applies the rule and writes ``benchmarks/results/defaults/defaults.json`` (per run:
success, rollouts to success, wall time; the ERTs and the choice).

    python benchmarks/defaults.py --run [--workers 2]
    python benchmarks/defaults.py --choose
"""

from __future__ import annotations

import argparse
import json
import sys
import zlib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "defaults"
RUNS = ROOT / "runs" / "defaults"
SCENARIOS = ("MTOF-Configuration-v2", "MTOF-Workspace-v2", "MTOF-WorkspaceDeactivation-v2")
INSTANCES = (4, 5)
CANDIDATES = {"pibb-8": ("pibb", 8), "cmaes": ("cmaes", None)}
BUDGET = 300
BUDGETS = tuple(range(100, BUDGET + 1, 50))
TARGET_SHARE = 0.9


def seed_of(env_id: str, instance: int, candidate: str) -> int:
    """THE DEFAULTS RULE's seed of one run."""
    return zlib.crc32(f"{env_id}/{instance}/{candidate}".encode()) % 2**31


def _popsize(name: str, popsize: int | None, env_id: str) -> int:
    if popsize is not None:
        return popsize
    import gymnasium as gym

    import mtof_gym  # noqa: F401
    import optimizers

    env = gym.make(env_id, compatibility=False)
    dim = env.action_space.shape[0]
    env.close()
    import numpy as np

    return int(optimizers.make(name, mean=np.zeros(dim), sigma=0.05, seed=0).popsize)


def run_one(env_id: str, instance: int, candidate: str, workers: int) -> dict:
    """One study run (resumed from its checkpoint if it has one); its summary row."""
    from mtof_gym.run.optimize import run_optimization
    from mtof_gym.run.readers import read_results

    name, popsize = CANDIDATES[candidate]
    popsize = _popsize(name, popsize, env_id)
    out = RUNS / f"{env_id}-i{instance}-{candidate}"
    result = run_optimization(
        env_id, optimizer=name, popsize=popsize, updates=10**6, budget=BUDGET,
        seed=seed_of(env_id, instance, candidate), workers=workers, out=out,
        resume=(out / "checkpoint.json").is_file(), progress=False,
        env_kwargs={"instance": instance, "compatibility": False},
    )  # fmt: skip
    rows = read_results(result.out)
    hit = rows[rows["success"].astype(bool)]
    first = int(hit["evaluation"].min()) if len(hit) else None
    return {
        "scenario": env_id, "instance": instance, "candidate": candidate,
        "optimizer": name, "popsize": popsize, "seed": seed_of(env_id, instance, candidate),
        "success": bool(result.success), "rollouts": int(result.evaluations),
        "first_success": first, "stop_reason": result.stop_reason,
        "wall_s": float(result.history["elapsed"].iloc[-1]),
        "initial_cost": float(result.initial_cost), "result_cost": float(result.result["cost"]),
    }  # fmt: skip


def choose(rows: list[dict]) -> dict:
    """THE DEFAULTS RULE applied to the study's rows."""
    ert = {}
    for candidate in CANDIDATES:
        mine = [r for r in rows if r["candidate"] == candidate]
        wins = sum(r["success"] for r in mine)
        spent = sum(r["first_success"] if r["success"] else r["rollouts"] for r in mine)
        ert[candidate] = spent / wins if wins else float("inf")
    best = min(ert.values())
    winner = "pibb-8" if ert["pibb-8"] == best else min(ert, key=ert.get)
    runs = [r for r in rows if r["candidate"] == winner]
    budget, share_at = BUDGET, {}
    for b in BUDGETS:
        share_at[b] = sum(r["success"] and r["first_success"] <= b for r in runs) / len(runs)
    reaching = [b for b in BUDGETS if share_at[b] >= TARGET_SHARE]
    budget = reaching[0] if reaching else BUDGET
    return {
        "ert": ert,
        "optimizer": CANDIDATES[winner][0],
        "candidate": winner,
        "popsize": runs[0]["popsize"],
        "budget": budget,
        "success_share_within": share_at,
        "reached_90pct": bool(reaching),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run", action="store_true", help="run (or resume) the study")
    parser.add_argument("--choose", action="store_true", help="apply THE DEFAULTS RULE")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    if not (args.run or args.choose):
        parser.error("nothing to do: give --run, --choose or both")
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / "runs.json"
    rows = json.loads(path.read_text()) if path.is_file() else []
    done = {(r["scenario"], r["instance"], r["candidate"]) for r in rows}
    if args.run:
        for env_id in SCENARIOS:
            for instance in INSTANCES:
                for candidate in CANDIDATES:
                    if (env_id, instance, candidate) in done:
                        continue
                    row = run_one(env_id, instance, candidate, args.workers)
                    rows.append(row)
                    path.write_text(json.dumps(rows, indent=1) + "\n")
                    n = row["first_success"] or row["rollouts"]
                    print(f"{env_id} i{instance} {candidate}: success {row['success']} after {n} "
                          "rollouts", file=sys.stderr)  # fmt: skip
    if args.choose:
        rule = __doc__.split("THE DEFAULTS RULE")[1].split("``--run``")[0].strip()
        result = {"rule": rule, **choose(rows), "runs": len(rows)}
        (OUT / "defaults.json").write_text(json.dumps(result, indent=1) + "\n")
        print(json.dumps({k: v for k, v in result.items() if k != "rule"}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
