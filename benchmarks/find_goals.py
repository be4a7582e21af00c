"""Systematic, seeded search of scenario goals and of the controller's joint regularisation.

SPEC section 7: the goals are not in the paper; they must make what the paper reports hold, and
the regularisation task decides whether configuration interference exists at all. For each
candidate regularisation (the same for every scenario) this script

1. screens single-hand goals on a grid (each hand with the standing task alone, < 2 cm);
2. pairs reachable left and right goals (a seeded sample) and runs both hands together;
3. for pairs where at least one hand ends > 5 cm away (test case 1) or both do (test case 2),
   checks joint reachability with a static whole-body IK (placo ``KinematicsSolver``: feet
   fixed, CoM over the feet, both palms on their goals, joint limits) and records the torso
   roll/yaw demands of each single-hand run (paper Fig. 4: opposing demands).

Every candidate's numbers go to ``benchmarks/results/find_goals.json``; the summary prints the
best candidates per scenario and regularisation. Run:

    python benchmarks/find_goals.py --scenario configuration --workers 2
    python benchmarks/find_goals.py --scenario workspace --workers 2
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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mtof_gym.analysis import static_ik  # noqa: E402
from mtof_gym.controller import CONTROLLER_VARIANTS, ControllerConfig  # noqa: E402
from mtof_gym.episode import EpisodeRunner, torso_margins  # noqa: E402
from mtof_gym.scenario import load_scenario  # noqa: E402

#: Candidate controllers (named variants of the package), the same for every scenario.
REGULARISATIONS = CONTROLLER_VARIANTS


def _grid(xs, ys, zs) -> list[tuple[float, float, float]]:
    """Every (x, y, z) goal of a box grid [m], x slowest."""
    return list(itertools.product(xs, ys, zs))


GRIDS = {
    # Round 2 (torque-rate controller): left goals in front, right goals behind, inside the region
    # where a single hand reaches with its torso off the stops.
    "configuration_v2": {
        "base": "MTOF-Configuration-v0",
        "left": _grid((0.30, 0.34, 0.38), (-0.05, 0.05, 0.15), (0.65, 0.75, 0.85)),
        "right": _grid((-0.02, -0.08, -0.14), (-0.10, -0.18, -0.26), (0.60, 0.70, 0.80)),
    },
    # Round 2, wider: left goals high or across the body, right goals low or high behind on
    # either side, to look for torso demands that go opposite ways (paper Fig. 4).
    "configuration_v2_cross": {
        "base": "MTOF-Configuration-v0",
        "left": _grid((0.30, 0.36), (-0.15, -0.05, 0.05, 0.15, 0.25), (0.70, 0.85, 0.95)),
        "right": _grid((-0.05, -0.12), (-0.30, -0.20, -0.10, 0.0), (0.55, 0.70, 0.85)),
    },
    # Round 2, fine: around the cross stage's interfering pairs (left high across the body,
    # right high behind), where the right hand alone was at the edge of its reach (2.0 cm).
    "configuration_v2_fine": {
        "base": "MTOF-Configuration-v0",
        "left": _grid((0.33, 0.36, 0.39), (-0.20, -0.15, -0.10), (0.80, 0.85, 0.90)),
        "right": _grid((-0.02, -0.05, -0.08), (-0.15, -0.10, -0.05, 0.0), (0.78, 0.82, 0.86)),
    },
    "workspace_v2": {
        "base": "MTOF-Workspace-v0",
        "left": _grid((0.0, 0.04, 0.08), (0.46, 0.49, 0.52), (0.6, 0.65, 0.7)),
        "right": [
            (x, -y, z)
            for x in (0.0, 0.04, 0.08)
            for y in (0.46, 0.49, 0.52)
            for z in (0.6, 0.65, 0.7)
        ],
    },
    "configuration": {
        "base": "MTOF-Configuration-v0",
        "left": _grid((0.35, 0.40, 0.45), (-0.05, 0.0, 0.05, 0.10), (0.70, 0.81, 0.90)),
        "right": _grid((-0.10, -0.15, -0.20), (-0.12, -0.18, -0.24), (0.65, 0.80)),
    },
    # Stage 2: a finer grid around the coarse stage's best near-misses (left high in front,
    # right low behind), where the damping-only controller came closest (4.1 / 4.5 cm together).
    "configuration_fine": {
        "base": "MTOF-Configuration-v0",
        "left": _grid((0.38, 0.40, 0.42, 0.44), (-0.10, -0.075, -0.05, -0.025), (0.86, 0.90, 0.94)),
        "right": _grid((-0.18, -0.20, -0.22), (-0.08, -0.10, -0.12, -0.14), (0.60, 0.65, 0.70)),
    },
    # Stage 3: right goals behind on either side and left goals across the front, to look for
    # single-hand runs whose torso roll / yaw go opposite ways (paper Fig. 4).
    "configuration_cross": {
        "base": "MTOF-Configuration-v0",
        "left": _grid((0.38, 0.42), (-0.10, 0.0, 0.10, 0.20), (0.75, 0.90)),
        "right": _grid((-0.15, -0.22), (-0.20, -0.10, 0.0, 0.10), (0.65, 0.80)),
    },
    "workspace": {
        "base": "MTOF-Workspace-v0",
        "left": [(x, y, 0.65) for x in (0.0, 0.06) for y in (0.40, 0.45, 0.50)],
        "right": [(x, -y, 0.65) for x in (-0.02, 0.04) for y in (0.40, 0.45, 0.50)],
    },
}


def controller_config(name: str) -> ControllerConfig:
    return ControllerConfig(**REGULARISATIONS[name])


_RUNNERS: dict = {}


def _episode(args):
    """Run one episode in a worker (runners cached per process and configuration)."""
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
    m = res.to_record()
    return {
        "regularisation": reg,
        "tasks": list(names),
        "goals": [list(g) for g in goals],
        "final_errors": res.final_errors,
        "errors_at_end_time": res.errors_at_end_time,
        "fell": res.fell,
        "termination_reason": res.recording.termination_reason,
        "cost": res.cost.total,
        "torso_final": res.recording.torso[-1].tolist(),
        "torso_mid": res.recording.torso[
            min(int(np.searchsorted(res.recording.t, 2.0)), res.recording.n_ticks - 1)
        ].tolist(),
        "peak_torso_roll": m["peak_torso_roll"],
        "peak_torso_yaw": m["peak_torso_yaw"],
        "foot_slip": m["foot_slip"],
        **torso_margins(res.recording),
    }


#: A single task must end with every torso joint at least this far from its stops [rad] and the
#: torso still (its largest change over the last second below HOLD_DRIFT [rad]).
END_MARGIN = 0.05
HOLD_DRIFT = 0.02


def _reached_alone(singles: list[dict], task: str) -> list:
    """Goals of the single-task runs of ``task`` that ended < 2 cm from the goal, standing, with
    the torso off its stops and still at the end."""
    return [
        r["goals"][0]
        for r in singles
        if r["tasks"] == [task]
        and r["final_errors"][task] < 0.02
        and r.get("termination_reason") is None
        and r.get("torso_end_margin", 1.0) >= END_MARGIN
        and r.get("hold_drift", 0.0) < HOLD_DRIFT
    ]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--scenario", choices=sorted(GRIDS), required=True)
    p.add_argument(
        "--regularisations", nargs="+", default=["torque_rate"], choices=list(REGULARISATIONS)
    )
    p.add_argument("--pairs", type=int, default=60, help="pairs sampled per regularisation")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--ik", type=int, default=5, help="static IK checks of the best pairs")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = p.parse_args(argv)

    grid = GRIDS[args.scenario]
    base = grid["base"]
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
                if args.scenario.startswith("configuration"):
                    cand["interferes"] = max(el, er) > 0.05
                else:
                    cand["interferes"] = min(el, er) > 0.05
                # Interference is an end state of a complete episode, not a fall or a failed QP.
                cand["interferes"] = bool(cand["interferes"] and r["termination_reason"] is None)
                candidates.append(cand)
            for cand in sorted(candidates, key=lambda c: -max(c["together"]))[: args.ik]:
                if cand["interferes"] or args.scenario.startswith("configuration"):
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
