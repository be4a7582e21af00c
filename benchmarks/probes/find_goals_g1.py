"""Seeded search of interference goals for the Unitree G1 (test cases 1 and 2 on the G1).

The G1's reaching scenario (``MTOF-G1-Reach-v0``) shows no interference: its palms end within a
millimetre of their goals, alone and together. This script looks for a goal pair (left palm,
right palm) that shows the paper's *configuration* interference on the G1 under the shipped
controller, with the criteria of ``analysis`` (the same as the iCub's test cases). A
grid names the interference it looks for (``kind``; configuration unless it says workspace):

1. singles: each goal of a grid (``--grid``, a key of ``GRIDS``) is run with its hand alone and the
   standing task (straight-line minimum-jerk reach of ``--duration`` s, ``--hold`` s hold). It
   qualifies when it meets ``meets_single_task_criteria``: a complete episode ending < 2 cm from
   the goal, with every waist joint (the G1's ``torso_joints``) >= 0.05 rad from its stops at the
   end and still (< 0.02 rad over the last second);
2. pairs: qualifying left and right goals are paired, ranked by how much the two singles' final
   waist angles oppose each other (sum over pitch / roll / yaw of max(0, -l * r): two demands of
   opposite signs), and the ``--pairs`` most opposed are run together (ties broken by a seeded
   permutation). A pair *interferes* (``interferes``) when, in a complete episode, at least one
   palm (configuration) or both palms (workspace) end > 5 cm from their goals;
3. for the interfering pairs (at most ``--ik``, the most clearly interfering first), the pairs
   meeting every criterion (``scenario_criteria``, with a standing episode of the same length)
   are listed under ``qualifying``, best interference margin first. Configuration criteria add
   joint reachability and holdability: the static whole-body IK (``static_ik(..., robot="g1")``:
   feet fixed, CoM over the feet) with the waist free and kept 0.05 rad inside its stops, and the
   hold of ``joint_ik``: the simulator starts in the posture of ``joint_ik`` (pelvis
   orientation held, as the standing task holds it, ``--starts`` starting postures) with both
   references on the goals, and both palms must stay within 2 cm for ``--hold-check`` s.

Every run's record goes to ``<out>/find_goals_g1_<grid>.json``. One process, serial (a G1
episode of 4 s takes about 0.6 s here). Run:

    python benchmarks/probes/find_goals_g1.py --grid opposed --pairs 150
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import sys
import time
from pathlib import Path

import numpy as np
from analysis import (
    END_MARGIN,
    goal_grid,
    interference_margin,
    interferes,
    meets_single_task_criteria,
    scenario_criteria,
    standing_episode,
    torso_at,
)

from mtof_gym.episode import EpisodeRunner
from mtof_gym.scenarios.files import load_scenario
from mtof_gym.scenarios.scenario import Scenario
from mtof_gym.sim.holding import hold_configuration, joint_ik, static_ik

ROOT = Path(__file__).resolve().parents[1]
BASE = "MTOF-G1-Reach-v0"
ROBOT = "g1"

#: Goal grids [m], world frame (x forward, y left, z up; the palms start at (0.20, +-0.15, 0.86)
#: and the shoulders are at (-0.04, +-0.10, 1.06)).
GRIDS = {
    # Broad: far forward, across the body, out to the side, high and low, for each palm; the
    # ranking by opposing waist demands picks the pairs.
    "opposed": {
        "left": goal_grid((0.30, 0.42, 0.54), (-0.20, 0.0, 0.20, 0.40), (0.55, 0.80, 1.05, 1.30)),
        "right": goal_grid((0.30, 0.42, 0.54), (-0.40, -0.20, 0.0, 0.20), (0.55, 0.80, 1.05, 1.30)),
    },
    # Low and central, where the "opposed" grid's complete pairs came closest (both palms low in
    # front: the waist pitch near its stop, the rolls opposed): 2.2 / 4.3 cm together.
    "low": {
        "left": goal_grid((0.24, 0.30, 0.36), (-0.10, 0.0, 0.10, 0.20), (0.50, 0.55, 0.60, 0.65)),
        "right": goal_grid((0.24, 0.30, 0.36), (-0.20, -0.10, 0.0, 0.10), (0.50, 0.55, 0.60, 0.65)),
    },
    # Far forward at mid height, each palm on its own side (the arms not crossed): each palm
    # alone yaws the waist towards the other side (the "opposed" grid: left (0.54, 0.2, 0.8)
    # alone -0.88 rad, right (0.54, -0.2, 0.8) alone +0.88 rad), and the two together ended
    # 4.1 / 4.0 cm off with a failed QP at 2.5 s.
    "forward": {
        "left": goal_grid((0.46, 0.52, 0.58), (0.05, 0.15, 0.25), (0.75, 0.85, 0.95)),
        "right": goal_grid((0.46, 0.52, 0.58), (-0.05, -0.15, -0.25), (0.75, 0.85, 0.95)),
        "uncrossed": True,
    },
    # Test case 2's geometry (the iCub's: each palm far out on its own side, beyond the arm's
    # reach from the upright torso): each palm alone rolls the waist to its side.
    "workspace": {
        "kind": "workspace",
        "left": goal_grid((-0.05, 0.05, 0.15), (0.50, 0.56, 0.62), (0.75, 0.90, 1.05)),
        "right": goal_grid((-0.05, 0.05, 0.15), (-0.50, -0.56, -0.62), (0.75, 0.90, 1.05)),
    },
    # Test case 1's geometry (the iCub's shipped pair: left palm in front across the body, right
    # palm behind on its side): the left palm's reach yaws and rolls the waist one way, the
    # right palm's the other. The first three grids gave interference only low in front, where
    # no posture holds both palms (find_goals_g1_low.json; joint_reach: 6 / 9.5 cm short).
    "behind": {
        "left": goal_grid((0.20, 0.35, 0.50), (-0.30, -0.15, 0.0, 0.15), (0.75, 0.95, 1.15)),
        "right": goal_grid((-0.25, -0.10, 0.05), (-0.45, -0.30, -0.15), (0.70, 0.90, 1.10)),
    },
}


def scenario(goals: dict[str, tuple], duration: float, hold: float) -> Scenario:
    """The G1's reaching scenario with some of its hand tasks, goals, duration and hold."""
    sc = load_scenario(BASE).with_tasks(list(goals))
    sc = sc.with_goals({n: np.asarray(g) for n, g in goals.items()})
    tasks = tuple(dataclasses.replace(t, duration=duration) for t in sc.tasks)
    return dataclasses.replace(sc, tasks=tasks, hold=hold)


_RUNNERS: dict = {}


def episode(goals: dict[str, tuple], duration: float, hold: float) -> dict:
    """One episode's record, with its goals and the waist at mid-motion and at the end."""
    sc = scenario(goals, duration, hold)
    key = tuple(goals)
    if key not in _RUNNERS:
        _RUNNERS[key] = EpisodeRunner(sc)
    runner = _RUNNERS[key]
    runner.set_scenario(sc)
    res = runner.run()
    return {
        "tasks": list(goals),
        "goals": [list(g) for g in goals.values()],
        **res.to_record(),
        "torso_final": res.recording.torso[-1].tolist(),
        "torso_mid": torso_at(res.recording, 0.5 * duration),
    }


def opposition(left: list[float], right: list[float]) -> float:
    """How much two waist configurations (pitch, roll, yaw) [rad] oppose: sum of max(0, -l r)."""
    return float(sum(max(0.0, -a * b) for a, b in zip(left, right, strict=True)))


def main(argv: list[str] | None = None) -> int:
    """Run the search of one grid; write its JSON and print a summary."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--grid", choices=sorted(GRIDS), default="opposed")
    p.add_argument("--duration", type=float, default=2.5, help="reach duration [s]")
    p.add_argument("--hold", type=float, default=1.0, help="hold after the reach [s]")
    p.add_argument("--pairs", type=int, default=150, help="pairs run together")
    p.add_argument("--ik", type=int, default=40, help="static IK checks of interfering pairs")
    p.add_argument("--starts", type=int, default=16, help="joint IK starting postures per pair")
    p.add_argument("--hold-check", type=float, default=2.0, help="hold from the joint IK [s]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "probes" / "results")
    args = p.parse_args(argv)

    grid = GRIDS[args.grid]
    kind = grid.get("kind", "configuration")
    rng = np.random.default_rng(args.seed)
    start = time.perf_counter()
    singles = {"left_hand": [], "right_hand": []}
    for task, side in (("left_hand", "left"), ("right_hand", "right")):
        for g in grid[side]:
            singles[task].append(episode({task: g}, args.duration, args.hold))
    ok = {t: [r for r in rs if meets_single_task_criteria(r)] for t, rs in singles.items()}
    print(
        f"[{time.perf_counter() - start:5.0f}s] singles qualifying: left "
        f"{len(ok['left_hand'])}/{len(grid['left'])}, right "
        f"{len(ok['right_hand'])}/{len(grid['right'])}",
        flush=True,
    )
    pairs = list(itertools.product(ok["left_hand"], ok["right_hand"]))
    if grid.get("uncrossed"):
        # The left palm's goal to the left of the right palm's: the arms do not cross.
        pairs = [(sl, sr) for sl, sr in pairs if sl["goals"][0][1] > sr["goals"][0][1]]
    tie = rng.permutation(len(pairs))
    order = sorted(
        range(len(pairs)),
        key=lambda i: (-opposition(pairs[i][0]["torso_final"], pairs[i][1]["torso_final"]), tie[i]),
    )
    candidates = []
    for i in order[: args.pairs]:
        sl, sr = pairs[i]
        goals = {"left_hand": tuple(sl["goals"][0]), "right_hand": tuple(sr["goals"][0])}
        both = episode(goals, args.duration, args.hold)
        alone = [sl["final_errors"]["left_hand"], sr["final_errors"]["right_hand"]]
        together = [both["final_errors"]["left_hand"], both["final_errors"]["right_hand"]]
        candidates.append(
            {
                "left_goal": sl["goals"][0],
                "right_goal": sr["goals"][0],
                "opposition": opposition(sl["torso_final"], sr["torso_final"]),
                "alone": alone,
                "together": together,
                "interferes": interferes(both, kind),
                "margin": interference_margin(alone, together, kind),
                "left_alone": sl,
                "right_alone": sr,
                "both": both,
            }
        )
    n_int = sum(c["interferes"] for c in candidates)
    print(
        f"[{time.perf_counter() - start:5.0f}s] pairs run {len(candidates)}, interfering {n_int}",
        flush=True,
    )
    standing = standing_episode(args.duration + args.hold, robot=ROBOT).to_record()
    interfering = sorted((c for c in candidates if c["interferes"]), key=lambda c: -c["margin"])
    qualifying = []
    for cand in interfering[: args.ik]:
        goals = np.array(cand["left_goal"]), np.array(cand["right_goal"])
        if kind == "configuration":
            cand["static_ik"] = static_ik(*goals, robot=ROBOT)
            cand["static_ik_torso_margin"] = static_ik(*goals, torso_margin=END_MARGIN, robot=ROBOT)
            held = joint_ik(*goals, starts=args.starts, seed=args.seed, robot=ROBOT)
            cand["joint_ik"] = {k: held[k] for k in ("left", "right", "start", "pelvis_turn")}
            cand["hold"] = hold_configuration(
                held["q"],
                {"left_hand": goals[0], "right_hand": goals[1]},
                duration=args.hold_check,
                robot=ROBOT,
            )
        cand["criteria"] = scenario_criteria(
            kind,
            standing=standing,
            left=cand["left_alone"],
            right=cand["right_alone"],
            both=cand["both"],
            ik=cand.get("static_ik"),
            ik_torso_margin=cand.get("static_ik_torso_margin"),
            hold=cand.get("hold"),
        )
        cand["all_criteria_hold"] = all(cand["criteria"].values())
        if cand["all_criteria_hold"]:
            qualifying.append(cand)
    results = {
        "grid": args.grid,
        "base": BASE,
        "robot": ROBOT,
        "duration": args.duration,
        "hold": args.hold,
        "seed": args.seed,
        "starts": args.starts,
        "hold_check": args.hold_check,
        "wall_time": time.perf_counter() - start,
        "standing": standing,
        "singles": singles,
        "n_left_qualifying": len(ok["left_hand"]),
        "n_right_qualifying": len(ok["right_hand"]),
        # The singles' records are under "singles"; a candidate keeps its pair's record.
        "candidates": [
            {k: v for k, v in c.items() if k not in ("left_alone", "right_alone")}
            for c in candidates
        ],
        "qualifying": [
            {k: c[k] for k in ("left_goal", "right_goal", "alone", "together", "margin")}
            for c in qualifying
        ],
    }
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"find_goals_g1_{args.grid}.json"
    path.write_text(json.dumps(results, indent=1))
    print(f"[{time.perf_counter() - start:5.0f}s] qualifying (every criterion): {len(qualifying)}")
    for c in interfering[: args.ik][:15]:
        line = (
            f"  L {c['left_goal']} R {c['right_goal']}: alone {c['alone'][0] * 100:.1f}/"
            f"{c['alone'][1] * 100:.1f} together {c['together'][0] * 100:.1f}/"
            f"{c['together'][1] * 100:.1f} cm; "
        )
        if kind == "configuration":
            ik, ikm = c["static_ik"], c["static_ik_torso_margin"]
            line += (
                f"IK {max(ik['left'], ik['right']) * 100:.2f}, margin IK "
                f"{max(ikm['left'], ikm['right']) * 100:.2f} cm; hold "
                f"{max(c['hold']['final_errors'].values()) * 100:.1f} cm; "
            )
        print(line + f"all criteria {c['all_criteria_hold']}", flush=True)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
