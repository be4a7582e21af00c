"""Scenarios as data: scenario files -> validated :class:`Scenario` objects."""

from mtof_gym.scenarios.scenario import (
    ReachWarning,
    Scenario,
    ScenarioError,
    TaskSpec,
    load_scenario,
    parse_scenario,
    scenario_data,
    scenario_files,
)

__all__ = [
    "ReachWarning",
    "Scenario",
    "ScenarioError",
    "TaskSpec",
    "load_scenario",
    "parse_scenario",
    "scenario_data",
    "scenario_files",
]
