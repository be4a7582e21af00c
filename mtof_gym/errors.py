"""The errors of the env package, in one tree (the optimiser package has its own,
:class:`optimizers.OptimizerError`).

Every error the package raises is an :class:`MtofError`, so a caller (the ``mtof`` command
among them) catches the whole family at once; each is also the built-in kind it stands for
(a bad value is a :class:`ValueError`, a failure while running a :class:`RuntimeError`), so
``except ValueError`` keeps working. Every message names the bad value and what was expected.
The DMP module (:mod:`mtof_gym.tasks.dmp`) stands alone and raises plain ``ValueError``.
"""

from __future__ import annotations

__all__ = [
    "BackendUnavailable",
    "InvalidArgument",
    "MtofError",
    "OptimizationError",
    "OutdatedScenarioWarning",
    "ReachWarning",
    "RenderUnavailable",
    "RobotError",
    "RunDirectoryBusy",
    "ScenarioError",
    "UncheckedScenarioWarning",
    "VideoUnavailable",
    "WorkerError",
]


class MtofError(Exception):
    """Base of every error mtof-gym raises."""


class InvalidArgument(MtofError, ValueError):
    """A bad value given to the package (an option, a shape, a name); the message names it and
    what was expected."""


class OptimizationError(MtofError, ValueError):
    """An invalid setting, file or run directory; the message names the valid choices."""


class BackendUnavailable(OptimizationError):
    """A backend whose optional dependency is not installed (the message says what to install)."""


class RunDirectoryBusy(OptimizationError):
    """Another process holds the run directory (a run or a resume in progress)."""


class WorkerError(MtofError, RuntimeError):
    """Workers kept dying while evaluating the same batch (more than ``max_restarts`` times)."""


class ScenarioError(MtofError, ValueError):
    """A scenario file or value is invalid; the message names the key and the valid choices."""


class RobotError(MtofError, ValueError):
    """A robot file, name or model is invalid or missing; the message names the key and the valid
    choices (or what to install)."""


class ReachWarning(UserWarning):
    """A task's goal or start lies beyond its palm's reach: no episode can get the palm there."""


class RenderUnavailable(MtofError, RuntimeError):
    """Offscreen rendering does not work here (the message says what to install or set)."""


class VideoUnavailable(RenderUnavailable):
    """No mp4 encoder: the ``video`` extra (imageio, imageio-ffmpeg) is not installed."""


class UncheckedScenarioWarning(UserWarning):
    """A run resumed from a checkpoint too old to hold its scenario's content: nothing could check
    that the scenario is still the one the run started with."""


class OutdatedScenarioWarning(FutureWarning):
    """A scenario id with a newer version: it still gives what it gave, the newer one is what the
    benchmark grades (the message names it; CHANGELOG.md, "Environments")."""
