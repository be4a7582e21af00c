"""Tests of mtof_gym.robots.spec and robot_files: the robot files, their registry and their
validation messages.

A robot file is read without its model; :func:`mtof_gym.robots.assets.assets` then checks its names
against the URDF. Each error names the file, the key and the valid choices (or what to install).
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import pytest
from helpers import REPO_ROOT as ROOT

import mtof_gym
from mtof_gym.errors import RobotError
from mtof_gym.robots.assets import assets
from mtof_gym.robots.robot_files import load_robot, parse_robot, robot_files
from mtof_gym.robots.spec import DEFAULT_ROBOT, SOLE_KINDS, RobotSpec, SoleRectangle

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def icub_data() -> dict:
    """The shipped iCub file as a mapping (tests edit it)."""
    with open(robot_files()["iCubGazeboV2_5"], "rb") as fh:
        return tomllib.load(fh)


def raises(data: dict, *fragments: str) -> str:
    """parse_robot(data) raises a RobotError whose message holds every fragment."""
    with pytest.raises(RobotError) as err:
        parse_robot(data, source="test.toml")
    message = str(err.value)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    return message


def write_variant(tmp_path: Path, name: str, old: str, new: str) -> Path:
    """A copy of the iCub's file with one piece of text replaced and another robot name."""
    text = robot_files()["iCubGazeboV2_5"].read_text()
    assert text.count(old) == 1, old
    text = text.replace(old, new).replace('name = "iCubGazeboV2_5"', f'name = "{name}"')
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


# ---------------------------------------------------------------------- registry
def test_shipped_robot_files():
    files = robot_files()
    assert list(files) == ["g1", "iCubGazeboV2_5"]
    for name, path in files.items():
        assert path.parent.name == "robots" and path.suffix == ".toml"
        spec = load_robot(name)
        assert isinstance(spec, RobotSpec) and spec.name == name and spec.source == str(path)
        assert load_robot(path) == spec  # by path too
        assert spec.description and spec.task_frames
    assert DEFAULT_ROBOT in files
    assert mtof_gym.load_robot is load_robot and mtof_gym.RobotError is RobotError


def test_robot_files_ship_in_the_wheel_and_the_g1_model_in_its_extra():
    """pyproject ships envs/robots/*.toml as mtof_gym.envs.robots, and each file's
    ``model.extra`` is a real extra that installs its distribution (the test extra too, so that
    CI runs its tests)."""
    with open(ROOT / "pyproject.toml", "rb") as fh:
        project = tomllib.load(fh)
    setuptools = project["tool"]["setuptools"]
    assert "mtof_gym.envs.robots" in setuptools["packages"]
    assert setuptools["package-dir"]["mtof_gym.envs.robots"] == "envs/robots"
    assert "*.toml" in setuptools["package-data"]["mtof_gym.envs.robots"]
    extras = project["project"]["optional-dependencies"]
    for name in robot_files():
        spec = load_robot(name)
        if spec.extra is None:
            continue
        for extra in (spec.extra, "test"):
            assert any(req.startswith(spec.distribution) for req in extras[extra]), (name, extra)


def test_unknown_robot_lists_the_shipped_ones():
    with pytest.raises(RobotError, match=r"unknown robot 'Nao'.*'g1', 'iCubGazeboV2_5'"):
        load_robot("Nao")


def test_icub_file_holds_the_numbers_the_code_had():
    spec = load_robot("iCubGazeboV2_5")
    assert spec.hand_frames == {"left": "l_hand", "right": "r_hand"}
    assert spec.site_frames == (
        "root_link",
        "chest",
        "head",
        "l_hand",
        "r_hand",
        "l_foot_contact",
        "r_foot_contact",
    )
    assert spec.base_yaw == math.pi and spec.fall_height == 0.45
    assert dict(spec.torque_limits) == {
        "torso_": 36.0,
        "neck_": 10.0,
        "shoulder_": 30.0,
        "elbow": 20.0,
        "wrist_": 5.0,
    }
    assert spec.sole == "urdf_box" and spec.initial_sink == 0.0
    assert set(spec.lean.values()) == {1.0}


def test_g1_file():
    spec = load_robot("g1")
    assert spec.distribution == "example-robot-data" and spec.extra == "g1"
    assert spec.sole == SoleRectangle((-0.05, 0.12), (-0.025, 0.025), -0.035, 0.01)
    assert spec.torque_limits == () and spec.base == "pelvis" and spec.base_yaw == 0.0
    assert spec.lean["left_hip_pitch_joint"] == -spec.lean["left_ankle_pitch_joint"]


# ---------------------------------------------------------------------- parsing errors
def test_the_shipped_mapping_parses():
    assert parse_robot(icub_data(), source="test.toml").name == "iCubGazeboV2_5"


@pytest.mark.parametrize("key", ["name", "model", "base", "frames", "feet", "standing"])
def test_missing_key_is_named(key):
    data = icub_data()
    del data[key]
    raises(data, "test.toml", "missing key(s)", repr(key), "required keys")


def test_unknown_keys_list_the_valid_ones():
    raises({**icub_data(), "colour": "white"}, "unknown key(s) ['colour']", "valid keys", "reach")
    data = icub_data()
    data["base"]["pitch"] = 0.1
    raises(data, "[base]: unknown key(s) ['pitch']", "'initial_sink'", "'link'", "'yaw'")
    data = icub_data()
    data["frames"]["tail"] = "tail_link"
    raises(data, "[frames]: unknown key(s) ['tail']", "'chest'", "'head'", "'left_hand'")


def test_model_needs_exactly_one_source():
    data = icub_data()
    data["model"]["directory"] = "."
    raises(data, "exactly one of 'distribution'", "'directory'")
    del data["model"]["directory"], data["model"]["distribution"]
    raises(data, "exactly one of 'distribution'")


def test_relative_directory_needs_a_file():
    data = icub_data()
    del data["model"]["distribution"]
    data["model"]["directory"] = "models"
    with pytest.raises(RobotError, match="relative folder needs a robot file"):
        parse_robot(data)


def test_sole_kinds():
    data = icub_data()
    data["feet"]["sole"] = "spheres"
    message = raises(data, "feet].sole = 'spheres'", "urdf_box")
    for kind in SOLE_KINDS:
        assert kind in message
    data["feet"]["sole"] = {"x": [-0.05, 0.12], "y": [-0.025, 0.025], "bottom": -0.035}
    raises(data, "sole: missing key(s) ['thickness']")
    data["feet"]["sole"]["thickness"] = 0.01
    data["feet"]["sole"]["x"] = [0.12, -0.05]
    raises(data, "sole.x = [0.12, -0.05]", "low < high")
    # A rectangle sole has no orientation frame (its contact frame is the foot link's).
    data["feet"]["sole"]["x"] = [-0.05, 0.12]
    raises(data, "[feet].left: unknown key(s) ['orientation']")


@pytest.mark.parametrize(
    ("edit", "fragments"),
    [
        (lambda d: d.update(torso_joints=["torso_pitch"]), ("torso_joints", "three different")),
        (lambda d: d.update(torso_joints=["a", "a", "b"]), ("torso_joints", "three different")),
        (lambda d: d.update(fall_height=0.0), ("fall_height = 0.0", "> 0")),
        (lambda d: d.update(fall_height="low"), ("fall_height = 'low'", "finite number")),
        (lambda d: d["base"].update(yaw=float("nan")), ("base.yaw", "finite number")),
        (lambda d: d["base"].update(initial_sink=-1e-3), ("initial_sink = -0.001", ">= 0")),
        (lambda d: d["standing"].update(lean={"l_knee": 0.0}), ("standing.lean", "non-zero")),
        (lambda d: d["standing"]["pose"].update(l_knee="bent"), ("standing.pose.l_knee",)),
        (lambda d: d.update(torque_limits={"torso_": -1.0}), ("torque_limits.torso_", "> 0")),
        (lambda d: d["frames"].update(chest="l_hand"), ("must differ",)),
        (lambda d: d["reach"]["left"].update(standing=[0.2, 0.1]), ("reach].left.standing",)),
        (lambda d: d["reach"].update(middle={}), ("[reach]: unknown key(s) ['middle']",)),
        (lambda d: d["model"].update(urdf=""), ("model.urdf = ''", "non-empty string")),
    ],
)
def test_bad_values_are_named(edit, fragments):
    data = icub_data()
    edit(data)
    raises(data, *fragments)


def test_invalid_toml(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("name = \n")
    with pytest.raises(RobotError, match="not valid TOML"):
        load_robot(path)


# ---------------------------------------------------------------------- the model's source
def test_missing_distribution_says_what_to_install(tmp_path):
    path = write_variant(
        tmp_path, "nowhere", 'distribution = "icub-models"', 'distribution = "no-such-robots"'
    )
    spec = load_robot(path)
    with pytest.raises(RobotError, match=r"'no-such-robots' is not installed: pip install"):
        spec.urdf_path()
    g1 = load_robot("g1")
    message = _package_root_message(dataclass_replace(g1, distribution="no-such-robots"))
    assert "pip install 'mtof-gym[g1]'" in message


def dataclass_replace(spec: RobotSpec, **changes) -> RobotSpec:
    import dataclasses

    return dataclasses.replace(spec, **changes)


def _package_root_message(spec: RobotSpec) -> str:
    with pytest.raises(RobotError) as err:
        spec.package_root()
    return str(err.value)


def test_urdf_missing_from_the_distribution(tmp_path):
    path = write_variant(
        tmp_path, "v9", "iCub/robots/iCubGazeboV2_5/model.urdf", "iCub/robots/iCubV9/model.urdf"
    )
    with pytest.raises(RobotError, match=r"'iCub/robots/iCubV9/model.urdf'.*installs no such"):
        load_robot(path).urdf_path()


def test_model_from_a_directory_relative_to_the_robot_file(tmp_path):
    """``model.directory`` instead of a distribution: the same URDF, the same robot."""
    share = load_robot("iCubGazeboV2_5").package_root()
    relative = os.path.relpath(share, tmp_path)
    path = write_variant(
        tmp_path, "icub_local", 'distribution = "icub-models"', f'directory = "{relative}"'
    )
    spec = load_robot(path)
    assert spec.distribution is None and Path(spec.directory) == share.resolve()
    local, shipped = assets(str(path)), assets("iCubGazeboV2_5")
    assert local.urdf.replace("icub_local", "") == shipped.urdf.replace("iCubGazeboV2_5", "")
    assert (local.q0 == shipped.q0).all()
    missing = write_variant(
        tmp_path, "icub_none", 'distribution = "icub-models"', f'directory = "{tmp_path}"'
    )
    with pytest.raises(RobotError, match="no such file in"):
        load_robot(missing).urdf_path()


# ---------------------------------------------------------------------- names in the URDF
@pytest.mark.parametrize(
    ("old", "new", "fragments"),
    [
        ("l_knee = -0.6", "l_kne = -0.6", ("standing.pose: 'l_kne'", "valid joints", "'l_knee'")),
        ('"torso_yaw"]', '"torso_twist"]', ("torso_joints: 'torso_twist'", "'torso_yaw'")),
        ('"elbow" = 20.0', '"ellbow" = 20.0', ("torque_limits: 'ellbow'", "part of no joint")),
        (
            'left_hand = "l_hand"',
            'left_hand = "l_palm"',
            ("frames.left_hand = 'l_palm'", "close frames"),
        ),
        ('link = "root_link"', 'link = "l_upper_leg"', ("base.link = 'l_upper_leg'", "root link")),
        ('link = "l_foot",', 'link = "l_fot",', ("feet.left.link = 'l_fot'", "close links")),
        ('orientation = "l_sole"', 'orientation = "r_sole"', ("'r_sole' is not a frame fixed",)),
    ],
)
def test_names_missing_from_the_urdf(tmp_path, old, new, fragments):
    name = f"icub_{abs(hash(new)) % 10**6}"
    path = write_variant(tmp_path, name, old, new)
    with pytest.raises(RobotError) as err:
        assets(str(path))
    message = str(err.value)
    assert str(path) in message
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
