"""The errors of the env package, in one place (the optimiser package has its own)."""

from __future__ import annotations

__all__ = [
    "BackendUnavailable",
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


class OptimizationError(ValueError):
    """An invalid setting, file or run directory; the message names the valid choices."""


class BackendUnavailable(OptimizationError):
    """A backend whose optional dependency is not installed (the message says what to install)."""


class RunDirectoryBusy(OptimizationError):
    """Another process holds the run directory (a run or a resume in progress)."""


class WorkerError(RuntimeError):
    """Workers kept dying while evaluating the same batch (more than ``max_restarts`` times)."""


class ScenarioError(ValueError):
    """A scenario file or value is invalid; the message names the key and the valid choices."""


class RobotError(ValueError):
    """A robot file, name or model is invalid or missing; the message names the key and the valid
    choices (or what to install)."""


class ReachWarning(UserWarning):
    """A task's goal or start lies beyond its palm's reach: no episode can get the palm there."""


class RenderUnavailable(RuntimeError):
    """Offscreen rendering does not work here (the message says what to install or set)."""


class VideoUnavailable(RenderUnavailable):
    """No mp4 encoder: the ``video`` extra (imageio, imageio-ffmpeg) is not installed."""


class UncheckedScenarioWarning(UserWarning):
    """A run resumed from a checkpoint too old to hold its scenario's content: nothing could check
    that the scenario is still the one the run started with."""


class OutdatedScenarioWarning(FutureWarning):
    """A scenario id with a newer version: it still gives what it gave, the newer one is what the
    benchmark grades (the message names it; CHANGELOG.md, "Environments")."""
