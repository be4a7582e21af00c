"""Rank the candidate goal pairs of a ``find_goals.py`` run by how clearly they meet the criteria.

Reads one ``find_goals_<grid>.json`` and keeps the pairs that interfere (see
``analysis.interferes``) with each hand alone under 2 cm. For configuration grids a pair
must also be jointly reachable (``analysis.jointly_reachable``: the static whole-body IK
puts both palms within 1 cm; the IK is run here for the pairs the search did not check), and
the single-hand runs' final torso roll / yaw are compared (``analysis.opposing_torso``:
opposite signs are the opposing demands of the paper's Fig. 4). The score
(``analysis.interference_margin``, higher is better) is the smaller of the margin under
2 cm alone and the margin over 5 cm together.

Writes the kept pairs, best first, to ``<input stem>_ranked.json`` beside the input and prints
the ten best.

    python benchmarks/probes/rank_goals.py \\
        benchmarks/probes/results/find_goals_configuration_v2_fine.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from analysis import (
    interference_kind,
    interference_margin,
    jointly_reachable,
    opposing_torso,
)

from mtof_gym.episode import REACHED
from mtof_gym.sim.holding import static_ik


def rank(data: dict) -> list[dict]:
    """The candidates of a ``find_goals.py`` result that meet every criterion, best first.

    Args:
        data: the parsed ``find_goals_<grid>.json``; candidates without ``static_ik`` get it.

    Returns:
        Each kept candidate with its ``regularisation`` and ``score`` [m] (and, for
        configuration grids, ``static_ik``, ``opposing_roll`` and ``opposing_yaw``).
    """
    kind = interference_kind(data["scenario"])
    ranked = []
    for reg, res in data["regularisations"].items():
        for c in res["candidates"]:
            if not c["interferes"] or max(c["alone"]) >= REACHED:
                continue
            if kind == "configuration":
                ik = c.get("static_ik") or static_ik(
                    np.array(c["left_goal"]), np.array(c["right_goal"])
                )
                c["static_ik"] = ik
                if not jointly_reachable(ik):
                    continue
                opposing = opposing_torso(c["torso_final_left_alone"], c["torso_final_right_alone"])
                c["opposing_roll"], c["opposing_yaw"] = opposing["roll"], opposing["yaw"]
            c["score"] = interference_margin(c["alone"], c["together"], kind)
            ranked.append({"regularisation": reg, **c})
    ranked.sort(key=lambda c: -c["score"])
    return ranked


def main(argv: list[str] | None = None) -> int:
    """Rank one result file; write ``<stem>_ranked.json`` and print the best candidates."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("results", type=Path, help="a find_goals.py result file")
    args = p.parse_args(argv)
    path: Path = args.results
    data = json.loads(path.read_text())
    ranked = rank(data)
    config = interference_kind(data["scenario"]) == "configuration"
    (path.parent / (path.stem + "_ranked.json")).write_text(json.dumps(ranked, indent=1))
    for c in ranked[:10]:
        extra = ""
        if config:
            extra = (
                f" opposing roll {c['opposing_roll']} yaw {c['opposing_yaw']};"
                f" torso L {np.round(c['torso_final_left_alone'], 2).tolist()}"
                f" R {np.round(c['torso_final_right_alone'], 2).tolist()}"
            )
        print(
            f"{c['score'] * 100:5.2f} {c['regularisation']:8s} L {c['left_goal']} "
            f"R {c['right_goal']} alone {c['alone'][0] * 100:.1f}/{c['alone'][1] * 100:.1f} "
            f"together {c['together'][0] * 100:.1f}/{c['together'][1] * 100:.1f} cm;{extra}"
        )
    print(f"{len(ranked)} candidates meet every criterion")
    return 0


if __name__ == "__main__":
    sys.exit(main())
