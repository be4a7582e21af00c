"""The ``mtof`` commands: what each does with its parsed arguments, and what it prints."""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from mtof_gym.cli.args import UsageError, as_usage, collect_env_kwargs, env_spec, one_line
from mtof_gym.defaults import DEFAULT_BUDGET
from mtof_gym.errors import RenderUnavailable, VideoUnavailable
from mtof_gym.registration import ENV_ID_CHOICES, GENERIC_ID, SCENARIO_IDS


def _print_json(data: Any) -> None:
    from mtof_gym.run.rundir import plain_json

    print(json.dumps(plain_json(data), indent=1))


def _cm(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{100 * float(value):.2f}"


def _yes_no(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return "yes" if bool(value) else "no"


def _task_names(record: dict[str, Any]) -> list[str]:
    return list(record["final_errors"])


# ------------------------------------------------------------------------------------------------
# commands


def cmd_optimize(args: argparse.Namespace) -> int:
    from mtof_gym.run.optimize import run_optimization
    from mtof_gym.run.plotting import plot_results
    from mtof_gym.run.render import render_run
    from mtof_gym.run.settings import check_sigma

    kwargs = collect_env_kwargs(args)
    env_spec(args.id, kwargs)
    as_usage(check_sigma, args.sigma)
    out = Path(args.out) if args.out else None  # None: runs/<the scenario's own id>-...
    start = time.perf_counter()
    budget, updates = args.budget, args.updates
    if budget is None and updates is None:
        budget = DEFAULT_BUDGET
    if updates is None:  # a rollout budget alone bounds the run
        updates = _UNBOUNDED_UPDATES if budget is not None else 15
    result = run_optimization(
        args.id,
        optimizer=args.optimizer,
        updates=updates,
        budget=budget,
        target=args.target,
        stop_on_success=not args.keep_going,
        popsize=args.popsize,
        seed=args.seed,
        workers=args.workers,
        backend=args.backend,
        out=out,
        resume=args.resume,
        threshold=args.threshold,
        threshold_margin=args.margin,
        sigma=args.sigma,
        env_kwargs=kwargs,
        progress=not args.quiet,
        ray_address=args.ray_address,
    )
    for line in _summary(args, result, time.perf_counter() - start):
        print(line)
    print(f"plot: {plot_results(result.out)}")
    if args.restore:  # a handful of episodes: serial is as fast as starting workers
        _restore(result.out, tolerance=args.tolerance, backend="serial", workers=None, trials=False)
    if args.no_render:
        return 0
    try:
        for path in render_run(result.out, video=False):
            print(f"render: {path}")
    except RenderUnavailable as exc:
        print(f"render skipped: {exc}")
    return 0


#: The update budget of a run bounded by its rollout budget alone (``--budget`` without
#: ``--updates``).
_UNBOUNDED_UPDATES = 10**6


def _summary(args: argparse.Namespace, result, seconds: float) -> list[str]:
    """The end of ``mtof optimize``: found or not, when, the cost before and after, each task's
    time to reach and final error, and where the files are."""
    res = result.result
    record = res["record"]
    where = f"rollout {res['evaluation']} of {result.evaluations}"
    if res["success"]:
        head = (
            f"found: an action that meets the scenario's success rule, at {where} "
            f"({seconds:.0f} s in this call)"
        )
    else:
        why = {
            "budget": "its budget",
            "optimizer": "the optimiser's own stop",
            "callback": "a callback",
            "threshold": "the cost of the mean reaching the threshold",
            "target": "the target cost",
        }.get(result.stop_reason, result.stop_reason)
        head = (
            f"not found: no evaluated action meets the scenario's success rule in "
            f"{result.evaluations} rollouts ({why}, {seconds:.0f} s in this call)"
        )
    if result.stop_reason == "target":
        head += f"; target cost {result.target:.4g} met"
    lines = [head]
    lines.append(
        f"cost: {result.initial_cost:.4g} (action 0) -> {res['cost']:.4g} (the result, {where}); "
        f"the final mean costs {result.cost_of_mean:.4g}"
    )
    reach = record.get("time_to_reach") or {}
    for name, error in (record.get("final_errors") or {}).items():
        t = reach.get(name)
        when = "never under 2 cm to the end" if t is None else f"reached at {t:.2f} s"
        lines.append(f"  {name}: {when}, final error {_cm(error)} cm")
    if not res["success"] and result.stop_reason in ("budget", "optimizer"):
        more = max(2 * result.evaluations, result.evaluations + 100)
        lines.append(f"go on: mtof optimize {args.id} --out {result.out} --resume --budget {more}")
    lines.append(
        f"files: {result.out}/ (params.json: the result; mean.json: the final mean; "
        "results.csv: every rollout)"
    )
    return lines


def cmd_evaluate(args: argparse.Namespace) -> int:
    import pandas as pd

    from mtof_gym.run.evaluators import evaluate_action
    from mtof_gym.run.readers import load_params

    if args.id not in ENV_ID_CHOICES:  # before reading --params, for the clearer message
        collect_env_kwargs(args)
    columns: dict[str, np.ndarray | None] = {"before": None}
    title = f"{args.id}: the fitted tasks (action 0)"
    meta: dict[str, Any] = {}
    if (args.best or args.mean) and args.params is None:
        flag = "--best" if args.best else "--mean"
        raise UsageError(f"{flag} needs --params (the run whose parameters to evaluate)")
    if args.params is not None:
        solution = "best" if args.best else ("mean" if args.mean else "result")
        action, meta = load_params(args.params, solution)
        if meta.get("env_id", args.id) != args.id:
            raise UsageError(f"{args.params} holds parameters of {meta['env_id']}, not {args.id}")
        columns["best" if args.best else "after"] = action
        update = f", update {meta['update']}" if "update" in meta else ""
        title += (
            f" vs {args.params}{update}"
            + {"best": " (its best sample)", "mean": " (its final mean)", "result": ""}[solution]
        )
    kwargs = collect_env_kwargs(args, meta.get("env_kwargs"))
    env = env_spec(args.id, kwargs).make()
    try:
        dim = env.action_space.shape[0]
        records = {}
        for label, action in columns.items():
            if action is not None and action.shape != (dim,):
                raise UsageError(
                    f"{args.params}: {action.size} parameters, but {args.id} takes {dim}"
                )
            records[label] = evaluate_action(env, np.zeros(dim) if action is None else action)
    finally:
        env.close()
    if args.json:
        _print_json({"id": args.id, "params": args.params, **records})
        return 0
    table = {}
    for label, rec in records.items():
        col = {
            "cost": f"{rec['cost']:.4g}",
            "trajectory cost": f"{rec['trajectory_cost']:.4g}",
            "goal cost": f"{rec['goal_cost']:.4g}",
        }
        for n in _task_names(rec):
            col[f"{n} final error [cm]"] = _cm(rec["final_errors"][n])
            col[f"{n} error at its end time [cm]"] = _cm(rec["errors_at_end_time"][n])
            col[f"{n} reached"] = _yes_no(rec["goals_reached"][n])
        col["fell"] = _yes_no(rec["fell"])
        col["termination"] = rec["termination_reason"] or "complete"
        table[label] = col
    print(title)
    print(pd.DataFrame(table).to_string())
    return 0


def cmd_list(args: argparse.Namespace) -> int:
    import pandas as pd

    from mtof_gym.registration import LEGACY_IDS
    from mtof_gym.scenarios.files import load_scenario
    from mtof_gym.scenarios.witness import status
    from mtof_gym.tasks.dmp import DEFAULT_N_BASIS, PARAM_GROUPS

    rows = []
    for env_id in SCENARIO_IDS:  # the generic ids take a file
        sc = load_scenario(env_id)
        dims = 3 * len(PARAM_GROUPS) * DEFAULT_N_BASIS  # per task: x, y, z; groups; kernels
        rows.append(
            {
                "id": env_id,
                "robot": sc.robot,
                "tasks": [t.name for t in sc.optimised_tasks],
                "action_dim": dims * len(sc.optimised_tasks),
                "version": "legacy" if env_id in LEGACY_IDS else "current",
                "status": status(env_id),
                "success": sc.success_criterion,
                "recommended_sigma": sc.recommended_sigma,
            }
        )
    if args.json:
        _print_json(rows)
        return 0
    table = pd.DataFrame(rows).drop(columns=["recommended_sigma", "success"])
    table["tasks"] = table["tasks"].map(", ".join)
    print(table.to_string(index=False))
    print("status: graded (a witness solves it, action 0 does not), tutorial (action 0 solves")
    print("it), open (no witness known); legacy ids are kept at their last definition")
    print(f"{GENERIC_ID} --scenario FILE: your own scenario file (a file without a [cost] table")
    print("costs eq. 10 + 0.1 rule; MTOF-Scenario-v0 gives it eq. 10 alone, as before v2)")
    return 0


def cmd_robot(args: argparse.Namespace) -> int:
    from mtof_gym.robots.assets import assets
    from mtof_gym.robots.reach import measure_palm_reach

    robot = assets(args.name)
    spec = robot.spec
    facts = {
        "name": robot.name,
        "source": spec.source,
        "joints": len(robot.joint_names),
        "base": robot.base_frame,
        "frames": dict(robot.frames),
        "torso_joints": list(spec.torso_joints),
        "fall_height": spec.fall_height,
        "reach": {
            # Radius rounded up, standing palm to the millimetre, as the robot files keep them.
            side: {
                "radius": math.ceil(r.radius * 1e3) / 1e3,
                "standing": [round(x, 3) for x in r.standing],
            }
            for side, r in (
                (side, measure_palm_reach(robot, frame))
                for side, frame in robot.hand_frames.items()
            )
        },
    }
    if args.json:
        _print_json(facts)
        return 0
    for key, value in facts.items():
        if key != "reach":
            print(f"{key}: {value}")
    print("[reach] table for the robot file (measured from the model):")
    for side, r in facts["reach"].items():
        print(f"{side} = {{ radius = {r['radius']}, standing = {r['standing']} }}")
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from mtof_gym.run.plotting import plot_results

    print(plot_results(args.dir, args.out))
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    from mtof_gym.render import check_video_encoder
    from mtof_gym.run.render import render_run

    video = not args.no_video
    if video:
        try:
            check_video_encoder()
        except VideoUnavailable as exc:  # the PNG all the same
            print(f"video skipped: {one_line(exc)}")
            video = False
    try:
        for path in render_run(args.dir, args.out, frames=args.frames, size=args.size, video=video):
            print(path)
    except RenderUnavailable as exc:
        print(f"render skipped: {exc}")
    return 0


def _restore(run, *, tolerance: float, backend: str, workers: int | None, trials: bool) -> None:
    """Run the restore step on a run's parameters and print what it did."""
    from mtof_gym.run.restore import restore_run

    workers = workers if backend != "serial" else None
    result, path = restore_run(run, tolerance=tolerance, backend=backend, workers=workers)
    for t in result.trials if trials else ():
        verdict = "restored" if t["accepted"] else "kept" if t["complete"] else "kept (fails)"
        print(
            f"round {t['round']}: {t['task']} back to its fitted reach -> cost {t['cost']:.4g}"
            f" ({verdict})"
        )
    rec = result.record
    reached = ", ".join(
        f"{n} {_yes_no(rec['goals_reached'][n])} "
        f"(at its end time {_cm(rec['errors_at_end_time'][n])} cm)"
        for n in _task_names(rec)
    )
    restored = ", ".join(result.restored) or "none"
    print(
        f"restored: {restored}; cost {result.initial_cost:.4g} -> {result.cost:.4g} "
        f"(tolerance {result.tolerance:g}); goals reached: {reached}"
    )
    print(f"restored params: {path}")


def cmd_restore(args: argparse.Namespace) -> int:
    _restore(
        args.run,
        tolerance=args.tolerance,
        backend=args.backend,
        workers=args.workers,
        trials=True,
    )
    return 0


def cmd_diagnose(args: argparse.Namespace) -> int:
    import pandas as pd

    from mtof_gym.run.backends import make_evaluator
    from mtof_gym.run.compatibility import interference_table, pair_verdicts
    from mtof_gym.run.evaluators import available_cores
    from mtof_gym.run.instances import holding_check

    spec = env_spec(args.id, collect_env_kwargs(args))
    env = spec.make()
    scenario = env.unwrapped.base_scenario
    names = [t.name for t in scenario.optimised_tasks]
    if args.backend == "serial":
        evaluator = make_evaluator("serial", spec, workers=args.workers, env=env)
    else:
        env.close()
        combos = len(names) * (len(names) + 1) // 2
        workers = args.workers or min(combos, available_cores())
        evaluator = make_evaluator(args.backend, spec, workers=workers)
    with evaluator:
        df = interference_table(evaluator, scenario)
    hold = holding_check(scenario) if args.hold else None
    if args.json:
        rows = [{k: v for k, v in r.items() if v == v} for r in df.to_dict("records")]
        out = {"id": args.id, "combinations": rows, "pairs": pair_verdicts(df)}
        _print_json(out if hold is None else {**out, "hold": hold})
        return 0
    table = pd.DataFrame({"tasks (+ standing)": df["tasks"]})
    table["cost"] = df["cost"].map(lambda v: f"{v:.4g}")
    table["sum alone"] = df["sum_alone"].map(lambda v: f"{v:.4g}")
    for n in names:
        table[f"{n} error [cm]"] = df[f"final_errors.{n}"].map(_cm)
        table[f"{n} reached"] = df[f"goals_reached.{n}"].map(_yes_no)
    table["end"] = df["termination_reason"].map(lambda r: r if isinstance(r, str) else "complete")
    print(f"{args.id}: each optimised task alone and each pair, fitted DMPs")
    print(table.to_string(index=False))
    for v in pair_verdicts(df):
        if v["failing_alone"]:
            why = "; ".join(
                f"{f['task']} fails alone ({f['reason']}, {_cm(f['error'])} cm from its goal)"
                for f in v["failing_alone"]
            )
            print(f"{v['tasks']}: not judged: {why}")
        else:
            print(f"{v['tasks']}: cost {v['ratio']:.2f} x the sum alone -> {v['verdict']}")
    if hold is not None:
        errors = ", ".join(f"{n} {_cm(e)} cm" for n, e in hold["hold_errors"].items())
        end = hold["termination_reason"] or "complete"
        verdict = "holdable" if hold["holdable"] else "not holdable"
        print(f"the rule's goals held at once: {errors} after the hold ({end}) -> {verdict}")
    return 0
