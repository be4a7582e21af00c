"""The registry of optimiser classes and of the state-dict loaders of adapted optimisers: what
:func:`optimizers.make` builds by name and :func:`from_state_dict` restores."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

from optimizers.errors import OptimizerError, UnknownOptimizerError
from optimizers.protocol import AskTell

__all__ = ["from_state_dict", "register", "register_state_loader", "registered"]

#: name -> optimiser class (an :class:`~optimizers.base.Optimizer` subclass).
_REGISTRY: dict[str, type] = {}
_STATE_LOADERS: dict[str, Callable[[dict[str, Any]], AskTell]] = {}

_T = TypeVar("_T", bound=type)


def register(name: str) -> Callable[[_T], _T]:
    """Class decorator adding an optimiser to the registry used by ``make`` and checkpoints.

    Args:
        name: the registry key, also stored as ``"name"`` in :meth:`Optimizer.state_dict`.
    """

    def decorator(cls: _T) -> _T:
        if name in _REGISTRY or name in _STATE_LOADERS:
            raise OptimizerError(f"optimiser name {name!r} is already registered")
        cls.name = name
        _REGISTRY[name] = cls
        return cls

    return decorator


def registered() -> dict[str, type]:
    """Return a copy of the registry, name -> class, sorted by name."""
    return dict(sorted(_REGISTRY.items()))


def register_state_loader(name: str, loader: Callable[[dict[str, Any]], AskTell]) -> None:
    """Let :func:`from_state_dict` restore state dicts named ``name`` that no registered class
    makes (the adapters of :mod:`optimizers.adapters` use it).

    Args:
        name: the ``"name"`` of the state dicts ``loader`` restores.
        loader: ``loader(state) -> optimiser``.
    """
    if name in _REGISTRY or name in _STATE_LOADERS:
        raise OptimizerError(f"state dict name {name!r} is already registered")
    _STATE_LOADERS[name] = loader


def from_state_dict(state: dict[str, Any]) -> AskTell:
    """Rebuild an optimiser of any registered kind from its ``state_dict()`` output.

    Args:
        state: the dict, dispatched on its ``"name"`` key: a registered optimiser
            (:meth:`Optimizer.state_dict`) or an adapted one
            (:meth:`optimizers.adapters.Adapter.state_dict`, name ``"adapted"``).

    Raises:
        UnknownOptimizerError: if the name is not registered.
        OptimizerError: if the dict is malformed or from another format version.
    """
    if not isinstance(state, dict) or "name" not in state:
        raise OptimizerError("a state dict must be a dict with a 'name' key (from state_dict())")
    name = state["name"]
    if name in _STATE_LOADERS:
        return _STATE_LOADERS[name](state)
    if name not in _REGISTRY:
        raise UnknownOptimizerError(
            f"state dict names optimiser {name!r}, which is not registered; "
            f"registered: {', '.join(sorted(_REGISTRY))}, and the state dicts of adapted "
            f"optimisers: {', '.join(sorted(_STATE_LOADERS)) or 'none'}"
        )
    return _REGISTRY[name]._from_state(state)
