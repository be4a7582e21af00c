"""The ``mtof`` command's parser: its subcommands, their options and defaults."""

from __future__ import annotations

import argparse

import optimizers
from mtof_gym.cli import commands
from mtof_gym.cli.args import (
    Parser,
    add_env_options,
    existing_path,
    non_negative_float,
    non_negative_int,
    optimizer_name,
    parse_sigma,
    parse_size,
    parse_threshold,
    positive_int,
)
from mtof_gym.defaults import (
    BACKENDS,
    DEFAULT_BUDGET,
    DEFAULT_MARGIN,
    DEFAULT_OPTIMIZER,
    DEFAULT_POPSIZES,
    DEFAULT_TOLERANCE,
)


def _add_tolerance(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--tolerance",
        type=non_negative_float,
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
    add_env_options(p)
    p.add_argument(
        "--optimizer",
        type=optimizer_name,
        default=DEFAULT_OPTIMIZER,
        help=f"{', '.join(optimizers.names())}, cma:CMAEvolutionStrategy (pycma) or ng:NAME "
        "(any optimiser of nevergrad's registry, e.g. ng:NGOpt; pip install mtof-gym[ng]); "
        "pibb is the paper's",
    )
    p.add_argument(
        "--updates", type=non_negative_int, default=None,
        help="update budget (default: none, the rollout budget bounds the run; 15 if the "
        "default budget is none)",
    )  # fmt: skip
    p.add_argument(
        "--budget", type=positive_int, default=None,
        help="rollout budget: stop before an update would exceed it (total, across --resume; "
        f"default: {DEFAULT_BUDGET}, unless --updates is given)",
    )  # fmt: skip
    p.add_argument(
        "--target", type=parse_threshold,
        help="stop once an evaluated action costs at most this, or 'auto' (the compatibility "
        "threshold); the run stops at success anyway",
    )  # fmt: skip
    p.add_argument(
        "--popsize", type=positive_int, default=None,
        help="samples per update (default: "
        + ", ".join(f"{k} {v}" for k, v in DEFAULT_POPSIZES.items())
        + ", the optimiser's own for the others)",
    )  # fmt: skip
    p.add_argument("--workers", type=positive_int, help="parallel envs (default: one per core)")
    p.add_argument("--backend", choices=BACKENDS, default="process", help="evaluation backend")
    p.add_argument("--seed", type=non_negative_int, default=0, help="the optimiser's seed")
    p.add_argument(
        "--out",
        metavar="DIR",
        help="run directory (default: runs/<the scenario's id>-<optimizer>-s<seed>)",
    )
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    p.add_argument("--threshold", type=parse_threshold, help="stop at this cost, or 'auto'")
    p.add_argument(
        "--margin", type=non_negative_float, default=DEFAULT_MARGIN,
        help="margin of --threshold auto",
    )  # fmt: skip
    p.add_argument(
        "--sigma",
        type=parse_sigma,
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
    p.set_defaults(func=commands.cmd_optimize)


def _add_json(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print JSON for scripts")


def _add_inspect(sub) -> None:
    p = sub.add_parser("evaluate", help="evaluate the fitted tasks, or a run's parameters")
    add_env_options(p)
    p.add_argument(
        "--params",
        metavar="FILE",
        type=existing_path,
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
    p.set_defaults(func=commands.cmd_evaluate)

    p = sub.add_parser("list", help="the registered scenarios: robot, tasks, action, success")
    _add_json(p)
    p.set_defaults(func=commands.cmd_list)

    p = sub.add_parser("robot", help="a robot's model facts and its palms' reach")
    p.add_argument("name", metavar="ROBOT", help="a shipped robot's name or a robot file")
    _add_json(p)
    p.set_defaults(func=commands.cmd_robot)

    p = sub.add_parser("diagnose", help="each task alone and each pair: which tasks interfere")
    add_env_options(p)
    p.add_argument("--backend", choices=BACKENDS, default="process", help="evaluation backend")
    p.add_argument("--workers", type=positive_int, help="parallel envs")
    p.add_argument(
        "--hold",
        action="store_true",
        help="also: can the controller hold the goals the success rule needs at once "
        "(a joint IK, then a 3 s hold started there; mtof_gym.run.instances)",
    )
    _add_json(p)
    p.set_defaults(func=commands.cmd_diagnose)


def _add_outputs(sub) -> None:
    p = sub.add_parser("plot", help="cost curve PNG from a run's results.csv")
    p.add_argument("dir", metavar="DIR", type=existing_path, help="run directory or results.csv")
    p.add_argument("--out", metavar="PNG", help="output file (default: DIR/cost.png)")
    p.set_defaults(func=commands.cmd_plot)

    p = sub.add_parser("render", help="time-lapse PNG (and mp4) of a run, before and after")
    p.add_argument(
        "dir",
        metavar="DIR",
        type=existing_path,
        help="run directory (or its checkpoint/params JSON)",
    )
    p.add_argument("--out", metavar="PNG", help="output image (default: DIR/render.png)")
    p.add_argument("--frames", type=positive_int, default=5, help="frames per row")
    p.add_argument("--size", type=parse_size, default=(320, 240), help="frame size WxH")
    p.add_argument(
        "--no-video",
        action="store_true",
        help="skip the mp4 (written with the video extra: pip install 'mtof-gym[video]')",
    )
    p.set_defaults(func=commands.cmd_render)

    p = sub.add_parser("restore", help="put back the tasks whose optimised changes buy no cost")
    p.add_argument(
        "run",
        metavar="RUN",
        type=existing_path,
        help="run directory (or its checkpoint/params JSON)",
    )
    _add_tolerance(p)
    p.add_argument("--backend", choices=BACKENDS, default="serial", help="evaluation backend")
    p.add_argument("--workers", type=positive_int, help="parallel envs (process, ray)")
    p.set_defaults(func=commands.cmd_restore)


def build_parser() -> argparse.ArgumentParser:
    from mtof_gym import __version__

    parser = Parser(prog="mtof", description="Optimise sets of simultaneous whole-body tasks "
                     "(MTOF) on simulated humanoids.")  # fmt: skip
    parser.add_argument("--version", action="version", version=f"mtof-gym {__version__}")
    sub = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=Parser
    )
    _add_optimize(sub)
    _add_inspect(sub)
    _add_outputs(sub)
    return parser
