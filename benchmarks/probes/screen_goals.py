"""Test case 1's last criterion for candidate goal pairs: does a short optimisation remove the
interference?

Reads the candidate pairs of ``find_goals.py`` result files and keeps those that meet every
criterion that needs no optimisation (``analysis``): each hand alone < 2 cm with the
torso >= 0.05 rad from its stops at the end, both together interfering (at least one > 5 cm in
a complete episode), and jointly reachable (static IK within 1 cm, with the torso kept
``--torso-margin`` from its stops). It ranks them by ``analysis.interference_margin``
and, for the best ``--top``, runs PI^BB (``mtof_gym.run.optimize.run_optimization``, the scenario's
recommended sigma, popsize ``--popsize``) for ``--updates`` updates. A pair is *solved* when
the final mean reaches both goals. Every screened pair's numbers go to ``--out``, solved or not.

    python benchmarks/probes/screen_goals.py \\
        benchmarks/probes/results/find_goals_configuration_v2_fine.json \\
        --top 6 --updates 25 --out benchmarks/probes/results/screen_goals_configuration.json
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
from analysis import (
    END_MARGIN,
    InterferenceKind,
    interference_kind,
    interference_margin,
    jointly_reachable,
)

from mtof_gym.episode import REACHED
from mtof_gym.run.optimize import run_optimization
from mtof_gym.scenarios.files import load_scenario
from mtof_gym.sim.holding import static_ik


def qualifying(
    paths: list[Path], torso_margin: float, kind: InterferenceKind = "configuration"
) -> list[dict]:
    """Candidates meeting every criterion that needs no optimisation, best margins first.

    Joint reachability is checked by the static IK with the torso kept ``torso_margin`` [rad]
    from its stops (computed here where the search did not), as the single tasks must be.

    Args:
        paths: ``find_goals.py`` result files.
        torso_margin: the torso margin of the IK check [rad].
        kind: the interference the pairs are to show (decides their score).

    Returns:
        One dict per goal pair (the last file's if several have it): the candidate, its
        ``source`` file name, ``static_ik_torso_margin`` and ``score`` [m].
    """
    found = []
    for path in paths:
        data = json.loads(path.read_text())
        for reg in data["regularisations"].values():
            for c in reg["candidates"]:
                if not (
                    c["interferes"]
                    and max(c["alone"]) < REACHED
                    and min(c.get("torso_end_margin_alone", [1.0])) >= END_MARGIN
                ):
                    continue
                ik = static_ik(
                    np.array(c["left_goal"]), np.array(c["right_goal"]), torso_margin=torso_margin
                )
                if not jointly_reachable(ik):
                    continue
                c = dict(c, source=path.name, static_ik_torso_margin=ik)
                c["score"] = interference_margin(c["alone"], c["together"], kind)
                found.append(c)
    unique = {(tuple(c["left_goal"]), tuple(c["right_goal"])): c for c in found}
    return sorted(unique.values(), key=lambda c: -c["score"])


def scenario_file(base_id: str, left: list[float], right: list[float], directory: Path) -> Path:
    """A copy of a shipped two-hand scenario with other goals, as a new TOML file in
    ``directory``."""
    base = load_scenario(base_id)
    lines = [
        f'id = "MTOF-Screen-v0"\ndescription = "goal screening"\nrobot = "{base.robot}"',
        f"hold = {base.hold!r}\ndeactivation = {str(base.deactivation).lower()}",
        f"recommended_sigma = {base.recommended_sigma!r}",
    ]
    for task, goal in zip(base.tasks, (left, right), strict=True):
        lines.append(
            f'\n[[tasks]]\nname = "{task.name}"\nframe = "{task.frame}"\n'
            f"goal = [{', '.join(repr(float(g)) for g in goal)}]\nduration = {task.duration!r}"
        )
    path = directory / f"screen_{len(list(directory.iterdir()))}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def main(argv: list[str] | None = None) -> int:
    """Screen the best qualifying pairs; write ``--out`` after each."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("results", nargs="+", type=Path, help="find_goals.py result files")
    p.add_argument("--base", default="MTOF-Configuration-v0")
    p.add_argument("--top", type=int, default=6)
    p.add_argument("--updates", type=int, default=25)
    p.add_argument("--popsize", type=int, default=8)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--torso-margin", type=float, default=END_MARGIN, help="of the IK [rad]")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    candidates = qualifying(args.results, args.torso_margin, interference_kind(args.base))
    print(f"{len(candidates)} qualifying pairs; screening the best {args.top}", flush=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for c in candidates[: args.top]:
            path = scenario_file(args.base, c["left_goal"], c["right_goal"], tmp)
            res = run_optimization(
                "MTOF-Scenario-v0",
                updates=args.updates,
                popsize=args.popsize,
                seed=args.seed,
                workers=args.workers,
                out=tmp / f"run_{len(rows)}",
                env_kwargs={"scenario": str(path)},
                progress=False,
                stop_on_success=False,  # the paper's fixed number of updates
            )
            rec = res.mean_record
            names = ("left_hand", "right_hand")
            row = {
                "left_goal": c["left_goal"],
                "right_goal": c["right_goal"],
                "source": c["source"],
                "alone": c["alone"],
                "together": c["together"],
                "static_ik_torso_margin": [
                    c["static_ik_torso_margin"]["left"],
                    c["static_ik_torso_margin"]["right"],
                ],
                "torso_end_margin_alone": c["torso_end_margin_alone"],
                "cost_before": res.initial_cost,
                "cost_after": res.cost_of_mean,
                "final_errors_after": dict(rec["final_errors"]),
                "solved": bool(all(rec["goals_reached"][n] for n in names)),
                "rollouts": res.evaluations,
            }
            rows.append(row)
            print(
                f"L {row['left_goal']} R {row['right_goal']}: together "
                f"{row['together'][0] * 100:.1f}/{row['together'][1] * 100:.1f} cm; after "
                + "/".join(f"{e * 100:.1f}" for e in row["final_errors_after"].values())
                + f" cm, cost {row['cost_before']:.4f} -> {row['cost_after']:.4f}"
                + (" SOLVED" if row["solved"] else ""),
                flush=True,
            )
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(
                json.dumps(
                    {
                        "settings": vars(args)
                        | {"results": [str(r) for r in args.results], "out": str(args.out)},
                        "n_qualifying": len(candidates),
                        "screened": rows,
                    },
                    indent=1,
                )
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
