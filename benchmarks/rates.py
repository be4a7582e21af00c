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

``--qp-settings`` applies THE RULE, unchanged, to the QP settings instead of the rates: at the
shipped rates, the reference is the controller as shipped before them
(``mtof_gym.defaults.PREVIOUS_QP_SETTINGS``), the candidates each change alone and both; a
change the rule does not admit is not shipped. It writes
``benchmarks/results/qp_settings/sweep.csv`` and ``verdicts.json``.

Writes ``benchmarks/results/rates/sweep.csv`` (one row per probe and candidate) and
``benchmarks/results/rates/rates.json`` (per candidate: admissible or not, each violation, wall
time, speed-up on the reference; the rule; the choice).

    python benchmarks/rates.py [--json] [--workers 2] [--random 20] [--scenarios ID ...]
        [--qp-settings]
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


def _with_options(kwargs: dict, options: dict | None) -> dict:
    """Env keyword arguments ``kwargs`` with a candidate's ``options`` on top (their
    ``controller_options`` merged into the env's own)."""
    out = dict(kwargs)
    for key, value in (options or {}).items():
        if key == "controller_options":
            out[key] = {**out.get(key, {}), **value}
        else:
            out[key] = value
    return out


def scenario_probes(
    env_id: str, qp: float, dt: float, n_random: int, options: dict | None = None
) -> list[dict]:
    """Every probe of one scenario at one candidate (runs in a worker); ``options``: further
    env keyword arguments of the candidate (e.g. ``controller_options``)."""
    import gymnasium as gym

    import mtof_gym  # noqa: F401

    rates = _with_options({"control_period": qp, "physics_dt": dt}, options)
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


def solution_probes(qp: float, dt: float, options: dict | None = None) -> list[dict]:
    """Every committed solution at one candidate, on the env it was optimised on."""
    import gymnasium as gym

    import mtof_gym  # noqa: F401
    from mtof_gym.run.readers import load_params

    rows = []
    for name, file, solution in committed_solutions():
        action, meta = load_params(file, solution)
        kwargs = {**meta.get("env_kwargs", {}), "control_period": qp, "physics_dt": dt}
        env = gym.make(meta["env_id"], **_with_options(kwargs, options))
        env.reset(seed=0)
        info, wall = _step(env, action)
        env.close()
        row = _probe_row(name, "deterministic", info, wall)
        row.update(scenario=meta["env_id"], control_period=qp, physics_dt=dt)
        rows.append(row)
    return rows


def _cost_close(cost: float, ref: float) -> bool:
    return abs(cost - ref) <= max(COST_RTOL * abs(ref), COST_ATOL)


def judge(
    sweep: pd.DataFrame,
    by: tuple[str, ...] = ("control_period", "physics_dt"),
    reference: tuple = REFERENCE,
) -> dict:
    """Each candidate against the reference, by THE RULE of the module docstring.

    Candidates are the groups of ``sweep`` by the columns ``by``; ``reference`` is the
    reference's values of those columns (the rates sweep: its QP period and physics step).
    """
    key = ["scenario", "probe"]
    is_ref = np.ones(len(sweep), dtype=bool)
    for column, value in zip(by, reference, strict=True):
        col = sweep[column]
        is_ref &= np.isclose(col, value) if isinstance(value, float) else (col == value)
    ref = sweep[is_ref].set_index(key)
    verdicts = {}
    for cand, rows in sweep.groupby(list(by)):
        cand = cand if isinstance(cand, tuple) else (cand,)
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
        labels = {"control_period": "control_period_s", "physics_dt": "physics_dt_s"}
        verdicts[cand] = {
            **{labels.get(c, c): v for c, v in zip(by, cand, strict=True)},
            "admissible": not violations,
            "violations": violations,
            "wall_s": float(rows.wall_s.sum()),
            "random_cost_close": [close, both],
        }
    ref_wall = next(v["wall_s"] for k, v in verdicts.items() if _same(k, reference))
    for v in verdicts.values():
        v["speedup_vs_reference"] = ref_wall / v["wall_s"]
    return verdicts


def _same(key: tuple, reference: tuple) -> bool:
    return all(
        math.isclose(k, r) if isinstance(r, float) else k == r
        for k, r in zip(key, reference, strict=True)
    )


def _job(args: tuple) -> list[dict]:
    kind, env_id, qp, dt, n_random, label, options = args
    if kind == "solutions":
        rows = solution_probes(qp, dt, options)
    else:
        rows = scenario_probes(env_id, qp, dt, n_random, options)
    if label is not None:
        for row in rows:
            row["settings"] = label
    return rows


def _sweep(jobs: list[tuple], workers: int) -> pd.DataFrame:
    t0 = time.perf_counter()
    rows = []
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for k, result in enumerate(pool.map(_job, jobs), 1):
            rows += result
            print(f"[{k}/{len(jobs)}] {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return pd.DataFrame(rows)


#: ``--qp-settings``: the reference is the controller as shipped before issue 30's QP settings.
QP_REFERENCE = "previous"
QP_OUT = ROOT / "benchmarks" / "results" / "qp_settings"


def qp_candidates() -> dict[str, dict]:
    """``--qp-settings``'s candidates, name -> ``controller_options``: the settings shipped
    before issue 30 (the reference), each change alone, and both."""
    return {
        QP_REFERENCE: {"eliminate_equalities": True, "contact_regularisation": 1e-8},
        "equalities_in_qp": {"eliminate_equalities": False, "contact_regularisation": 1e-8},
        "no_contact_regularisation": {"eliminate_equalities": True, "contact_regularisation": 0.0},
        "both": {"eliminate_equalities": False, "contact_regularisation": 0.0},
    }


def _largest_change(sweep: pd.DataFrame, name: str) -> float:
    """A candidate's largest relative cost change on the deterministic probes that complete at
    the reference and at the candidate, among changes over the rule's 1e-6 floor."""
    key = ["scenario", "probe"]
    ref = sweep[sweep.settings == QP_REFERENCE].set_index(key)
    rows = sweep[sweep.settings == name].set_index(key).loc[ref.index]
    ok = (rows.kind == "deterministic") & (rows.ending == "complete") & (ref.ending == "complete")
    change = (rows.cost[ok] - ref.cost[ok]).abs()
    rel = (change / ref.cost[ok].abs())[change > COST_ATOL]
    return float(rel.max()) if len(rel) else 0.0


def qp_settings(scenarios: list[str], n_random: int, workers: int, out: Path) -> int:
    """THE RULE applied to the QP settings at the shipped rates (the reference: the previous
    settings); writes ``sweep.csv`` and ``verdicts.json`` under ``out``. Returns 0 when every
    candidate is admissible."""
    qp, dt = REFERENCE
    cands = qp_candidates()
    # The compatibility threshold's extra episodes change no probe's ending, verdict or cost.
    opts = {name: {"controller_options": o, "compatibility": False} for name, o in cands.items()}
    jobs = [("scenario", s, qp, dt, n_random, c, opts[c]) for c in cands for s in scenarios]
    jobs += [("solutions", None, qp, dt, 0, c, opts[c]) for c in cands]
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    sweep = _sweep(jobs, workers)
    sweep.to_csv(out / "sweep.csv", index=False)
    verdicts = judge(sweep, by=("settings",), reference=(QP_REFERENCE,))
    summary = {
        "rule": __doc__.split("THE RULE")[1].split("The probes of a scenario")[0].strip(),
        "reference": QP_REFERENCE,
        "rates": {"control_period_s": qp, "physics_dt_s": dt},
        "probes_per_candidate": int(len(sweep) / len(verdicts)),
        "sweep_wall_s": time.perf_counter() - t0,
        "candidates": [],
    }
    for name, options in cands.items():
        v = verdicts[(name,)]
        v["controller_options"] = options
        v["largest_relative_cost_change"] = _largest_change(sweep, name)
        summary["candidates"].append(v)
    (out / "verdicts.json").write_text(json.dumps(summary, indent=1) + "\n")
    for v in summary["candidates"]:
        mark = "admissible" if v["admissible"] else f"{len(v['violations'])} violation(s)"
        print(
            f"{v['settings']}: {mark}; largest relative cost change "
            f"{v['largest_relative_cost_change']:.2e}; random probes' costs within 1 %: "
            f"{v['random_cost_close'][0]} of {v['random_cost_close'][1]}"
        )
        for line in v["violations"]:
            print(f"  {line}")
    return 0 if all(v["admissible"] for v in summary["candidates"]) else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--random", type=int, default=20, help="random probes per scenario")
    parser.add_argument("--scenarios", nargs="*", default=None)
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument(
        "--qp-settings",
        action="store_true",
        help="judge the QP settings at the shipped rates instead (benchmarks/results/qp_settings)",
    )
    args = parser.parse_args(argv)
    if args.workers < 1 or args.random < 0:
        parser.error(f"--workers {args.workers} / --random {args.random}: expected >= 1 / >= 0")
    import mtof_gym

    scenarios = args.scenarios or list(mtof_gym.SCENARIO_IDS)
    if args.qp_settings:
        return qp_settings(scenarios, args.random, args.workers, args.out or QP_OUT)
    out = args.out or OUT
    jobs = [
        ("scenario", s, qp, dt, args.random, None, None)
        for qp, dt in candidates()
        for s in scenarios
    ]
    jobs += [("solutions", None, qp, dt, 0, None, None) for qp, dt in candidates()]
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    sweep = _sweep(jobs, args.workers)
    sweep.to_csv(out / "sweep.csv", index=False)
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
    (out / "rates.json").write_text(json.dumps(summary, indent=1) + "\n")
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
