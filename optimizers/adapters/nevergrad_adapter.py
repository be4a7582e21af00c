"""A nevergrad optimiser behind the package's protocol, and ``"ng:<name>"``.

nevergrad asks and tells one candidate at a time; the adapter asks ``popsize`` candidates per
update (at most the optimiser's ``num_workers``, the number of pending candidates nevergrad plans
for) and tells each with ``tell(candidate, cost)``. The rest:

- :attr:`~Adapter.mean`: the value of ``optimizer.recommend()`` after each update (before the
  first one, the parametrisation's initial value), computed once per update.
- :attr:`~Adapter.sigma`: nevergrad has no common step size, so this is the standard deviation per
  parameter of the last told population (an observed spread; 0 with ``popsize=1``), and before
  the first update the parametrisation's mutation scale.
- :attr:`~Adapter.best`: tracked by the adapter over the samples told through it.
- :meth:`~Adapter.stop`: True once the optimiser's ``budget`` (in evaluations) no longer holds a
  whole population; nevergrad itself keeps asking past its budget, which is only a plan.

Only vector parametrisations fit the protocol: an ``ng.p.Array`` of shape (dim,).

Checkpoints embed the optimiser's ``dump(path)`` pickle, made and read back through a temporary
file. Its random numbers come from the parametrisation's ``random_state`` (inside the pickle) and,
in places, from numpy's global RNG (the adapter's private stream, saved beside it).

nevergrad is optional (``pip install 'mtof-gym[ng]'``): it is imported only when an ``"ng:"``
optimiser is built or restored, and importing it leaves the caller's global RNG as found.
"""

from __future__ import annotations

import difflib
import os
import tempfile
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optimizers.adapters.core import Adapter, check_start
from optimizers.adapters.rng import PrivateGlobalRNG, preserved_global_rng
from optimizers.base import Seed
from optimizers.errors import (
    AdaptError,
    CheckpointError,
    MissingDependencyError,
    OptimizerError,
    UnknownOptimizerError,
)

__all__ = ["NevergradAdapter", "import_nevergrad", "make_nevergrad", "nevergrad_names"]


def import_nevergrad() -> ModuleType:
    """``import nevergrad`` (leaving numpy's global RNG as found), or a clear error.

    Raises:
        MissingDependencyError: nevergrad is not installed.
    """
    try:
        with preserved_global_rng():
            import nevergrad
    except ImportError as exc:
        raise MissingDependencyError(
            "nevergrad is not installed (it is optional): pip install 'mtof-gym[ng]' or "
            f"pip install 'nevergrad>=1.0,<2' ({exc})"
        ) from exc
    return nevergrad


def nevergrad_names() -> tuple[str, ...]:
    """The names of ``ng.optimizers.registry``, sorted (empty when nevergrad is absent)."""
    try:
        ng = import_nevergrad()
    except MissingDependencyError:
        return ()
    return tuple(sorted(ng.optimizers.registry))


class NevergradAdapter(Adapter):
    """A nevergrad optimiser (``ng.optimizers.base.Optimizer``) behind the protocol.

    Args:
        optimizer: the optimiser, with an ``ng.p.Array`` parametrisation of shape (dim,) and no
            pending asks.
        rng: its private stream of numpy's global RNG.
        popsize: candidates asked per update (None: the optimiser's ``num_workers``).
        sigma: the spread reported before the first update (None: the parametrisation's mutation
            scale, or 0 when it has none of the expected form).
        box: ``(lower, upper)`` the asked points are clipped into (+-inf for an open side), or
            None. nevergrad is told each cost against its own candidate.

    Raises:
        AdaptError: a parametrisation that is not a vector, or a popsize that is not an integer
            in [1, num_workers].
    """

    kind = "nevergrad"

    def __init__(
        self,
        optimizer: Any,
        *,
        rng: PrivateGlobalRNG,
        popsize: int | None = None,
        sigma: ArrayLike | None = None,
        box: tuple[ArrayLike, ArrayLike] | None = None,
    ) -> None:
        ng = import_nevergrad()
        name = type(optimizer).__name__
        param = optimizer.parametrization
        if not isinstance(param, ng.p.Array) or np.ndim(param.value) != 1:
            raise AdaptError(
                f"the parametrization of the nevergrad optimiser {name} is "
                f"{type(param).__name__} of shape {np.shape(param.value)}: the adapter needs an "
                "ng.p.Array of shape (dim,) (vectors in, vectors out)"
            )
        workers = int(optimizer.num_workers)
        popsize = workers if popsize is None else popsize
        if (
            isinstance(popsize, bool)
            or not isinstance(popsize, int | np.integer)
            or not 1 <= popsize <= workers
        ):
            raise AdaptError(
                f"popsize must be an integer in [1, num_workers={workers}] for the nevergrad "
                f"optimiser {name}, got {popsize!r}: nevergrad plans for at most num_workers "
                f"pending candidates (build it with num_workers={popsize})"
            )
        if sigma is None:
            sigma = _mutation_scale(param)
        dim = int(np.size(param.value))
        super().__init__(
            optimizer,
            rng=rng,
            dim=dim,
            popsize=int(popsize),
            mean=None,
            sigma=np.broadcast_to(np.asarray(sigma, dtype=float), (dim,)),
        )
        self._box = None if box is None else tuple(np.asarray(b, dtype=float) for b in box)

    def _ask(self) -> tuple[list[NDArray[np.float64]], list[Any]]:
        candidates = [self._wrapped.ask() for _ in range(self._popsize)]
        values = [np.asarray(c.value, dtype=float) for c in candidates]
        if self._box is not None:
            values = [np.clip(v, *self._box) for v in values]
        return values, candidates

    @property
    def algorithm(self) -> str:
        """The chain of what draws the samples, e.g. ``NGOpt > _MetaModel > _CMA``: a
        meta-optimiser's pick (``.optim``), followed down."""
        names, opt = [self._type_name()], self._wrapped
        for _ in range(8):
            opt = getattr(opt, "optim", None) or getattr(opt, "_optim", None)
            if opt is None or not hasattr(opt, "ask"):
                break
            names.append(type(opt).__name__)
        return " > ".join(names)

    def _extra_state(self) -> dict[str, Any]:
        if self._box is None:
            return {"box": None}
        # Strict JSON: an open side (+-inf) is null.
        return {"box": [[None if np.isinf(v) else float(v) for v in b] for b in self._box]}

    def _load_extra_state(self, state: dict[str, Any]) -> None:
        box = state.get("box")
        if box is None:
            self._box = None
            return
        lower, upper = box
        self._box = (
            np.array([-np.inf if v is None else v for v in lower], dtype=float),
            np.array([np.inf if v is None else v for v in upper], dtype=float),
        )

    def _tell(
        self, samples: NDArray[np.float64], costs: NDArray[np.float64], rows: NDArray[np.intp]
    ) -> None:
        candidates = list(self._handles)
        for i in rows:  # repaired by the caller: told to nevergrad as a point it did not ask
            candidates[i] = self._wrapped.parametrization.spawn_child(new_value=samples[i].copy())
        for candidate, cost in zip(candidates, costs, strict=True):
            self._wrapped.tell(candidate, float(cost))

    def _current_mean(self) -> ArrayLike:
        return self._wrapped.recommend().value

    def _stop(self) -> bool:
        budget = self._wrapped.budget
        return budget is not None and budget - self._wrapped.num_ask < self._popsize

    def _close(self) -> None:
        # nevergrad runs scipy's optimisers (COBYLA, Powell, ...; NGOpt picks them for small
        # problems) in a thread that waits on a queue for the next cost, stopped only when the
        # optimiser is garbage collected, which an interpreter exiting with a reference to it
        # never does: it waits for that thread forever. Stop every such thread in the tree.
        for opt in _optimizer_tree(self._wrapped):
            thread = getattr(opt, "_messaging_thread", None)
            if thread is not None:
                thread.stop()
                opt._messaging_thread = None  # nevergrad starts a new one at the next ask
                inner = getattr(thread, "_thread", None)  # the threading.Thread it wraps
                if inner is not None:
                    inner.join(timeout=_JOIN_TIMEOUT)

    def _dumps(self) -> bytes:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "optimizer.pkl"
            try:
                self._wrapped.dump(path)
            except Exception as exc:
                raise CheckpointError(
                    f"cannot checkpoint the nevergrad optimiser {self._type_name()}: its dump() "
                    f"failed ({type(exc).__name__}: {exc})"
                ) from exc
            return path.read_bytes()

    @classmethod
    def _loads(cls, data: bytes) -> Any:
        ng = import_nevergrad()
        fd, name = tempfile.mkstemp(suffix=".pkl")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
            return ng.optimizers.base.Optimizer.load(name)
        finally:
            os.unlink(name)


#: How long :meth:`NevergradAdapter.close` waits for a stopped thread to end [s] (it ends at its
#: next evaluation request, one step of the scipy optimiser away).
_JOIN_TIMEOUT = 10.0


def _optimizer_tree(root: Any) -> list[Any]:
    """``root`` and every nevergrad optimiser it holds, at any depth (a meta-optimiser's choice,
    a portfolio's members, a chain's stages)."""
    base = import_nevergrad().optimizers.base.Optimizer
    found, stack, seen = [], [root], set()
    while stack:
        obj = stack.pop()
        if id(obj) in seen:
            continue
        seen.add(id(obj))
        found.append(obj)
        for value in vars(obj).values():
            items = value if isinstance(value, list | tuple) else (value,)
            stack.extend(v for v in items if isinstance(v, base))
    return found


def _mutation_scale(param: Any) -> ArrayLike:
    """The mutation scale of an ``ng.p.Array`` (``set_mutation(sigma=...)``), else 0."""
    try:
        value = np.asarray(param.sigma.value, dtype=float)
        np.broadcast_to(value, np.shape(param.value))
    except (AttributeError, TypeError, ValueError):
        return 0.0
    return value


def make_nevergrad(
    optimizer: str,
    mean: ArrayLike,
    sigma: ArrayLike,
    popsize: int | None = None,
    seed: Seed = None,
    bounds: tuple[ArrayLike, ArrayLike] | None = None,
    budget: int | None = None,
) -> NevergradAdapter:
    """``ng.optimizers.registry[optimizer](...)`` on a vector parametrisation, seeded and adapted.

    Args:
        optimizer: a name of ``ng.optimizers.registry``, e.g. "NGOpt", "TBPSA", "DE",
            "OnePlusOne".
        mean: the initial value of the ``ng.p.Array`` parametrisation  # (dim,)
        sigma: its mutation scale (``set_mutation(sigma=...)``), one number or one per parameter
            # () or (dim,)
        popsize: candidates per update, passed as ``num_workers`` (None: 1).
        seed: seeds the parametrisation's ``random_state`` and the optimiser's private stream of
            numpy's global RNG (two streams spawned from ``numpy.random.SeedSequence(seed)``); a
            Generator seeds them from a number drawn from it; None from fresh OS entropy.
        bounds: ``(lower, upper)``, +-inf for an open side: the adapter clips the asked points
            into it, and the parametrisation stays unbounded, so the first samples are drawn
            around the mean with the mutation scale, as in the other optimisers of this package
            (nevergrad's ``set_bounds`` would make its CMA start at 0.15 of that scale).
        budget: evaluations the optimiser plans for (None: no budget); some optimisers, NGOpt
            first, choose their algorithm from it and from ``num_workers``. The adapter stops
            once the budget no longer holds a whole population.

    Raises:
        UnknownOptimizerError: a name nevergrad does not know (with close matches).
        MissingDependencyError: nevergrad is not installed.
        OptimizerError: a bad mean, sigma, popsize, seed, bounds or budget (naming the value),
            or nevergrad refusing to build the optimiser.
    """
    ng = import_nevergrad()
    registry = ng.optimizers.registry
    check_nevergrad_name(optimizer, registry)
    x0, sigma_vec, box = check_start(mean, sigma, bounds)
    popsize = 1 if popsize is None else popsize
    if isinstance(popsize, bool) or not isinstance(popsize, int | np.integer) or popsize < 1:
        raise OptimizerError(f"popsize must be an integer >= 1, got {popsize!r}")
    if budget is not None and (
        isinstance(budget, bool) or not isinstance(budget, int | np.integer) or budget < popsize
    ):
        raise OptimizerError(
            f"budget must be None or an integer >= popsize={popsize} (evaluations, at least one "
            f"population), got {budget!r}"
        )
    param_seed, global_seed = _seed_sequence(seed).spawn(2)
    rng = PrivateGlobalRNG.seeded(global_seed)
    scale = float(sigma_vec[0]) if np.all(sigma_vec == sigma_vec[0]) else sigma_vec
    with rng.active():
        # No set_bounds: on a fully bounded parametrisation nevergrad's CMA (NGOpt's pick for
        # many parameters) starts at 0.15 of the mutation scale (its _CMA's scale_multiplier),
        # which is no equal start. The adapter clips the asked points into the box instead.
        param = ng.p.Array(init=x0).set_mutation(sigma=scale)
        param.random_state = np.random.RandomState(np.random.MT19937(param_seed))
        try:
            opt = registry[optimizer](
                parametrization=param,
                budget=None if budget is None else int(budget),
                num_workers=int(popsize),
            )
        except Exception as exc:
            raise OptimizerError(
                f"nevergrad could not build {optimizer!r} with popsize (num_workers)={popsize}, "
                f"budget={budget}: {type(exc).__name__}: {exc}"
            ) from exc
    return NevergradAdapter(opt, rng=rng, popsize=int(popsize), sigma=sigma_vec, box=box)


def check_nevergrad_name(name: str, registry: Any = None) -> None:
    """Raise :class:`UnknownOptimizerError` with close matches unless ``name`` is registered.

    Args:
        name: a name of ``ng.optimizers.registry`` (case matters).
        registry: the registry (None: import nevergrad's).
    """
    if registry is None:
        registry = import_nevergrad().optimizers.registry
    if isinstance(name, str) and name in registry:
        return
    by_lower: dict[str, list[str]] = {}
    for known in sorted(registry):
        by_lower.setdefault(known.lower(), []).append(known)
    close = difflib.get_close_matches(str(name).lower(), list(by_lower), n=6, cutoff=0.6)
    matches = [known for c in close for known in by_lower[c]]
    hint = "no close match"
    if matches:
        hint = f"close matches: {', '.join('ng:' + m for m in matches)}"
    raise UnknownOptimizerError(
        f"unknown nevergrad optimiser {name!r}; {hint} (nevergrad has {len(registry)} names: "
        "optimizers.names(external=True) lists them)"
    )


def _seed_sequence(seed: Seed) -> np.random.SeedSequence:
    if isinstance(seed, np.random.Generator):
        return np.random.SeedSequence(int(seed.integers(2**63)))
    if seed is None:
        return np.random.SeedSequence()
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise OptimizerError(
            f"seed must be a non-negative int, a numpy Generator or None, got {seed!r}"
        )
    return np.random.SeedSequence(int(seed))
