"""Test case 1's v1 goals: the committed holdable pairs judged by the v1 rule, one chosen by a
criterion that no optimiser and no random action enters.

THE SELECTION (written and committed before this script first ran):

- Candidates: every pair of ``results/joint_reach_configuration_v3.json`` (the committed search
  of front/back goal pairs on the shipped controller) that is *holdable*: started in the posture
  of a whole-body IK that holds the pelvis as the standing task does, the controller keeps both
  palms on their goals (``joint_reach.py``). Left goal in front, right goal behind, 4 s
  straight-line reaches: the paper's geometry.
- Each candidate is run as the v1 scenario would run it (hold 2 s, the "settled" rule): the left
  hand alone, the right hand alone, both together, the fitted straight-line reaches (action 0).
- It *qualifies* when (1) each hand alone completes and is reached by the "settled" rule (under
  2 cm from 0.5 s after its 4 s end time to the end) with every torso joint at least 0.05 rad
  from its stops over the whole motion; (2) together, the episode completes and at least one hand
  ends more than 5 cm from its goal.
- The chosen pair is the qualifying one with the largest *interference margin*:
  ``min(2 cm - the largest error of a hand alone over [4.5 s, end], the larger final error of
  the two hands together - 5 cm)`` (how clearly each hand succeeds alone and the pair fails);
  ties go to the first in the file's order.

Also reported for the chosen pair: Fig. 4's test (the final torso roll and yaw of the two
single-hand runs: opposite signs or not).

Writes ``benchmarks/probes/results/select_configuration_goals.json``.

    python benchmarks/probes/select_configuration_goals.py [--workers 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from mtof_gym.episode import EpisodeRunner
from mtof_gym.scenarios.files import load_scenario
from mtof_gym.scenarios.success import REACHED, SETTLE_WINDOW

ROOT = Path(__file__).resolve().parents[2]
SOURCE = ROOT / "benchmarks" / "probes" / "results" / "joint_reach_configuration_v3.json"
OUT = ROOT / "benchmarks" / "probes" / "results" / "select_configuration_goals.json"
NOT_REACHED = 0.05
TORSO_MARGIN = 0.05
HOLD = 2.0

_RUNNERS: dict = {}


def _scenario(left, right):
    base = load_scenario("MTOF-Configuration-v0")
    base = dataclasses.replace(base, hold=HOLD, success_at="settled")
    return base.with_goals({"left_hand": np.asarray(left), "right_hand": np.asarray(right)})


def _run(args: tuple) -> dict:
    """One episode of a task set (cached runner per process), summarised."""
    names, left, right = args
    scenario = _scenario(left, right).with_tasks(list(names))
    runner = _RUNNERS.get(names)
    if runner is None:
        runner = _RUNNERS[names] = EpisodeRunner(scenario)
    else:
        runner.set_scenario(scenario)
    result = runner.run()
    rec = result.recording
    lo, hi = rec.torso_range[:, 0], rec.torso_range[:, 1]
    motion = rec.t >= 0
    margin = np.minimum(rec.torso - lo, hi - rec.torso)[motion]
    errors_after = {}
    for i, task in enumerate(scenario.tasks):
        dist = np.linalg.norm(rec.position[i] - runner.goals[i], axis=1)
        after = rec.t >= task.duration + SETTLE_WINDOW - 1e-9
        errors_after[task.name] = float(dist[after].max()) if after.any() else float("inf")
    return {
        "tasks": list(names),
        "complete": rec.termination_reason is None,
        "reached": result.goals_reached,
        "time_to_reach": result.time_to_reach,
        "final_errors": result.final_errors,
        "max_error_after_window": errors_after,
        "torso_min_margin": float(margin.min()) if margin.size else 0.0,
        "torso_final": rec.torso[-1].tolist(),
    }


def judge(left: dict, right: dict, both: dict) -> dict:
    """THE SELECTION's criteria and margin for one candidate's three episodes."""
    singles_ok = all(
        r["complete"] and all(r["reached"].values()) and r["torso_min_margin"] >= TORSO_MARGIN
        for r in (left, right)
    )
    worst_together = max(both["final_errors"].values())
    interferes = both["complete"] and worst_together > NOT_REACHED
    alone_worst = max(
        left["max_error_after_window"]["left_hand"], right["max_error_after_window"]["right_hand"]
    )
    return {
        "qualifies": bool(singles_ok and interferes),
        "singles_ok": bool(singles_ok),
        "interferes": bool(interferes),
        "margin": float(min(REACHED - alone_worst, worst_together - NOT_REACHED)),
        "opposing_torso": {
            axis: bool(np.sign(left["torso_final"][k]) != np.sign(right["torso_final"][k]))
            for k, axis in ((1, "roll"), (2, "yaw"))
        },
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    pairs = [p for p in json.loads(SOURCE.read_text())["pairs"] if p["pelvis_held"]["holdable"]]
    jobs = []
    for p in pairs:
        for names in (("left_hand",), ("right_hand",), ("left_hand", "right_hand")):
            jobs.append((names, tuple(p["left_goal"]), tuple(p["right_goal"])))
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        runs = list(pool.map(_run, jobs, chunksize=3))
    rows = []
    for k, p in enumerate(pairs):
        left, right, both = runs[3 * k : 3 * k + 3]
        rows.append(
            {
                "left_goal": p["left_goal"],
                "right_goal": p["right_goal"],
                **judge(left, right, both),
                "left_alone": left,
                "right_alone": right,
                "together": both,
            }
        )
    qualifying = [r for r in rows if r["qualifies"]]
    chosen = max(qualifying, key=lambda r: r["margin"]) if qualifying else None
    out = {
        "selection": __doc__.split("THE SELECTION")[1].split("Writes")[0].strip(),
        "source": str(SOURCE.relative_to(ROOT)),
        "candidates": len(rows),
        "qualifying": len(qualifying),
        "chosen": chosen,
        "pairs": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    print(f"{len(qualifying)} of {len(rows)} holdable pairs qualify")
    if chosen:
        print(
            f"chosen: left {chosen['left_goal']}, right {chosen['right_goal']}, "
            f"margin {100 * chosen['margin']:.2f} cm"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
