"""mtof-gym: the Multiple Task Optimization Framework (Lober, Padois & Sigaud, Humanoids 2015).

Sets of simultaneous whole-body tasks on a torque-controlled humanoid in MuJoCo (the iCub; a
Unitree G1 with ``example-robot-data``), each task a DMP,
tracked by a weighted-sum QP (placo), scored by the compatibility cost and exposed as Gymnasium
envs. Importing the package registers the envs (nothing heavy is built at import time)::

    import gymnasium as gym
    import mtof_gym  # noqa: F401

    env = gym.make("MTOF-Configuration-v0")

``mtof_gym.to_dm_env(env_id, **kwargs)`` gives the same envs a ``dm_env.Environment`` face (see
:mod:`mtof_gym.dm_env_face`; dm_env is imported on first use).
"""

from __future__ import annotations

import os
from typing import Any

# Offscreen rendering backend, read by MuJoCo when it is first imported. EGL where it exists,
# else OSMesa (Debian: libegl1 / libosmesa6). An explicit MUJOCO_GL is left alone.
if "MUJOCO_GL" not in os.environ:
    import ctypes.util

    os.environ["MUJOCO_GL"] = "egl" if ctypes.util.find_library("EGL") else "osmesa"

from gymnasium.envs.registration import register, registry

from .errors import RobotError
from .robots import load_robot, robot_files
from .scenario import ReachWarning, Scenario, ScenarioError, load_scenario, scenario_files

__all__ = [
    "ENV_IDS",
    "ENV_ID_CHOICES",
    "SCENARIO_IDS",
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
__version__ = "0.1.0"

#: The paper's scenarios (the iCub's), one file each in the repository's ``envs/``
#: (installed as ``mtof_gym/envs/``).
ENV_IDS = ("MTOF-Configuration-v0", "MTOF-Workspace-v0", "MTOF-WorkspaceDeactivation-v0")

#: Every shipped scenario file's id (the paper's first, then the others by id): each is
#: registered. Reading them parses a few small TOML files; no model is built.
SCENARIO_IDS = (*ENV_IDS, *sorted(set(scenario_files()) - set(ENV_IDS)))

#: Every registered id: the shipped scenarios and "MTOF-Scenario-v0", which takes ``scenario=``
#: a file.
ENV_ID_CHOICES = (*SCENARIO_IDS, "MTOF-Scenario-v0")


def _register() -> None:
    for env_id in ENV_ID_CHOICES:
        if env_id in registry:
            continue
        kwargs = {} if env_id == "MTOF-Scenario-v0" else {"scenario": env_id}
        # One step is one whole episode: no TimeLimit; the env terminates itself.
        register(id=env_id, entry_point="mtof_gym.env:MultiTaskEnv", kwargs=kwargs)


_register()


def __getattr__(name: str) -> Any:
    # Lazy export: ``import mtof_gym`` stays free of dm_env until to_dm_env is asked for.
    if name == "to_dm_env":
        from .dm_env_face import to_dm_env

        globals()["to_dm_env"] = to_dm_env  # later look-ups skip __getattr__
        return to_dm_env
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
