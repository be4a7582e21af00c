"""The v3 instances of the graded scenarios: goals drawn farther, kept by a rule, all recorded.

THE DRAWS (written and committed before this script first ran; no optimiser is consulted):

- For each graded v2 scenario (``MTOF-Configuration-v2``, ``MTOF-Workspace-v2``,
  ``MTOF-G1-Workspace-v2``), its v3 differs only in ``[instances]``: ``radius = 0.06`` (each
  optimised goal moved by a point drawn uniformly in a ball of 6 cm, three times the 2 cm
  tolerance) drawn from the v3 id's own seed (``Scenario.draw``: the generator of
  ``Scenario.instance``, seeded by the id and the draw number alone).
- Draws 2, 3, ... are judged in order by THE INSTANCE RULE (``mtof_gym.run.instances``; its
  joint IK seeded 0): each task alone reaches its goal by the scenario's success rule, the tasks
  together fail it at action 0, and the goals the rule needs can be held at once. The first
  ``ACCEPT`` = 5 draws that pass are the v3 instances 2+ (the v3 file's ``[instances] accepted``
  lists their draw numbers); at most ``MAX_DRAWS`` = 40 draws are judged per scenario (fewer
  accepted is then what the file says).
- Instance 1 (the shipped goals, v2's) is judged and recorded too; it is the scenario itself and
  is kept whatever the rule says of it.
- Every judged draw is written, accepted or rejected, with the checks that failed.

Written to ``benchmarks/results/instances/``: ``instances.csv`` (one row per judged draw: the
v3 id, the draw, each optimised goal's offset [cm] and goal [m], each check, ``accepted`` and
``rejected_by``) and ``instances.json`` (this rule, the accepted draws per id, the versions).

    python benchmarks/instances.py [--workers 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "instances"
GRADED_V2 = ("MTOF-Configuration-v2", "MTOF-Workspace-v2", "MTOF-G1-Workspace-v2")
RADIUS = 0.06
ACCEPT = 5
MAX_DRAWS = 40


def v3_base(v2_id: str):
    """The v3 scenario's draws: v2's scenario with v3's id, radius and seed."""
    from mtof_gym.scenarios.files import load_scenario

    v3_id = v2_id.replace("-v2", "-v3")
    base = load_scenario(v2_id)
    return dataclasses.replace(
        base, id=v3_id, instance_radius=RADIUS, instance_seed=None, instance_accepted=None
    )


def rejected_by(checks: dict) -> list[str]:
    """The checks of THE INSTANCE RULE a draw fails, by name (empty: accepted)."""
    out = [f"{n} alone" for n, ok in checks["alone_reached"].items() if not ok]
    if checks["together_success"]:
        out.append("together succeeds")
    if not checks["hold"]["holdable"]:
        out.append("not holdable")
    return out


def row(base, k: int, checks: dict) -> dict:
    """One judged draw as a flat row."""
    scenario = base.draw(k)
    out: dict = {"scenario": base.id, "draw": k}
    for t in base.optimised_tasks:
        goal = np.asarray(scenario.task(t.name).goal)
        out[f"offset_cm.{t.name}"] = round(100 * float(np.linalg.norm(goal - t.goal)), 3)
        out[f"goal.{t.name}"] = json.dumps([round(float(g), 5) for g in goal])
        out[f"alone_rule_error_cm.{t.name}"] = round(100 * checks["alone"][t.name], 3)
        out[f"alone_reached.{t.name}"] = checks["alone_reached"][t.name]
        err = checks["together_rule_errors"].get(t.name)
        out[f"together_rule_error_cm.{t.name}"] = None if err is None else round(100 * err, 3)
    out["together_success"] = checks["together_success"]
    for name, e in checks["hold"]["hold_errors"].items():
        out[f"hold_error_cm.{name}"] = round(100 * e, 3) if np.isfinite(e) else None
    out["hold_end"] = checks["hold"]["termination_reason"] or "complete"
    out["holdable"] = checks["hold"]["holdable"]
    out["accepted"] = checks["accepted"]
    out["rejected_by"] = "; ".join(rejected_by(checks))
    return out


def judge(v2_id: str, workers: int) -> list[dict]:
    """Every judged draw of one scenario (instance 1, then draws until ``ACCEPT`` pass)."""
    from mtof_gym.run.backends import make_evaluator
    from mtof_gym.run.evaluators import EnvSpec
    from mtof_gym.run.instances import instance_checks

    base = v3_base(v2_id)
    rows, accepted = [], 0
    with make_evaluator("process", EnvSpec(v2_id, {}), workers=workers) as evaluator:
        for k in range(1, MAX_DRAWS + 2):
            r = row(base, k, instance_checks(evaluator, base.draw(k)))
            rows.append(r)
            accepted += bool(k > 1 and r["accepted"])
            print(f"{base.id} draw {k}: {'accepted' if r['accepted'] else r['rejected_by']}")
            if accepted >= ACCEPT:
                break
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    from mtof_gym.run.provenance import versions

    rows = [r for v2_id in GRADED_V2 for r in judge(v2_id, args.workers)]
    OUT.mkdir(parents=True, exist_ok=True)
    frame = pd.DataFrame(rows)
    frame.to_csv(OUT / "instances.csv", index=False)
    kept = frame[(frame["draw"] > 1) & frame["accepted"]]
    summary = {
        "rule": __doc__.split("THE DRAWS ", 1)[1].split("\n\nWritten to", 1)[0],
        "accepted": {i: [int(k) for k in g["draw"]] for i, g in kept.groupby("scenario")},
        "judged": {i: int((g["draw"] > 1).sum()) for i, g in frame.groupby("scenario")},
        "versions": versions(),
    }
    (OUT / "instances.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps(summary["accepted"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
