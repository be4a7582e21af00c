"""Systematic, seeded search of scenario goals and of the controller's joint regularisation.

The paper does not give its goals. The shipped ones must make its scenarios show what it reports
(the criteria of ``analysis``), and the controller's regularisation decides whether
configuration interference exists at all. For each candidate regularisation (a named variant of
``variants.CONTROLLER_VARIANTS``, the same for every scenario) and one grid of goals
(``--scenario``, a key of ``GRIDS``) this script

1. screens single-hand goals on the grid: each hand with the standing task alone must meet the
   single-task criteria (``analysis.meets_single_task_criteria``: a complete episode
   ending < 2 cm from the goal, with every torso joint >= 0.05 rad from its stops and the torso
   still over the last second);
2. pairs reachable left and right goals (a seeded sample of ``--pairs``) and runs both hands
   together; a pair *interferes* (``analysis.interferes``) when, in a complete episode,
   at least one hand ends > 5 cm away (configuration) or both do (workspace);
3. for the ``--ik`` pairs that end farthest off, checks joint reachability with the static
   whole-body IK (``analysis.static_ik``), with the torso free and kept 0.05 rad from
   its stops, and keeps each single-hand run's torso angles at 2 s and at the end (whether the
   two pull the torso roll / yaw in opposite directions, as in the paper's Fig. 4).

Every run's episode record and every candidate pair go to
``<out>/find_goals_<scenario>.json`` (rewritten after each regularisation); the summary prints
the pairs ending farthest off per regularisation. ``benchmarks/probes/rank_goals.py`` and
``benchmarks/probes/screen_goals.py`` read that file. Run:

    python benchmarks/probes/find_goals.py --scenario configuration_v2 --workers 2
    python benchmarks/probes/find_goals.py --scenario workspace_v2 --workers 2
"""

from __future__ import annotations

import argparse
import itertools
import json
import multiprocessing as mp
import sys
import time
from pathlib import Path

import numpy as np
from analysis import (
    END_MARGIN,
    goal_grid,
    interference_kind,
    interferes,
    meets_single_task_criteria,
    torso_at,
)
from variants import CONTROLLER_VARIANTS

from mtof_gym.control.controller import ControllerConfig
from mtof_gym.episode import EpisodeRunner
from mtof_gym.scenarios.files import load_scenario
from mtof_gym.sim.holding import static_ik

ROOT = Path(__file__).resolve().parents[1]

#: Candidate controllers (named variants of the package), the same for every scenario.
REGULARISATIONS = CONTROLLER_VARIANTS


GRIDS = {
    # Round 2 (torque-rate controller): left goals in front, right goals behind, inside the region
    # where a single hand reaches with its torso off the stops.
    "configuration_v2": {
        "base": "MTOF-Configuration-v0",
        "left": goal_grid((0.30, 0.34, 0.38), (-0.05, 0.05, 0.15), (0.65, 0.75, 0.85)),
        "right": goal_grid((-0.02, -0.08, -0.14), (-0.10, -0.18, -0.26), (0.60, 0.70, 0.80)),
    },
    # Round 2, wider: left goals high or across the body, right goals low or high behind on
    # either side, to look for torso demands that go opposite ways (paper Fig. 4).
    "configuration_v2_cross": {
        "base": "MTOF-Configuration-v0",
        "left": goal_grid((0.30, 0.36), (-0.15, -0.05, 0.05, 0.15, 0.25), (0.70, 0.85, 0.95)),
        "right": goal_grid((-0.05, -0.12), (-0.30, -0.20, -0.10, 0.0), (0.55, 0.70, 0.85)),
    },
    # Round 2, fine: around the cross stage's interfering pairs (left high across the body,
    # right high behind), where the right hand alone was at the edge of its reach (2.0 cm).
    "configuration_v2_fine": {
        "base": "MTOF-Configuration-v0",
        "left": goal_grid((0.33, 0.36, 0.39), (-0.20, -0.15, -0.10), (0.80, 0.85, 0.90)),
        "right": goal_grid((-0.02, -0.05, -0.08), (-0.15, -0.10, -0.05, 0.0), (0.78, 0.82, 0.86)),
    },
    # Round 3: around the pairs of the fine stage that the controller can hold together (the
    # pelvis held, benchmarks/probes/joint_reach.py): right goals farther behind and lower.
    "configuration_v3": {
        "base": "MTOF-Configuration-v0",
        "left": goal_grid((0.33, 0.36, 0.39), (-0.20, -0.15), (0.80, 0.85, 0.90)),
        "right": goal_grid((-0.06, -0.08, -0.10, -0.12), (-0.20, -0.15, -0.10), (0.74, 0.78, 0.82)),
    },
    "workspace_v2": {
        "base": "MTOF-Workspace-v0",
        "left": goal_grid((0.0, 0.04, 0.08), (0.46, 0.49, 0.52), (0.6, 0.65, 0.7)),
        "right": goal_grid((0.0, 0.04, 0.08), (-0.46, -0.49, -0.52), (0.6, 0.65, 0.7)),
    },
    "configuration": {
        "base": "MTOF-Configuration-v0",
        "left": goal_grid((0.35, 0.40, 0.45), (-0.05, 0.0, 0.05, 0.10), (0.70, 0.81, 0.90)),
        "right": goal_grid((-0.10, -0.15, -0.20), (-0.12, -0.18, -0.24), (0.65, 0.80)),
    },
    # Stage 2: a finer grid around the coarse stage's best near-misses (left high in front,
    # right low behind), where the damping-only controller came closest (4.1 / 4.5 cm together).
    "configuration_fine": {
        "base": "MTOF-Configuration-v0",
        "left": goal_grid(
            (0.38, 0.40, 0.42, 0.44), (-0.10, -0.075, -0.05, -0.025), (0.86, 0.90, 0.94)
        ),
        "right": goal_grid((-0.18, -0.20, -0.22), (-0.08, -0.10, -0.12, -0.14), (0.60, 0.65, 0.70)),
    },
    # Stage 3: right goals behind on either side and left goals across the front, to look for
    # single-hand runs whose torso roll / yaw go opposite ways (paper Fig. 4).
    "configuration_cross": {
        "base": "MTOF-Configuration-v0",
        "left": goal_grid((0.38, 0.42), (-0.10, 0.0, 0.10, 0.20), (0.75, 0.90)),
        "right": goal_grid((-0.15, -0.22), (-0.20, -0.10, 0.0, 0.10), (0.65, 0.80)),
    },
    "workspace": {
        "base": "MTOF-Workspace-v0",
        "left": goal_grid((0.0, 0.06), (0.40, 0.45, 0.50), (0.65,)),
        "right": goal_grid((-0.02, 0.04), (-0.40, -0.45, -0.50), (0.65,)),
    },
}


def controller_config(name: str) -> ControllerConfig:
    """The controller of a named regularisation."""
    return ControllerConfig(**REGULARISATIONS[name])


_RUNNERS: dict = {}


def _episode(args: tuple[str, str, list[str], list]) -> dict:
    """Run one episode in a worker (runners cached per process and configuration).

    Args:
        args: regularisation name, base scenario id, task names, one goal per task.

    Returns:
        The episode's record, with the run's settings and the torso at 2 s and at the end.
    """
    reg, base, names, goals = args
    key = (reg, base, tuple(names))
    if key not in _RUNNERS:
        sc = load_scenario(base).with_tasks(names)
        _RUNNERS[key] = EpisodeRunner(sc, controller=controller_config(reg))
    runner = _RUNNERS[key]
    sc = (
        load_scenario(base)
        .with_tasks(names)
        .with_goals({n: np.asarray(g) for n, g in zip(names, goals, strict=True)})
    )
    runner.set_scenario(sc)
    res = runner.run()
    return {
        "regularisation": reg,
        "tasks": list(names),
        "goals": [list(g) for g in goals],
        **res.to_record(),
        "torso_final": res.recording.torso[-1].tolist(),
        "torso_mid": torso_at(res.recording, 2.0),
    }


def _reached_alone(singles: list[dict], task: str) -> list:
    """Goals of the single-task runs of ``task`` that meet the single-task criteria."""
    return [
        r["goals"][0] for r in singles if r["tasks"] == [task] and meets_single_task_criteria(r)
    ]


def main(argv: list[str] | None = None) -> int:
    """Run the search of one grid; write its JSON and print a summary."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--scenario", choices=sorted(GRIDS), required=True)
    p.add_argument(
        "--regularisations", nargs="+", default=["torque_rate"], choices=list(REGULARISATIONS)
    )
    p.add_argument("--pairs", type=int, default=60, help="pairs sampled per regularisation")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--ik", type=int, default=5, help="static IK checks of the best pairs")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "probes" / "results")
    args = p.parse_args(argv)

    grid = GRIDS[args.scenario]
    base = grid["base"]
    kind = interference_kind(base)
    rng = np.random.default_rng(args.seed)
    results = {"scenario": args.scenario, "seed": args.seed, "regularisations": {}}
    start = time.perf_counter()
    with mp.get_context("spawn").Pool(args.workers) as pool:
        for reg in args.regularisations:
            jobs = [(reg, base, ["left_hand"], [g]) for g in grid["left"]]
            jobs += [(reg, base, ["right_hand"], [g]) for g in grid["right"]]
            singles = pool.map(_episode, jobs)
            ok_left, ok_right = (_reached_alone(singles, t) for t in ("left_hand", "right_hand"))
            pairs = list(itertools.product(ok_left, ok_right))
            if len(pairs) > args.pairs:
                idx = rng.choice(len(pairs), args.pairs, replace=False)
                pairs = [pairs[i] for i in sorted(idx)]
            both = pool.map(
                _episode, [(reg, base, ["left_hand", "right_hand"], list(pr)) for pr in pairs]
            )
            single_by_goal = {(tuple(r["tasks"]), tuple(r["goals"][0])): r for r in singles}
            candidates = []
            for r in both:
                lg, rg = (tuple(g) for g in r["goals"])
                el, er = r["final_errors"]["left_hand"], r["final_errors"]["right_hand"]
                sl = single_by_goal[(("left_hand",), lg)]
                sr = single_by_goal[(("right_hand",), rg)]
                cand = {
                    "left_goal": list(lg),
                    "right_goal": list(rg),
                    "alone": [sl["final_errors"]["left_hand"], sr["final_errors"]["right_hand"]],
                    "together": [el, er],
                    "together_fell": r["fell"],
                    "together_reason": r["termination_reason"],
                    "torso_final_left_alone": sl["torso_final"],
                    "torso_final_right_alone": sr["torso_final"],
                    "torso_final_together": r["torso_final"],
                }
                cand["torso_end_margin_alone"] = [sl["torso_end_margin"], sr["torso_end_margin"]]
                cand["torso_mid_left_alone"] = sl.get("torso_mid")
                cand["torso_mid_right_alone"] = sr.get("torso_mid")
                cand["interferes"] = interferes(r, kind)
                candidates.append(cand)
            for cand in sorted(candidates, key=lambda c: -max(c["together"]))[: args.ik]:
                if cand["interferes"] or kind == "configuration":
                    goals = np.array(cand["left_goal"]), np.array(cand["right_goal"])
                    cand["static_ik"] = static_ik(*goals)
                    cand["static_ik_torso_margin"] = static_ik(*goals, torso_margin=END_MARGIN)
            results["regularisations"][reg] = {
                "config": REGULARISATIONS[reg],
                "singles": singles,
                "n_left_reachable": len(ok_left),
                "n_right_reachable": len(ok_right),
                "candidates": candidates,
            }
            args.out.mkdir(parents=True, exist_ok=True)
            (args.out / f"find_goals_{args.scenario}.json").write_text(
                json.dumps(results, indent=1)
            )
            n_int = sum(c["interferes"] for c in candidates)
            print(
                f"[{time.perf_counter() - start:6.0f}s] {reg}: reachable L {len(ok_left)}/"
                f"{len(grid['left'])} R {len(ok_right)}/{len(grid['right'])}; pairs "
                f"{len(candidates)}, interfering {n_int}",
                flush=True,
            )
            for cand in sorted(candidates, key=lambda c: -max(c["together"]))[:5]:
                ik = cand.get("static_ik")
                ik_s = f" IK L {ik['left'] * 100:.1f} R {ik['right'] * 100:.1f} cm" if ik else ""
                print(
                    f"    L {cand['left_goal']} R {cand['right_goal']}: alone "
                    f"{cand['alone'][0] * 100:.1f}/{cand['alone'][1] * 100:.1f} together "
                    f"{cand['together'][0] * 100:.1f}/{cand['together'][1] * 100:.1f} cm"
                    f" {cand['together_reason'] or ''}{ik_s}",
                    flush=True,
                )
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"find_goals_{args.scenario}.json"
    path.write_text(json.dumps(results, indent=1))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
