"""The ``mtof`` command's entry point: parse, run the command, and turn what went wrong into
one line and an exit status."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from collections.abc import Sequence
from typing import Any

from mtof_gym.cli.args import UsageError, one_line
from mtof_gym.cli.parser import build_parser
from mtof_gym.errors import MtofError
from optimizers.errors import OptimizerError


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
    parser = build_parser()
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
    except UsageError as exc:
        print(f"mtof {args.command}: error: {one_line(exc)}", file=sys.stderr)
        return 2
    # The package's errors are one tree; the optimiser package (its own) and the operating
    # system (a file that cannot be written) are the two others a command can meet.
    except (MtofError, OptimizerError, OSError) as exc:
        if os.environ.get("MTOF_DEBUG"):
            raise
        print(f"mtof {args.command}: error: {one_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        how, status = ("terminated", 143) if isinstance(exc, _Terminated) else ("interrupted", 130)
        print(f"mtof {args.command}: {how} (continue a run with --resume)", file=sys.stderr)
        return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
