"""Robots as data: a TOML file per robot, loaded into a frozen, validated :class:`RobotSpec`.

A robot file says where the model comes from (an installed distribution and the URDF's path in
the folder that ``package://`` URIs resolve to), which frames the package uses (the floating
base, the palms of the hand tasks, optional chest and head frames), the feet and their sole
patches, the torque limits that replace placeholders of the URDF, the standing pose and its
lean, the torso-like joints, the fall height and the palms' reach (docs/model.md, "Robot
files"). Loading one reads the TOML only: no URDF is parsed and no model built, so scenario
loading checks its robot and task frames with it. :func:`mtof_gym.robots.assets.assets` builds the
models from it and checks every name against the URDF.

The shipped files are ``envs/robots/*.toml`` (installed as ``mtof_gym/envs/robots/``); adding a
robot is adding a file. Example (``envs/robots/iCubGazeboV2_5.toml``, abridged)::

    name = "iCubGazeboV2_5"
    fall_height = 0.45
    torso_joints = ["torso_pitch", "torso_roll", "torso_yaw"]

    [model]
    distribution = "icub-models"
    urdf = "iCub/robots/iCubGazeboV2_5/model.urdf"

    [base]
    link = "root_link"
    yaw = 3.141592653589793
"""

from __future__ import annotations

import difflib
import functools
import importlib.metadata
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from mtof_gym.errors import RobotError
from mtof_gym.validation import check_keys, read_toml

__all__ = [
    "COM_KEY",
    "DEFAULT_ROBOT",
    "SIDES",
    "SOLE_KINDS",
    "FootSpec",
    "PalmReach",
    "RobotError",
    "RobotSpec",
    "SoleRectangle",
    "close_matches",
    "load_robot",
    "parse_robot",
    "robot_files",
]

#: The robot of a scenario file that names none.
DEFAULT_ROBOT = "iCubGazeboV2_5"

#: The task key of a centre-of-mass task, beside the ``[frames]`` keys of position tasks
#: (docs/model.md, "Task kinds").
COM_KEY = "com"

#: The two sides of the body, in the order of the feet's records (left, right).
SIDES = ("left", "right")

#: How a robot file declares its soles (``[feet] sole``): the bottom face of each foot link's one
#: ``<box>`` collision ("urdf_box"), or a rectangle given in the file (a ``[feet.sole]`` table).
SOLE_KINDS = ("urdf_box", "rectangle")

#: Optional named frames beyond the base and the palms, each given a MuJoCo site.
_EXTRA_FRAMES = ("chest", "head")


@dataclass(frozen=True)
class PalmReach:
    """The reach of one palm frame.

    Attributes:
        radius: the palm is never farther than this from the world origin (the midpoint of the
            feet) while a foot stands where it starts [m].
        standing: the palm's position in the standing pose [m], (3,): the start of a task that
            declares none.
    """

    radius: float
    standing: tuple[float, float, float]


@dataclass(frozen=True)
class FootSpec:
    """One foot.

    Attributes:
        link: the URDF link that carries the sole.
        contact_frame: name of the frame the cleaning adds at the sole's bottom centre (the
            planar contact of the QP and the feet's recorded position).
        orientation: "urdf_box" soles only: a frame fixed to ``link`` whose orientation the
            contact frame takes (z up out of the sole), or None for the link's own.
    """

    link: str
    contact_frame: str
    orientation: str | None = None


@dataclass(frozen=True)
class SoleRectangle:
    """A sole given in the robot file, in the foot link's frame, the same for both feet.

    The cleaning replaces every collision of the foot link by a box of this footprint and
    thickness whose bottom face is the sole.

    Attributes:
        x: the sole's extent along the link's x axis (back, front) [m].
        y: its extent along the link's y axis (right, left) [m].
        bottom: the height of its bottom face in the link's frame [m].
        thickness: the box's height above the bottom face [m].
    """

    x: tuple[float, float]
    y: tuple[float, float]
    bottom: float
    thickness: float


@dataclass(frozen=True)
class RobotSpec:
    """A robot as its file declares it (see the module docstring and docs/model.md).

    Attributes:
        name: registry name (what a scenario's ``robot`` key names).
        description: one line for humans.
        distribution: the installed Python distribution holding the URDF (``importlib.metadata``
            name, e.g. "icub-models"), or None for a model in ``directory``.
        directory: a folder holding the model (absolute; a file gives it relative to itself), or
            None for a model in ``distribution``.
        urdf: the URDF's path relative to the folder that ``package://`` URIs resolve to (for a
            distribution: the installed folder whose path ends with it).
        extra: the ``mtof-gym`` extra that installs ``distribution`` (named in errors), or None.
        base: the floating-base link (waist height, pelvis orientation, free joint).
        base_yaw: the base's yaw in the standing pose that makes world +x the forward direction
            [rad].
        initial_sink: depth of the soles below the floor at the start [m].
        hand_frames: hand side -> palm frame (the frames of the hand tasks).
        extra_frames: role ("chest", "head") -> frame, given MuJoCo sites.
        feet: side -> :class:`FootSpec`.
        sole: "urdf_box" or a :class:`SoleRectangle`.
        torque_limits: (joint-name substring, limit [N m]) in file order: a revolute joint takes
            the first matching limit, the others keep the URDF's.
        standing_pose: joint -> angle [rad] before the lean; every other joint starts at 0.
        lean: joint -> coefficient: the pose is leaned by ``coefficient * lean`` on each of
            these joints until the centre of mass is over the middle of the feet.
        torso_joints: the torso-like joints (pitch, roll, yaw) recorded as ``torso`` and kept
            off their stops by the controller.
        fall_height: a base height below this ends an episode as a fall [m].
        reach: hand side -> :class:`PalmReach` (sides missing are not checked).
        source: the file it was read from, if any.
    """

    name: str
    description: str
    distribution: str | None
    directory: str | None
    urdf: str
    extra: str | None
    base: str
    base_yaw: float
    initial_sink: float
    hand_frames: dict[str, str]
    extra_frames: dict[str, str]
    feet: dict[str, FootSpec]
    sole: str | SoleRectangle
    torque_limits: tuple[tuple[str, float], ...]
    standing_pose: dict[str, float]
    lean: dict[str, float]
    torso_joints: tuple[str, str, str]
    fall_height: float
    reach: dict[str, PalmReach]
    source: str | None = None

    @property
    def frames(self) -> dict[str, str]:
        """Every frame of the ``[frames]`` table, key -> frame: ``"left_hand"``,
        ``"right_hand"`` and the optional ``"chest"``, ``"head"`` (the task keys of position
        tasks, docs/model.md, "Task kinds")."""
        return {
            **{f"{side}_hand": frame for side, frame in self.hand_frames.items()},
            **self.extra_frames,
        }

    @property
    def task_frames(self) -> dict[str, str]:
        """The frames a scenario's position tasks may name, frame -> its ``[frames]`` key."""
        return {frame: key for key, frame in self.frames.items()}

    @property
    def contact_frames(self) -> dict[str, str]:
        """Side -> the foot's contact frame."""
        return {side: foot.contact_frame for side, foot in self.feet.items()}

    @property
    def site_frames(self) -> tuple[str, ...]:
        """The frames that get a MuJoCo site: base, extra frames, palms, foot contacts."""
        return (
            self.base,
            *self.extra_frames.values(),
            *self.hand_frames.values(),
            *self.contact_frames.values(),
        )

    @property
    def where(self) -> str:
        """The file (or the robot's name) for error messages."""
        return self.source or f"robot {self.name!r}"

    def package_root(self) -> Path:
        """The folder that ``package://`` URIs of the URDF resolve to.

        Raises:
            RobotError: the distribution is not installed (the message says what to install),
                or holds no file at ``urdf``.
        """
        return _package_root(self.distribution, self.directory, self.urdf, self.extra, self.where)

    def urdf_path(self) -> Path:
        """The URDF file (see :meth:`package_root`)."""
        return self.package_root() / self.urdf


@functools.lru_cache(maxsize=16)
def _package_root(
    distribution: str | None, directory: str | None, urdf: str, extra: str | None, where: str
) -> Path:
    if directory is not None:
        root = Path(directory)
        if not (root / urdf).is_file():
            raise RobotError(f"{where}: model.urdf = {urdf!r}: no such file in {root}")
        return root
    try:
        dist = importlib.metadata.distribution(distribution)
    except importlib.metadata.PackageNotFoundError:
        hint = f"pip install {distribution}"
        if extra:
            hint += f" (or the extra: pip install 'mtof-gym[{extra}]')"
        raise RobotError(
            f"{where}: the model's distribution {distribution!r} is not installed: {hint}"
        ) from None
    suffix = "/" + urdf.strip("/")
    for file in dist.files or ():
        text = "/" + str(file).replace(os.sep, "/")
        if text.endswith(suffix):
            path = os.path.normpath(os.path.abspath(str(dist.locate_file(file))))
            return Path(path[: len(path) - len(suffix)])
    raise RobotError(
        f"{where}: model.urdf = {urdf!r}: distribution {distribution!r} "
        f"{dist.version} installs no such file"
    )


# ---------------------------------------------------------------------- validation helpers
def _name(value, key: str) -> str:
    if not isinstance(value, str) or not value:
        raise RobotError(f"{key} = {value!r}: expected a non-empty name")
    return value


def _number(value, key: str, *, low: float = -np.inf, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise RobotError(f"{key} = {value!r}: expected a finite number")
    if value < low or (positive and value <= 0):
        bound = "> 0" if positive else f">= {low}"
        raise RobotError(f"{key} = {value!r}: expected a number {bound}")
    return float(value)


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


def close_matches(name: str, choices: Sequence[str], what: str) -> str:
    """The tail of an unknown-name message: close matches, or every choice if they are few."""
    if len(choices) <= 40:
        return f"valid {what}: {sorted(choices)}"
    near = difflib.get_close_matches(name, choices, n=5, cutoff=0.5)
    return f"close {what}: {near}" if near else f"none of the {len(choices)} {what} is close"


# ---------------------------------------------------------------------- parsing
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
        frames, {"left_hand", "right_hand"}, set(_EXTRA_FRAMES), f"{where}: [frames]", RobotError
    )
    hand_frames = {s: _name(frames[f"{s}_hand"], f"{where}: frames.{s}_hand") for s in SIDES}
    extra_frames = {
        role: _name(frames[role], f"{where}: frames.{role}")
        for role in _EXTRA_FRAMES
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


# ---------------------------------------------------------------------- registry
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
