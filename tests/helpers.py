"""Test helpers shared by several test modules (picklable, for worker processes)."""

from __future__ import annotations

import functools
import importlib.metadata
import importlib.util
import os
import signal
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

from mtof_gym.errors import ScenarioError
from mtof_gym.run.evaluators import evaluate_action
from mtof_gym.scenarios.parser import parse_scenario
from mtof_gym.sim.recording import Recording

#: The repository's root (the tests live in ``tests/<layer>/``).
REPO_ROOT = Path(__file__).resolve().parents[1]
BENCH = REPO_ROOT / "benchmarks"
#: How many shares the slow tests are dealt into; one runs with ``-m "not slow"`` (conftest.py).
SLOW_SHARES = 16


@functools.cache
def load_script(name: str, folder: Path = BENCH) -> ModuleType:
    """A script of ``folder`` (default ``benchmarks/``) imported as a module from its file, with
    ``sys.path`` left alone (benchmark scripts import no sibling)."""
    spec = importlib.util.spec_from_file_location(
        f"_script_{folder.name}_{name}", folder / f"{name}.py"
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


class KillWorkerOnce:
    """An episode function that kills its own process once, mid-batch.

    The first call with a non-zero action anywhere (marked by creating ``marker`` atomically; the
    zero action of update 0 is spared so that the kill hits a population, with other
    evaluations in flight) sends SIGKILL to the calling process, as if the worker had crashed;
    every other call is :func:`~mtof_gym.run.evaluators.evaluate_action`. Only for worker backends
    (it would kill a serial caller).
    """

    def __init__(self, marker: str | os.PathLike) -> None:
        self.marker = str(marker)

    def __call__(self, env, action: np.ndarray) -> dict[str, Any]:
        if not np.any(action):
            return evaluate_action(env, action)
        try:
            fd = os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            return evaluate_action(env, action)
        os.close(fd)
        os.kill(os.getpid(), signal.SIGKILL)
        raise AssertionError("unreachable")  # pragma: no cover


def recording(position, reference, t, active=None, tasks=("left_hand", "right_hand"), reason=None):
    """A Recording with only what the cost reads filled in (the rest zeros)."""
    position = np.asarray(position, float)
    n = len(t)
    return Recording(
        t=np.asarray(t, float),
        tasks=tuple(tasks),
        position=position,
        reference=np.asarray(reference, float),
        active=np.ones((len(tasks), n), bool) if active is None else np.asarray(active, bool),
        deactivated_at=dict.fromkeys(tasks),
        torso=np.zeros((n, 3)),
        com=np.zeros((n, 3)),
        waist=np.zeros((n, 3)),
        feet=np.zeros((2, n, 3)),
        contact_force=np.zeros((n, 2)),
        qpos=np.zeros((n, 39)),
        fell=reason == "fall",
        qp_failures=int(reason == "qp_failure"),
        termination_reason=reason,
    )


def scenario_raises(data: dict, *fragments: str) -> str:
    """parse_scenario(data) raises a ScenarioError whose message holds every fragment."""
    with pytest.raises(ScenarioError) as err:
        parse_scenario(data)
    message = str(err.value)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    return message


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


def robot_or_skip(name: str):
    """A robot's assets, or a skip naming what to install if its model's distribution is absent.

    The test is skipped only when the robot file's ``model.distribution`` is not installed
    (``importlib.metadata`` says so); any other failure to build the robot fails the test.
    """
    from mtof_gym.robots.assets import assets
    from mtof_gym.robots.robot_files import load_robot

    spec = load_robot(name)
    if spec.distribution is not None:
        try:
            importlib.metadata.distribution(spec.distribution)
        except importlib.metadata.PackageNotFoundError:
            extra = f" (pip install 'mtof-gym[{spec.extra}]')" if spec.extra else ""
            pytest.skip(f"robot {name!r}: its model's {spec.distribution} is not installed{extra}")
    return assets(name)
