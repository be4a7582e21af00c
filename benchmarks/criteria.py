"""Criteria beyond eq. 10: what adding a named cost term changes in the optimised solution.

Each case is one resumable run of ``mtof_gym.run.optimize.run_optimization`` (PI^BB, popsize 8, seed
0, the env's recommended sigma, the full update budget, no threshold, no restore step) with the
env option ``cost={...}``; its final mean is then replayed with the recording on and measured
with every term of ``mtof_gym.cost`` whatever the run optimised:

- the palms' distances to their goals at their tasks' own end times and at the end;
- ``energy`` (mean squared joint torque relative to its limit, over the motion);
- the closest approach of any joint to a stop and the ``joint_limits`` barrier;
- the smallest margin of the centre of pressure inside the support polygon and ``balance``.

The four demonstrations compare the cases, each judged on the run's final mean (a run's result,
as declared for every table before the v1 re-runs; its best sample told is recorded beside, and
judged beside under "demonstrations_best"). The cases run on the v2 ids; each replaces the
scenario's cost by its own weights, so of the scenario only its tasks, goals, instance 1 and
success rule (v1's, unchanged in v2) enter:

1. test case 1 with ``punctuality`` added: both palms reached by the settled rule (within 2 cm
   from 4.5 s to the end), with and without balance on top;
2. test case 2 without deactivation with ``punctuality``: the optimiser's own result attains the
   right goal (within 2 cm at its end time, 3 s);
3. test case 1 with ``energy`` added (two weights): lower energy than with eq. 10 alone, at
   equal success (every goal eq. 10 alone reaches after the hold, reached too);
4. test case 1 with ``balance`` added: a larger centre-of-pressure margin than with eq. 10 alone,
   and than with punctuality alone when added to punctuality.

    python benchmarks/criteria.py [--updates 25] [--workers 2] [--out benchmarks/results/criteria]
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mtof_gym.cost import (
    COST_TERMS,
    compatibility_cost,
    cost_terms,
    joint_margins,
    support_margins,
)
from mtof_gym.episode import REACHED
from mtof_gym.run.evaluators import EnvSpec
from mtof_gym.run.optimize import run_optimization

ROOT = Path(__file__).resolve().parents[1]

#: name -> (env id, cost weights). The energy weight puts the term at the scale of eq. 10 on the
#: fitted reaches (energy ~0.23, eq. 10 ~0.06); balance likewise (~0.39).
CASES: dict[str, tuple[str, dict[str, float]]] = {
    "tc1_eq10": ("MTOF-Configuration-v2", {"eq10": 1.0}),
    "tc1_punctuality": ("MTOF-Configuration-v2", {"eq10": 1.0, "punctuality": 1.0}),
    "tc1_energy": ("MTOF-Configuration-v2", {"eq10": 1.0, "energy": 0.1}),
    "tc1_energy_low": ("MTOF-Configuration-v2", {"eq10": 1.0, "energy": 0.02}),
    "tc1_balance": ("MTOF-Configuration-v2", {"eq10": 1.0, "balance": 0.1}),
    # Punctual reaches are brisk and take the centre of pressure near the edge of the feet:
    # balance on top of punctuality.
    "tc1_punctuality_balance": (
        "MTOF-Configuration-v2",
        {"eq10": 1.0, "punctuality": 1.0, "balance": 0.1},
    ),
    # A fifth of that balance weight: how much of the punctuality survives a light margin term.
    "tc1_punctuality_balance_low": (
        "MTOF-Configuration-v2",
        {"eq10": 1.0, "punctuality": 1.0, "balance": 0.02},
    ),
    "tc2_eq10": ("MTOF-Workspace-v2", {"eq10": 1.0}),
    "tc2_punctuality": ("MTOF-Workspace-v2", {"eq10": 1.0, "punctuality": 1.0}),
}


def measure(env_id: str, action: np.ndarray, env_kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """Replay ``action`` with the recording on and measure it with every cost term."""
    kwargs = {k: v for k, v in env_kwargs.items() if k != "cost"}
    env = EnvSpec(env_id, {**kwargs, "record": True}).make()
    try:
        _, _, _, _, info = env.step(np.asarray(action, dtype=float))
        base = env.unwrapped
        rec = info["recording"]
        tasks = base.scenario.tasks
        names = {t.key: t.name for t in tasks}
        eq10 = compatibility_cost(rec, names, goal_weight=base.runner.goal_weight)
        terms = cost_terms(
            rec,
            eq10,
            COST_TERMS,
            goals=base.runner.goals,
            durations=[t.duration for t in tasks],
            goal_weight=base.runner.goal_weight,
            rule_errors=[info["rule_errors"][n] for n in base.scenario.success_goals],
        )
    finally:
        env.close()
    motion = rec.t >= 0
    return {
        "complete": info["termination_reason"] is None,
        "terms": terms,
        "errors_at_end_time": info["errors_at_end_time"],
        "final_errors": info["final_errors"],
        "goals_reached": info["goals_reached"],
        "time_to_reach": info["time_to_reach"],
        "success": info["success"],
        "attained_at_end_time": {n: e < REACHED for n, e in info["errors_at_end_time"].items()},
        "closest_joint_approach": float(joint_margins(rec)[motion].min()),
        "min_support_margin": float(support_margins(rec)[motion].min()),
    }


def run_case(name: str, args: argparse.Namespace) -> dict[str, Any]:
    env_id, weights = CASES[name]
    env_kwargs = {"cost": weights, **args.env_kwargs}
    result = run_optimization(
        env_id,
        optimizer="pibb",
        updates=args.updates,
        popsize=args.popsize,
        seed=0,
        workers=args.workers,
        backend="process" if args.workers > 1 else "serial",
        out=args.out / name,
        resume=True,
        env_kwargs=env_kwargs,
        progress=False,
        stop_on_success=False,  # the paper's fixed number of updates
    )
    before = measure(env_id, np.zeros_like(result.mean), args.env_kwargs)
    after = measure(env_id, result.mean, args.env_kwargs)
    # The optimiser's incumbent: the best sample told, by the cost the run optimised (the
    # recommendation of a noise-free black-box run, pycma's xbest); the simulation is
    # deterministic, so its replay is the episode that was scored.
    best = None if result.best is None else measure(env_id, result.best.x, args.env_kwargs)
    print(
        f"{name}: cost {result.initial_cost:.4f} -> {result.cost_of_mean:.4f}; at end time "
        + ", ".join(f"{n} {100 * e:.1f} cm" for n, e in after["errors_at_end_time"].items())
        + f"; energy {after['terms']['energy']:.4f}; CoP margin "
        f"{100 * after['min_support_margin']:.2f} cm",
        file=sys.stderr,
        flush=True,
    )
    return {
        "env_id": env_id,
        "cost": weights,
        "updates": result.updates,
        "rollouts": result.evaluations,
        "cost_of_mean": {"before": result.initial_cost, "after": result.cost_of_mean},
        "best_cost": None if result.best is None else float(result.best.cost),
        "before": before,
        "after": after,
        "best": best,
    }


def demonstrations(
    cases: Mapping[str, Mapping[str, Any]], solution: str = "after"
) -> dict[str, dict[str, Any]]:
    """The four demonstrations' verdicts from the measured cases (missing cases are skipped).

    Args:
        cases: case name -> its record (``run_case``).
        solution: which solution of each run is judged: "after" (the final mean) or "best" (the
            best sample told).
    """
    if solution not in ("after", "best"):
        raise ValueError(f"solution={solution!r}: expected 'after' or 'best'")
    cases = {n: dict(c, after=c[solution]) for n, c in cases.items() if c.get(solution)}
    out: dict[str, dict[str, Any]] = {}
    if "tc1_punctuality" in cases:
        after = cases["tc1_punctuality"]["after"]
        out["tc1_punctuality_both_settled"] = {
            "holds": bool(after["complete"] and after["success"]),
            "time_to_reach": after["time_to_reach"],
            "errors_at_end_time": after["errors_at_end_time"],
            "eq10_alone": cases.get("tc1_eq10", {}).get("after", {}).get("time_to_reach"),
            # The cases that add balance to punctuality, for the record (the verdict is the
            # punctuality case's): the low one is MTOF-Configuration-v1's declared cost
            # (v2's adds the rule term).
            "with_balance": {
                name: {
                    "success": cases[name]["after"]["success"],
                    "time_to_reach": cases[name]["after"]["time_to_reach"],
                }
                for name in ("tc1_punctuality_balance", "tc1_punctuality_balance_low")
                if name in cases
            },
        }
    if "tc2_punctuality" in cases:
        after = cases["tc2_punctuality"]["after"]
        out["tc2_punctuality_right_attained_at_3s"] = {
            "holds": bool(after["complete"] and after["attained_at_end_time"]["right_hand"]),
            "right_error_at_3s": after["errors_at_end_time"]["right_hand"],
            "eq10_alone": cases.get("tc2_eq10", {})
            .get("after", {})
            .get("errors_at_end_time", {})
            .get("right_hand"),
        }
    for name in ("tc1_energy", "tc1_energy_low"):
        if not {name, "tc1_eq10"} <= set(cases):
            continue
        e, b = cases[name]["after"], cases["tc1_eq10"]["after"]
        out[f"{name}_lower_at_equal_success"] = {
            "holds": bool(
                e["terms"]["energy"] < b["terms"]["energy"]
                and all(e["goals_reached"][n] >= r for n, r in b["goals_reached"].items())
                and e["complete"]
            ),
            "energy": e["terms"]["energy"],
            "energy_eq10_alone": b["terms"]["energy"],
            "goals_reached": e["goals_reached"],
            "goals_reached_eq10_alone": b["goals_reached"],
        }
    for name, base in (
        ("tc1_balance", "tc1_eq10"),
        ("tc1_punctuality_balance", "tc1_punctuality"),
    ):
        if not {name, base} <= set(cases):
            continue
        e, b = cases[name]["after"], cases[base]["after"]
        out[f"{name}_larger_cop_margin"] = {
            "holds": bool(e["min_support_margin"] > b["min_support_margin"] and e["complete"]),
            "compared_with": base,
            "min_support_margin": e["min_support_margin"],
            "min_support_margin_without_balance": b["min_support_margin"],
            "final_errors": e["final_errors"],
            "final_errors_without_balance": b["final_errors"],
            "errors_at_end_time": e["errors_at_end_time"],
        }
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    parser.add_argument(
        "--updates", type=int, default=25, help="update budget of the cases run (25; a budget "
        "above a finished run's continues it)"
    )  # fmt: skip
    parser.add_argument("--popsize", type=int, default=8)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "criteria")
    parser.add_argument(
        "--env", dest="env_kwargs", type=json.loads, default={}, help="extra env options (JSON)"
    )
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    file = args.out / "criteria.json"
    cases = json.loads(file.read_text())["cases"] if file.is_file() else {}
    cases.update({name: run_case(name, args) for name in args.cases})  # the others kept
    summary = {
        "settings": {"popsize": args.popsize, "optimizer": "pibb", "seed": 0},
        "cases": {name: cases[name] for name in CASES if name in cases},
        "solution": "the final mean (the best sample told is judged beside: demonstrations_best)",
        "demonstrations": demonstrations(cases),
        "demonstrations_best": demonstrations(cases, "best"),
    }
    file.write_text(json.dumps(summary, indent=1) + "\n")
    print({name: d["holds"] for name, d in summary["demonstrations"].items()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
