"""Interference check of the shipped scenarios, without any optimisation.

For each scenario and each combination (standing alone; standing + left; standing + right;
standing + both) it runs the straight-line minimum-jerk reaches and reports the final palm-to-goal
distance of each hand, its mean tracking error, the peak torso roll and yaw, the fraction of
ticks with a torso joint within 0.02 rad of a stop (``torso_limit_fraction``), the torso's
change over the last second (``hold_drift``) and its smallest margin to a stop at the end
(``torso_end_margin``), the foot slip, the waist height error and whether the robot fell; then
it evaluates the criteria of the scenarios:

- the robot never falls; standing alone keeps the waist within 1 cm of its height;
- each single hand reaches its goal (< 2 cm), with its torso off the stops at the end (every
  torso joint >= 0.05 rad from a stop) and still over the last second (< 0.02 rad);
- both together do not (configuration: at least one hand > 5 cm; workspace: both > 5 cm);
- configuration: both goals are jointly reachable (static whole-body IK, see find_goals.py).

    python benchmarks/interference.py --json > benchmarks/results/interference.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mtof_gym import ENV_IDS  # noqa: E402
from mtof_gym.analysis import static_ik  # noqa: E402
from mtof_gym.episode import REACHED, EpisodeRunner, torso_margins  # noqa: E402
from mtof_gym.robot import assets  # noqa: E402
from mtof_gym.scenario import load_scenario  # noqa: E402
from mtof_gym.simulation import Simulator  # noqa: E402

NOT_REACHED = 0.05  # [m] SPEC section 7
SIDES = {"left_hand": "left", "right_hand": "right"}


def standing_alone(duration: float) -> dict:
    """The standing task alone (no hand task) for a scenario's episode length."""
    sim = Simulator(assets(), hands=())
    n = sim.n_ticks(duration)
    rec = sim.rollout(np.zeros((0, n, 3, 3)))
    feet0 = rec.feet[:, :1, :2]
    motion = rec.t >= 0
    return {
        "fell": rec.fell,
        "termination_reason": rec.termination_reason,
        "waist_height_error": float(np.abs(rec.waist[:, 2] - rec.waist[0, 2]).max()),
        "foot_slip": float(np.linalg.norm(rec.feet[:, :, :2] - feet0, axis=2).max()),
        "peak_torso_roll": float(np.abs(rec.torso[motion, 1]).max()),
        "peak_torso_yaw": float(np.abs(rec.torso[motion, 2]).max()),
        "torso_max_drift": float(np.abs(rec.torso - rec.torso[0]).max()),
        **torso_margins(rec),
        "hands": {},
    }


def combination(scenario, names: list[str]) -> dict:
    runner = EpisodeRunner(scenario.with_tasks(names))
    result = runner.run()
    m = result.to_record()
    out = {
        k: m[k]
        for k in (
            "fell",
            "termination_reason",
            "waist_height_error",
            "foot_slip",
            "peak_torso_roll",
            "peak_torso_yaw",
            "cost",
            "torso_limit_fraction",
            "hold_drift",
            "torso_end_margin",
            "qp_failure_detail",
            "joint_limit_relaxations",
        )
    }
    out["hands"] = {
        SIDES[name]: {
            "final_error": result.final_errors[name],
            "error_at_end_time": result.errors_at_end_time[name],
            "mean_tracking_error": result.mean_tracking_errors[name],
            "deactivated_at": result.deactivated[name],
        }
        for name in names
    }
    rec = result.recording
    joints = ("pitch", "roll", "yaw")
    out["torso_final"] = dict(zip(joints, rec.torso[-1].tolist(), strict=True))
    # The torso's demand while the tasks move (paper Fig. 4): its angles at mid-motion.
    mid = int(np.searchsorted(rec.t, 0.5 * max(t.duration for t in scenario.tasks)))
    out["torso_mid_motion"] = dict(
        zip(joints, rec.torso[min(mid, rec.n_ticks - 1)].tolist(), strict=True)
    )
    return out


def run_scenario(env_id: str) -> dict:
    sc = load_scenario(env_id)
    res = {"standing": standing_alone(sc.duration)}
    res["left"] = combination(sc, ["left_hand"])
    res["right"] = combination(sc, ["right_hand"])
    res["both"] = combination(sc, ["left_hand", "right_hand"])
    both = [res["both"]["hands"][s]["final_error"] for s in ("left", "right")]
    crit = {
        "never_falls": not any(res[c]["fell"] for c in res),
        "standing_waist_within_1cm": res["standing"]["waist_height_error"] < 0.01,
        "left_alone_reaches": res["left"]["hands"]["left"]["final_error"] < REACHED,
        "right_alone_reaches": res["right"]["hands"]["right"]["final_error"] < REACHED,
        # A single task alone must not need a saturated torso, and must end with it still.
        "singles_hold_drift_below_0.02": all(
            res[c]["hold_drift"] < 0.02 for c in ("left", "right")
        ),
        "singles_torso_end_margin_at_least_0.05": all(
            res[c]["torso_end_margin"] >= 0.05 for c in ("left", "right")
        ),
    }
    if env_id == "MTOF-Configuration-v0":
        crit["both_at_least_one_not_reached"] = max(both) > NOT_REACHED
        goals = {t.name: np.array(t.goal) for t in sc.tasks}
        ik = static_ik(goals["left_hand"], goals["right_hand"])
        res["joint_reachability"] = {"method": "static whole-body IK (placo)", **ik}
        crit["jointly_reachable"] = max(ik["left"], ik["right"]) < 0.01
        # ... and without a saturated torso (the margin the single tasks keep).
        ik_m = static_ik(goals["left_hand"], goals["right_hand"], torso_margin=0.05)
        res["joint_reachability_torso_margin_0.05"] = ik_m
        crit["jointly_reachable_torso_off_stops"] = max(ik_m["left"], ik_m["right"]) < 0.01
        # Paper Fig. 4: the single-hand runs pull the torso roll / yaw in opposite directions,
        # read at mid-motion (the demand while the hands move); the final angles are reported too.
        lt, rt = res["left"]["torso_mid_motion"], res["right"]["torso_mid_motion"]
        crit["opposing_torso_roll"] = bool(np.sign(lt["roll"]) != np.sign(rt["roll"]))
        crit["opposing_torso_yaw"] = bool(np.sign(lt["yaw"]) != np.sign(rt["yaw"]))
        lf, rf = res["left"]["torso_final"], res["right"]["torso_final"]
        res["opposing_torso_at_end"] = {
            j: bool(np.sign(lf[j]) != np.sign(rf[j])) for j in ("roll", "yaw")
        }
    else:
        crit["both_neither_reached"] = min(both) > NOT_REACHED
    res["criteria"] = crit
    res["all_criteria_hold"] = all(crit.values())
    return res


def main(argv=None) -> int:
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
