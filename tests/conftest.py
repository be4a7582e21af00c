"""Shared fixtures of the simulation-side tests: robot assets and short scenarios.

Everything expensive (URDF cleaning, model compilation, env construction) is built once per
session here or once per module in the test files; episodes are kept short (about 1 s of motion)
so that the default run stays fast. Long end-to-end runs are marked ``slow``; a test that starts a
process pool is marked ``processes`` and one that runs a subprocess ``subprocess`` (both found
from its source at collection), so ``-m "not slow and not processes and not subprocess"`` cuts
the run further.

The README's test command (``-m "not slow"``, CI's) still runs one share of the slow tests:
they are dealt, in node-id order, into ``helpers.SLOW_SHARES`` (16) shares, and the run takes
share ``c mod 16``, ``c`` the checkout's commit count (``git rev-list --count HEAD``;
``MTOF_SLOW_SHARE=k`` picks share k, ``MTOF_SLOW_SHARE=none`` none). Successive commits take
successive shares, so every slow test runs in CI over any 16 consecutive commits; the header
names the share, and ``-m slow`` runs them all.

The tests run on pytest-xdist's workers (``-n auto`` in pyproject.toml: one per core the process
may use, at most :data:`MAX_WORKERS`, since each worker holds its own robot models); ``-n 0``
runs them in one process.
"""

from __future__ import annotations

import functools
import inspect
import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest
from helpers import SHORT_SCENARIO, SLOW_SHARES, robot_or_skip, scenario_toml

#: The most xdist workers ``-n auto`` starts.
MAX_WORKERS = 4


def pytest_xdist_auto_num_workers(config) -> int:
    """``-n auto``: the cores this process may run on, at most :data:`MAX_WORKERS`."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, min(MAX_WORKERS, cores or 1))


@pytest.fixture(scope="session")
def robot_assets():
    """The default iCub's assets (cleaned URDF, joint names, standing pose)."""
    from mtof_gym.robots.assets import assets

    return assets()


#: The shipped robots the physics tests run for (``each_robot``).
ROBOTS = ("iCubGazeboV2_5", "g1")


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
        sim: the :class:`~mtof_gym.sim.simulator.Simulator`.
        goals: per hand, goal (3,) [m].
        durations: per hand, reach time [s].
        motion: motion time of the episode (after the settle) [s].
    """
    from mtof_gym.tasks.minimum_jerk import minimum_jerk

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
#: tests (use it through ``gym.make("MTOF-Scenario-v1", scenario=...)``).
@pytest.fixture(scope="session")
def tiny_scenario_file(short_scenario_file) -> str:
    """The tests' one toy scenario, :data:`SHORT_SCENARIO`, as a path string (the form the run
    options record)."""
    return str(short_scenario_file)


@pytest.fixture(autouse=True)
def _hermetic_cwd(tmp_path, monkeypatch):
    """Every test runs in its own empty working directory: what a user's earlier commands left
    in the checkout (e.g. the main job's ``runs/``) cannot change a test's outcome."""
    monkeypatch.chdir(tmp_path)


@pytest.fixture
def sigint_raises():
    """SIGINT raises KeyboardInterrupt in this process and in the processes it starts, for one test.

    A shell starts a background job (``pytest &``, ``nohup``) with SIGINT ignored, and every
    process it starts inherits that; a test of what Ctrl-C does would then hang or raise nothing.
    A handled signal is reset to its default on exec, so a child Python installs its own."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


#: What in a test's source marks it (see the module's docstring).
_MARKED_BY = {
    "processes": ("ProcessEvaluator(", 'backend="process"', '"--backend", "process"',
                  "ProcessPoolExecutor("),
    "subprocess": ("subprocess.run(", "subprocess.Popen(", "subprocess.check_"),
}  # fmt: skip


@functools.cache
def slow_share() -> int | None:
    """The share of slow tests this run takes (module docstring); None: no share. Read once
    per process (the header and the collection both ask)."""
    chosen = os.environ.get("MTOF_SLOW_SHARE", "").strip()
    if chosen == "none":
        return None
    if chosen:
        if not chosen.isdigit() or int(chosen) >= SLOW_SHARES:
            raise pytest.UsageError(
                f"MTOF_SLOW_SHARE={chosen!r}: expected 'none' or a share 0 to {SLOW_SHARES - 1}"
            )
        return int(chosen)
    try:
        count = subprocess.run(
            ["git", "rev-list", "--count", "HEAD"], cwd=Path(__file__).parent,
            capture_output=True, text=True, timeout=30, check=True,
        ).stdout  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return None  # not a git checkout (or no git): no share
    return int(count) % SLOW_SHARES


def pytest_report_header(config) -> str:
    share = slow_share()
    which = "none" if share is None else f"share {share} of 0-{SLOW_SHARES - 1}"
    return f"slow tests run with -m 'not slow': {which} (MTOF_SLOW_SHARE, tests/conftest.py)"


def _unmark_slow_share(items) -> None:
    """Drop the ``slow`` mark of this run's share of the slow tests (module docstring)."""
    share = slow_share()
    if share is None:
        return
    slow = sorted((i for i in items if i.get_closest_marker("slow")), key=lambda i: i.nodeid)
    for item in slow[share::SLOW_SHARES]:
        item.own_markers[:] = [m for m in item.own_markers if m.name != "slow"]
        item.add_marker(pytest.mark.slow_share)


def pytest_collection_modifyitems(config, items):
    _unmark_slow_share(items)
    for item in items:
        function = getattr(item, "function", None)
        if function is None:
            continue
        try:
            source = inspect.getsource(function)
        except (OSError, TypeError):
            continue
        for marker, needles in _MARKED_BY.items():
            if any(n in source for n in needles):
                item.add_marker(getattr(pytest.mark, marker))
