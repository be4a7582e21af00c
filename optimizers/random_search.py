"""Random search: a baseline that samples around the initial mean and keeps the best."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optimizers.base import Optimizer, RepairedMode, Seed
from optimizers.registration import register

__all__ = ["RandomSearch"]


@register("random")
class RandomSearch(Optimizer):
    """Gaussian random search around a fixed centre.

    Every population is drawn from ``N(initial mean, diag(sigma**2))``: the distribution never
    moves. :attr:`mean` is the best sample told so far (the initial mean before the first tell).

    Args:
        mean: initial mean, the fixed sampling centre  # (dim,)
        sigma: standard deviation, one number or one per parameter  # () or (dim,)
        popsize: samples per update (default 10).
        seed: int, explicit Generator, or None (see :class:`~optimizers.base.Optimizer`).
        bounds: optional ``(lower, upper)``; samples are clipped into them.
        repaired: ``"accept"`` (default) or ``"strict"``. With ``"accept"``, samples that the
            caller repaired before evaluating them (e.g. clipped into a box) are told as they are;
            nothing is adapted, so the only effect is that :attr:`best` (and so :attr:`mean`) is
            the evaluated, repaired sample with the lowest cost. Later populations are drawn as
            before. ``"strict"`` refuses such samples (see :meth:`~optimizers.base.Optimizer.tell`).
    """

    def __init__(
        self,
        mean: ArrayLike,
        sigma: ArrayLike,
        popsize: int = 10,
        seed: Seed = None,
        bounds: tuple[ArrayLike, ArrayLike] | None = None,
        repaired: RepairedMode = "accept",
    ) -> None:
        super().__init__(mean, sigma, popsize, seed=seed, bounds=bounds, repaired=repaired)

    def _sample(self) -> NDArray[np.float64]:
        z = self._rng.standard_normal((self.popsize, self.dim))
        return self._initial_mean + z * self._initial_sigma

    def _update(self, samples: NDArray[np.float64], costs: NDArray[np.float64]) -> None:
        # Nothing to adapt: the base class already keeps the best told (evaluated) sample.
        pass

    def _current_mean(self) -> NDArray[np.float64]:
        return self._initial_mean if self._best is None else self._best.x

    def _current_sigma(self) -> NDArray[np.float64]:
        return self._initial_sigma
