"""The ``mtof`` command's argument types and shared options: each bad value is a usage error that
names it and what was expected."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any, NoReturn

import optimizers
from mtof_gym.errors import MtofError
from mtof_gym.registration import ENV_ID_CHOICES, GENERIC_ID, GENERIC_IDS


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (argparse's usage is behind ``-h``) and
    whose help shows every default."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", argparse.ArgumentDefaultsHelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} -h)\n")


class UsageError(MtofError, ValueError):
    """A bad command-line value found after parsing (exit status 2)."""


def parse_threshold(text: str) -> str | float:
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


def positive_int(text: str) -> int:
    return _at_least(text, int, "an integer", 1)


def non_negative_int(text: str) -> int:
    return _at_least(text, int, "an integer", 0)


def non_negative_float(text: str) -> float:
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


def parse_sigma(text: str) -> float | dict[str, float]:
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


def optimizer_name(text: str) -> str:
    try:
        optimizers.check_name(text)
    except optimizers.OptimizerError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def existing_path(text: str) -> str:
    """A path that exists (a run directory or file named on the command line)."""
    if not Path(text).expanduser().exists():
        raise argparse.ArgumentTypeError(f"{text}: no such file or directory")
    return text


def parse_size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid size {text!r}: expected WIDTHxHEIGHT") from None
    if width < 16 or height < 16:
        raise argparse.ArgumentTypeError(f"invalid size {text!r}: at least 16x16 pixels")
    return width, height


# ------------------------------------------------------------------------------------------------
# helpers


def collect_env_kwargs(
    args: argparse.Namespace, base: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Env options: ``base`` (e.g. a run's), then ``--scenario`` and ``--env KEY=VALUE``."""
    if args.id not in ENV_ID_CHOICES:
        raise UsageError(f"unknown env id {args.id!r}; valid ids: {', '.join(ENV_ID_CHOICES)}")
    given: dict[str, Any] = dict(args.env or [])
    if args.scenario is not None:
        given["scenario"] = args.scenario
    if "scenario" in given:
        if args.id not in GENERIC_IDS:
            raise UsageError(
                f"--scenario only applies to {GENERIC_ID} ({args.id} has its own scenario)"
            )
        path = Path(str(given["scenario"])).expanduser()
        if not path.is_file():
            raise UsageError(f"--scenario {given['scenario']}: no such scenario file")
        given["scenario"] = str(path.resolve())  # recorded in the checkpoint: any cwd resumes
    kwargs = {**(base or {}), **given}
    if args.id in GENERIC_IDS and "scenario" not in kwargs:
        raise UsageError(f"{args.id} needs --scenario FILE (a scenario TOML file)")
    return kwargs


def add_env_options(parser: argparse.ArgumentParser) -> None:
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


def env_spec(env_id: str, kwargs: dict[str, Any]):
    from mtof_gym.run.evaluators import EnvSpec
    from mtof_gym.run.settings import check_env_id, check_env_kwargs

    return EnvSpec(env_id, as_usage(check_env_kwargs, kwargs, check=lambda: check_env_id(env_id)))


def as_usage(fn, *args, check=None):
    """``fn(*args)`` with its errors of a bad option value turned into usage errors."""
    from mtof_gym.errors import OptimizationError

    try:
        if check is not None:
            check()
        return fn(*args)
    except OptimizationError as exc:
        raise UsageError(str(exc)) from None


def one_line(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    return " ".join(text.split())
