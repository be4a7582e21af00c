"""Shared fixtures of the simulation-side tests: robot assets and short scenarios.

Everything expensive (URDF cleaning, model compilation, env construction) is built once per
session here or once per module in the test files; episodes are kept short (about 1 s of motion)
so that the default run stays fast. Long end-to-end runs are marked ``slow``.
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import numpy as np
import pytest

# Before anything imports mujoco: importing mtof_gym picks the offscreen GL backend (MUJOCO_GL),
# which mujoco reads once, at its own import (a test module importing mujoco first would
# otherwise leave rendering on GLFW, which needs a display).
import mtof_gym  # noqa: F401

#: A short two-hand scenario: reachable goals in front of the palms, 0.6 s / 0.4 s reaches.
SHORT_SCENARIO = {
    "id": "MTOF-Short-v0",
    "description": "short two-hand reach for the tests",
    "robot": "iCubGazeboV2_5",
    "hold": 0.2,
    "deactivation": False,
    "tasks": [
        {"name": "left_hand", "frame": "l_hand", "goal": [0.26, 0.20, 0.70], "duration": 0.6},
        {"name": "right_hand", "frame": "r_hand", "goal": [0.25, -0.20, 0.68], "duration": 0.4},
    ],
}


def scenario_toml(data: dict) -> str:
    """A scenario mapping as TOML text (only the value types scenarios use)."""

    def value(v) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, list | tuple):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(float(v)) if isinstance(v, float) else repr(v)

    lines = [f"{k} = {value(v)}" for k, v in data.items() if k != "tasks"]
    for task in data.get("tasks", []):
        lines += ["", "[[tasks]]"] + [f"{k} = {value(v)}" for k, v in task.items()]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="session")
def robot_assets():
    """The default iCub's assets (cleaned URDF, joint names, standing pose)."""
    from mtof_gym.robot import assets

    return assets()


#: The shipped robots the physics tests run for (``each_robot``).
ROBOTS = ("iCubGazeboV2_5", "g1")


def robot_or_skip(name: str):
    """A robot's assets, or a skip naming what to install if its model's distribution is absent.

    The test is skipped only when the robot file's ``model.distribution`` is not installed
    (``importlib.metadata`` says so); any other failure to build the robot fails the test.
    """
    from mtof_gym.robot import assets
    from mtof_gym.robots import load_robot

    spec = load_robot(name)
    if spec.distribution is not None:
        try:
            importlib.metadata.distribution(spec.distribution)
        except importlib.metadata.PackageNotFoundError:
            extra = f" (pip install 'mtof-gym[{spec.extra}]')" if spec.extra else ""
            pytest.skip(f"robot {name!r}: its model's {spec.distribution} is not installed{extra}")
    return assets(name)


@pytest.fixture(scope="session")
def g1_robot():
    """The G1's assets (skipped without example-robot-data)."""
    return robot_or_skip("g1")


@pytest.fixture(scope="session", params=ROBOTS)
def each_robot(request):
    """Every shipped robot's assets in turn (skipped for a robot whose model is not installed)."""
    return robot_or_skip(request.param)


@pytest.fixture(scope="session")
def short_scenario_file(tmp_path_factory) -> Path:
    """:data:`SHORT_SCENARIO` written as a TOML file."""
    path = tmp_path_factory.mktemp("scenarios") / "short.toml"
    path.write_text(scenario_toml(SHORT_SCENARIO))
    return path


def _min_jerk_references(sim, goals, durations, motion: float) -> np.ndarray:
    """Straight minimum-jerk references from the palms' start, (n_hands, n_ticks, 3, 3).

    Args:
        sim: the :class:`~mtof_gym.simulation.Simulator`.
        goals: per hand, goal (3,) [m].
        durations: per hand, reach time [s].
        motion: motion time of the episode (after the settle) [s].
    """
    from mtof_gym.dmp import minimum_jerk

    t = sim.tick_times(motion)
    refs = np.zeros((len(sim.tasks), len(t), 3, 3))
    for i, (goal, duration) in enumerate(zip(goals, durations, strict=True)):
        pos, vel, acc = minimum_jerk(sim.task_start[i], np.asarray(goal, float), duration, t)
        refs[i, :, 0], refs[i, :, 1], refs[i, :, 2] = pos, vel, acc
    return refs


@pytest.fixture(scope="session")
def min_jerk_references():
    """The function :func:`_min_jerk_references` (straight reaches for a Simulator)."""
    return _min_jerk_references


@pytest.fixture
def short_scenario() -> dict:
    """A fresh deep copy of :data:`SHORT_SCENARIO` (tests may edit it)."""
    import copy

    return copy.deepcopy(SHORT_SCENARIO)


@pytest.fixture(scope="session")
def to_toml():
    """The function :func:`scenario_toml`."""
    return scenario_toml


#: Two 1 s reaches with a 0.2 s hold: the cheapest real scenario, for the optimisation and CLI
#: tests (use it through ``gym.make("MTOF-Scenario-v0", scenario=...)``).
TINY_SCENARIO = """\
id = "Tiny-v0"
description = "two short reaches (tests)"
hold = 0.2

[[tasks]]
name = "left_hand"
frame = "l_hand"
goal = [0.30, 0.10, 0.70]
duration = 1.0

[[tasks]]
name = "right_hand"
frame = "r_hand"
goal = [0.30, -0.10, 0.70]
duration = 1.0
"""


@pytest.fixture(scope="session")
def tiny_scenario_file(tmp_path_factory) -> str:
    """:data:`TINY_SCENARIO` written as a TOML file (its path as a string)."""
    path = tmp_path_factory.mktemp("scenario") / "tiny.toml"
    path.write_text(TINY_SCENARIO)
    return str(path)


@pytest.fixture(autouse=True)
def _hermetic_cwd(tmp_path, monkeypatch):
    """Every test runs in its own empty working directory: what a user's earlier commands left
    in the checkout (e.g. the main job's ``runs/``) cannot change a test's outcome."""
    monkeypatch.chdir(tmp_path)
