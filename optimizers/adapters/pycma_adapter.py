"""pycma's :class:`cma.CMAEvolutionStrategy` behind the package's protocol, and ``"cma:..."``.

What the adapter reads of the strategy:

- ``ask()``/``tell(solutions, costs)``: pycma's own; rows told unchanged are pycma's own arrays,
  which it finds in its archive of sent solutions; a repaired row is new to it, and pycma maps it
  back to its genotype and shortens a too long step itself.
- :attr:`~Adapter.mean`: ``es.result.xfavorite``, pycma's mean mapped into the search space: it is
  ``es.mean`` itself unless the strategy has bounds (``es.mean`` may then lie outside the box,
  where the cost function is not defined) or a genotype-phenotype transformation.
- :attr:`~Adapter.sigma`: ``es.stds``, pycma's standard deviation per coordinate (step size times
  the square root of the covariance diagonal, times ``CMA_stds``).
- :attr:`~Adapter.best`: ``es.result.xbest`` and ``fbest`` (so it counts tells made before the
  strategy was adapted).
- :meth:`~Adapter.stop`: ``bool(es.stop())``, pycma's termination criteria; the popsize is
  ``es.popsize``.

Checkpoints embed the strategy's pickle, made like ``es.pickle_dumps()`` but keeping numpy's
global RNG a reference (:func:`~optimizers.adapters.rng.dumps`). pycma samples through its
``'randn'`` option, which is ``numpy.random.randn`` (the global RNG) by default: the adapter's
private stream of the global RNG (see :mod:`optimizers.adapters.rng`) makes those draws
reproducible and saves them with the strategy. A strategy adapted right after it was built with
``{"seed": s}`` draws exactly what pycma alone would.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optimizers.adapters.core import Adapter, check_start
from optimizers.adapters.rng import PrivateGlobalRNG, dumps
from optimizers.base import Seed
from optimizers.errors import CheckpointError, OptimizerError, UnknownOptionError
from optimizers.protocol import Best

if TYPE_CHECKING:
    import cma

__all__ = ["PYCMA_NAMES", "PycmaAdapter", "make_pycma"]

PYCMA_NAMES = ("CMAEvolutionStrategy",)
"""The pycma classes ``make("cma:<name>", ...)`` builds."""

_SET_BY_MAKE = ("seed", "popsize", "bounds", "CMA_stds", "randn")


class PycmaAdapter(Adapter):
    """A :class:`cma.CMAEvolutionStrategy` behind the protocol (see the module docstring).

    Args:
        es: the strategy (not asked since its last tell).
        rng: its private stream of numpy's global RNG.
    """

    kind = "pycma"

    def __init__(self, es: cma.CMAEvolutionStrategy, *, rng: PrivateGlobalRNG) -> None:
        with rng.active():
            sigma = np.asarray(es.stds, dtype=float)
        super().__init__(
            es, rng=rng, dim=int(es.N_pheno), popsize=int(es.popsize), mean=None, sigma=sigma
        )

    @property
    def best(self) -> Best | None:
        """pycma's best told solution ``es.result.xbest`` and its cost ``fbest``, or None."""
        result = self._wrapped.result
        if result.xbest is None or result.fbest is None or not math.isfinite(result.fbest):
            return None
        return Best(np.array(result.xbest, dtype=float), float(result.fbest))

    @property
    def popsize(self) -> int:
        """``es.popsize``."""
        return int(self._wrapped.popsize)

    def _ask(self) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]:
        solutions = self._wrapped.ask()
        return solutions, solutions

    def _tell(
        self, samples: NDArray[np.float64], costs: NDArray[np.float64], rows: NDArray[np.intp]
    ) -> None:
        solutions = list(self._handles)
        for i in rows:
            solutions[i] = samples[i].copy()
        self._wrapped.tell(solutions, costs.tolist())

    def _current_mean(self) -> ArrayLike:
        return self._wrapped.result.xfavorite

    def _current_sigma(self) -> ArrayLike:
        return self._wrapped.stds

    def _stop(self) -> bool:
        return bool(self._wrapped.stop())

    def _dumps(self) -> bytes:
        # es.pickle_dumps() but for the global RNG, kept a reference (see core.dumps); like it,
        # drop the objective function es.optimize() may have stored if that does not pickle.
        es = self._wrapped
        try:
            try:
                return dumps(es)
            except Exception:
                if getattr(es, "objective_function", None) is None:
                    raise
            es.objective_function, fun = None, es.objective_function
            try:
                return dumps(es)
            finally:
                es.objective_function = fun
        except Exception as exc:
            raise CheckpointError(
                f"cannot checkpoint the pycma strategy: pickling it failed "
                f"({type(exc).__name__}: {exc}); an unpicklable option (e.g. a lambda as "
                "'randn' or a termination callback) is the usual cause"
            ) from exc


def make_pycma(
    mean: ArrayLike,
    sigma: ArrayLike,
    popsize: int | None = None,
    seed: Seed = None,
    bounds: tuple[ArrayLike, ArrayLike] | None = None,
    options: dict[str, Any] | None = None,
) -> PycmaAdapter:
    """``cma.CMAEvolutionStrategy(mean, sigma, {...})``, seeded and adapted (``"cma:..."``).

    Args:
        mean: initial mean x0  # (dim,)
        sigma: initial step size, one number or one per parameter  # () or (dim,); a vector is
            passed as ``sigma0 = max(sigma)`` and ``CMA_stds = sigma / max(sigma)``.
        popsize: pycma's ``popsize`` (None: its default ``4 + floor(3 ln dim)``).
        seed: an int in [0, 2**32) seeds the strategy's private stream of numpy's global RNG as
            ``numpy.random.seed(seed)`` would, so that for seed >= 1 the numbers are pycma's own
            for ``{"seed": seed}`` (pycma itself reads 0 as "seed from the clock"); a Generator
            seeds it from a number drawn from it; None from fresh OS entropy.
        bounds: ``(lower, upper)`` for pycma's ``'bounds'`` option (its boundary transformation,
            so asked samples are inside the box), +-inf for an open side.
        options: further pycma options (``cma.CMAOptions``), e.g. ``{"tolfun": 1e-9}``; the
            ones set from the other arguments (seed, popsize, bounds, CMA_stds, randn) are
            refused. pycma runs quietly (``verbose=-9``, no log files) unless overridden here.

    Raises:
        OptimizerError: a bad mean, sigma, popsize, seed or bounds (naming the value).
        UnknownOptionError: an option pycma does not know (with close matches) or one set by the
            other arguments.
    """
    import cma

    x0, sigma_vec, box = check_start(mean, sigma, bounds)
    sigma0 = float(sigma_vec.max())
    opts: dict[str, Any] = {"seed": float("nan"), "verbose": -9, "verb_log": 0, "verb_disp": 0}
    if popsize is not None:
        if isinstance(popsize, bool) or not isinstance(popsize, int | np.integer) or popsize < 2:
            raise OptimizerError(f"popsize must be an integer >= 2 for pycma, got {popsize!r}")
        opts["popsize"] = int(popsize)
    if not np.all(sigma_vec == sigma0):
        opts["CMA_stds"] = (sigma_vec / sigma0).tolist()
    if box is not None:
        opts["bounds"] = [[float(v) if math.isfinite(v) else None for v in side] for side in box]
    opts.update(_checked_options(cma, options))
    rng = _pycma_rng(seed)
    with rng.active():
        es = cma.CMAEvolutionStrategy(x0.tolist(), sigma0, opts)
    return PycmaAdapter(es, rng=rng)


def _checked_options(cma_module: Any, options: dict[str, Any] | None) -> dict[str, Any]:
    import difflib

    options = dict(options or {})
    valid = set(cma_module.CMAOptions())
    for key in options:
        if key in _SET_BY_MAKE:
            raise UnknownOptionError(
                f"pycma option {key!r} is set by make() from its arguments (mean, sigma, popsize, "
                "seed, bounds); pass it there"
            )
        if key not in valid:
            close = difflib.get_close_matches(key, sorted(valid), n=5)
            hint = f"close matches: {', '.join(close)}" if close else "see cma.CMAOptions()"
            raise UnknownOptionError(f"unknown pycma option {key!r}; {hint}")
    return options


def _pycma_rng(seed: Seed) -> PrivateGlobalRNG:
    if isinstance(seed, np.random.Generator):
        return PrivateGlobalRNG.seeded(int(seed.integers(2**32)))
    if seed is None:
        return PrivateGlobalRNG.seeded(np.random.SeedSequence())
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not 0 <= seed < 2**32:
        raise OptimizerError(
            f"seed must be an int in [0, 2**32), a numpy Generator or None, got {seed!r}"
        )
    return PrivateGlobalRNG.seeded(int(seed))
