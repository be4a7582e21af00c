"""Which QP period and physics step to ship: a sweep judged by a rule fixed before it ran.

THE RULE (written and committed before the first sweep was run; never changed after):

The reference is the QP every 2 ms on 1 ms physics steps (the defaults up to this sweep). A
candidate (QP period, physics step) is *admissible* when, over every probe below of every shipped
scenario:

- Deterministic probes (standing, each task alone, each pair of tasks, action 0, every committed
  optimised solution):
  1. every probe ends as at the reference (complete, fall, qp_failure or non_finite);
  2. every verdict equals the reference's: the scenario's success and each task's
     ``goals_reached``;
  3. every probe that completes costs within 1 % of the reference's cost, or within 1e-6 m^2 of
     it (1 mm RMS: below that, a cost difference is no difference in any result).
- Random probes (20 seeded Gaussian actions per scenario at its recommended sigma), which sample
  the edge where references start to fail their QP and where a discretisation may tip a single
  episode either way:
  4. in every scenario, the ending and the success verdict both equal the reference's for at
     least 18 of the 20;
  5. of the random probes that complete at both rates, at least 90 % cost within 1 % (or 1e-6).

The fastest admissible candidate (the least total wall time over the sweep's probes) ships as the
default. Candidates: QP periods 2, 4, 5, 8, 10 ms on physics steps of 1 and 2 ms (every pair
where the QP period is a multiple of the physics step).

The probes of a scenario:
- ``standing``: every task held where it starts for the scenario's duration (the standing drift);
- ``alone:<task>``: each optimised task alone with the standing task (action 0);
- ``pair:<a>+<b>``: each pair of optimised tasks (only where a scenario has more than two);
- ``action0``: the scenario itself, the fitted straight-line tasks;
- ``random:<i>``: Gaussian actions, seeded by the scenario id and i, clipped to the box;
- ``solution:<run>`` / ``best:<run>``: every committed run's final mean (its ``params.json``)
  and best sample told (its checkpoint), on the env (and cost) it was optimised on.

Writes ``benchmarks/results/rates/sweep.csv`` (one row per probe and candidate) and
``benchmarks/results/rates/rates.json`` (per candidate: admissible or not, each violation, wall
time, speed-up on the reference; the rule; the choice).

    python benchmarks/rates.py [--json] [--workers 2] [--random 20] [--scenarios ID ...]
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time
import zlib
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "rates"
REFERENCE = (2e-3, 1e-3)
QP_PERIODS = (2e-3, 4e-3, 5e-3, 8e-3, 10e-3)
PHYSICS_STEPS = (1e-3, 2e-3)
COST_RTOL, COST_ATOL = 0.01, 1e-6
RANDOM_AGREE, RANDOM_COST_SHARE = 18, 0.9


def candidates() -> list[tuple[float, float]]:
    """Every (QP period, physics step) pair whose period is a multiple of the step [s]."""
    pairs = []
    for qp, dt in itertools.product(QP_PERIODS, PHYSICS_STEPS):
        ratio = qp / dt
        if abs(ratio - round(ratio)) < 1e-9:
            pairs.append((qp, dt))
    return pairs


def committed_solutions() -> list[tuple[str, Path, str]]:
    """(probe name, run file, solution) of every committed optimised run."""
    out = []
    results = ROOT / "benchmarks" / "results"
    for params in sorted(results.rglob("params.json")):
        run = params.parent
        name = str(run.relative_to(results))
        out.append((f"solution:{name}", params, "mean"))
        if (run / "checkpoint.json").is_file():
            out.append((f"best:{name}", run / "checkpoint.json", "best"))
    return out


def _probe_row(name: str, kind: str, record: dict, wall: float) -> dict:
    return {
        "probe": name,
        "kind": kind,
        "cost": record["cost"],
        "ending": record["termination_reason"] or "complete",
        "success": bool(record["success"]),
        "goals_reached": json.dumps(record["goals_reached"], sort_keys=True),
        "final_errors": json.dumps(record["final_errors"], sort_keys=True),
        "errors_at_end_time": json.dumps(record["errors_at_end_time"], sort_keys=True),
        "qp_failures": record["qp_failures"],
        "wall_s": wall,
    }


def _step(env, action) -> tuple[dict, float]:
    t0 = time.perf_counter()
    _, _, _, _, info = env.step(np.asarray(action, dtype=float))
    return info, time.perf_counter() - t0


def scenario_probes(env_id: str, qp: float, dt: float, n_random: int) -> list[dict]:
    """Every probe of one scenario at one candidate (runs in a worker)."""
    import gymnasium as gym

    import mtof_gym  # noqa: F401

    rates = {"control_period": qp, "physics_dt": dt}
    env = gym.make(env_id, **rates)
    env.reset(seed=0)
    base = env.unwrapped.base_scenario
    starts = env.unwrapped.runner.starts
    rows = []

    def run(name, kind, scenario, action=None):
        e = env if scenario is None else gym.make("MTOF-Scenario-v0", scenario=scenario, **rates)
        e.reset(seed=0)
        a = np.zeros(e.action_space.shape) if action is None else action
        info, wall = _step(e, a)
        rows.append(_probe_row(name, kind, info, wall))
        if e is not env:
            e.close()

    held = base.with_goals({t.name: starts[i] for i, t in enumerate(base.tasks)})
    run("standing", "deterministic", held)
    names = [t.name for t in base.optimised_tasks]
    for name in names:
        run(f"alone:{name}", "deterministic", base.with_tasks([name]))
    if len(names) > 2:
        for a, b in itertools.combinations(names, 2):
            run(f"pair:{a}+{b}", "deterministic", base.with_tasks([a, b]))
    run("action0", "deterministic", None)
    sigma = env.unwrapped.recommended_sigma
    shape = env.action_space.shape
    for i in range(n_random):
        rng = np.random.default_rng([zlib.crc32(env_id.encode()), i])
        run(f"random:{i}", "random", None, np.clip(rng.normal(0.0, sigma, shape), -1, 1))
    env.close()
    for row in rows:
        row.update(scenario=env_id, control_period=qp, physics_dt=dt)
    return rows


def solution_probes(qp: float, dt: float) -> list[dict]:
    """Every committed solution at one candidate, on the env it was optimised on."""
    import gymnasium as gym

    import mtof_gym  # noqa: F401
    from mtof_gym.run.optimize import load_params

    rows = []
    for name, file, solution in committed_solutions():
        action, meta = load_params(file, solution)
        env = gym.make(
            meta["env_id"], **meta.get("env_kwargs", {}), control_period=qp, physics_dt=dt
        )
        env.reset(seed=0)
        info, wall = _step(env, action)
        env.close()
        row = _probe_row(name, "deterministic", info, wall)
        row.update(scenario=meta["env_id"], control_period=qp, physics_dt=dt)
        rows.append(row)
    return rows


def _cost_close(cost: float, ref: float) -> bool:
    return abs(cost - ref) <= max(COST_RTOL * abs(ref), COST_ATOL)


def judge(sweep: pd.DataFrame) -> dict:
    """Each candidate against the reference, by THE RULE of the module docstring."""
    key = ["scenario", "probe"]
    ref = sweep[
        np.isclose(sweep.control_period, REFERENCE[0]) & np.isclose(sweep.physics_dt, REFERENCE[1])
    ].set_index(key)
    verdicts = {}
    for (qp, dt), rows in sweep.groupby(["control_period", "physics_dt"]):
        rows = rows.set_index(key).loc[ref.index]
        violations = []
        det = rows.kind == "deterministic"
        for (scenario, probe), row in rows[det].iterrows():
            r = ref.loc[(scenario, probe)]
            where = f"{scenario} {probe}"
            if row.ending != r.ending:
                violations.append(f"rule 1: {where} ends {row.ending}, reference {r.ending}")
                continue
            if row.success != r.success or row.goals_reached != r.goals_reached:
                violations.append(
                    f"rule 2: {where} success {row.success} goals {row.goals_reached}, "
                    f"reference {r.success} {r.goals_reached}"
                )
            if row.ending == "complete" and not _cost_close(row.cost, r.cost):
                violations.append(f"rule 3: {where} cost {row.cost:.6g}, reference {r.cost:.6g}")
        rnd = rows[~det]
        close, both = 0, 0
        for scenario, group in rnd.groupby(level=0):
            agree = 0
            for (sc, probe), row in group.iterrows():
                r = ref.loc[(sc, probe)]
                agree += int(row.ending == r.ending and row.success == r.success)
                if row.ending == "complete" and r.ending == "complete":
                    both += 1
                    close += int(_cost_close(row.cost, r.cost))
            if agree < min(RANDOM_AGREE, len(group)):
                violations.append(
                    f"rule 4: {scenario}: {agree} of {len(group)} random probes end and succeed "
                    "as at the reference"
                )
        if both and close / both < RANDOM_COST_SHARE:
            violations.append(
                f"rule 5: {close} of {both} random probes complete at both rates cost within 1 %"
            )
        verdicts[(qp, dt)] = {
            "control_period_s": qp,
            "physics_dt_s": dt,
            "admissible": not violations,
            "violations": violations,
            "wall_s": float(rows.wall_s.sum()),
            "random_cost_close": [close, both],
        }
    ref_wall = verdicts[REFERENCE]["wall_s"]
    for v in verdicts.values():
        v["speedup_vs_reference"] = ref_wall / v["wall_s"]
    return verdicts


def _job(args: tuple) -> list[dict]:
    kind, env_id, qp, dt, n_random = args
    if kind == "solutions":
        return solution_probes(qp, dt)
    return scenario_probes(env_id, qp, dt, n_random)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--random", type=int, default=20, help="random probes per scenario")
    parser.add_argument("--scenarios", nargs="*", default=None)
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    import mtof_gym

    scenarios = args.scenarios or list(mtof_gym.SCENARIO_IDS)
    jobs = [("scenario", s, qp, dt, args.random) for qp, dt in candidates() for s in scenarios]
    jobs += [("solutions", None, qp, dt, 0) for qp, dt in candidates()]
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows = []
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        for k, result in enumerate(pool.map(_job, jobs), 1):
            rows += result
            print(f"[{k}/{len(jobs)}] {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    sweep = pd.DataFrame(rows)
    sweep.to_csv(args.out / "sweep.csv", index=False)
    verdicts = judge(sweep)
    admissible = [v for v in verdicts.values() if v["admissible"]]
    chosen = min(admissible, key=lambda v: v["wall_s"])
    summary = {
        "rule": __doc__.split("THE RULE")[1].split("The probes of a scenario")[0].strip(),
        "reference": {"control_period_s": REFERENCE[0], "physics_dt_s": REFERENCE[1]},
        "chosen": {k: chosen[k] for k in ("control_period_s", "physics_dt_s")},
        "probes_per_candidate": int(len(sweep) / len(verdicts)),
        "sweep_wall_s": time.perf_counter() - t0,
        "candidates": sorted(verdicts.values(), key=lambda v: v["wall_s"]),
    }
    (args.out / "rates.json").write_text(json.dumps(summary, indent=1) + "\n")
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        for v in summary["candidates"]:
            mark = "admissible" if v["admissible"] else f"{len(v['violations'])} violation(s)"
            print(
                f"QP {v['control_period_s'] * 1e3:g} ms, physics {v['physics_dt_s'] * 1e3:g} ms:"
                f" {v['speedup_vs_reference']:.2f}x, {mark}"
            )
        print(f"chosen: {summary['chosen']}")
    return 0 if math.isfinite(chosen["wall_s"]) else 1


if __name__ == "__main__":
    sys.exit(main())
