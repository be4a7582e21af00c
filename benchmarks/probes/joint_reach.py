"""Can the controller hold both palms on their goals at once? Test case 1's goal pairs, checked.

For the shipped configuration pair, and for every interfering pair that ``find_goals.py`` found
(each hand alone < 2 cm with the torso off its stops, both together a complete episode with at
least one hand > 5 cm), it runs ``mtof_gym.sim.holding.joint_ik`` twice, with the pelvis free (the
check the goals were chosen by) and with the pelvis orientation held as the controller's
standing task holds it, each from ``--starts`` postures. From each IK posture it then runs
``hold_configuration``: the simulator starts there with both references on the goals, and the
pair is *holdable* when both palms stay within 2 cm for ``--hold`` seconds.

A pair that is not holdable cannot be solved by any reference: the episode's hold settles into an
equilibrium of the controller, and none has both palms on the goals.

    python benchmarks/probes/joint_reach.py \\
        benchmarks/probes/results/find_goals_configuration_v2*.json \\
        --out benchmarks/probes/results/joint_reach_configuration.json
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from analysis import END_MARGIN

from mtof_gym.episode import REACHED
from mtof_gym.robots.spec import DEFAULT_ROBOT
from mtof_gym.run.rundir import write_json_atomic
from mtof_gym.scenarios.files import load_scenario
from mtof_gym.sim.holding import hold_configuration, holdable, joint_ik

ROOT = Path(__file__).resolve().parents[1]


def interfering_pairs(paths: list[Path]) -> list[dict]:
    """The configuration candidates of ``find_goals.py`` files that meet every criterion that
    needs no IK (unique goal pairs, the last file's entry kept)."""
    found = {}
    for path in paths:
        data = json.loads(path.read_text())
        for reg in data["regularisations"].values():
            for c in reg["candidates"]:
                # find_goals.py's own verdict (analysis.interferes) for the pair.
                if (
                    c["interferes"]
                    and max(c["alone"]) < REACHED
                    and min(c.get("torso_end_margin_alone", [1.0])) >= END_MARGIN
                ):
                    key = (tuple(c["left_goal"]), tuple(c["right_goal"]))
                    found[key] = {
                        "left_goal": c["left_goal"],
                        "right_goal": c["right_goal"],
                        "alone": c["alone"],
                        "together": c["together"],
                        "source": path.name,
                    }
    return list(found.values())


def check(pair: dict, starts: int, hold: float, seed: int) -> dict:
    """Both IKs and their holds for one pair (on ``pair["robot"]``, the iCub by default)."""
    out = dict(pair)
    robot = pair.get("robot", DEFAULT_ROBOT)
    others = pair.get("others", {})
    goals = {"left_hand": pair["left_goal"], "right_hand": pair["right_goal"], **others}
    for label, weight in (("pelvis_free", 0.0), ("pelvis_held", 1.0)):
        ik = joint_ik(
            pair["left_goal"], pair["right_goal"], starts=starts, seed=seed,
            pelvis_weight=weight, robot=robot, others=others,
        )  # fmt: skip
        h = hold_configuration(ik["q"], goals, duration=hold, robot=robot)
        out[label] = {
            "ik_errors": [ik["left"], ik["right"], *ik["others"].values()],
            "ik_pelvis_turn": ik["pelvis_turn"],
            "ik_torso": ik["torso"],
            "ik_start": ik["start"],
            "hold_final_errors": [h["final_errors"][k] for k in goals],
            "hold_termination": h["termination_reason"],
            "hold_torso_end": h["torso_end"],
            "hold_pelvis_turn_end": h["pelvis_turn_end"],
            "holdable": holdable(h),
        }
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("results", nargs="*", type=Path, help="find_goals.py result files")
    p.add_argument("--starts", type=int, default=16, help="IK starting postures per pair")
    p.add_argument("--hold", type=float, default=3.0, help="hold from the IK posture [s]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--ids", nargs="+", default=["MTOF-Configuration-v0"],
        help="scenarios whose two palm goals are checked first, each on its own robot",
    )  # fmt: skip
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks/probes/results/joint_reach.json")
    args = p.parse_args(argv)
    shipped = []
    for env_id in args.ids:
        scenario = load_scenario(env_id)
        others = {  # the scenario's other frame goals (the chest, the head), held too
            t.key: [float(x) for x in t.goal]
            for t in scenario.optimised_tasks
            if t.key in ("chest", "head")
        }
        shipped.append(
            {
                "left_goal": [float(x) for x in scenario.task("left_hand").goal],
                "right_goal": [float(x) for x in scenario.task("right_hand").goal],
                "others": others,
                "source": env_id,
                "robot": scenario.robot,
            }
        )
    pairs = [*shipped, *interfering_pairs(args.results)]
    print(f"{len(pairs)} pairs (the scenarios' first)", flush=True)
    rows = []
    with ProcessPoolExecutor(args.workers) as pool:
        futures = [pool.submit(check, pair, args.starts, args.hold, args.seed) for pair in pairs]
        for k, f in enumerate(futures):
            rows.append(f.result())
            r = rows[-1]
            print(
                f"{k:3d} {r['left_goal']} {r['right_goal']}: IK pelvis free "
                f"{max(r['pelvis_free']['ik_errors']) * 100:.1f} cm (turn "
                f"{r['pelvis_free']['ik_pelvis_turn']:.2f} rad, holdable "
                f"{r['pelvis_free']['holdable']}), pelvis held "
                f"{max(r['pelvis_held']['ik_errors']) * 100:.1f} cm (holdable "
                f"{r['pelvis_held']['holdable']})",
                flush=True,
            )
    summary = {
        "pairs": len(rows),
        "ik_reached_pelvis_free": sum(max(r["pelvis_free"]["ik_errors"]) < 0.01 for r in rows),
        "holdable_pelvis_free": sum(r["pelvis_free"]["holdable"] for r in rows),
        "ik_reached_pelvis_held": sum(max(r["pelvis_held"]["ik_errors"]) < 0.01 for r in rows),
        "holdable_pelvis_held": sum(r["pelvis_held"]["holdable"] for r in rows),
        "holdable_either": sum(
            r["pelvis_free"]["holdable"] or r["pelvis_held"]["holdable"] for r in rows
        ),
    }
    write_json_atomic(
        args.out,
        {
            "starts": args.starts,
            "hold": args.hold,
            "seed": args.seed,
            "sources": [p.name for p in args.results],
            "summary": summary,
            "pairs": rows,
        },
    )
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
