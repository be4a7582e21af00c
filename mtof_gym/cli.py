"""The ``mtof`` command: optimise, evaluate, plot, render, diagnose and restore MTOF scenarios.

::

    mtof optimize MTOF-Configuration-v0            # PI^BB, 15 updates of 8, then the restore step
    mtof evaluate MTOF-Configuration-v0 --params runs/MTOF-Configuration-v0-pibb-s0
    mtof plot runs/MTOF-Configuration-v0-pibb-s0    # cost.png from results.csv
    mtof render runs/MTOF-Configuration-v0-pibb-s0  # render.png (time-lapse), render.mp4
    mtof diagnose MTOF-Configuration-v0             # which tasks interfere
    mtof restore runs/MTOF-Workspace-v0-pibb-s0     # undo the changes the cost does not need

Errors (unknown ids, options or files) print one line naming the valid choices and exit with
status 2; set ``MTOF_DEBUG=1`` to get the traceback instead.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

__all__ = ["ENV_ID_CHOICES", "main", "plot_results", "render_run"]

ENV_ID_CHOICES = (
    "MTOF-Configuration-v0",
    "MTOF-Workspace-v0",
    "MTOF-WorkspaceDeactivation-v0",
    "MTOF-Scenario-v0",
)
"""The env ids the command takes ("MTOF-Scenario-v0" needs ``--scenario FILE``)."""

_OPTIMIZERS = ("cmaes", "pibb", "random")  # = optimizers.names(), without importing it for --help
_BACKENDS = ("serial", "process", "ray")  # = mtof_gym.optimize.BACKENDS


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (argparse's usage is behind ``-h``)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} -h)\n")


class _UsageError(ValueError):
    """A bad command-line value found after parsing (exit status 2)."""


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
        if args.id != "MTOF-Scenario-v0":
            raise _UsageError(
                f"--scenario only applies to MTOF-Scenario-v0 ({args.id} has its own scenario)"
            )
        path = Path(str(given["scenario"])).expanduser()
        if not path.is_file():
            raise _UsageError(f"--scenario {given['scenario']}: no such scenario file")
        given["scenario"] = str(path.resolve())  # recorded in the checkpoint: any cwd resumes
    kwargs = {**(base or {}), **given}
    if args.id == "MTOF-Scenario-v0" and "scenario" not in kwargs:
        raise _UsageError("MTOF-Scenario-v0 needs --scenario FILE (a scenario TOML file)")
    return kwargs


def _add_env_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("id", metavar="ID", help=f"env id, one of: {', '.join(ENV_ID_CHOICES)}")
    parser.add_argument(
        "--scenario", metavar="FILE", help="scenario TOML file (with ID MTOF-Scenario-v0)"
    )
    parser.add_argument(
        "--env",
        metavar="KEY=VALUE",
        type=_key_value,
        action="append",
        help="env option (repeatable), VALUE as JSON or a bare string, e.g. settle=0.1",
    )


def _make_env(env_id: str, kwargs: dict[str, Any], **extra: Any):
    from .optimize import EnvSpec, _check_env_id, _check_env_kwargs

    _check_env_id(env_id)
    spec = EnvSpec(env_id, {**_check_env_kwargs(kwargs), **extra})
    return spec.make()


def _cm(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{100 * float(value):.2f}"


def _yes_no(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return "yes" if bool(value) else "no"


def _task_names(record: dict[str, Any]) -> list[str]:
    return [k.removeprefix("final_error_") for k in record if k.startswith("final_error_")]


# ------------------------------------------------------------------------------------------------
# plot and render (also used by `mtof optimize`)


def plot_results(results: str | os.PathLike, png: str | os.PathLike | None = None) -> Path:
    """Plot the cost curve of a run from its ``results.csv`` alone.

    Draws, per update against the rollouts done, the cost of the mean, the best sample of the
    update and the best sample so far (log scale), and the threshold when the run had one.

    Args:
        results: the run directory or its ``results.csv``.
        png: output file (default: ``cost.png`` next to ``results.csv``).

    Returns:
        The PNG's path.

    Raises:
        OptimizationError: no results file, or not one written by :func:`run_optimization`.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    from .optimize import RESULTS, OptimizationError

    path = Path(results)
    csv_path = path / RESULTS if path.is_dir() else path
    if not csv_path.is_file():
        raise OptimizationError(f"{path}: no results file (expected a run directory or {RESULTS})")
    try:
        df = pd.read_csv(csv_path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise OptimizationError(f"{csv_path}: not a readable CSV file ({exc})") from None
    needed = {"update", "evaluation", "is_mean", "cost"}
    missing = sorted(needed - set(df.columns))
    if missing or df.empty:
        raise OptimizationError(
            f"{csv_path}: not an mtof results file (missing columns {missing})"
            if missing
            else f"{csv_path}: no rows yet"
        )
    is_mean = df["is_mean"].astype(str).str.lower() == "true"
    rollouts = df.groupby("update")["evaluation"].max()
    mean_cost = df[is_mean].groupby("update")["cost"].last()
    samples = df[~is_mean]
    best_sample = samples.groupby("update")["cost"].min()
    best_so_far = best_sample.cummin()

    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    ax.plot(rollouts[mean_cost.index], mean_cost, "o-", label="cost of the mean")
    if not best_sample.empty:
        ax.plot(rollouts[best_sample.index], best_sample, ".", alpha=0.6, label="best sample")
        ax.plot(rollouts[best_so_far.index], best_so_far, "-", label="best so far")
    if "threshold" in df.columns and df["threshold"].notna().any():
        ax.axhline(
            float(df["threshold"].dropna().iloc[0]), color="k", ls="--", lw=1, label="threshold"
        )
    if (df["cost"] > 0).all():
        ax.set_yscale("log")
    scenario = df["scenario"].iloc[0] if "scenario" in df.columns else ""
    optimizer = df["optimizer"].iloc[0] if "optimizer" in df.columns else ""
    ax.set(xlabel="rollouts", ylabel="cost J (eq. 10)", title=f"{scenario} {optimizer}".strip())
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    out = Path(png) if png is not None else csv_path.with_name("cost.png")
    fig.savefig(out)
    plt.close(fig)
    return out


def render_run(
    run: str | os.PathLike,
    png: str | os.PathLike | None = None,
    *,
    frames: int = 5,
    size: tuple[int, int] = (320, 240),
    video: bool = True,
    after_label: str = "optimised",
) -> list[Path]:
    """Time-lapse of a run's execution before (action 0) and after optimisation (paper Fig. 6).

    Replays both episodes with recording on, draws ``frames`` evenly spaced configurations of the
    motion (after the settle) side by side, the fitted tasks above the optimised ones, with the
    goals as markers; with ``video`` and ffmpeg on the PATH also an mp4 of the optimised one.

    Args:
        run: run directory (or its checkpoint / params JSON).
        png: output image (default ``render.png`` in the run directory).
        frames: configurations per row.
        size: (width, height) of one frame [px].
        video: also write ``render.mp4`` (skipped without ffmpeg).
        after_label: title of the second row.

    Returns:
        The files written.

    Raises:
        RenderUnavailable: no offscreen OpenGL.
        OptimizationError: no parameters in ``run``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .optimize import OptimizationError, load_params
    from .render import Renderer, timelapse, write_video

    action, meta = load_params(run)
    if "env_id" not in meta:
        raise OptimizationError(f"{run}: the parameters do not say which env they are for")
    base_dir = Path(run) if Path(run).is_dir() else Path(run).parent
    env = _make_env(meta["env_id"], meta.get("env_kwargs", {}), record=True)
    try:
        scenario = env.unwrapped.scenario
        rows = []
        for label, act in (("fitted tasks", np.zeros_like(action)), (after_label, action)):
            _, _, _, _, info = env.step(act)
            rows.append((label, info))
        renderer = Renderer(
            env.unwrapped.runner.simulator, *size, goals={t.name: t.goal for t in scenario.tasks}
        )
        strips = []
        for _, info in rows:
            rec = info["recording"]
            motion = rec.t >= 0
            strips.append(timelapse(renderer, rec.qpos[motion], frames))
        times = np.linspace(0.0, float(rows[-1][1]["recording"].t[-1]), frames)
        written = []
        width, height = size
        fig, axes = plt.subplots(
            2, 1, figsize=(frames * width / 100, 2 * height / 100 + 0.9), dpi=100
        )
        for ax, (label, info), strip in zip(axes, rows, strips, strict=True):
            ax.imshow(strip)
            ax.set_axis_off()
            errors = ", ".join(f"{n} {_cm(e)} cm" for n, e in info["final_errors"].items())
            ax.set_title(f"{label}: cost {info['cost']:.4g}; final errors {errors}", fontsize=9)
        fig.suptitle(
            f"{scenario.id}: t = " + ", ".join(f"{t:.1f}" for t in times) + " s", fontsize=10
        )
        fig.tight_layout()
        out = Path(png) if png is not None else base_dir / "render.png"
        fig.savefig(out)
        plt.close(fig)
        written.append(out)
        if video:
            rec = rows[-1][1]["recording"]
            mp4 = write_video(renderer, rec.qpos, rec.t, out.with_suffix(".mp4"))
            if mp4 is not None:
                written.append(Path(mp4))
        renderer.close()
        return written
    finally:
        env.close()


# ------------------------------------------------------------------------------------------------
# commands


def _cmd_optimize(args: argparse.Namespace) -> int:
    from .optimize import default_out, run_optimization
    from .render import RenderUnavailable

    kwargs = _env_kwargs(args)
    out = Path(args.out) if args.out else default_out(args.id, args.optimizer, args.seed)
    start = time.perf_counter()
    result = run_optimization(
        args.id,
        optimizer=args.optimizer,
        updates=args.updates,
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
    reached = ", ".join(
        f"{n} {_yes_no(result.mean_record[f'reached_{n}'])}"
        for n in _task_names(result.mean_record)
    )
    threshold = "" if result.threshold is None else f" (threshold {result.threshold:.4g})"
    print(
        f"stopped ({result.stop_reason}) after {result.updates} updates, {result.evaluations} "
        f"rollouts, {time.perf_counter() - start:.0f} s; cost of the mean "
        f"{result.initial_cost:.4g} -> {result.cost_of_mean:.4g}{threshold}; goals reached: "
        f"{reached}"
    )
    print(f"results: {result.results_path}")
    print(f"plot: {plot_results(result.out)}")
    if not args.no_restore:  # a handful of episodes: serial is as fast as starting workers
        _restore(result.out, tolerance=args.tolerance, backend="serial", workers=None, trials=False)
    if args.no_render:
        return 0
    try:
        for path in render_run(result.out, video=False):
            print(f"render: {path}")
    except RenderUnavailable as exc:
        print(f"render skipped: {exc}")
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    import pandas as pd

    from .optimize import evaluate_action, load_params

    if args.id not in ENV_ID_CHOICES:  # before reading --params, for the clearer message
        _env_kwargs(args)
    columns: dict[str, np.ndarray | None] = {"before": None}
    title = f"{args.id}: the fitted tasks (action 0)"
    meta: dict[str, Any] = {}
    if args.params is not None:
        action, meta = load_params(args.params)
        if meta.get("env_id", args.id) != args.id:
            raise _UsageError(f"{args.params} holds parameters of {meta['env_id']}, not {args.id}")
        columns["after"] = action
        update = f", update {meta['update']}" if "update" in meta else ""
        title += f" vs {args.params}{update}"
    kwargs = _env_kwargs(args, meta.get("env_kwargs"))
    env = _make_env(args.id, kwargs)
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
    table = {}
    for label, rec in records.items():
        col = {
            "cost": f"{rec['cost']:.4g}",
            "trajectory cost": f"{rec['trajectory_cost']:.4g}",
            "goal cost": f"{rec['goal_cost']:.4g}",
        }
        for n in _task_names(rec):
            col[f"{n} final error [cm]"] = _cm(rec[f"final_error_{n}"])
            col[f"{n} error at its end time [cm]"] = _cm(rec[f"error_at_end_{n}"])
            col[f"{n} reached"] = _yes_no(rec[f"reached_{n}"])
        col["fell"] = _yes_no(rec["fell"])
        col["termination"] = rec["termination_reason"] or "complete"
        table[label] = col
    print(title)
    print(pd.DataFrame(table).to_string())
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    print(plot_results(args.dir, args.out))
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    from .render import RenderUnavailable

    try:
        for path in render_run(
            args.dir, args.out, frames=args.frames, size=args.size, video=not args.no_video
        ):
            print(path)
    except RenderUnavailable as exc:
        print(f"render skipped: {exc}")
    return 0


def _restore(run, *, tolerance: float, backend: str, workers: int | None, trials: bool) -> None:
    """Run the restore step on a run's parameters and print what it did."""
    from .restore import restore_run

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
        f"{n} {_yes_no(rec[f'reached_{n}'])} (at its end time {_cm(rec[f'error_at_end_{n}'])} cm)"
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

    from .optimize import (
        EnvSpec,
        _check_env_id,
        _check_env_kwargs,
        _cores,
        interference_table,
        make_evaluator,
    )

    kwargs = _env_kwargs(args)
    _check_env_id(args.id)
    spec = EnvSpec(args.id, _check_env_kwargs(kwargs))
    env = spec.make()
    scenario = env.unwrapped.base_scenario
    names = [t.name for t in scenario.optimised_tasks]
    if args.backend == "serial":
        evaluator = make_evaluator("serial", spec, workers=args.workers, env=env)
    else:
        env.close()
        evaluator = make_evaluator(
            args.backend,
            spec,
            workers=args.workers or min(len(names) * (len(names) + 1) // 2, _cores()),
        )
    with evaluator:
        df = interference_table(evaluator, scenario)
    table = pd.DataFrame({"tasks (+ standing)": df["tasks"]})
    table["cost"] = df["cost"].map(lambda v: f"{v:.4g}")
    table["sum alone"] = df["sum_alone"].map(lambda v: f"{v:.4g}")
    for n in names:
        table[f"{n} error [cm]"] = df[f"final_error_{n}"].map(_cm)
        table[f"{n} reached"] = df[f"reached_{n}"].map(_yes_no)
    table["fell"] = df["fell"].map(_yes_no)
    print(f"{args.id}: each optimised task alone and each pair, fitted DMPs")
    print(table.to_string(index=False))
    pairs = df[df["tasks"].str.contains(" + ", regex=False)]
    for _, row in pairs.iterrows():
        ratio = row["cost"] / row["sum_alone"] if row["sum_alone"] > 0 else math.inf
        verdict = "interfere" if ratio > 1.5 else "compatible"
        print(f"{row['tasks']}: cost {ratio:.2f} x the sum alone -> {verdict}")
    return 0


def _add_tolerance(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--tolerance",
        type=_non_negative_float,
        default=0.01,
        help="restore step: relative cost increase that counts as not needed (0.01)",
    )


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="mtof", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=_Parser
    )

    p = sub.add_parser("optimize", help="optimise the tasks of a scenario (the MTOF loop)")
    _add_env_options(p)
    p.add_argument("--optimizer", choices=_OPTIMIZERS, default="pibb")
    p.add_argument("--updates", type=_non_negative_int, default=15, help="update budget (15)")
    p.add_argument("--popsize", type=_positive_int, default=8, help="samples per update (8)")
    p.add_argument("--workers", type=_positive_int, help="parallel envs (default: one per core)")
    p.add_argument("--backend", choices=_BACKENDS, default="process")
    p.add_argument("--seed", type=_non_negative_int, default=0)
    p.add_argument("--out", metavar="DIR", help="run directory (runs/<ID>-<optimizer>-s<seed>)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    p.add_argument("--threshold", type=_threshold, help="stop at this cost, or 'auto'")
    p.add_argument("--margin", type=float, default=0.1, help="margin of --threshold auto (0.1)")
    p.add_argument(
        "--sigma",
        type=_sigma,
        help="initial sigma: X or a=X,b=X,c=X,sigma2=X (default: the env's recommended_sigma)",
    )
    p.add_argument("--ray-address", help="Ray cluster address (--backend ray; default local)")
    p.add_argument("--no-render", action="store_true", help="skip the render at the end")
    p.add_argument(
        "--no-restore", action="store_true", help="skip the restore step (see mtof restore)"
    )
    _add_tolerance(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_optimize)

    p = sub.add_parser("evaluate", help="evaluate the fitted tasks, or a run's parameters")
    _add_env_options(p)
    p.add_argument("--params", metavar="FILE", help="a run directory, checkpoint.json or params")
    p.set_defaults(func=_cmd_evaluate)

    p = sub.add_parser("plot", help="cost curve PNG from a run's results.csv")
    p.add_argument("dir", metavar="DIR", help="run directory or results.csv")
    p.add_argument("--out", metavar="PNG", help="output file (DIR/cost.png)")
    p.set_defaults(func=_cmd_plot)

    p = sub.add_parser("render", help="time-lapse PNG (and mp4) of a run, before and after")
    p.add_argument("dir", metavar="DIR", help="run directory (or its checkpoint/params JSON)")
    p.add_argument("--out", metavar="PNG", help="output image (DIR/render.png)")
    p.add_argument("--frames", type=_positive_int, default=5, help="frames per row (5)")
    p.add_argument("--size", type=_size, default=(320, 240), help="frame size WxH (320x240)")
    p.add_argument("--no-video", action="store_true", help="skip the mp4")
    p.set_defaults(func=_cmd_render)

    p = sub.add_parser("restore", help="put back the tasks whose optimised changes buy no cost")
    p.add_argument("run", metavar="RUN", help="run directory (or its checkpoint/params JSON)")
    _add_tolerance(p)
    p.add_argument("--backend", choices=_BACKENDS, default="serial")
    p.add_argument("--workers", type=_positive_int, help="parallel envs (process, ray)")
    p.set_defaults(func=_cmd_restore)

    p = sub.add_parser("diagnose", help="each task alone and each pair: which tasks interfere")
    _add_env_options(p)
    p.add_argument("--backend", choices=_BACKENDS, default="process")
    p.add_argument("--workers", type=_positive_int, help="parallel envs")
    p.set_defaults(func=_cmd_diagnose)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``mtof`` command; returns the exit status (2 for bad ids, options or files)."""
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2), already printed
        return int(exc.code or 0)
    from .optimize import WorkerError

    try:
        return int(args.func(args))
    except (ValueError, OSError) as exc:  # includes OptimizationError, ScenarioError, ...
        if os.environ.get("MTOF_DEBUG"):
            raise
        print(f"mtof {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except WorkerError as exc:
        print(f"mtof {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"mtof {args.command}: interrupted (continue a run with --resume)", file=sys.stderr)
        return 130


def _one_line(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    return " ".join(text.split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
