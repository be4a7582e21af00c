"""The shipped scenario files (every version) and loading a scenario by id or path."""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Mapping
from importlib import resources
from pathlib import Path

from mtof_gym.cost import DEFAULT_COST
from mtof_gym.errors import ScenarioError
from mtof_gym.scenarios import reach
from mtof_gym.scenarios.parser import parse
from mtof_gym.scenarios.scenario import Scenario
from mtof_gym.validation import read_toml

__all__ = ["SCENARIO_PACKAGES", "load_scenario", "scenario_data", "scenario_files"]


#: The data packages holding scenario files: the current versions, then the frozen older ones.
SCENARIO_PACKAGES = ("mtof_gym.envs", "mtof_gym.envs.v2", "mtof_gym.envs.v1", "mtof_gym.envs.v0")


def scenario_files() -> dict[str, Path]:
    """The scenario files shipped with the package, keyed by their id (every version)."""
    out = {}
    for package in SCENARIO_PACKAGES:
        for entry in resources.files(package).iterdir():  # folders (robots/, v0/) are skipped
            if entry.name.endswith(".toml"):
                path = Path(str(entry))
                out[read_toml(path, ScenarioError)["id"]] = path
    return dict(sorted(out.items()))


def _scenario_path(path_or_id: str | os.PathLike) -> Path:
    """The file of a shipped scenario's id, or the file named."""
    shipped = scenario_files()
    key = str(path_or_id)
    if key in shipped:
        return shipped[key]
    path = Path(path_or_id)
    if not path.is_file():
        raise ScenarioError(
            f"scenario {key!r} is neither a shipped id ({sorted(shipped)}) nor a file"
        )
    return path


def scenario_data(scenario: str | os.PathLike | Scenario) -> dict:
    """A scenario's full content, as JSON data (what a run records to be reproduced).

    Args:
        scenario: a shipped scenario's id or a TOML file (its parsed TOML data: what the file
            says, defaults left out), or a :class:`Scenario` (its fields, but ``source``, which
            says where it was read from, not what it is).

    Raises:
        ScenarioError: unknown id, unreadable file or invalid TOML.
    """
    if isinstance(scenario, Scenario):
        data = {k: v for k, v in dataclasses.asdict(scenario).items() if k != "source"}
    else:
        data = read_toml(_scenario_path(scenario), ScenarioError)
    return json.loads(json.dumps(data, default=str))  # tuples become lists


def load_scenario(
    path_or_id: str | Path, default_cost: Mapping[str, float] = DEFAULT_COST
) -> Scenario:
    """Load a scenario from a TOML file, or by the id of a shipped scenario.

    ``default_cost`` is the cost of a file without a ``[cost]`` table (every shipped file has
    one).

    Raises:
        ScenarioError: unknown id (the message lists the shipped ids), unreadable file, invalid
            content.

    Warns:
        ReachWarning: a task's goal or explicit start lies beyond its palm's reach
            (:func:`check_reach`).
    """
    path = _scenario_path(path_or_id)
    scenario = parse(read_toml(path, ScenarioError), str(path), default_cost)
    reach.warn_unreachable(scenario)
    return scenario
