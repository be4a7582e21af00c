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

import functools
import importlib.metadata
import os
from dataclasses import dataclass
from pathlib import Path

from mtof_gym.errors import RobotError

__all__ = [
    "COM_KEY",
    "DEFAULT_ROBOT",
    "EXTRA_FRAMES",
    "SIDES",
    "SOLE_KINDS",
    "FootSpec",
    "PalmReach",
    "RobotSpec",
    "SoleRectangle",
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
EXTRA_FRAMES = ("chest", "head")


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
