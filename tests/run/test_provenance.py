"""mtof_gym.run.provenance: the versions a run records and how a changed scenario is named."""

from __future__ import annotations

import platform

import pytest

from mtof_gym.errors import OptimizationError
from mtof_gym.run.provenance import check_scenario_unchanged, content_changes, versions


def test_versions_name_the_software_and_the_machine():
    v = versions()
    assert list(v)[:5] == ["mtof-gym", "mujoco", "placo", "numpy", "cma"]
    assert v["python"] == platform.python_version() and v["machine"] == platform.machine()
    assert v["cpu"] and v["cpu"] != "unknown"
    v["numpy"] = "edited"
    assert versions()["numpy"] != "edited"  # a copy each time


def test_content_changes_name_each_changed_value():
    old = {"id": "A-v0", "hold": 1, "flag": True, "tasks": [{"goal": [0.3, 0.1]}], "x": 1}
    new = {"id": "A-v0", "hold": 1.0, "flag": 1, "tasks": [{"goal": [0.3, 0.2]}], "y": 2}
    assert content_changes(old, old) == []
    assert content_changes(old, new) == [
        "flag: True -> 1",  # a boolean is not a number in a scenario file
        "tasks[0].goal: [0.3, 0.1] -> [0.3, 0.2]",
        "x removed (was 1)",
        "y added (2)",
    ]  # hold 1 -> 1.0 is no change
    assert content_changes({"tasks": [{}]}, {"tasks": [{}, {}]}) == ["tasks: [{}] -> [{}, {}]"]


def test_check_names_at_most_three_changes(tmp_path, to_toml, short_scenario):
    path = tmp_path / "s.toml"
    path.write_text(to_toml(short_scenario))
    check_scenario_unchanged(short_scenario, str(path), "run")  # the same: no error
    changed = {**short_scenario, "a": 1, "b": 2, "c": 3, "d": 4}
    with pytest.raises(OptimizationError, match=r"^run: its scenario .*; and 1 more\)"):
        check_scenario_unchanged(changed, str(path), "run")
    path.unlink()
    with pytest.raises(OptimizationError, match=r"^run: its scenario cannot be read any more"):
        check_scenario_unchanged(short_scenario, str(path), "run")
