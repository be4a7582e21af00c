"""A run's settings: the initial sigma, the env options and id, the run directory's default name,
every setting checked into JSON data before anything is built, and the optimiser a new run
starts with."""

from __future__ import annotations

import inspect
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import optimizers
from mtof_gym.defaults import DEFAULT_POPSIZES
from mtof_gym.errors import OptimizationError
from mtof_gym.run.rundir import plain_json
from optimizers.validation import is_number

__all__ = [
    "DEFAULT_SIGMA",
    "check_env_id",
    "check_env_kwargs",
    "check_same_settings",
    "check_sigma",
    "default_out",
    "default_popsize",
    "new_optimizer",
    "run_settings",
    "sigma_vector",
]


DEFAULT_SIGMA = {"a": 0.1, "b": 0.1, "c": 0.05, "sigma2": 0.05}
"""Initial standard deviation per DMP parameter group, in action units (the action box is [-1, 1]):
slopes and offsets of the forcing term 0.1 (10 % of their range), kernel centres 0.05 (5 % of the
kernel spacing) and widths 0.05 (4.5 % of the fitted width): the centres and widths shape where the
forcing acts rather than how much, and large steps in them mostly add noise."""


def sigma_vector(
    labels: Sequence[str], sigma: float | Mapping[str, float] | Sequence[float] | None = None
) -> np.ndarray:
    """The initial standard deviation of every action entry.

    Args:
        labels: parameter group of each action entry ("a", "b", "c" or "sigma2")  # (dim,)
        sigma: None for :data:`DEFAULT_SIGMA`; a number for every entry; a dict group -> value
            overriding some groups of :data:`DEFAULT_SIGMA`; or one value per entry  # (dim,)

    Returns:
        sigma  # (dim,), every entry finite and > 0

    Raises:
        OptimizationError: unknown group, wrong length or a non-positive value.
    """
    labels = np.asarray(labels)
    if sigma is None or isinstance(sigma, Mapping):
        unknown = sorted(set(sigma or {}) - set(DEFAULT_SIGMA))
        if unknown:
            raise OptimizationError(
                f"unknown sigma group(s) {unknown}; valid groups: {', '.join(DEFAULT_SIGMA)}"
            )
        groups = {**DEFAULT_SIGMA, **(sigma or {})}
        try:
            values = np.array([float(groups[str(g)]) for g in labels])
        except (TypeError, ValueError) as exc:
            raise OptimizationError(f"sigma values must be numbers, got {sigma!r}") from exc
    else:
        try:
            values = np.broadcast_to(np.asarray(sigma, dtype=float), labels.shape).copy()
        except (TypeError, ValueError) as exc:
            raise OptimizationError(
                f"sigma must be None, a number, a dict group -> number or {labels.size} numbers, "
                f"got {sigma!r}"
            ) from exc
    if not np.all(np.isfinite(values) & (values > 0)):
        raise OptimizationError(f"sigma must be finite and > 0 everywhere, got {sigma!r}")
    return values


def check_sigma(sigma: float | Mapping[str, float] | Sequence[float] | None) -> None:
    """Check a ``sigma`` setting without knowing the action's size (see :func:`sigma_vector`).

    Raises:
        OptimizationError: unknown group, or a value that is not a finite number > 0.
    """
    if sigma is None or isinstance(sigma, Mapping) or np.ndim(sigma) == 0:
        sigma_vector(list(DEFAULT_SIGMA), sigma)
    else:
        sigma_vector(["a"] * len(sigma), sigma)


def check_env_kwargs(env_kwargs: Mapping[str, Any] | None) -> dict[str, Any]:
    """The env options of a run, checked against :class:`~mtof_gym.env.MultiTaskEnv`'s
    arguments and made JSON data (a scenario file becomes an absolute path).

    Raises:
        OptimizationError: unknown option (the message names the valid ones), or not JSON data.
    """
    from mtof_gym.env import MultiTaskEnv

    kwargs = dict(env_kwargs or {})
    valid = [p for p in inspect.signature(MultiTaskEnv.__init__).parameters if p != "self"]
    unknown = sorted(set(kwargs) - set(valid))
    if unknown:
        raise OptimizationError(
            f"unknown env option(s) {unknown}; valid options: {', '.join(valid)}"
        )
    scenario = kwargs.get("scenario")
    if isinstance(scenario, str | os.PathLike) and Path(scenario).is_file():
        # Recorded in the checkpoint: an absolute path resumes from any working directory.
        kwargs["scenario"] = str(Path(scenario).resolve())
    try:
        json.dumps(kwargs)
    except TypeError as exc:
        raise OptimizationError(
            f"env options must be JSON data (numbers, strings, lists, dicts) to be recorded in "
            f"the checkpoint: {exc}"
        ) from None
    return kwargs


def check_env_id(env_id: str) -> None:
    """Raise :class:`OptimizationError` naming the valid ids if ``env_id`` is not registered."""
    import gymnasium as gym

    from mtof_gym.registration import ENV_ID_CHOICES

    if env_id not in gym.registry:
        valid = ", ".join(ENV_ID_CHOICES)
        raise OptimizationError(f"unknown env id {env_id!r}; valid ids: {valid}")


def default_out(scenario_id: str, optimizer: str, seed: int) -> Path:
    """The default run directory, ``runs/<ID>-<optimizer>-s<seed>`` under the working directory,
    with ``ID`` the scenario's own id (a file's, for "MTOF-Scenario-v1") and an outside
    optimiser's ``lib:Name`` written ``lib-Name``."""
    return Path.cwd() / "runs" / f"{scenario_id}-{optimizer.replace(':', '-')}-s{seed}"


def run_settings(
    env_id: str,
    optimizer: str,
    updates: int,
    popsize: int | None,
    seed: int,
    threshold: str | float | None,
    threshold_margin: float,
    sigma: Any,
    env_kwargs: Mapping[str, Any] | None,
    optimizer_options: Mapping[str, Any] | None,
    budget: int | None = None,
    target: str | float | None = None,
) -> dict[str, Any]:
    """Every setting of a run checked (before anything is built or written), as JSON data."""
    try:
        optimizers.check_name(optimizer)  # ours, "cma:CMAEvolutionStrategy" or "ng:<name>"
    except optimizers.OptimizerError as exc:
        raise OptimizationError(str(exc)) from None
    checked = [("updates", updates, 0), ("seed", seed, 0)]
    if popsize is not None:  # None: the optimiser's default, once the action's size is known
        checked.append(("popsize", popsize, 1))
    for name, value, low in checked:
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
            raise OptimizationError(f"{name} must be an integer >= {low}, got {value!r}")
    if not (threshold is None or threshold == "auto" or is_number(threshold)):
        raise OptimizationError(f"threshold must be None, 'auto' or a number, got {threshold!r}")
    if not (target is None or target == "auto" or is_number(target)):
        raise OptimizationError(f"target must be None, 'auto' or a number, got {target!r}")
    if budget is not None and (
        isinstance(budget, bool) or not isinstance(budget, int | np.integer) or budget < 1
    ):
        raise OptimizationError(
            f"budget must be None or an integer >= 1 (rollouts), got {budget!r}"
        )
    if not (is_number(threshold_margin) and threshold_margin >= 0):
        raise OptimizationError(
            f"threshold margin must be a finite number >= 0, got {threshold_margin!r}"
        )
    check_sigma(sigma)
    options = dict(optimizer_options or {})
    reserved = sorted(set(options) & {"mean", "sigma", "popsize", "seed", "bounds", "budget"})
    if reserved:
        raise OptimizationError(
            f"optimizer option(s) {reserved} are set by the loop; use the arguments of "
            "run_optimization (sigma, popsize, seed) instead"
        )
    check_env_id(env_id)
    return plain_json(
        {
            "env_id": env_id,
            "env_kwargs": check_env_kwargs(env_kwargs),
            "optimizer": optimizer,
            "optimizer_options": options,
            "popsize": None if popsize is None else int(popsize),
            "seed": int(seed),
            "sigma": sigma,
            "threshold": threshold,
            "threshold_margin": float(threshold_margin),
            "updates": int(updates),
            **({} if budget is None else {"budget": int(budget)}),
            **({} if target is None else {"target": target}),
        }
    )


def default_popsize(optimizer: str, popsize: int | None, dim: int) -> int:
    """The population size of a run: ``popsize`` if given, else the package's default for
    ``optimizer`` (:data:`~mtof_gym.defaults.DEFAULT_POPSIZES`), else the optimiser's own
    default for ``dim`` parameters (PI^BB and random search 10, CMA-ES pycma's
    ``4 + 3 ln(dim)``), else (an outside optimiser) 8."""
    if popsize is not None:
        return int(popsize)
    if optimizer in DEFAULT_POPSIZES:
        return DEFAULT_POPSIZES[optimizer]
    if optimizer in optimizers.names():
        return int(optimizers.make(optimizer, mean=np.zeros(dim), sigma=1.0, seed=0).popsize)
    return 8


def new_optimizer(
    name: str,
    sigma: np.ndarray,
    *,
    popsize: int,
    seed: int,
    updates: int,
    options: Mapping[str, Any] | None = None,
):
    """The optimiser a new run starts: ``name`` from action 0 in the action box, at ``sigma``
    (dim,) (see :func:`sigma_vector`); an optimiser that plans by a budget of evaluations
    (nevergrad's) is given ``updates * popsize``."""
    extra = {}
    if "budget" in optimizers.options(name):
        # nevergrad plans by its budget of evaluations (NGOpt picks its algorithm by it).
        extra["budget"] = updates * popsize
    return optimizers.make(
        name, mean=np.zeros(len(sigma)), sigma=sigma, popsize=popsize, seed=seed,
        bounds=(-1.0, 1.0), **extra, **(options or {}),
    )  # fmt: skip


def check_same_settings(saved: dict, settings: dict, out: Path) -> None:
    """Raise :class:`OptimizationError` if a resumed run's settings differ from its checkpoint's
    in anything but its budget (updates or rollouts)."""
    for key in sorted(set(saved) | set(settings)):
        if key in ("updates", "budget"):
            continue
        if saved.get(key) != settings.get(key):
            raise OptimizationError(
                f"cannot resume {out}: {key}={settings.get(key)!r} differs from the "
                f"checkpoint's {saved.get(key)!r} (only the budget, in updates or rollouts, "
                "may change)"
            )
