"""mtof-gym: the Multiple Task Optimization Framework (Lober, Padois & Sigaud, Humanoids 2015).

Sets of simultaneous whole-body tasks on a torque-controlled humanoid in MuJoCo (the iCub; a
Unitree G1 with ``example-robot-data``), each task a DMP,
tracked by a weighted-sum QP (placo), scored by the compatibility cost and exposed as Gymnasium
envs. Importing the package registers the envs (nothing heavy is built at import time)::

    import gymnasium as gym
    import mtof_gym  # noqa: F401

    env = gym.make("MTOF-Configuration-v2")

``mtof_gym.to_dm_env(env_id, **kwargs)`` gives the same envs a ``dm_env.Environment`` face (see
:mod:`mtof_gym.dm_env_face`; dm_env is imported on first use).
"""

from __future__ import annotations

import importlib.metadata
from typing import Any

from mtof_gym.errors import (
    InvalidArgument,
    MtofError,
    OutdatedScenarioWarning,
    ReachWarning,
    RobotError,
    ScenarioError,
)
from mtof_gym.registration import (
    CURRENT_IDS,
    ENV_ID_CHOICES,
    ENV_IDS,
    LEGACY_IDS,
    SCENARIO_IDS,
)
from mtof_gym.robots.robot_files import load_robot, robot_files
from mtof_gym.scenarios.files import load_scenario, scenario_files
from mtof_gym.scenarios.scenario import Scenario

__all__ = [
    "CURRENT_IDS",
    "ENV_IDS",
    "ENV_ID_CHOICES",
    "LEGACY_IDS",
    "SCENARIO_IDS",
    "InvalidArgument",
    "MtofError",
    "OutdatedScenarioWarning",
    "ReachWarning",
    "RobotError",
    "Scenario",
    "ScenarioError",
    "load_robot",
    "load_scenario",
    "robot_files",
    "scenario_files",
    "to_dm_env",
]
try:
    __version__ = importlib.metadata.version("mtof-gym")
except importlib.metadata.PackageNotFoundError:  # pragma: no cover (a source tree on sys.path)
    __version__ = "unknown"


def __getattr__(name: str) -> Any:
    # Lazy export: ``import mtof_gym`` stays free of dm_env until to_dm_env is asked for.
    if name == "to_dm_env":
        from mtof_gym.dm_env_face import to_dm_env

        globals()["to_dm_env"] = to_dm_env  # later look-ups skip __getattr__
        return to_dm_env
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
