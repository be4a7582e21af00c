"""Scenarios as data: scenario files -> validated :class:`Scenario` objects.

:mod:`~mtof_gym.scenarios.scenario` holds the dataclasses, :mod:`~mtof_gym.scenarios.parser`
checks a file's content into them, :mod:`~mtof_gym.scenarios.files` finds and loads the files,
:mod:`~mtof_gym.scenarios.reach` checks goals against the robot's reach,
:mod:`~mtof_gym.scenarios.success` holds the success rules and
:mod:`~mtof_gym.scenarios.witness` the witnesses.
"""

from mtof_gym.errors import ReachWarning, ScenarioError
from mtof_gym.scenarios.files import load_scenario, scenario_data, scenario_files
from mtof_gym.scenarios.parser import parse_scenario
from mtof_gym.scenarios.scenario import Scenario, TaskSpec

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
