"""What a run record holds to be reproduced, and the check that its scenario is still the same.

A run's ``checkpoint.json`` and ``params.json`` keep the scenario's full content
(:func:`~mtof_gym.scenarios.files.scenario_data`: the parsed TOML of its file) and the
:func:`versions` of the software and the machine that wrote them. An id or a file name alone can
lie: a scenario file edited after a run gives other episodes under the same name, so a resume,
an evaluation, a render or a restore of the run's parameters refuses a scenario whose content
changed (:func:`check_scenario_unchanged`), naming what changed.
"""

from __future__ import annotations

import functools
import importlib.metadata
import platform
from collections.abc import Mapping
from typing import Any

from mtof_gym.errors import OptimizationError, ScenarioError
from mtof_gym.scenarios.files import scenario_data

__all__ = [
    "DISTRIBUTIONS",
    "check_scenario_unchanged",
    "content_changes",
    "scenario_source",
    "versions",
]

#: The distributions whose versions a run records (nevergrad only when installed).
DISTRIBUTIONS = ("mtof-gym", "mujoco", "placo", "numpy", "cma", "nevergrad")
_OPTIONAL = ("nevergrad",)
#: Changes named in one error message at most (the rest are counted).
_MAX_NAMED = 3


def _cpu() -> str:
    """The CPU's model name (Linux's /proc/cpuinfo), else what ``platform.processor()`` says."""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                key, sep, value = line.partition(":")
                if sep and key.strip() == "model name":
                    return value.strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


@functools.lru_cache(maxsize=1)
def _versions() -> tuple[tuple[str, str | None], ...]:
    out: list[tuple[str, str | None]] = []
    for name in DISTRIBUTIONS:
        try:
            out.append((name, importlib.metadata.version(name)))
        except importlib.metadata.PackageNotFoundError:
            if name not in _OPTIONAL:
                out.append((name, None))
    out += [
        ("python", platform.python_version()),
        ("cpu", _cpu()),
        ("machine", platform.machine()),
        ("platform", platform.platform()),
    ]
    return tuple(out)


def versions() -> dict[str, str | None]:
    """The versions of what a run's numbers depend on, and the machine they were computed on.

    Returns:
        ``mtof-gym``, ``mujoco``, ``placo``, ``numpy``, ``cma`` (None if not installed),
        ``nevergrad`` (only if installed), ``python``, ``cpu`` (the CPU's model name),
        ``machine`` (e.g. "x86_64") and ``platform`` (the OS and its C library).
    """
    return dict(_versions())


def scenario_source(env_id: str, env_kwargs: Mapping[str, Any]) -> str:
    """What the scenario of a run is read from: its ``scenario`` option (a file, for
    "MTOF-Scenario-v1" and "-v0"), else the shipped id itself."""
    return str(env_kwargs.get("scenario", env_id))


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def content_changes(old: Any, new: Any, where: str = "") -> list[str]:
    """What differs between two scenario contents (JSON data), one entry per changed value.

    Args:
        old: the recorded content.
        new: the current content.
        where: the key path of ``old`` and ``new`` (empty at the top).

    Returns:
        e.g. ``["hold: 0.2 -> 0.5", "tasks[0].goal: [0.3, 0.1, 0.7] -> [0.35, 0.1, 0.7]"]``,
        ``"<key> added (...)"`` or ``"<key> removed (was ...)"``; empty if they are equal.
    """
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for key in sorted(set(old) | set(new), key=str):
            path = f"{where}.{key}" if where else str(key)
            if key not in new:
                out.append(f"{path} removed (was {_show(old[key])})")
            elif key not in old:
                out.append(f"{path} added ({_show(new[key])})")
            else:
                out += content_changes(old[key], new[key], path)
        return out
    nested = isinstance(old, list) and isinstance(new, list) and len(old) == len(new)
    if nested and any(isinstance(v, dict | list) for v in [*old, *new]):
        out = []
        for i, (a, b) in enumerate(zip(old, new, strict=True)):
            out += content_changes(a, b, f"{where}[{i}]")
        return out
    # true is not 1 in a scenario file, though Python finds them equal.
    if old != new or isinstance(old, bool) != isinstance(new, bool):
        return [f"{where or 'content'}: {_show(old)} -> {_show(new)}"]
    return []


def check_scenario_unchanged(recorded: Any, source: str, what: str) -> None:
    """Raise unless the scenario read from ``source`` now has the ``recorded`` content.

    Args:
        recorded: the content a run recorded (:func:`~mtof_gym.scenarios.files.scenario_data`).
        source: the scenario's file or shipped id (:func:`scenario_source`).
        what: the start of the message, e.g. "cannot resume runs/x".

    Raises:
        OptimizationError: the content differs (the message names the first changes) or the
            scenario cannot be read any more.
    """
    try:
        current = scenario_data(source)
    except ScenarioError as exc:
        raise OptimizationError(f"{what}: its scenario cannot be read any more: {exc}") from None
    changes = content_changes(recorded, current)
    if not changes:
        return
    named = "; ".join(changes[:_MAX_NAMED])
    if len(changes) > _MAX_NAMED:
        named += f"; and {len(changes) - _MAX_NAMED} more"
    raise OptimizationError(
        f"{what}: its scenario {source} changed since the run recorded it ({named}); put the "
        "recorded content back (it is in the run's checkpoint.json) or start a new run"
    )
