"""Build optimisers by name: ``make("pibb", mean=..., sigma=...)``, ``make("ng:NGOpt", ...)``.

Two kinds of names:

- registered optimisers of this package: ``"cmaes"``, ``"cmaes-ipop"``, ``"pibb"``, ``"random"``
  (:func:`names`);
- prefixed names of outside libraries, built and adapted by :mod:`optimizers.adapters`:
  ``"cma:CMAEvolutionStrategy"`` (pycma) and ``"ng:<name>"`` for any name of nevergrad's
  ``ng.optimizers.registry`` (``names(external=True)`` lists them).

Both take ``mean``, ``sigma``, ``popsize``, ``seed`` and ``bounds`` (what the env runs pass), plus
their own options (:func:`options`).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

from optimizers.adapters import external_builder, external_names
from optimizers.base import Optimizer
from optimizers.errors import OptimizerError, UnknownOptimizerError, UnknownOptionError
from optimizers.protocol import AskTell
from optimizers.registration import registered

__all__ = ["check_name", "make", "names", "options"]


def names(external: bool = False) -> tuple[str, ...]:
    """The optimiser names :func:`make` builds.

    Args:
        external: also list the prefixed names of the outside libraries installed here
            (``"cma:..."``, then ``"ng:..."``, some 500 of them; importing nevergrad takes a
            second or two).

    Returns:
        The registered names, sorted (then the prefixed ones when ``external``).
    """
    own = tuple(registered())
    return (*own, *external_names()) if external else own


def _builder(name: str) -> tuple[Callable[..., AskTell], bool]:
    """The class or builder of ``name``, and whether its first parameter is ``self``."""
    if isinstance(name, str) and ":" in name:
        return external_builder(name), False
    classes = registered()
    if not isinstance(name, str) or name not in classes:
        raise UnknownOptimizerError(
            f"unknown optimiser {name!r}; valid names: {', '.join(classes)}, or a prefixed "
            "name: cma:CMAEvolutionStrategy, ng:<nevergrad optimiser> (e.g. ng:NGOpt)"
        )
    return classes[name].__init__, True


def check_name(name: str) -> None:
    """Raise unless :func:`make` knows ``name`` (without building anything).

    Raises:
        UnknownOptimizerError: an unknown name (the message lists the valid names, or close
            matches for a nevergrad name).
        MissingDependencyError: a prefixed name whose library is not installed.
    """
    _builder(name)


def options(name: str) -> dict[str, Any]:
    """The options of optimiser ``name``: option name -> default (``inspect.Parameter.empty``
    for required ones), in signature order."""
    function, method = _builder(name)
    parameters = list(inspect.signature(function).parameters.values())
    return {p.name: p.default for p in parameters[1 if method else 0 :]}


def make(name: str, **kwargs: Any) -> Optimizer | AskTell:
    """Build an optimiser by name.

    Args:
        name: one of :func:`names` (``"cmaes"``, ``"pibb"``, ``"random"``), or a prefixed name:
            ``"cma:CMAEvolutionStrategy"`` (:func:`optimizers.adapters.make_pycma`) or
            ``"ng:<name>"`` with a name of ``ng.optimizers.registry``
            (:func:`optimizers.adapters.make_nevergrad`), e.g.
            ``make("ng:NGOpt", mean=x0, sigma=0.3, seed=0, popsize=8, bounds=(lo, hi),
            budget=300)``.
        **kwargs: the optimiser's options (``mean`` and ``sigma`` are required).

    Raises:
        UnknownOptimizerError: for an unknown name (the message lists the valid names, or close
            matches for a nevergrad name).
        UnknownOptionError: for an option the optimiser does not take (the message lists those it
            takes), or a missing required one.
        MissingDependencyError: a prefixed name whose library is not installed.
    """
    function, method = _builder(name)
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
    if method:
        return registered()[name](**kwargs)
    return function(**kwargs)
