"""Exceptions (and the one warning) raised by the optimisers.

Every error is an :class:`OptimizerError`, itself a :class:`ValueError`, so callers can catch the
whole family at once or one kind precisely. Messages name the offending value and list the valid
choices where there is a finite set of them.
"""

from __future__ import annotations

__all__ = [
    "AdaptError",
    "CheckpointError",
    "InvalidTellError",
    "MissingDependencyError",
    "NonFiniteCostError",
    "OptimizerError",
    "RepairedSamplesWarning",
    "UnknownOptimizerError",
    "UnknownOptionError",
]


class OptimizerError(ValueError):
    """Base class of every error raised by :mod:`optimizers`."""


class UnknownOptimizerError(OptimizerError):
    """An optimiser name that is not registered (the message lists the registered names)."""


class UnknownOptionError(OptimizerError):
    """A keyword option an optimiser does not take (the message lists the ones it takes)."""


class AdaptError(OptimizerError):
    """An object that :func:`optimizers.adapt` cannot turn into the ask/tell protocol (the message
    names its type and what it lacks, e.g. "has no tell()")."""


class CheckpointError(OptimizerError):
    """An optimiser whose state cannot be saved or restored (the message says why)."""


class MissingDependencyError(OptimizerError):
    """An optional library (pycma, nevergrad) needed by an optimiser name is not installed."""


class InvalidTellError(OptimizerError):
    """``tell()`` got samples or costs that do not match the population of the last ``ask()``."""


class NonFiniteCostError(InvalidTellError):
    """A cost is NaN or infinite.

    The mtof-gym envs return a finite, large penalty for failed rollouts (falls, simulation errors),
    so a non-finite cost always means a bug in the cost function rather than a bad sample.
    """


class RepairedSamplesWarning(UserWarning):
    """``tell()`` accepted samples that differ from the asked ones (``repaired="accept"``).

    Issued once per run (the first time an optimiser is told repaired samples; a run restored from
    a checkpoint that already had some does not warn again). Silence it with
    ``warnings.filterwarnings("ignore", category=RepairedSamplesWarning)`` when repairing is
    intended, or build the optimiser with ``repaired="strict"`` to get an
    :class:`InvalidTellError` instead.
    """
