"""Build optimisers by name: ``make("pibb", mean=..., sigma=...)``."""

from __future__ import annotations

import inspect
from typing import Any

from optimizers.base import Optimizer, registered
from optimizers.errors import OptimizerError, UnknownOptimizerError, UnknownOptionError

__all__ = ["make", "names", "options"]


def names() -> tuple[str, ...]:
    """The registered optimiser names, sorted."""
    return tuple(registered())


def _class_for(name: str) -> type[Optimizer]:
    classes = registered()
    if not isinstance(name, str) or name not in classes:
        raise UnknownOptimizerError(
            f"unknown optimiser {name!r}; valid names: {', '.join(classes)}"
        )
    return classes[name]


def options(name: str) -> dict[str, Any]:
    """The options of optimiser ``name``: option name -> default (``inspect.Parameter.empty``
    for required ones), in signature order."""
    parameters = inspect.signature(_class_for(name).__init__).parameters
    return {p.name: p.default for p in list(parameters.values())[1:]}


def make(name: str, **kwargs: Any) -> Optimizer:
    """Build a registered optimiser.

    Args:
        name: one of :func:`names`: ``"cmaes"``, ``"pibb"``, ``"random"``.
        **kwargs: the optimiser's constructor options (``mean`` and ``sigma`` are required).

    Raises:
        UnknownOptimizerError: for an unregistered name (the message lists the valid names).
        UnknownOptionError: for an option the optimiser does not take (the message lists those it
            takes), or a missing required one.
    """
    cls = _class_for(name)
    valid = options(name)
    unknown = sorted(set(kwargs) - set(valid))
    if unknown:
        raise UnknownOptionError(
            f"unknown option(s) {', '.join(map(repr, unknown))} for optimiser {name!r}; "
            f"valid options: {', '.join(valid)}"
        )
    missing = [k for k, v in valid.items() if v is inspect.Parameter.empty and k not in kwargs]
    if missing:
        raise OptimizerError(
            f"missing required option(s) {', '.join(map(repr, missing))} for optimiser {name!r}; "
            f"valid options: {', '.join(valid)}"
        )
    return cls(**kwargs)
