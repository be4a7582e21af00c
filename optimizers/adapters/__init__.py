"""Outside optimisers behind the package's protocol: :func:`adapt`, and ``"cma:"``/``"ng:"`` names.

:func:`adapt` wraps a pycma strategy, a nevergrad optimiser or any object with ``ask`` and
``tell`` into an :class:`Adapter`, which the loop (:func:`optimizers.drive`,
:func:`optimizers.minimize`) and the env runs take like any :class:`~optimizers.base.Optimizer`.
:func:`make_pycma` and :func:`make_nevergrad` build seeded ones by name; ``optimizers.make`` calls
them for the names ``"cma:CMAEvolutionStrategy"`` and ``"ng:<nevergrad name>"``.

Example:
    >>> import cma, numpy as np, optimizers
    >>> es = cma.CMAEvolutionStrategy(np.full(4, 2.0), 0.5, {"seed": 1, "verbose": -9})
    >>> history = optimizers.minimize(lambda x: float(x @ x), optimizers.adapt(es), updates=40)
    >>> bool(history["cost_of_mean"].iloc[-1] < 1e-3)
    True
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from typing import Any

from numpy.typing import ArrayLike

from optimizers.adapters.core import STATE_NAME, Adapter
from optimizers.adapters.generic import AskTellAdapter
from optimizers.adapters.nevergrad_adapter import (
    NevergradAdapter,
    check_nevergrad_name,
    make_nevergrad,
    nevergrad_names,
)
from optimizers.adapters.pycma_adapter import PYCMA_NAMES, PycmaAdapter, make_pycma
from optimizers.adapters.rng import PrivateGlobalRNG
from optimizers.base import Optimizer
from optimizers.errors import AdaptError, OptimizerError, UnknownOptimizerError

__all__ = [
    "PREFIXES",
    "STATE_NAME",
    "Adapter",
    "AskTellAdapter",
    "NevergradAdapter",
    "PycmaAdapter",
    "adapt",
    "external_builder",
    "external_names",
    "make_nevergrad",
    "make_pycma",
]

PREFIXES = ("cma", "ng")
"""The library prefixes of optimiser names: ``"cma:<class>"`` (pycma), ``"ng:<name>"``
(nevergrad)."""


def adapt(
    obj: Any,
    *,
    popsize: int | None = None,
    mean: ArrayLike | None = None,
    sigma: ArrayLike | None = None,
    seed: int | None = None,
) -> Adapter | Optimizer:
    """Turn an outside optimiser into the package's ask/tell protocol.

    Recognised, in this order:

    - an :class:`~optimizers.base.Optimizer` or an :class:`Adapter`: returned as it is;
    - a :class:`cma.CMAEvolutionStrategy` (pycma): :class:`PycmaAdapter`;
    - a nevergrad optimiser (``ng.optimizers.base.Optimizer``): :class:`NevergradAdapter`;
    - any object with callable ``ask`` and ``tell``: :class:`AskTellAdapter`.

    The library types are recognised without importing pycma or nevergrad (an object of theirs
    exists only once they are imported).

    Args:
        obj: the optimiser, not asked since its last tell.
        popsize: nevergrad: candidates per update (None: its ``num_workers``); ask/tell object:
            the popsize reported before its first ask. Not for pycma (``es.popsize``).
        mean: ask/tell object: the starting point (dim,), required when it has no ``mean``.
        sigma: nevergrad or ask/tell object: the spread reported before the first update.
        seed: seeds the object's private stream of numpy's global RNG as
            ``numpy.random.seed(seed)`` would (see :mod:`optimizers.adapters.rng`); None (the
            default) starts it from a copy of the global state now, which is where pycma's
            ``{"seed": s}`` put it when the strategy was just built.

    Returns:
        An object satisfying :class:`~optimizers.protocol.AskTell`.

    Raises:
        AdaptError: an object of none of these kinds (naming its type and what it lacks, e.g.
            "has no tell()"), or an option that does not apply to its kind.
    """
    name = f"{type(obj).__module__}.{type(obj).__qualname__}"
    given = {"popsize": popsize, "mean": mean, "sigma": sigma, "seed": seed}
    if isinstance(obj, Optimizer | Adapter):
        _refuse(name, "it already follows the protocol", given, ())
        return obj
    if seed is not None and (
        isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**32
    ):
        raise OptimizerError(f"seed must be None or an int in [0, 2**32), got {seed!r}")
    rng = PrivateGlobalRNG.capture() if seed is None else PrivateGlobalRNG.seeded(seed)
    cma = sys.modules.get("cma")
    if cma is not None and isinstance(obj, cma.CMAEvolutionStrategy):
        _refuse(name, "pycma has its own", given, ("seed",))
        return PycmaAdapter(obj, rng=rng)
    ng = sys.modules.get("nevergrad")
    if ng is not None and isinstance(obj, ng.optimizers.base.Optimizer):
        _refuse(name, "its mean is nevergrad's recommendation", given, ("popsize", "sigma", "seed"))
        return NevergradAdapter(obj, rng=rng, popsize=popsize, sigma=sigma)
    missing = [m for m in ("ask", "tell") if not callable(getattr(obj, m, None))]
    if missing:
        raise AdaptError(
            f"cannot adapt {name}: it has no {' and no '.join(m + '()' for m in missing)}; "
            "adapt() takes a cma.CMAEvolutionStrategy, a nevergrad optimiser, or an object with "
            "ask() (returning a (popsize, dim) array or a list of vectors) and "
            "tell(samples, costs)"
        )
    return AskTellAdapter(obj, rng=rng, mean=mean, sigma=sigma, popsize=popsize)


def _refuse(name: str, why: str, given: dict[str, Any], allowed: tuple[str, ...]) -> None:
    bad = [k for k, v in given.items() if v is not None and k not in allowed]
    if bad:
        raise AdaptError(
            f"option(s) {', '.join(bad)} do not apply to {name} ({why}); "
            f"valid here: {', '.join(allowed) or 'none'}"
        )


def external_builder(name: str) -> Callable[..., Adapter]:
    """The builder of a prefixed optimiser name, its name part checked.

    Args:
        name: ``"cma:CMAEvolutionStrategy"`` or ``"ng:<name of ng.optimizers.registry>"``.

    Returns:
        :func:`make_pycma`, or :func:`make_nevergrad` with the nevergrad name bound: call it with
        ``mean``, ``sigma`` and the other options.

    Raises:
        UnknownOptimizerError: an unknown prefix, or a name the library does not have (with close
            matches for nevergrad).
        MissingDependencyError: an ``"ng:"`` name without nevergrad installed.
    """
    prefix, _, rest = str(name).partition(":")
    if prefix == "cma":
        if rest not in PYCMA_NAMES:
            raise UnknownOptimizerError(
                f"unknown pycma optimiser {rest!r} in {name!r}; valid: "
                f"{', '.join('cma:' + n for n in PYCMA_NAMES)}"
            )
        return make_pycma
    if prefix == "ng":
        check_nevergrad_name(rest)
        return functools.partial(make_nevergrad, rest)
    raise UnknownOptimizerError(
        f"unknown optimiser prefix {prefix!r} in {name!r}; valid prefixes: "
        f"{', '.join(p + ':' for p in PREFIXES)}"
    )


def external_names() -> tuple[str, ...]:
    """Every prefixed name that can be built here: ``cma:...``, then ``ng:...`` if installed."""
    return (
        *(f"cma:{n}" for n in PYCMA_NAMES),
        *(f"ng:{n}" for n in nevergrad_names()),
    )
