"""The ``mtof`` command: optimise, evaluate, plot, render, diagnose and restore MTOF scenarios.

::

    mtof optimize MTOF-Configuration-v2            # until the success rule is met, or the budget
    mtof evaluate MTOF-Configuration-v2 --params runs/MTOF-Configuration-v2-pibb-s0
    mtof plot runs/MTOF-Configuration-v2-pibb-s0    # cost.png from results.csv
    mtof render runs/MTOF-Configuration-v2-pibb-s0  # render.png (time-lapse), render.mp4
    mtof diagnose MTOF-Configuration-v2             # which tasks interfere
    mtof list [--json]                              # the scenarios
    mtof robot iCubGazeboV2_5                       # a robot's model facts and palm reach
    mtof restore runs/MTOF-Workspace-v2-pibb-s0     # undo the changes the cost does not need

A usage error (unknown id, option or value) prints one line naming the valid choices and exits
with status 2; a failure while running (a bad scenario file, a run directory in use, workers that
keep dying) prints one line and exits with status 1. Set ``MTOF_DEBUG=1`` for the traceback.
``--json`` (list, evaluate, diagnose, robot) prints JSON for scripts.

Stopping: SIGINT (Ctrl-C) exits with status 130, SIGTERM with 143 (128 + the signal's number,
as a shell reports a process the signal killed). Both take the same way out: the workers a
command started (processes or Ray actors) are ended, a run's last checkpoint is kept as it was
written (``--resume`` continues it) and nothing is left running.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

import optimizers
from mtof_gym.defaults import BACKENDS, DEFAULT_MARGIN, DEFAULT_N_BASIS, DEFAULT_TOLERANCE
from mtof_gym.errors import RenderUnavailable, VideoUnavailable, WorkerError
from mtof_gym.registration import ENV_ID_CHOICES, GENERIC_ID, GENERIC_IDS, SCENARIO_IDS

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (argparse's usage is behind ``-h``) and
    whose help shows every default."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", argparse.ArgumentDefaultsHelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} -h)\n")


class _UsageError(ValueError):
    """A bad command-line value found after parsing (exit status 2)."""


def _print_json(data: Any) -> None:
    from mtof_gym.run.rundir import plain_json

    print(json.dumps(plain_json(data), indent=1))


# ------------------------------------------------------------------------------------------------
# argument types


def _threshold(text: str) -> str | float:
    if text == "auto":
        return text
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"invalid threshold {text!r}: expected 'auto' or a cost (a number >= 0)"
        ) from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"invalid threshold {text!r}: expected a number >= 0")
    return value


def _at_least(text: str, parse, noun: str, minimum: int):
    try:
        value = parse(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid value {text!r}: expected {noun}") from None
    if not (math.isfinite(value) and value >= minimum):
        raise argparse.ArgumentTypeError(f"invalid value {text!r}: expected {noun} >= {minimum}")
    return value


def _positive_int(text: str) -> int:
    return _at_least(text, int, "an integer", 1)


def _non_negative_int(text: str) -> int:
    return _at_least(text, int, "an integer", 0)


def _non_negative_float(text: str) -> float:
    return _at_least(text, float, "a number", 0)


def _key_value(text: str) -> tuple[str, Any]:
    key, sep, raw = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"invalid env option {text!r}: expected KEY=VALUE")
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        value = raw  # a bare string, e.g. regularisation=posture
    return key, value


def _sigma(text: str) -> float | dict[str, float]:
    try:
        if "=" not in text:
            return float(text)
        out = {}
        for item in text.split(","):
            group, _, value = item.partition("=")
            out[group.strip()] = float(value)
        return out
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"invalid sigma {text!r}: expected a number or GROUP=VALUE,... "
            "with groups a, b, c, sigma2"
        ) from None


def _optimizer_name(text: str) -> str:
    try:
        optimizers.check_name(text)
    except optimizers.OptimizerError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def _existing(text: str) -> str:
    """A path that exists (a run directory or file named on the command line)."""
    if not Path(text).expanduser().exists():
        raise argparse.ArgumentTypeError(f"{text}: no such file or directory")
    return text


def _size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid size {text!r}: expected WIDTHxHEIGHT") from None
    if width < 16 or height < 16:
        raise argparse.ArgumentTypeError(f"invalid size {text!r}: at least 16x16 pixels")
    return width, height


# ------------------------------------------------------------------------------------------------
# helpers


def _env_kwargs(args: argparse.Namespace, base: dict[str, Any] | None = None) -> dict[str, Any]:
    """Env options: ``base`` (e.g. a run's), then ``--scenario`` and ``--env KEY=VALUE``."""
    if args.id not in ENV_ID_CHOICES:
        raise _UsageError(f"unknown env id {args.id!r}; valid ids: {', '.join(ENV_ID_CHOICES)}")
    given: dict[str, Any] = dict(args.env or [])
    if args.scenario is not None:
        given["scenario"] = args.scenario
    if "scenario" in given:
        if args.id not in GENERIC_IDS:
            raise _UsageError(
                f"--scenario only applies to {GENERIC_ID} ({args.id} has its own scenario)"
            )
        path = Path(str(given["scenario"])).expanduser()
        if not path.is_file():
            raise _UsageError(f"--scenario {given['scenario']}: no such scenario file")
        given["scenario"] = str(path.resolve())  # recorded in the checkpoint: any cwd resumes
    kwargs = {**(base or {}), **given}
    if args.id in GENERIC_IDS and "scenario" not in kwargs:
        raise _UsageError(f"{args.id} needs --scenario FILE (a scenario TOML file)")
    return kwargs


def _add_env_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("id", metavar="ID", help=f"env id, one of: {', '.join(ENV_ID_CHOICES)}")
    parser.add_argument(
        "--scenario", metavar="FILE", help=f"scenario TOML file (with ID {GENERIC_ID})"
    )
    parser.add_argument(
        "--env",
        metavar="KEY=VALUE",
        type=_key_value,
        action="append",
        help="env option (repeatable), VALUE as JSON or a bare string, e.g. settle=0.1",
    )


def _spec(env_id: str, kwargs: dict[str, Any]):
    from mtof_gym.run.evaluators import EnvSpec
    from mtof_gym.run.settings import check_env_id, check_env_kwargs

    return EnvSpec(env_id, _as_usage(check_env_kwargs, kwargs, check=lambda: check_env_id(env_id)))


def _as_usage(fn, *args, check=None):
    """``fn(*args)`` with its errors of a bad option value turned into usage errors."""
    from mtof_gym.errors import OptimizationError

    try:
        if check is not None:
            check()
        return fn(*args)
    except OptimizationError as exc:
        raise _UsageError(str(exc)) from None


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


def _cmd_optimize(args: argparse.Namespace) -> int:
    from mtof_gym.run.optimize import run_optimization
    from mtof_gym.run.plotting import plot_results
    from mtof_gym.run.render import render_run
    from mtof_gym.run.settings import check_sigma

    kwargs = _env_kwargs(args)
    _spec(args.id, kwargs)
    _as_usage(check_sigma, args.sigma)
    out = Path(args.out) if args.out else None  # None: runs/<the scenario's own id>-...
    start = time.perf_counter()
    updates = args.updates
    if updates is None:  # a rollout budget alone bounds the run
        updates = _UNBOUNDED_UPDATES if args.budget is not None else 15
    result = run_optimization(
        args.id,
        optimizer=args.optimizer,
        updates=updates,
        budget=args.budget,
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


def _cmd_evaluate(args: argparse.Namespace) -> int:
    import pandas as pd

    from mtof_gym.run.evaluators import evaluate_action
    from mtof_gym.run.rundir import load_params

    if args.id not in ENV_ID_CHOICES:  # before reading --params, for the clearer message
        _env_kwargs(args)
    columns: dict[str, np.ndarray | None] = {"before": None}
    title = f"{args.id}: the fitted tasks (action 0)"
    meta: dict[str, Any] = {}
    if (args.best or args.mean) and args.params is None:
        flag = "--best" if args.best else "--mean"
        raise _UsageError(f"{flag} needs --params (the run whose parameters to evaluate)")
    if args.params is not None:
        solution = "best" if args.best else ("mean" if args.mean else "result")
        action, meta = load_params(args.params, solution)
        if meta.get("env_id", args.id) != args.id:
            raise _UsageError(f"{args.params} holds parameters of {meta['env_id']}, not {args.id}")
        columns["best" if args.best else "after"] = action
        update = f", update {meta['update']}" if "update" in meta else ""
        title += (
            f" vs {args.params}{update}"
            + {"best": " (its best sample)", "mean": " (its final mean)", "result": ""}[solution]
        )
    kwargs = _env_kwargs(args, meta.get("env_kwargs"))
    env = _spec(args.id, kwargs).make()
    try:
        dim = env.action_space.shape[0]
        records = {}
        for label, action in columns.items():
            if action is not None and action.shape != (dim,):
                raise _UsageError(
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


def _cmd_list(args: argparse.Namespace) -> int:
    import pandas as pd

    from mtof_gym.registration import LEGACY_IDS
    from mtof_gym.scenarios.files import load_scenario
    from mtof_gym.scenarios.witness import status
    from mtof_gym.tasks.dmp import PARAM_GROUPS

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


def _cmd_robot(args: argparse.Namespace) -> int:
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


def _cmd_plot(args: argparse.Namespace) -> int:
    from mtof_gym.run.plotting import plot_results

    print(plot_results(args.dir, args.out))
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    from mtof_gym.render import check_video_encoder
    from mtof_gym.run.render import render_run

    video = not args.no_video
    if video:
        try:
            check_video_encoder()
        except VideoUnavailable as exc:  # the PNG all the same
            print(f"video skipped: {_one_line(exc)}")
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


def _cmd_restore(args: argparse.Namespace) -> int:
    _restore(
        args.run,
        tolerance=args.tolerance,
        backend=args.backend,
        workers=args.workers,
        trials=True,
    )
    return 0


def _cmd_diagnose(args: argparse.Namespace) -> int:
    import pandas as pd

    from mtof_gym.run.compatibility import interference_table, pair_verdicts
    from mtof_gym.run.evaluators import available_cores, make_evaluator

    spec = _spec(args.id, _env_kwargs(args))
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
    if args.json:
        rows = [{k: v for k, v in r.items() if v == v} for r in df.to_dict("records")]
        _print_json({"id": args.id, "combinations": rows, "pairs": pair_verdicts(df)})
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
    return 0


def _add_tolerance(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--tolerance",
        type=_non_negative_float,
        default=DEFAULT_TOLERANCE,
        help="restore step: relative cost increase that counts as not needed",
    )


def _add_optimize(sub) -> None:
    p = sub.add_parser(
        "optimize",
        help="optimise the tasks of a scenario (the MTOF loop)",
        description="Optimise the tasks of a scenario (the MTOF loop). Bounds: actions live in "
        "[-1, 1]; the optimiser gets bounds=(-1, 1): PI^BB and random search clip every sample "
        "into the box before it is evaluated, CMA-ES uses pycma's boundary handling, so what is "
        "evaluated is what the optimiser is told. A run directory is held by one process at a "
        "time.",
    )
    _add_env_options(p)
    p.add_argument(
        "--optimizer",
        type=_optimizer_name,
        default="pibb",
        help=f"{', '.join(optimizers.names())}, cma:CMAEvolutionStrategy (pycma) or ng:NAME "
        "(any optimiser of nevergrad's registry, e.g. ng:NGOpt; pip install mtof-gym[ng])",
    )
    p.add_argument(
        "--updates", type=_non_negative_int, default=None,
        help="update budget (default 15, or none with --budget)",
    )  # fmt: skip
    p.add_argument(
        "--budget", type=_positive_int, default=None,
        help="rollout budget: stop before an update would exceed it (total, across --resume)",
    )  # fmt: skip
    p.add_argument(
        "--target", type=_threshold,
        help="stop once an evaluated action costs at most this, or 'auto' (the compatibility "
        "threshold); the run stops at success anyway",
    )  # fmt: skip
    p.add_argument("--popsize", type=_positive_int, default=8, help="samples per update")
    p.add_argument("--workers", type=_positive_int, help="parallel envs (default: one per core)")
    p.add_argument("--backend", choices=BACKENDS, default="process", help="evaluation backend")
    p.add_argument("--seed", type=_non_negative_int, default=0, help="the optimiser's seed")
    p.add_argument(
        "--out",
        metavar="DIR",
        help="run directory (default: runs/<the scenario's id>-<optimizer>-s<seed>)",
    )
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    p.add_argument("--threshold", type=_threshold, help="stop at this cost, or 'auto'")
    p.add_argument(
        "--margin", type=_non_negative_float, default=DEFAULT_MARGIN,
        help="margin of --threshold auto",
    )  # fmt: skip
    p.add_argument(
        "--sigma",
        type=_sigma,
        help="initial sigma: X or a=X,b=X,c=X,sigma2=X (default: the env's recommended_sigma)",
    )
    p.add_argument("--ray-address", help="Ray cluster address (--backend ray; default: local)")
    p.add_argument("--no-render", action="store_true", help="skip the render at the end")
    p.add_argument(
        "--keep-going", action="store_true",
        help="do not stop at the first success: run the whole budget (the result is still the "
        "best evaluated action, a success first)",
    )  # fmt: skip
    p.add_argument(
        "--restore", action="store_true", help="run the restore step on the result (mtof restore)"
    )
    p.add_argument("--no-restore", action="store_true", help=argparse.SUPPRESS)  # the old default
    _add_tolerance(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_optimize)


def _add_json(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print JSON for scripts")


def _add_inspect(sub) -> None:
    p = sub.add_parser("evaluate", help="evaluate the fitted tasks, or a run's parameters")
    _add_env_options(p)
    p.add_argument(
        "--params",
        metavar="FILE",
        type=_existing,
        help="a run directory, checkpoint.json or params",
    )
    which = p.add_mutually_exclusive_group()
    which.add_argument(
        "--best",
        action="store_true",
        help="with --params: the run's best sample told (by its cost alone), not its result",
    )
    which.add_argument(
        "--mean",
        action="store_true",
        help="with --params: the run's final mean, not its result (the best evaluated action)",
    )
    _add_json(p)
    p.set_defaults(func=_cmd_evaluate)

    p = sub.add_parser("list", help="the registered scenarios: robot, tasks, action, success")
    _add_json(p)
    p.set_defaults(func=_cmd_list)

    p = sub.add_parser("robot", help="a robot's model facts and its palms' reach")
    p.add_argument("name", metavar="ROBOT", help="a shipped robot's name or a robot file")
    _add_json(p)
    p.set_defaults(func=_cmd_robot)

    p = sub.add_parser("diagnose", help="each task alone and each pair: which tasks interfere")
    _add_env_options(p)
    p.add_argument("--backend", choices=BACKENDS, default="process", help="evaluation backend")
    p.add_argument("--workers", type=_positive_int, help="parallel envs")
    _add_json(p)
    p.set_defaults(func=_cmd_diagnose)


def _add_outputs(sub) -> None:
    p = sub.add_parser("plot", help="cost curve PNG from a run's results.csv")
    p.add_argument("dir", metavar="DIR", type=_existing, help="run directory or results.csv")
    p.add_argument("--out", metavar="PNG", help="output file (default: DIR/cost.png)")
    p.set_defaults(func=_cmd_plot)

    p = sub.add_parser("render", help="time-lapse PNG (and mp4) of a run, before and after")
    p.add_argument(
        "dir", metavar="DIR", type=_existing, help="run directory (or its checkpoint/params JSON)"
    )
    p.add_argument("--out", metavar="PNG", help="output image (default: DIR/render.png)")
    p.add_argument("--frames", type=_positive_int, default=5, help="frames per row")
    p.add_argument("--size", type=_size, default=(320, 240), help="frame size WxH")
    p.add_argument(
        "--no-video",
        action="store_true",
        help="skip the mp4 (written with the video extra: pip install 'mtof-gym[video]')",
    )
    p.set_defaults(func=_cmd_render)

    p = sub.add_parser("restore", help="put back the tasks whose optimised changes buy no cost")
    p.add_argument(
        "run", metavar="RUN", type=_existing, help="run directory (or its checkpoint/params JSON)"
    )
    _add_tolerance(p)
    p.add_argument("--backend", choices=BACKENDS, default="serial", help="evaluation backend")
    p.add_argument("--workers", type=_positive_int, help="parallel envs (process, ray)")
    p.set_defaults(func=_cmd_restore)


def _parser() -> argparse.ArgumentParser:
    from mtof_gym import __version__

    parser = _Parser(prog="mtof", description="Optimise sets of simultaneous whole-body tasks "
                     "(MTOF) on simulated humanoids.")  # fmt: skip
    parser.add_argument("--version", action="version", version=f"mtof-gym {__version__}")
    sub = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=_Parser
    )
    _add_optimize(sub)
    _add_inspect(sub)
    _add_outputs(sub)
    return parser


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the program is, to leave by the way of an interrupt."""


def _on_sigterm(signum: int, frame: Any) -> None:
    # One clean-up: a second SIGTERM while the workers are being ended is ignored.
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise _Terminated


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``mtof`` command; returns the exit status: 0, 2 for a usage error (unknown id,
    option or value), 1 for a failure while running, 130 when interrupted (SIGINT), 143 when
    terminated (SIGTERM)."""
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help / --version (0) or a usage error (2)
        return int(exc.code or 0)
    # Signal handlers can only be set from the main thread (main() may run in another).
    handle = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if handle else None
    try:
        return _run(args)
    finally:
        if handle:  # None: a handler not set from Python, which cannot be put back
            signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


def _run(args: argparse.Namespace) -> int:
    """The command of ``args`` and its exit status (see :func:`main`)."""
    try:
        return int(args.func(args))
    except _UsageError as exc:
        print(f"mtof {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except (ValueError, OSError, WorkerError) as exc:  # OptimizationError, ScenarioError, ...
        if os.environ.get("MTOF_DEBUG"):
            raise
        print(f"mtof {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        how, status = ("terminated", 143) if isinstance(exc, _Terminated) else ("interrupted", 130)
        print(f"mtof {args.command}: {how} (continue a run with --resume)", file=sys.stderr)
        return status


def _one_line(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    return " ".join(text.split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
