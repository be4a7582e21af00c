"""Robot files: the shipped ones, loading one by name or path, and its content checked into a
:class:`~mtof_gym.robots.spec.RobotSpec` (each error names the file, the key and the bad value)."""

from __future__ import annotations

import os
from collections.abc import Mapping
from importlib import resources
from pathlib import Path

import numpy as np

from mtof_gym.errors import RobotError
from mtof_gym.robots.spec import (
    EXTRA_FRAMES,
    SIDES,
    SOLE_KINDS,
    FootSpec,
    PalmReach,
    RobotSpec,
    SoleRectangle,
)
from mtof_gym.validation import check_keys, finite_number, read_toml, string

__all__ = ["load_robot", "parse_robot", "robot_files"]


def _name(value, key: str) -> str:
    return string(value, key, RobotError, empty=False)


def _number(value, key: str, *, low: float = -np.inf, positive: bool = False) -> float:
    return finite_number(value, key, RobotError, low=low, positive=positive)


def _pair(value, key: str) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise RobotError(f"{key} = {value!r}: expected two numbers [low, high] [m]")
    low, high = (_number(v, key) for v in value)
    if not low < high:
        raise RobotError(f"{key} = {value!r}: expected low < high")
    return low, high


def _joint_table(table, key: str) -> dict[str, float]:
    if not isinstance(table, Mapping):
        raise RobotError(f"{key} must be a table joint = number")
    return {_name(k, key): _number(v, f"{key}.{k}") for k, v in table.items()}


_TOP = {"name", "model", "base", "frames", "feet", "standing", "torso_joints", "fall_height"}
_TOP_OPTIONAL = {"description", "torque_limits", "reach"}


def parse_robot(data: Mapping, source: str | None = None) -> RobotSpec:
    """Validate a robot mapping (as read from TOML) and build the :class:`RobotSpec`.

    Raises:
        RobotError: a missing, unknown or invalid key (the message names it and the choices).
    """
    where = source or "robot file"
    check_keys(data, _TOP, _TOP_OPTIONAL, where, RobotError)
    name = _name(data["name"], f"{where}: name")

    distribution, directory, extra = _model(data["model"], where, source)
    model = data["model"]

    base = data["base"]
    check_keys(base, {"link", "yaw"}, {"initial_sink"}, f"{where}: [base]", RobotError)
    frames = data["frames"]
    check_keys(
        frames, {"left_hand", "right_hand"}, set(EXTRA_FRAMES), f"{where}: [frames]", RobotError
    )
    hand_frames = {s: _name(frames[f"{s}_hand"], f"{where}: frames.{s}_hand") for s in SIDES}
    extra_frames = {
        role: _name(frames[role], f"{where}: frames.{role}")
        for role in EXTRA_FRAMES
        if role in frames
    }
    feet, sole = _feet(data["feet"], f"{where}: [feet]")
    named = [base["link"], *hand_frames.values(), *extra_frames.values()]
    named += [f.contact_frame for f in feet.values()]
    if len(set(named)) != len(named):
        raise RobotError(f"{where}: base, frames and contact frames must differ, got {named}")

    standing = data["standing"]
    check_keys(standing, {"pose", "lean"}, set(), f"{where}: [standing]", RobotError)
    lean = _joint_table(standing["lean"], f"{where}: standing.lean")
    if not lean or not any(lean.values()):
        raise RobotError(f"{where}: standing.lean must give at least one non-zero coefficient")

    torso = data["torso_joints"]
    if not isinstance(torso, list) or len(torso) != 3 or len(set(map(str, torso))) != 3:
        raise RobotError(
            f"{where}: torso_joints = {torso!r}: expected three different joint names (pitch, "
            "roll, yaw)"
        )
    limits = data.get("torque_limits", {})
    if not isinstance(limits, Mapping):
        raise RobotError(f"{where}: [torque_limits] must be a table substring = limit [N m]")
    return RobotSpec(
        name=name,
        description=str(data.get("description", "")),
        distribution=distribution,
        directory=directory,
        urdf=_name(model["urdf"], f"{where}: model.urdf"),
        extra=extra,
        base=_name(base["link"], f"{where}: base.link"),
        base_yaw=_number(base["yaw"], f"{where}: base.yaw"),
        initial_sink=_number(base.get("initial_sink", 0.0), f"{where}: base.initial_sink", low=0),
        hand_frames=hand_frames,
        extra_frames=extra_frames,
        feet=feet,
        sole=sole,
        torque_limits=tuple(
            (
                _name(k, f"{where}: torque_limits"),
                _number(v, f"{where}: torque_limits.{k}", positive=True),
            )
            for k, v in limits.items()
        ),
        standing_pose=_joint_table(standing["pose"], f"{where}: standing.pose"),
        lean=lean,
        torso_joints=tuple(_name(j, f"{where}: torso_joints") for j in torso),
        fall_height=_number(data["fall_height"], f"{where}: fall_height", positive=True),
        reach=_reach(data.get("reach", {}), f"{where}: [reach]"),
        source=source,
    )


def _model(model, where: str, source: str | None) -> tuple[str | None, str | None, str | None]:
    """The ``[model]`` table: (distribution, directory made absolute, extra), checked."""
    check_keys(
        model, {"urdf"}, {"distribution", "directory", "extra"}, f"{where}: [model]", RobotError
    )
    if ("distribution" in model) == ("directory" in model):
        raise RobotError(
            f"{where}: [model] needs exactly one of 'distribution' (an installed package) and "
            "'directory' (a folder, relative to the robot file)"
        )
    directory = None
    if "directory" in model:
        directory = _name(model["directory"], f"{where}: model.directory")
        if source is None and not Path(directory).is_absolute():
            raise RobotError(
                f"{where}: model.directory = {directory!r}: a relative folder needs a robot file "
                "to be relative to (give an absolute one)"
            )
        if source is not None:
            directory = str((Path(source).parent / directory).resolve())
    distribution = (
        _name(model["distribution"], f"{where}: model.distribution")
        if "distribution" in model
        else None
    )
    extra = _name(model["extra"], f"{where}: model.extra") if "extra" in model else None
    return distribution, directory, extra


def _feet(table, where: str) -> tuple[dict[str, FootSpec], str | SoleRectangle]:
    check_keys(table, {"sole", *SIDES}, set(), where, RobotError)
    raw = table["sole"]
    if isinstance(raw, Mapping):
        check_keys(raw, {"x", "y", "bottom", "thickness"}, set(), f"{where}.sole", RobotError)
        sole: str | SoleRectangle = SoleRectangle(
            x=_pair(raw["x"], f"{where}.sole.x"),
            y=_pair(raw["y"], f"{where}.sole.y"),
            bottom=_number(raw["bottom"], f"{where}.sole.bottom"),
            thickness=_number(raw["thickness"], f"{where}.sole.thickness", positive=True),
        )
    elif raw == "urdf_box":
        sole = raw
    else:
        raise RobotError(
            f'{where}.sole = {raw!r}: expected "urdf_box" or a table with keys bottom, '
            f"thickness, x, y (kinds: {', '.join(SOLE_KINDS)})"
        )
    feet = {}
    for side in SIDES:
        key = f"{where}.{side}"
        foot = table[side]
        optional = {"orientation"} if sole == "urdf_box" else set()
        check_keys(foot, {"link", "contact_frame"}, optional, key, RobotError)
        feet[side] = FootSpec(
            link=_name(foot["link"], f"{key}.link"),
            contact_frame=_name(foot["contact_frame"], f"{key}.contact_frame"),
            orientation=(
                _name(foot["orientation"], f"{key}.orientation") if "orientation" in foot else None
            ),
        )
    return feet, sole


def _reach(table, where: str) -> dict[str, PalmReach]:
    check_keys(table, set(), set(SIDES), where, RobotError)
    out = {}
    for side, entry in table.items():
        key = f"{where}.{side}"
        check_keys(entry, {"radius", "standing"}, set(), key, RobotError)
        point = entry["standing"]
        if not isinstance(point, list) or len(point) != 3:
            raise RobotError(f"{key}.standing = {point!r}: expected 3 numbers [m] (x, y, z)")
        x, y, z = (_number(v, f"{key}.standing") for v in point)
        out[side] = PalmReach(_number(entry["radius"], f"{key}.radius", positive=True), (x, y, z))
    return out


def robot_files() -> dict[str, Path]:
    """The robot files shipped with the package (``envs/robots/*.toml``), keyed by robot name."""
    out: dict[str, Path] = {}
    folder = resources.files("mtof_gym.envs") / "robots"
    for entry in folder.iterdir():
        if entry.name.endswith(".toml"):
            path = Path(str(entry))
            name = read_toml(path, RobotError).get("name")
            if name in out:
                raise RobotError(f"robot name {name!r} declared by both {out[name]} and {path}")
            out[str(name)] = path
    return dict(sorted(out.items()))


def load_robot(name_or_path: str | os.PathLike) -> RobotSpec:
    """Load a robot file: by the name of a shipped robot, or from a path.

    Raises:
        RobotError: unknown name (the message lists the shipped robots), unreadable file,
            invalid content.
    """
    shipped = robot_files()
    key = str(name_or_path)
    if key in shipped:
        path = shipped[key]
    else:
        path = Path(name_or_path)
        if not (key.endswith(".toml") and path.is_file()):
            raise RobotError(
                f"unknown robot {key!r}; expected one of {sorted(shipped)} or a robot file (.toml)"
            )
    return parse_robot(read_toml(path, RobotError), source=str(path))
