"""IPOP-CMA-ES: CMA-ES restarted with a doubled population whenever pycma says it has stopped.

Auger and Hansen (2005), "A restart CMA evolution strategy with increasing population size",
as pycma's ``fmin(..., restarts=k, incpopsize=2)`` runs it: when one of pycma's termination
criteria (``CMAEvolutionStrategy.stop()``: ``tolfun``, ``tolx``, ``tolstagnation``,
``tolflatfitness``, ...) is met, a new strategy starts from the initial mean and step size with
``incpopsize`` times the population; the best sample so far is kept across restarts. pycma offers
the restarts only inside ``fmin``, which owns the loop; this class gives them through the
package's ask/tell protocol, built on :class:`~optimizers.cmaes.CMAES` (its RNG guard, bounds and
replay checkpoints).

Until its first restart an IPOP run asks exactly what a :class:`CMAES` of the same seed asks.
pycma's criteria are written for long runs: in 120 dimensions ``tolstagnation`` waits for
``N (5 + 100 / popsize)`` generations, over a thousand; :attr:`IPOPCMAES.restarts` says how many
restarts a run made, so a short run that made none is seen to be CMA-ES.

Checkpoints replay every told population from the initial strategy (as :class:`CMAES` does);
the restarts happen again at the same updates, since each is decided by the strategy's state.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optimizers.base import RepairedMode, Seed
from optimizers.cmaes import CMAES
from optimizers.errors import OptimizerError
from optimizers.registration import register

__all__ = ["IPOPCMAES"]


@register("cmaes-ipop")
class IPOPCMAES(CMAES):
    """IPOP-CMA-ES through the ask/tell protocol (see the module docstring).

    Args:
        mean, sigma, popsize: as :class:`~optimizers.cmaes.CMAES` (``popsize`` is the first
            strategy's).
        incpopsize: the population's factor at each restart (pycma's default, 2).
        max_restarts: at most this many restarts (pycma's ``fmin`` default ``restarts=0`` runs
            none; 9 here, after which :meth:`stop` reports the last strategy's criteria).
        seed, bounds, repaired: as :class:`~optimizers.cmaes.CMAES`.
    """

    def __init__(
        self,
        mean: ArrayLike,
        sigma: ArrayLike,
        popsize: int | None = None,
        incpopsize: float = 2.0,
        max_restarts: int = 9,
        seed: Seed = None,
        bounds: tuple[ArrayLike, ArrayLike] | None = None,
        repaired: RepairedMode = "accept",
    ) -> None:
        if not (isinstance(incpopsize, int | float) and incpopsize > 1):
            raise OptimizerError(f"incpopsize must be a number > 1, got {incpopsize!r}")
        if isinstance(max_restarts, bool) or not isinstance(max_restarts, int) or max_restarts < 0:
            raise OptimizerError(f"max_restarts must be an integer >= 0, got {max_restarts!r}")
        self._incpopsize, self._max_restarts = float(incpopsize), int(max_restarts)
        self._restarts_at: list[int] = []  # the updates after which a restart happened
        super().__init__(mean, sigma, popsize, seed=seed, bounds=bounds, repaired=repaired)
        self._first_popsize = self._popsize

    @property
    def restarts(self) -> int:
        """Restarts made so far."""
        return len(self._restarts_at)

    @property
    def restarts_at(self) -> tuple[int, ...]:
        """The number of updates after which each restart happened."""
        return tuple(self._restarts_at)

    def _update(self, samples: NDArray[np.float64], costs: NDArray[np.float64]) -> None:
        super()._update(samples, costs)
        if self.restarts < self._max_restarts and CMAES._stop(self):
            self._restarts_at.append(len(self._told_costs))
            self._popsize = round(self._popsize * self._incpopsize)
            self._es = self._new_strategy()

    def _stop(self) -> bool:
        return self.restarts >= self._max_restarts and CMAES._stop(self)

    def _options(self) -> dict[str, Any]:
        return {"incpopsize": self._incpopsize, "max_restarts": self._max_restarts}

    def _algorithm_state(self) -> dict[str, Any]:
        return {
            **super()._algorithm_state(),
            "first_popsize": self._first_popsize,
            "restarts_at": list(self._restarts_at),
        }

    def _load_algorithm_state(self, state: dict[str, Any]) -> None:
        self._popsize = self._first_popsize = int(state["first_popsize"])
        self._restarts_at = []
        super()._load_algorithm_state(state)
        if self._restarts_at != [int(k) for k in state["restarts_at"]]:
            raise OptimizerError(
                "IPOPCMAES state dict is inconsistent: the replay restarted after updates "
                f"{self._restarts_at}, the state says {state['restarts_at']}"
            )
