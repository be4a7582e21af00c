"""Tests of mtof_gym.scenarios: the TOML schema, shipped files, validation messages, variants."""

from __future__ import annotations

import copy
import dataclasses
import re
import warnings

import gymnasium as gym
import numpy as np
import pytest
from helpers import REPO_ROOT
from helpers import scenario_raises as raises

import mtof_gym
from mtof_gym.errors import ReachWarning, ScenarioError
from mtof_gym.robots.reach import measure_palm_reach
from mtof_gym.robots.robot_files import load_robot, robot_files
from mtof_gym.scenarios.files import load_scenario, scenario_data, scenario_files
from mtof_gym.scenarios.parser import parse_scenario
from mtof_gym.scenarios.reach import check_reach
from mtof_gym.scenarios.scenario import Scenario, TaskSpec

SHIPPED = ("MTOF-Configuration-v1", "MTOF-Workspace-v1", "MTOF-WorkspaceDeactivation-v1")
#: The shipped scenarios that are not the paper's (other robots).
OTHERS = (
    "MTOF-G1-CoMShift-v1",
    "MTOF-G1-Configuration-v1",
    "MTOF-G1-HeadAndPalms-v1",
    "MTOF-G1-Reach-v1",
    "MTOF-G1-Workspace-v1",
    "MTOF-G1-WorkspaceDeactivation-v1",
    "MTOF-HeadAndPalms-v1",
)
#: The ids that start at v1 (no v0).
NEW_IN_V1 = ("MTOF-G1-Workspace-v1",)
#: The v1 ids whose v3 (v2 with other instances) is current: the graded ones.
WITH_V3 = ("MTOF-Configuration-v1", "MTOF-Workspace-v1", "MTOF-G1-Workspace-v1")


def _current(v1_id: str) -> str:
    return v1_id.replace("-v1", "-v3" if v1_id in WITH_V3 else "-v2")


#: The iCub's task frames.
FRAMES = {"l_hand": "left", "r_hand": "right"}
TOP_KEYS = ["deactivation", "deactivation_margin", "description", "hold", "id", "robot", "tasks"]
TASK_KEYS = ["duration", "frame", "goal", "name", "optimised", "start"]


def ok_data() -> dict:
    return {
        "id": "MTOF-Test-v0",
        "tasks": [
            {"name": "left_hand", "frame": "l_hand", "goal": [0.3, 0.15, 0.7], "duration": 1.0},
            {"name": "right_hand", "frame": "r_hand", "goal": [0.3, -0.15, 0.7], "duration": 0.5},
        ],
    }


# ---------------------------------------------------------------------- shipped files
def test_shipped_files_are_the_registered_ids():
    files = scenario_files()
    current = tuple(_current(i) for i in SHIPPED + OTHERS)
    v0 = tuple(i.replace("-v1", "-v0") for i in SHIPPED + OTHERS if i not in NEW_IN_V1)
    v2 = tuple(i.replace("-v1", "-v2") for i in WITH_V3)
    names = [i.rpartition("-v")[0] for i in current]
    legacy = tuple(sorted(v0 + SHIPPED + OTHERS + v2, key=lambda i: (names.index(i[:-3]), i)))
    assert tuple(files) == tuple(sorted(current + legacy))
    assert mtof_gym.ENV_IDS == current[:3] and mtof_gym.CURRENT_IDS == current
    assert mtof_gym.LEGACY_IDS == legacy
    assert mtof_gym.SCENARIO_IDS == current + legacy
    assert mtof_gym.ENV_ID_CHOICES == (*current, *legacy, "MTOF-Scenario-v1", "MTOF-Scenario-v0")
    for env_id, path in files.items():
        assert path.is_file() and path.suffix == ".toml"
        assert env_id in gym.registry
        assert gym.spec(env_id).kwargs == {"env_id": env_id}


def test_v2_is_v1_with_the_rule_term_and_v1s_instances():
    """v2 changes only the cost (v1's plus 0.1 rule); its instances are v1's."""
    for v1_id in SHIPPED + OTHERS:
        v1, v2 = load_scenario(v1_id), load_scenario(v1_id.replace("-v1", "-v2"))
        assert v2.cost_weights == {**v1.cost_weights, "rule": 0.1}
        assert v2.instance_seed == v1_id and v1.instance_seed is None
        same = ("id", "cost", "instance_seed", "source", "description")
        for f in dataclasses.fields(Scenario):
            if f.name not in same:
                assert getattr(v2, f.name) == getattr(v1, f.name), (v1_id, f.name)
        for k in (2, 5):
            assert v2.instance(k).tasks == v1.instance(k).tasks
    # and every v0 and v1 file writes its cost out, so the new default changes none of them
    for env_id in mtof_gym.LEGACY_IDS:
        assert "cost" in scenario_data(env_id), env_id


def test_a_file_without_a_cost_table_gets_the_default_cost_of_its_generic_id(tmp_path):
    from mtof_gym.cost import DEFAULT_COST, LEGACY_DEFAULT_COST

    assert DEFAULT_COST == {"eq10": 1.0, "rule": 0.1} and LEGACY_DEFAULT_COST == {"eq10": 1.0}
    assert parse_scenario(ok_data()).cost_weights == DEFAULT_COST
    assert parse_scenario(ok_data(), default_cost=LEGACY_DEFAULT_COST).cost_weights == {"eq10": 1.0}
    path = tmp_path / "mine.toml"
    path.write_text(
        'id = "MTOF-Mine-v0"\n[[tasks]]\nname = "left_hand"\nframe = "l_hand"\n'
        "goal = [0.3, 0.15, 0.7]\nduration = 1.0\n"
    )
    current = gym.make("MTOF-Scenario-v1", scenario=str(path)).unwrapped
    assert current.base_scenario.cost_weights == DEFAULT_COST
    with pytest.warns(mtof_gym.OutdatedScenarioWarning, match="MTOF-Scenario-v1"):
        legacy = gym.make("MTOF-Scenario-v0", scenario=str(path)).unwrapped
    assert legacy.base_scenario.cost_weights == LEGACY_DEFAULT_COST


def test_the_older_ids_warn_that_a_newer_one_exists():
    with pytest.warns(mtof_gym.OutdatedScenarioWarning, match="MTOF-Configuration-v3"):
        gym.make("MTOF-Configuration-v1")
    with pytest.warns(mtof_gym.OutdatedScenarioWarning, match="MTOF-Configuration-v3"):
        gym.make("MTOF-Configuration-v2")


def test_v3_is_v2_with_instances_the_rule_kept():
    """v3 changes only the instances: drawn within 6 cm from its own seed, the accepted draws
    those of benchmarks/results/instances/instances.csv; its instance 1 is v2's."""
    import pandas as pd

    table = pd.read_csv(REPO_ROOT / "benchmarks" / "results" / "instances" / "instances.csv")
    for v1_id in WITH_V3:
        v2 = load_scenario(v1_id.replace("-v1", "-v2"))
        v3 = load_scenario(v1_id.replace("-v1", "-v3"))
        same = ("id", "instance_radius", "instance_seed", "instance_accepted", "source")
        for f in dataclasses.fields(Scenario):
            if f.name not in same:
                assert getattr(v3, f.name) == getattr(v2, f.name), (v1_id, f.name)
        assert v3.instance_radius == 0.06 and v3.instance_seed is None
        rows = table[table["scenario"] == v3.id]
        kept = rows[(rows["draw"] > 1) & rows["accepted"]]["draw"].tolist()
        assert list(v3.instance_accepted) == kept and len(kept) >= 3
        offsets = [c for c in rows.columns if c.startswith("offset_cm.")]
        assert rows[offsets].to_numpy().max() > 3.0  # goals move farther than the tolerance


def test_instances_seed_id_is_checked():
    raises({**ok_data(), "instances": {"seed_id": 3}}, "seed_id", "expected a Gymnasium id")
    raises({**ok_data(), "instances": {"seed_id": "no version"}}, "seed_id", "'no version'")
    sc = parse_scenario({**ok_data(), "instances": {"seed_id": "MTOF-Other-v1"}})
    other = parse_scenario({**ok_data(), "id": "MTOF-Other-v1"})
    assert sc.instance(3).tasks == other.instance(3).tasks != sc.tasks


def test_instances_accepted_lists_the_draws_the_rule_kept():
    """With ``accepted``, an instance is 1 or an accepted draw; a rejected draw is refused by
    name, yet stays reachable as a draw (what the rule judged)."""
    sc = parse_scenario({**ok_data(), "instances": {"radius": 0.06, "accepted": [3, 5]}})
    assert sc.instances == (1, 3, 5) and sc.instance_radius == 0.06
    assert sc.instance(3).tasks == sc.draw(3).tasks != sc.tasks
    assert sc.instance(1) is sc
    with pytest.raises(ScenarioError, match=r"instance 2 is a draw .* rejected.*\[1, 3, 5\]"):
        sc.instance(2)
    assert parse_scenario(ok_data()).instances is None
    for bad in ([1, 3], [3, 3], "3", [2.0], [True]):
        raises({**ok_data(), "instances": {"accepted": bad}}, "accepted", "distinct draw numbers")


def test_g1_scenario_loads_without_its_model():
    """Loading reads the scenario and robot files only: no URDF, so no example-robot-data."""
    sc = load_scenario("MTOF-G1-Reach-v1")
    assert sc.robot == "g1" and sc.success_goals == ("left_hand", "right_hand")
    g1 = load_robot("g1")
    assert [t.frame for t in sc.tasks] == [g1.hand_frames["left"], g1.hand_frames["right"]]
    assert [t.hand for t in sc.tasks] == ["left", "right"]
    assert check_reach(sc) == []


@pytest.mark.parametrize("env_id", SHIPPED)
def test_every_shipped_file_loads(env_id):
    sc = load_scenario(env_id)
    assert sc.id == env_id
    assert sc.source == str(scenario_files()[env_id])
    assert load_scenario(sc.source) == sc  # by path too
    assert sc.robot == "iCubGazeboV2_5" and sc.hold == 2.0 and sc.description
    assert [t.name for t in sc.tasks] == ["left_hand", "right_hand"]
    assert [t.hand for t in sc.tasks] == ["left", "right"]
    assert all(t.optimised and t.start is None for t in sc.tasks)
    assert sc.optimised_tasks == sc.tasks
    for task in sc.tasks:
        assert np.all(np.isfinite(task.goal)) and 0.3 < task.goal[2] < 1.2


def test_configuration_goals_front_and_back():
    sc = load_scenario("MTOF-Configuration-v1")
    left, right = sc.task("left_hand"), sc.task("right_hand")
    assert left.duration == right.duration == 4.0
    assert left.goal[0] > 0.3  # in front of the robot (palms start at x = 0.22)
    assert right.goal[0] < 0.0  # behind it
    assert not sc.deactivation
    assert sc.duration == 6.0
    # v0 kept its own: the previous goals and a 3 s hold.
    v0 = load_scenario("MTOF-Configuration-v0")
    assert v0.hold == 3.0 and v0.task("left_hand").goal == (0.39, -0.15, 0.90)


@pytest.mark.parametrize("env_id", ["MTOF-Workspace-v1", "MTOF-WorkspaceDeactivation-v1"])
def test_workspace_scenarios(env_id):
    sc = load_scenario(env_id)
    left, right = sc.task("left_hand"), sc.task("right_hand")
    assert (left.duration, right.duration) == (4.0, 3.0)
    # At the robot's sides (the exact goals come from benchmarks/probes/find_goals.py).
    assert left.goal[1] > 0.4 and right.goal[1] < -0.4
    assert sc.deactivation == (env_id == "MTOF-WorkspaceDeactivation-v1")
    assert sc.deactivation_margin == 0.02
    assert sc.duration == 6.0


def test_workspace_variants_differ_only_in_deactivation():
    plain = load_scenario("MTOF-Workspace-v1")
    deact = load_scenario("MTOF-WorkspaceDeactivation-v1")
    assert plain.tasks == deact.tasks
    assert (
        dataclasses.replace(
            plain,
            id=deact.id,
            description=deact.description,
            deactivation=True,
            success=deact.success,
            success_at=deact.success_at,
            source=deact.source,
        )
        == deact
    )


# ---------------------------------------------------------------------- loading
def test_unknown_id_lists_shipped_ids():
    with pytest.raises(ScenarioError) as err:
        load_scenario("MTOF-Nowhere-v0")
    message = str(err.value)
    assert "MTOF-Nowhere-v0" in message
    for env_id in SHIPPED:
        assert env_id in message


def test_load_from_file(tmp_path, to_toml):
    path = tmp_path / "mine.toml"
    path.write_text(to_toml({**ok_data(), "hold": 0.5, "deactivation": True}))
    sc = load_scenario(path)
    assert sc.id == "MTOF-Test-v0" and sc.hold == 0.5 and sc.deactivation
    assert sc.source == str(path)
    assert load_scenario(str(path)) == sc


def test_invalid_toml_raises_scenario_error(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("id = \n[[tasks]\n")
    with pytest.raises(ScenarioError, match=re.escape(str(path)) + ".*not valid TOML"):
        load_scenario(path)


def test_invalid_file_content_names_the_file(tmp_path, to_toml):
    data = ok_data()
    data["tasks"][1]["frame"] = "l_foot"
    path = tmp_path / "bad.toml"
    path.write_text(to_toml(data))
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert str(path) in str(err.value) and "tasks[1].frame" in str(err.value)


def test_scenario_data_is_the_file_or_the_fields(tmp_path, to_toml):
    path = tmp_path / "s.toml"
    path.write_text(to_toml(ok_data()))
    assert scenario_data(path) == scenario_data(str(path)) == ok_data()  # the file, as written
    shipped = scenario_data("MTOF-Configuration-v1")
    assert shipped["id"] == "MTOF-Configuration-v1" and "success" in shipped
    fields = scenario_data(load_scenario(path))  # an object: every field but its source
    assert "source" not in fields and fields["hold"] == 1.0 and fields["success_at"] == "end"
    assert fields["tasks"][0] == {
        "name": "left_hand", "frame": "l_hand", "goal": [0.3, 0.15, 0.7], "duration": 1.0,
        "start": None, "optimised": True, "key": "left_hand", "kind": "position",
    }  # fmt: skip
    with pytest.raises(ScenarioError, match="neither a shipped id"):
        scenario_data(tmp_path / "missing.toml")


def test_scenario_error_is_value_error():
    assert issubclass(ScenarioError, ValueError)
    assert mtof_gym.ScenarioError is ScenarioError


# ---------------------------------------------------------------------- parsing
def test_defaults():
    sc = parse_scenario(ok_data())
    assert sc == Scenario(
        id="MTOF-Test-v0",
        description="",
        tasks=(
            TaskSpec("left_hand", "l_hand", (0.3, 0.15, 0.7), 1.0, key="left_hand"),
            TaskSpec("right_hand", "r_hand", (0.3, -0.15, 0.7), 0.5, key="right_hand"),
        ),
    )
    assert sc.robot == "iCubGazeboV2_5" and sc.hold == 1.0
    assert not sc.deactivation and sc.deactivation_margin == 0.02
    assert sc.duration == 2.0


def test_explicit_start_and_not_optimised():
    data = ok_data()
    data["tasks"][0].update(start=[0.2, 0.15, 0.65], optimised=False)
    data["tasks"][1]["start"] = "initial"
    sc = parse_scenario(data)
    assert sc.tasks[0].start == (0.2, 0.15, 0.65) and not sc.tasks[0].optimised
    assert sc.tasks[1].start is None
    assert sc.optimised_tasks == (sc.tasks[1],)
    assert all(isinstance(v, float) for v in sc.tasks[0].goal + sc.tasks[0].start)


def test_unknown_top_level_key():
    data = {**ok_data(), "holdd": 1.0}
    message = raises(data, "unknown key(s) ['holdd']", "valid keys")
    for key in TOP_KEYS:
        assert key in message


def test_unknown_task_key():
    data = ok_data()
    data["tasks"][1]["gaol"] = [0.3, 0.0, 0.7]
    message = raises(data, "tasks[1]", "unknown key(s) ['gaol']", "valid keys")
    for key in TASK_KEYS:
        assert key in message


@pytest.mark.parametrize("key", ["id", "tasks"])
def test_missing_top_level_field(key):
    data = ok_data()
    del data[key]
    raises(data, f"missing key(s) ['{key}']", "required keys")


@pytest.mark.parametrize("key", ["name", "frame", "goal", "duration"])
def test_missing_task_field(key):
    data = ok_data()
    del data["tasks"][0][key]
    message = raises(data, "tasks[0]", f"missing key(s) ['{key}']", "required keys")
    for required in ("duration", "goal", "name"):
        assert required in message


@pytest.mark.parametrize("value", [0, 0.0, -1.0, float("inf"), float("nan"), "1.0", True])
def test_bad_task_duration(value):
    data = ok_data()
    data["tasks"][1]["duration"] = value
    raises(data, "tasks[1].duration", repr(value))


@pytest.mark.parametrize("value", [-0.5, float("nan"), "1", False])
def test_bad_hold(value):
    raises({**ok_data(), "hold": value}, "hold", repr(value))


def test_zero_hold_allowed():
    assert parse_scenario({**ok_data(), "hold": 0}).duration == 1.0


@pytest.mark.parametrize("value", [0, -0.02, float("inf"), "0.02"])
def test_bad_deactivation_margin(value):
    raises({**ok_data(), "deactivation_margin": value}, "deactivation_margin", repr(value))


@pytest.mark.parametrize("value", [1, "true", 0])
def test_bad_deactivation_flag(value):
    raises({**ok_data(), "deactivation": value}, "deactivation", "true or false")


@pytest.mark.parametrize("value", [5, 1.5, 0, -0.1, float("nan"), "0.1", True])
def test_recommended_sigma_must_lie_in_0_1(value):
    message = raises(
        {**ok_data(), "recommended_sigma": value}, "recommended_sigma", repr(value), "(0, 1]"
    )
    assert "\n" not in message


def test_recommended_sigma_of_1_allowed():
    assert parse_scenario({**ok_data(), "recommended_sigma": 1}).recommended_sigma == 1.0


@pytest.mark.parametrize("value", ["not a gym id!", "MTOF-Test", "MTOF-Test-v", "-v0", 5, ""])
def test_id_must_be_a_gymnasium_id_with_a_version(value):
    message = raises({**ok_data(), "id": value}, "id = " + repr(value), "Name-v<k>")
    assert "\n" not in message


@pytest.mark.parametrize("value", ["MTOF-Test-v12", "my_ns/Reach.Far-v0", "a:b-v3"])
def test_gymnasium_ids_allowed(value):
    assert parse_scenario({**ok_data(), "id": value}).id == value


@pytest.mark.parametrize("value", [5, 1.5, True, ["left"]])
def test_task_name_must_be_a_string(value):
    data = ok_data()
    data["tasks"][0]["name"] = value
    raises(data, "tasks[0].name = " + repr(value), "expected a string")


@pytest.mark.parametrize("value", [5, False, ["a line"]])
def test_description_must_be_a_string(value):
    raises({**ok_data(), "description": value}, "description = " + repr(value), "a string")


@pytest.mark.parametrize("frame", ["l_foot", "L_HAND", "left", ""])
def test_unknown_frame_lists_valid_frames(frame):
    data = ok_data()
    data["tasks"][0]["frame"] = frame
    message = raises(data, "tasks[0].frame", repr(frame), "valid frames")
    for valid in FRAMES:
        assert valid in message


@pytest.mark.parametrize(
    "goal",
    [[0.3, 0.1], [0.3, 0.1, 0.7, 0.0], [0.3, float("nan"), 0.7], "here", 0.3, [[0.3] * 3],
     [0.3, "x", 0.7], [0.3, [0.1, 0.2], 0.7], {"x": 0.3}],
)  # fmt: skip
def test_bad_goal(goal):
    data = ok_data()
    data["tasks"][0]["goal"] = goal
    raises(data, "tasks[0].goal", "3 finite numbers")


@pytest.mark.parametrize("start", [[0.3, 0.1], "elsewhere", [0.3, float("inf"), 0.7]])
def test_bad_start(start):
    data = ok_data()
    data["tasks"][0]["start"] = start
    raises(data, "tasks[0].start", "3 finite numbers")


@pytest.mark.parametrize("tasks", [[], {}, "left", None])
def test_tasks_must_be_non_empty_list(tasks):
    raises({**ok_data(), "tasks": tasks}, "'tasks' must be a non-empty list")


def test_task_must_be_table():
    data = ok_data()
    data["tasks"][1] = "right_hand"
    raises(data, "tasks[1] must be a table")


def test_duplicate_names_and_frames():
    data = ok_data()
    data["tasks"][1]["name"] = "left_hand"
    raises(data, "task names must be unique", "left_hand")
    data = ok_data()
    data["tasks"][1]["frame"] = "l_hand"
    raises(data, "one task per frame", "l_hand")


def test_source_names_where_the_error_is():
    data = {**ok_data(), "colour": "red"}
    with pytest.raises(ScenarioError, match=r"^my/file\.toml: unknown key"):
        parse_scenario(data, source="my/file.toml")


def test_parse_does_not_mutate_input():
    data = ok_data()
    before = copy.deepcopy(data)
    parse_scenario(data)
    assert data == before


def test_unhashable_frame_raises_scenario_error():
    data = ok_data()
    data["tasks"][0]["frame"] = ["l_hand"]
    raises(data, "tasks[0].frame", "valid frames")


def test_infinite_hold_raises():
    raises({**ok_data(), "hold": float("inf")}, "hold")


def test_non_boolean_optimised_raises():
    data = ok_data()
    data["tasks"][0]["optimised"] = "false"
    raises(data, "optimised", "true or false")


# ---------------------------------------------------------------------- variants
def test_frozen():
    sc = parse_scenario(ok_data())
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.hold = 2.0  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.tasks[0].goal = (0, 0, 0)  # type: ignore[misc]


def test_with_tasks():
    sc = parse_scenario({**ok_data(), "hold": 0.3, "deactivation": True})
    right = sc.with_tasks(["right_hand"])
    assert right.tasks == (sc.tasks[1],)
    assert right.duration == pytest.approx(0.8)
    assert (right.id, right.hold, right.deactivation) == (sc.id, 0.3, True)
    both = sc.with_tasks(("right_hand", "left_hand"))  # order follows the request
    assert [t.name for t in both.tasks] == ["right_hand", "left_hand"]
    assert len(sc.tasks) == 2  # original untouched


def test_with_tasks_unknown_name_lists_tasks():
    sc = parse_scenario(ok_data())
    with pytest.raises(ScenarioError, match=r"no task 'head'.*\['left_hand', 'right_hand'\]"):
        sc.with_tasks(["left_hand", "head"])


def test_with_goals():
    sc = parse_scenario(ok_data())
    moved = sc.with_goals({"right_hand": np.array([0.1, -0.3, 0.9])})
    assert moved.task("right_hand").goal == (0.1, -0.3, 0.9)
    assert all(isinstance(v, float) for v in moved.task("right_hand").goal)
    assert moved.task("left_hand") == sc.task("left_hand")
    assert dataclasses.replace(moved, tasks=sc.tasks) == sc  # nothing else changed
    assert sc.task("right_hand").goal == (0.3, -0.15, 0.7)  # original untouched
    assert sc.with_goals({}) == sc


def test_with_goals_invalid_goal_raises():
    sc = parse_scenario(ok_data())
    with pytest.raises(ScenarioError, match=r"left_hand\.goal"):
        sc.with_goals({"left_hand": [0.1, np.nan, 0.2]})
    with pytest.raises(ScenarioError, match=r"left_hand\.goal"):
        sc.with_goals({"left_hand": [0.1, 0.2]})


def test_with_goals_unknown_task_raises():
    sc = parse_scenario(ok_data())
    with pytest.raises(ScenarioError, match=r"lefthand.*left_hand"):
        sc.with_goals({"lefthand": [0.1, 0.2, 0.3]})


def test_task_lookup():
    sc = parse_scenario(ok_data())
    assert sc.task("left_hand") is sc.tasks[0]
    assert sc.tasks[1].hand == "right"


# ---------------------------------------------------------------------- reach
def far_data() -> dict:
    """ok_data with the left goal 5 m in front of the robot."""
    data = ok_data()
    data["tasks"][0]["goal"] = [5.0, 0.0, 0.8]
    return data


def test_goal_beyond_reach_warns_with_task_and_distance():
    with pytest.warns(ReachWarning) as record:
        sc = parse_scenario(far_data())
    assert sc.task("left_hand").goal == (5.0, 0.0, 0.8)  # still loaded
    assert len(record) == 1
    message = str(record[0].message)
    # 5.06 m from the midpoint of the feet; the palm starts at (0.24, 0.16, 0.65): 4.77 m away.
    for fragment in ("'left_hand'", "goal (5.00, 0.00, 0.80)", "5.06 m", "reach of 1.43 m"):
        assert fragment in message, f"{fragment!r} not in {message!r}"
    assert "4.77 m from the task's start (the palm in the standing pose" in message
    assert "right_hand" not in message
    assert record[0].filename == __file__  # points at the caller


def test_load_from_file_beyond_reach_warns_naming_the_file(tmp_path, to_toml):
    path = tmp_path / "far.toml"
    path.write_text(to_toml(far_data()))
    with pytest.warns(ReachWarning, match=re.escape(str(path)) + r": task 'left_hand'"):
        load_scenario(path)


def test_explicit_start_beyond_reach_warns():
    data = ok_data()
    data["tasks"][1]["start"] = [0.2, -2.0, 0.7]
    with pytest.warns(ReachWarning, match=r"'right_hand' \(r_hand\): its start .* 2\.13 m"):
        parse_scenario(data)


def test_goal_from_explicit_start_names_the_start():
    data = far_data()
    data["tasks"][0]["start"] = [0.3, 0.15, 0.7]
    with pytest.warns(ReachWarning, match=r"4\.70 m from the task's start \(0\.30, 0\.15, 0\.70\)"):
        parse_scenario(data)


@pytest.mark.parametrize("env_id", SHIPPED)
def test_shipped_scenarios_load_without_warnings(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sc = load_scenario(env_id)
    assert check_reach(sc) == []


def test_reachable_goals_do_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parse_scenario(ok_data())
        # Out of reach in practice (about 1 m from the torso) but within the bound: only
        # clearly unreachable points warn.
        data = ok_data()
        data["tasks"][0]["goal"] = [0.9, 0.3, 0.9]
        parse_scenario(data)


def test_robot_without_reach_data_is_not_checked(monkeypatch):
    import mtof_gym.scenarios.parser
    import mtof_gym.scenarios.reach

    icub = load_robot("iCubGazeboV2_5")
    no_reach = dataclasses.replace(icub, reach={})
    for module in (mtof_gym.scenarios.parser, mtof_gym.scenarios.reach):
        monkeypatch.setattr(module, "load_robot", lambda name: no_reach)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sc = parse_scenario(far_data())
    assert check_reach(sc) == []


def test_unknown_robot_lists_the_robot_files():
    message = raises({**ok_data(), "robot": "SomeOtherRobot"}, "robot = 'SomeOtherRobot'")
    for name in robot_files():
        assert repr(name) in message


def test_frames_are_the_robots():
    """A task frame must be a palm frame of the scenario's robot, not of another one."""
    data = {**ok_data(), "robot": "g1"}
    message = raises(data, "tasks[0].frame = 'l_hand'", "robot 'g1'", "left_rubber_hand")
    assert "'l_hand'" not in message.split("valid frames")[1]
    data["tasks"][0]["frame"], data["tasks"][1]["frame"] = "left_rubber_hand", "right_rubber_hand"
    assert [t.hand for t in parse_scenario(data).tasks] == ["left", "right"]


def test_reach_warning_is_exported_user_warning():
    assert issubclass(ReachWarning, UserWarning)
    assert mtof_gym.ReachWarning is ReachWarning


def test_reach_data_matches_the_model(each_robot):
    robot = each_robot
    reach = robot.spec.reach
    assert set(reach) == {"left", "right"}
    for side, stored in reach.items():
        frame = robot.hand_frames[side]
        measured = measure_palm_reach(robot, frame)
        # Rounded up to the millimetre: still a bound, and no looser than needed.
        assert measured.radius <= stored.radius <= measured.radius + 1e-3, frame
        np.testing.assert_allclose(stored.standing, measured.standing, atol=6e-4)


def test_reach_bound_holds_in_random_configurations(each_robot):
    """No configuration of the legs, torso and arms (limits ignored) puts a palm beyond reach."""
    from mtof_gym.robots.assets import build_placo_robot

    robot = each_robot
    contacts = robot.contact_frames
    wrapper = build_placo_robot(robot.urdf)
    wrapper.state.q = robot.q0
    wrapper.update_kinematics()
    standing = {c: wrapper.get_T_world_frame(c)[:3, 3].copy() for c in contacts.values()}
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = np.array(robot.q0)
        q[7:] = rng.uniform(-np.pi, np.pi, q.size - 7)
        wrapper.state.q = q
        wrapper.update_kinematics()
        for side, frame in robot.hand_frames.items():
            palm = wrapper.get_T_world_frame(frame)[:3, 3]
            for contact in contacts.values():
                # Translate the robot so that this foot's contact frame is where it stands.
                foot = wrapper.get_T_world_frame(contact)[:3, 3]
                moved = palm - foot + standing[contact]
                assert np.linalg.norm(moved) <= robot.spec.reach[side].radius, side


# ---------------------------------------------------------------------- success criterion
def test_success_table_defaults_and_errors():
    sc = parse_scenario(ok_data())
    assert sc.success_goals == ("left_hand", "right_hand") and sc.success_at == "end"
    sc = parse_scenario({**ok_data(), "success": {"goals": ["right_hand"], "at": "end_time"}})
    assert sc.success_goals == ("right_hand",)
    assert sc.success_criterion == "right_hand reached at each task's end time"
    assert sc.with_tasks(["left_hand"]).success_goals == ("left_hand",)  # back to the default
    raises({**ok_data(), "success": {"at": "soon"}}, "[success].at = 'soon'", "end, end_time")
    raises({**ok_data(), "success": {"goals": ["head"]}}, "unknown task(s) ['head']")
    raises({**ok_data(), "success": {"when": 1}}, "when")


def test_shipped_success_criteria():
    crit = {i: load_scenario(i).success_criterion for i in SHIPPED}
    settled = "reached within 2 cm from 0.5 s after each end time to the end"
    assert crit == {
        "MTOF-Configuration-v1": f"left_hand, right_hand {settled}",
        "MTOF-Workspace-v1": "right_hand reached within 2 cm at each task's end time",
        "MTOF-WorkspaceDeactivation-v1": f"left_hand, right_hand {settled}",
    }
    assert load_scenario("MTOF-Workspace-v0").success_criterion == (
        "right_hand reached at each task's end time"
    )


@pytest.mark.parametrize("env_id", SHIPPED + OTHERS)
def test_every_v1_scenario_holds_at_most_2_s_and_names_its_rule(env_id):
    sc = load_scenario(env_id)
    assert 0.5 <= sc.hold <= 2.0
    without_deactivation = ("MTOF-Workspace-v1", "MTOF-G1-Workspace-v1")  # paper IV-D 1
    assert sc.success_at == ("attained" if env_id in without_deactivation else "settled")
