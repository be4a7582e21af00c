"""Rank the candidates of a find_goals.py run against SPEC section 7's criteria.

For test case 1 every interfering pair gets the static whole-body IK check, and the single-hand
runs' final torso roll / yaw are compared (opposite signs = the paper's Fig. 4 opposing demands).
Score (higher is better): margin under 2 cm alone, margin over 5 cm together, IK reachability.

    python benchmarks/rank_goals.py benchmarks/results/find_goals_configuration_fine.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from find_goals import static_ik


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    path = Path(argv[0])
    data = json.loads(path.read_text())
    config = data["scenario"].startswith("configuration")
    ranked = []
    for reg, res in data["regularisations"].items():
        for c in res["candidates"]:
            if not c["interferes"] or max(c["alone"]) >= 0.02:
                continue
            if config:
                ik = c.get("static_ik") or static_ik(
                    np.array(c["left_goal"]), np.array(c["right_goal"])
                )
                c["static_ik"] = ik
                if max(ik["left"], ik["right"]) >= 0.01:
                    continue
                lt, rt = c["torso_final_left_alone"], c["torso_final_right_alone"]
                c["opposing_roll"] = bool(np.sign(lt[1]) != np.sign(rt[1]))
                c["opposing_yaw"] = bool(np.sign(lt[2]) != np.sign(rt[2]))
            worst_together = max(c["together"]) if config else min(c["together"])
            c["score"] = min(0.02 - max(c["alone"]), worst_together - 0.05)
            ranked.append((c["score"], reg, c))
    ranked.sort(key=lambda r: -r[0])
    out = [{"regularisation": reg, **c} for _, reg, c in ranked]
    (path.parent / (path.stem + "_ranked.json")).write_text(json.dumps(out, indent=1))
    for score, reg, c in ranked[:10]:
        extra = ""
        if config:
            extra = (
                f" opposing roll {c['opposing_roll']} yaw {c['opposing_yaw']};"
                f" torso L {np.round(c['torso_final_left_alone'], 2).tolist()}"
                f" R {np.round(c['torso_final_right_alone'], 2).tolist()}"
            )
        print(
            f"{score * 100:5.2f} {reg:8s} L {c['left_goal']} R {c['right_goal']} alone "
            f"{c['alone'][0] * 100:.1f}/{c['alone'][1] * 100:.1f} together "
            f"{c['together'][0] * 100:.1f}/{c['together'][1] * 100:.1f} cm;{extra}"
        )
    print(f"{len(ranked)} candidates meet every criterion")
    return 0


if __name__ == "__main__":
    sys.exit(main())
