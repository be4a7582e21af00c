"""The ask/tell protocol written down: what the loop and the env runs read of an optimiser.

:class:`AskTell` lists every method and attribute that :func:`optimizers.drive`,
:func:`optimizers.minimize`, :func:`optimizers.history_row` and the env package's run
(``mtof_gym.run.optimize.run_optimization``, its run directory and progress bar) use. Every
:class:`~optimizers.base.Optimizer` satisfies it, and so does every object
:func:`optimizers.adapt` returns, so the loop takes either.

Who reads what:

- the loop (``drive``): ``stop()``, ``n_updates``, ``ask()``, ``tell()``, ``mean`` (to evaluate
  it after each update, and before the first one when asked to), and ``close()`` when the run
  ends, if the optimiser has one (optional: an adapted library's threads or pools are released);
- the history rows (``history_row``): ``best``, ``sigma``;
- ``minimize``: ``n_updates`` and ``n_evaluations`` (to continue a resumed run's counters);
- the env run: ``mean``, ``best``, ``n_updates`` (results, progress bar), ``state_dict()`` after
  every update (the checkpoint, which also copies its ``"rng"`` entry) and ``dim`` (checked on
  restore, through :func:`optimizers.from_state_dict`).

``isinstance(obj, AskTell)`` checks that the members exist (a structural check: neither their
types nor their behaviour). On Python 3.10 and 3.11 the check reads the properties, so they must
not raise anything but :class:`AttributeError`.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["AskTell", "Best"]


class Best(NamedTuple):
    """The best sample told so far.

    Attributes:
        x: the sample  # (dim,)
        cost: its cost
    """

    x: NDArray[np.float64]
    cost: float


@runtime_checkable
class AskTell(Protocol):
    """An optimiser the loop can drive: ask a population, tell its costs, repeat until stop.

    Protocol:
        1. ``samples = opt.ask()``  # (popsize, dim)
        2. evaluate each row, giving ``costs``  # (popsize,)
        3. ``opt.tell(samples, costs)``
        4. repeat until ``opt.stop()`` or the budget is spent.

    ``ask()`` called again before ``tell()`` must return the same population (the loop may retry
    a failed evaluation).
    """

    @property
    def dim(self) -> int:
        """Number of parameters."""
        ...

    @property
    def popsize(self) -> int:
        """Number of samples per :meth:`ask`."""
        ...

    @property
    def n_updates(self) -> int:
        """Number of completed :meth:`tell` calls (counts restored ones after a checkpoint)."""
        ...

    @property
    def n_evaluations(self) -> int:
        """Number of samples told so far."""
        ...

    @property
    def mean(self) -> NDArray[np.float64]:
        """The current estimate of the optimum, the point the loop evaluates  # (dim,)."""
        ...

    @property
    def sigma(self) -> NDArray[np.float64]:
        """A finite, non-negative spread of the search per parameter (history columns)  # (dim,)."""
        ...

    @property
    def best(self) -> Best | None:
        """The best sample told so far and its cost, or None before the first :meth:`tell`."""
        ...

    def ask(self) -> NDArray[np.float64]:
        """The population to evaluate next  # (popsize, dim)."""
        ...

    def tell(self, samples: ArrayLike, costs: ArrayLike) -> Any:
        """Update on the costs of the last asked population (the return value is not used).

        Args:
            samples: the evaluated population, as asked  # (popsize, dim)
            costs: one finite cost per sample, lower is better  # (popsize,)
        """
        ...

    def stop(self) -> bool:
        """Whether the optimiser's own termination criteria are met."""
        ...

    def state_dict(self) -> dict[str, Any]:
        """The state as strict-JSON data, restored by :func:`optimizers.from_state_dict`.

        May raise :class:`~optimizers.errors.CheckpointError` for an optimiser that cannot be
        saved: the loop itself never calls it, the env run does after every update.
        """
        ...
