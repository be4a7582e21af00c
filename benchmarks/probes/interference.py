"""Interference check of the shipped scenarios, without any optimisation.

For each scenario and each combination (standing alone; standing + left; standing + right;
standing + both) it runs the straight-line minimum-jerk reaches and reports, from each episode's
record (``EpisodeResult.to_record()``), the final palm-to-goal distance of each hand, its mean
tracking error, the peak torso roll and yaw, the fraction of ticks with a torso joint within
0.02 rad of a stop (``torso_limit_fraction``), the torso's change over the last second
(``hold_drift``) and its smallest margin to a stop at the end (``torso_end_margin``), the foot
slip, the waist height error and whether the robot fell. It then evaluates the criteria of the
scenarios' goals (``analysis.scenario_criteria``):

- the robot never falls; standing alone keeps the waist within 1 cm of its height;
- each single hand reaches its goal (< 2 cm), with its torso off the stops at the end (every
  torso joint >= 0.05 rad from a stop) and still over the last second (< 0.02 rad);
- both together do not (configuration: at least one hand > 5 cm; workspace: both > 5 cm);
- configuration: both goals are jointly reachable by static whole-body IK
  (``analysis.static_ik``), with the torso free and kept 0.05 rad from its stops,
  and *holdable*: started in the best posture of an IK that holds the pelvis orientation as
  the standing task does (``mtof_gym.sim.holding.joint_ik``, 16 starts), the controller keeps
  both palms within 2 cm of their goals for 3 s (``hold_configuration``).

``all_criteria_hold`` is their conjunction. For the configuration scenario it also reports
whether the single-hand runs pull the torso roll / yaw in opposite directions (the paper's
Fig. 4), at mid-motion and at the end; that is an observation, not a criterion.

    python benchmarks/probes/interference.py --json > benchmarks/probes/results/interference.json
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
from analysis import (
    END_MARGIN,
    interference_kind,
    opposing_torso,
    scenario_criteria,
    standing_episode,
    torso_at,
    torso_drift,
)

from mtof_gym import ENV_IDS
from mtof_gym.episode import EpisodeRunner
from mtof_gym.scenarios.files import load_scenario
from mtof_gym.scenarios.scenario import Scenario
from mtof_gym.sim.holding import hold_configuration, joint_ik, pelvis_turn, static_ik

SIDES = {"left_hand": "left", "right_hand": "right"}
JOINTS = ("pitch", "roll", "yaw")
#: Keys of an episode record reported per combination.
REPORTED = (
    "fell",
    "termination_reason",
    "waist_height_error",
    "foot_slip",
    "peak_torso_roll",
    "peak_torso_yaw",
    "torso_limit_fraction",
    "hold_drift",
    "torso_end_margin",
)


def standing_alone(duration: float) -> dict:
    """The standing task alone (no hand task) for a scenario's episode length."""
    result = standing_episode(duration)
    record = result.to_record()
    return {
        **{k: record[k] for k in REPORTED},
        "torso_max_drift": torso_drift(result.recording),
        "hands": {},
    }


def combination(scenario: Scenario, names: list[str]) -> tuple[dict, dict]:
    """Some of a scenario's hand tasks with the standing task, straight-line reaches.

    Returns:
        The reported figures (per hand under ``hands``; the torso at the end and at mid-motion)
        and the episode's record.
    """
    result = EpisodeRunner(scenario.with_tasks(names)).run()
    record = result.to_record()
    out = {
        k: record[k] for k in (*REPORTED, "cost", "qp_failure_detail", "joint_limit_relaxations")
    }
    out["hands"] = {
        SIDES[name]: {
            "final_error": record["final_errors"][name],
            "error_at_end_time": record["errors_at_end_time"][name],
            "mean_tracking_error": record["mean_tracking_errors"][name],
            "deactivated_at": record["deactivated"][name],
        }
        for name in names
    }
    rec = result.recording
    out["torso_final"] = dict(zip(JOINTS, rec.torso[-1].tolist(), strict=True))
    # The torso's demand while the tasks move (paper Fig. 4): its angles at mid-motion.
    mid = 0.5 * max(t.duration for t in scenario.tasks)
    out["torso_mid_motion"] = dict(zip(JOINTS, torso_at(rec, mid), strict=True))
    return out, record


def run_scenario(env_id: str, scenario: Scenario | None = None) -> dict:
    """Every combination of a scenario, and the criteria of its goals.

    Args:
        env_id: a shipped scenario's id; it decides the interference the goals must show.
        scenario: the tasks to check (default: the shipped scenario ``env_id``), e.g. the
            shipped tasks with other goals; its tasks must be named "left_hand", "right_hand".
    """
    sc = load_scenario(env_id) if scenario is None else scenario
    kind = interference_kind(env_id)
    res: dict = {"standing": standing_alone(sc.duration)}
    records = {}
    for combo, names in (
        ("left", ["left_hand"]),
        ("right", ["right_hand"]),
        ("both", ["left_hand", "right_hand"]),
    ):
        res[combo], records[combo] = combination(sc, names)
    ik = ik_margin = hold = None
    if kind == "configuration":
        goals = {t.name: np.array(t.goal) for t in sc.tasks}
        ik = static_ik(goals["left_hand"], goals["right_hand"])
        res["joint_reachability"] = {"method": "static whole-body IK (placo)", **ik}
        # ... and without a saturated torso (the margin the single tasks keep).
        ik_margin = static_ik(goals["left_hand"], goals["right_hand"], torso_margin=END_MARGIN)
        res["joint_reachability_torso_margin_0.05"] = ik_margin
        # ... and held by the controller itself (the pelvis orientation held, as it holds it).
        held = joint_ik(goals["left_hand"], goals["right_hand"], pelvis_weight=1.0)
        hold = hold_configuration(held["q"], goals)
        res["jointly_holdable"] = {
            "ik_errors": [held["left"], held["right"]],
            "ik_pelvis_turn": held["pelvis_turn"],
            # the pelvis turn of the IK above (pelvis free), which the controller does not keep
            "ik_pelvis_free_turn": pelvis_turn(ik["q"]),
            **hold,
        }
        # Paper Fig. 4: do the single-hand runs pull the torso roll / yaw in opposite
        # directions? Read at mid-motion (the demand while the hands move) and at the end.
        for when, key in (("mid_motion", "torso_mid_motion"), ("at_end", "torso_final")):
            lt, rt = (tuple(res[c][key][j] for j in JOINTS) for c in ("left", "right"))
            res[f"opposing_torso_{when}"] = opposing_torso(lt, rt)
    res["criteria"] = scenario_criteria(
        kind,
        standing=res["standing"],
        left=records["left"],
        right=records["right"],
        both=records["both"],
        ik=ik,
        ik_torso_margin=ik_margin,
        hold=hold,
    )
    res["all_criteria_hold"] = all(res["criteria"].values())
    return res


def main(argv: list[str] | None = None) -> int:
    """Run the check; print a summary, or with ``--json`` the full results."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--json", action="store_true", help="print JSON only")
    p.add_argument("--scenarios", nargs="+", default=list(ENV_IDS), choices=list(ENV_IDS))
    args = p.parse_args(argv)
    out = {env_id: run_scenario(env_id) for env_id in args.scenarios}
    if args.json:
        print(json.dumps(out, indent=1))
        return 0
    for env_id, res in out.items():
        print(env_id)
        for combo in ("standing", "left", "right", "both"):
            r = res[combo]
            hands = ", ".join(
                f"{s} {h['final_error'] * 100:.1f} cm (track {h['mean_tracking_error'] * 100:.1f})"
                for s, h in r["hands"].items()
            )
            print(
                f"  {combo:8s} fell={r['fell']!s:5s} waist {r['waist_height_error'] * 1000:.1f} mm"
                f" slip {r['foot_slip'] * 1000:.1f} mm roll {r['peak_torso_roll']:.2f}"
                f" yaw {r['peak_torso_yaw']:.2f}  {hands}"
            )
        print("  criteria:", res["criteria"])
        for key in ("opposing_torso_mid_motion", "opposing_torso_at_end"):
            if key in res:
                print(f"  {key}:", res[key])
    return 0


if __name__ == "__main__":
    sys.exit(main())
