"""Does the end of an episode depend on the action? A check for the scenarios left open.

Every task's DMP ends on its goal: the forcing term is gated to zero by the end of the motion
(``mtof_gym.tasks.dmp``), so during the hold every reference sits on its goal whatever the action.
What the settled success rule judges (the error from 0.5 s after a task's end time to the end of
the episode) is then the controller's equilibrium with the references on their goals, and an
action can change it only through the posture the motion ends in (the QP's null space). If that
equilibrium is the same for every action and leaves a goal over 2 cm, no action meets the rule:
the id is open by construction, not for want of search.

For each id (default: the open current ids) this runs, on the id's own env:

- each needed task alone at action 0 (its own equilibrium with the standing task);
- all tasks at action 0, at the closest action a witness search kept
  (``benchmarks/results/witness_search/<id>.json``) and at ``--n`` seeded Gaussian actions at
  the recommended sigma (``run_optimization``'s sigma vector);

and records every needed task's final error and rule error, with their minimum and spread over
the actions. It decides nothing; it measures.

    python benchmarks/probes/end_equilibrium.py [--ids ID ...] [--n 8] \\
        --out benchmarks/probes/results/end_equilibrium.json
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import numpy as np

import mtof_gym
from mtof_gym.env import MultiTaskEnv
from mtof_gym.run.rundir import write_json_atomic
from mtof_gym.run.settings import sigma_vector
from mtof_gym.scenarios.files import load_scenario
from mtof_gym.scenarios.witness import status

ROOT = Path(__file__).resolve().parents[2]
SEARCH = ROOT / "benchmarks" / "results" / "witness_search"


def _errors(env, action) -> dict:
    _, _, _, _, info = env.step(np.asarray(action, float))
    env.reset(seed=0)
    return {
        "final_errors": info["final_errors"],
        "rule_errors": info["rule_errors"],
        "success": bool(info["success"]),
        "termination_reason": info["termination_reason"],
    }


def probe(env_id: str, n: int) -> dict:
    """The measurements above for one scenario (an id or a scenario file)."""
    scenario = load_scenario(env_id)
    needed = list(scenario.success_goals)
    alone = {}
    for name in needed:
        single = MultiTaskEnv(scenario.with_tasks([name]), compatibility=False)
        single.reset(seed=0)
        alone[name] = _errors(single, np.zeros(single.action_space.shape))["final_errors"][name]
        single.close()
    env = MultiTaskEnv(scenario, compatibility=False)
    env.reset(seed=0)
    sigma = sigma_vector(env.parameters.labels, float(env.recommended_sigma))
    rng = np.random.default_rng(0)
    actions = {"action 0": np.zeros(env.action_space.shape)}
    kept = SEARCH / f"{scenario.id}.json"
    if kept.is_file():
        actions["closest kept"] = np.asarray(json.loads(kept.read_text())["action"], float)
    for k in range(n):
        actions[f"random {k}"] = rng.normal(0.0, sigma)
    records = {}
    for label, action in actions.items():
        records[label] = _errors(env, action)
        rule_cm = {t: round(100 * e, 2) for t, e in records[label]["rule_errors"].items()}
        print(env_id, label, rule_cm, file=sys.stderr, flush=True)
    env.close()
    complete = [r for r in records.values() if r["termination_reason"] is None]
    summary = {}
    for name in needed:
        finals = [r["final_errors"][name] for r in complete]
        summary[name] = {
            "alone_action_0": alone[name],
            "final_min": min(finals) if finals else None,
            "final_max": max(finals) if finals else None,
            "rule_min": min(r["rule_errors"][name] for r in complete) if complete else None,
        }
    return {"needed": needed, "complete_episodes": len(complete), "tasks": summary,
            "records": records}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ids", nargs="+", default=None, help="default: the open current ids")
    parser.add_argument("--n", type=int, default=8, help="seeded Gaussian actions per id")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    if args.n < 0:
        parser.error(f"--n {args.n}: expected a count >= 0")
    ids = args.ids or [i for i in mtof_gym.CURRENT_IDS if status(i) == "open"]
    warnings.simplefilter("ignore", category=UserWarning)
    out = {"command": " ".join(["python", "benchmarks/probes/end_equilibrium.py", *sys.argv[1:]])}
    out["ids"] = {env_id: probe(env_id, args.n) for env_id in ids}
    write_json_atomic(args.out, out)
    for env_id, res in out["ids"].items():
        for name, t in res["tasks"].items():
            print(f"{env_id} {name}: alone {100 * t['alone_action_0']:.2f} cm, final "
                  f"{100 * t['final_min']:.2f}-{100 * t['final_max']:.2f} cm over "
                  f"{res['complete_episodes']} complete episodes")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
