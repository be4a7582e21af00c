"""CMA-ES: a thin adapter over :class:`cma.CMAEvolutionStrategy` (pycma).

Random numbers. pycma draws its samples through its ``'randn'`` option, which defaults to
``numpy.random.randn`` (the global RNG, seeded with ``np.random.seed(opts['seed'])`` at
construction). The adapter instead passes ``randn=`` the optimiser's own
:class:`numpy.random.Generator` and ``seed=nan`` (pycma's "do not seed"), so the samples depend on
``seed`` only. With the options used here, pycma 4.6 then makes no global draw at all, but some
of its code paths still call ``numpy.random`` directly (e.g. the stochastic rounding of the number
of mirrors for ``CMA_mirrormethod`` 0 or 1), and later versions may add more. As a safeguard, every
call into pycma runs inside a guard that saves the global state, seeds it from the optimiser's
generator (so even such paths would be reproducible) and restores it afterwards: the global
``numpy.random`` state is left exactly as found (not thread-safe: do not use the global RNG from
another thread while this adapter runs).

Bounds. pycma's own ``'bounds'`` option (its default ``BoundTransform``) maps the internal search
point into the box, so every asked sample is already inside the bounds and the evaluated sample is
exactly the told one; no clipping happens in the adapter. :attr:`CMAES.mean` is pycma's
``result.xfavorite``, the in-bound image of its internal mean.

Repaired samples. With ``repaired="accept"`` (the default) samples that the caller changed before
evaluating them (e.g. clipped into a box of its own) are handed to pycma's
``CMAEvolutionStrategy.tell`` as they are, with ``check_points=None``, pycma's recommended
setting: rows told unchanged are pycma's own arrays, found in its archive of sent solutions
(``sent_solutions``, keyed by the array bytes), so their genotype is used unchanged; a repaired row
is unknown to the archive, so pycma maps it back to its genotype (undoing its bound transformation
and ``CMA_stds`` scaling) and applies ``repair_genotype``, which shortens a step ``x - mean`` whose
Mahalanobis norm exceeds ``sqrt(dim) + 2 dim / (dim + 2)`` to that length, so that a far repaired
sample cannot derail the covariance and step-size updates. The adapter re-implements none of this.
pycma's ``best`` and this adapter's :attr:`~optimizers.base.Optimizer.best` are then a told,
repaired sample.

Checkpoints by deterministic replay. pycma's state is a large object graph and pickling is ruled
out, so :meth:`CMAES.state_dict` stores the initial RNG state and the costs told at every update;
restoring builds a fresh strategy from the same options and replays every ask/tell. This is exact
(bit-identical to an uninterrupted run, checked against the saved RNG state) and independent of
pycma's internals, at the price of a state that grows by ``popsize`` floats per update and a
restore time linear in the number of updates (milliseconds per update for tens of parameters).
Repaired samples are stored too (only the rows that differed, as ``[update, row, values]``) and
told again in the replay.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optimizers.base import Optimizer, RepairedMode, Seed
from optimizers.errors import OptimizerError
from optimizers.registration import register
from optimizers.serialisation import rng_state, set_rng_state

if TYPE_CHECKING:
    import cma

__all__ = ["CMAES"]


@register("cmaes")
class CMAES(Optimizer):
    """CMA-ES (Hansen) through pycma's ask/tell interface.

    Args:
        mean: initial mean x0  # (dim,)
        sigma: initial step size, one number or one per parameter  # () or (dim,). A vector is
            passed to pycma as ``sigma0 = max(sigma)`` and ``CMA_stds = sigma / max(sigma)``.
        popsize: samples per update; None (default) for pycma's ``4 + floor(3 ln dim)``.
        seed: int, explicit Generator, or None (see :class:`~optimizers.base.Optimizer`).
        bounds: optional ``(lower, upper)`` with lower < upper, handled by pycma's ``'bounds'``
            option (samples are inside the box by construction, see the module docstring).
        repaired: ``"accept"`` (default): samples repaired by the caller are passed to pycma's
            ``tell``, which handles them as described in the module docstring (long repaired
            steps are shortened); ``"strict"``: they are refused (see
            :meth:`~optimizers.base.Optimizer.tell`).

    pycma runs quietly (``verbose=-9``, no log files) with its default options otherwise;
    :meth:`stop` reports pycma's own termination criteria (see :attr:`termination`).
    """

    _clips_samples = False

    def __init__(
        self,
        mean: ArrayLike,
        sigma: ArrayLike,
        popsize: int | None = None,
        seed: Seed = None,
        bounds: tuple[ArrayLike, ArrayLike] | None = None,
        repaired: RepairedMode = "accept",
    ) -> None:
        super().__init__(mean, sigma, popsize, seed=seed, bounds=bounds, repaired=repaired)
        if self._lower is not None and self._upper is not None:
            equal = self._lower == self._upper
            if equal.any():
                i = int(np.flatnonzero(equal)[0])
                raise OptimizerError(
                    f"CMAES needs lower < upper; both bounds are {float(self._lower[i])} at index "
                    f"{i} (leave a fixed parameter out of the search instead)"
                )
        self._initial_rng = rng_state(self._rng)
        self._told_costs: list[list[float]] = []
        self._told_repaired: list[tuple[int, int, list[float]]] = []  # (update, row, sample)
        self._asked: list[NDArray[np.float64]] | None = None
        self._es = self._new_strategy()

    def _default_popsize(self, dim: int) -> int:
        return 4 + int(3 * math.log(dim))

    def _min_popsize(self) -> int:
        return 2

    # --- pycma plumbing ------------------------------------------------------------------------

    def _randn(self, *shape: int) -> NDArray[np.float64]:
        """Stand-in for ``numpy.random.randn(d0, d1, ...)`` drawing from the own generator."""
        return self._rng.standard_normal(shape)

    @contextmanager
    def _global_rng_guard(self, *, seed: bool) -> Iterator[None]:
        """Leave numpy's global RNG as found; optionally seed it from the own generator inside."""
        # The legacy global API is the very thing being shielded here.
        saved = np.random.get_state()  # noqa: NPY002
        if seed:
            np.random.seed(int(self._rng.integers(2**32)))  # noqa: NPY002
        try:
            yield
        finally:
            np.random.set_state(saved)  # noqa: NPY002

    def _new_strategy(self) -> cma.CMAEvolutionStrategy:
        import cma  # slow to import (it imports matplotlib): only when a CMAES is built

        sigma0 = float(self._initial_sigma.max())
        options: dict[str, Any] = {
            "seed": float("nan"),  # pycma: never seed (the global RNG)
            "randn": self._randn,
            "popsize": self.popsize,
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
        }
        if not np.all(self._initial_sigma == sigma0):
            options["CMA_stds"] = (self._initial_sigma / sigma0).tolist()
        if self._lower is not None and self._upper is not None:
            options["bounds"] = [
                [float(v) if math.isfinite(v) else None for v in self._lower],
                [float(v) if math.isfinite(v) else None for v in self._upper],
            ]
        with self._global_rng_guard(seed=True):
            es = cma.CMAEvolutionStrategy(self._initial_mean.tolist(), sigma0, options)
        if es.popsize != self.popsize:
            raise AssertionError(f"pycma chose popsize {es.popsize}, not {self.popsize}")
        return es

    # --- Optimizer hooks -----------------------------------------------------------------------

    def _sample(self) -> NDArray[np.float64]:
        with self._global_rng_guard(seed=True):
            self._asked = self._es.ask()
        return np.array(self._asked, dtype=float)

    def _update(self, samples: NDArray[np.float64], costs: NDArray[np.float64]) -> None:
        # Unchanged rows: pycma's own arrays, which it finds in its archive of sent solutions (an
        # equal copy would do too unless it differs in the bytes, e.g. -0.0 for 0.0). Repaired
        # rows: new arrays, unknown to the archive, which pycma repairs (check_points=None).
        asked = self._asked
        if asked is None:  # a bug in the adapter, not in the caller
            raise AssertionError("_update() without a pending _sample()")
        solutions: list[NDArray[np.float64]] = []
        for i, (told, own) in enumerate(zip(samples, asked, strict=True)):
            if np.array_equal(told, own):
                solutions.append(own)
            else:
                solutions.append(np.array(told, dtype=float))
                self._told_repaired.append((len(self._told_costs), i, told.tolist()))
        with self._global_rng_guard(seed=True):
            self._es.tell(solutions, costs.tolist(), check_points=None)
        self._asked = None
        self._told_costs.append(costs.tolist())

    def _current_mean(self) -> NDArray[np.float64]:
        with self._global_rng_guard(seed=False):
            return np.array(self._es.result.xfavorite, dtype=float)

    def _current_sigma(self) -> NDArray[np.float64]:
        with self._global_rng_guard(seed=False):
            return np.array(self._es.stds, dtype=float)

    def _stop(self) -> bool:
        return bool(self.termination)

    @property
    def termination(self) -> dict[str, Any]:
        """pycma's termination criteria met so far, e.g. ``{'tolfun': 1e-11}`` (empty: running)."""
        with self._global_rng_guard(seed=False):
            return dict(self._es.stop())

    @property
    def strategy(self) -> cma.CMAEvolutionStrategy:
        """The wrapped pycma object, to inspect only (asking or telling it breaks the adapter)."""
        return self._es

    def _algorithm_state(self) -> dict[str, Any]:
        return {
            "initial_rng": self._initial_rng,
            "costs": [list(c) for c in self._told_costs],
            "repaired": [[k, i, list(x)] for k, i, x in self._told_repaired],
            # Not needed to restore; checked after the replay to catch an edited state or a pycma
            # version that computes differently.
            "check": self._fingerprint(),
        }

    def _fingerprint(self) -> dict[str, Any]:
        return {
            "mean": np.asarray(self._es.mean, dtype=float).tolist(),
            "sigma": float(self._es.sigma),
        }

    def _load_algorithm_state(self, state: dict[str, Any]) -> None:
        expected_rng = rng_state(self._rng)
        self._initial_rng = state["initial_rng"]
        set_rng_state(self._rng, self._initial_rng)
        self._told_costs = []
        self._told_repaired = []
        self._es = self._new_strategy()
        repaired: dict[int, list[tuple[int, list[float]]]] = {}
        for k, i, x in state.get("repaired", []):  # absent from states saved before repairs
            repaired.setdefault(int(k), []).append((int(i), x))
        for k, costs in enumerate(state["costs"]):
            samples = self._sample()
            for i, x in repaired.get(k, []):
                samples[i] = x
            self._update(samples, np.asarray(costs, dtype=float))
        if rng_state(self._rng) != expected_rng or self._fingerprint() != state["check"]:
            raise OptimizerError(
                "CMAES state dict is inconsistent: replaying its told costs did not reproduce its "
                "RNG state, mean and step size (was it edited, or saved with another pycma?)"
            )
