"""Witnesses: for each scenario id, an action that meets its success rule with margin.

A witness (``envs/witnesses/<id>.json``, installed as ``mtof_gym/envs/witnesses/``) holds an
action (``"action"``), the record it gave when it was found (``"record"``) and how it was found
(``"found_by"``: command, optimiser, seed, budget). It shows the scenario can be solved, with
margin: every goal its success needs within :data:`MARGIN_ERROR` (1.5 cm) where the rule looks,
no failed QP, and the centre of pressure at least :data:`MARGIN_SUPPORT` (1 cm) inside the feet
throughout the motion. A scenario without one is *open*: listed and runnable, not graded.

A scenario's status (:func:`status`): "open" (no witness), "tutorial" (a witness, and action 0
already succeeds), "misaligned" (a witness, but its cost failed the held-out alignment
measurement: ``envs/verdicts.json``, from ``benchmarks/alignment.py``) or "graded".
"""

from __future__ import annotations

import json
from importlib import resources
from typing import Any

__all__ = [
    "MARGIN_ERROR",
    "MARGIN_SUPPORT",
    "STATUSES",
    "load_witness",
    "meets_margin",
    "misaligned",
    "status",
]

#: A witness's needed goals are at most this far where its rule looks [m].
MARGIN_ERROR = 0.015
#: ... and its centre of pressure at least this far inside the support polygon [m].
MARGIN_SUPPORT = 0.01
#: What a scenario is to the benchmark.
STATUSES = ("graded", "tutorial", "misaligned", "open")


def load_witness(env_id: str) -> dict[str, Any] | None:
    """The witness of ``env_id``, or None if it has none (the scenario is open)."""
    entry = resources.files("mtof_gym.envs.witnesses").joinpath(f"{env_id}.json")
    if not entry.is_file():
        return None
    with entry.open("r") as fh:
        return json.load(fh)


def meets_margin(record: dict[str, Any], needed: list[str] | tuple[str, ...]) -> list[str]:
    """Why an episode record is not a witness of a scenario whose success needs ``needed``.

    Returns:
        The unmet conditions in words (empty: it is a witness).
    """
    problems = []
    if not record["success"]:
        problems.append("the episode does not meet its success rule")
    if record["termination_reason"] is not None or record["qp_failures"]:
        problems.append(f"it ends early ({record['termination_reason']})")
    for name in needed:
        error = record["rule_errors"][name]
        if not error <= MARGIN_ERROR:
            problems.append(f"{name} is {100 * error:.2f} cm off where the rule looks (> 1.5 cm)")
    if not record["support_margin"] >= MARGIN_SUPPORT:
        problems.append(
            f"its centre of pressure comes {100 * record['support_margin']:.2f} cm from the "
            "edge of the feet (< 1 cm)"
        )
    return problems


def misaligned() -> dict[str, str]:
    """The scenarios whose cost failed the held-out alignment measurement, and why."""
    entry = resources.files("mtof_gym.envs").joinpath("verdicts.json")
    with entry.open("r") as fh:
        return dict(json.load(fh)["misaligned"])


def status(env_id: str, action0_success: bool | None = None) -> str:
    """ "open" without a witness; with one, "tutorial" if action 0 succeeds (its witness record
    says whether, unless ``action0_success`` is given), else "misaligned" if its cost failed the
    held-out alignment measurement (:func:`misaligned`), else "graded"."""
    witness = load_witness(env_id)
    if witness is None:
        return "open"
    if action0_success is None:
        action0_success = bool(witness.get("action0_success", False))
    if action0_success:
        return "tutorial"
    return "misaligned" if env_id in misaligned() else "graded"
