"""Robot assets and models: one cleaned URDF, a placo (pinocchio) and a MuJoCo model from it.

Everything robot-specific comes from the robot's file (:mod:`mtof_gym.robots.spec`): this module
reads
the URDF it names, cleans it by the file's rules, and places the standing pose. Both models come
from the same cleaned URDF string so that their kinematics and inertias agree to round-off
(checked by the tests). Everything expensive is built once per process and cached.

World frame (docs/model.md, "World frame"): +x is the robot's forward direction, +y its left,
+z up, the origin at the midpoint of the feet. The robot file's ``base.yaw`` turns the floating
base so that its forward direction is +x (the iCub's ``root_link`` has x backward: yaw pi).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np

from mtof_gym.errors import RobotError
from mtof_gym.robots.robot_files import load_robot
from mtof_gym.robots.scene import build_mujoco_model
from mtof_gym.robots.spec import DEFAULT_ROBOT, RobotSpec
from mtof_gym.robots.standing import standing_configuration
from mtof_gym.robots.urdf import FootContact, clean_urdf
from mtof_gym.validation import close_matches

__all__ = ["RobotAssets", "assets", "build_placo_robot", "import_placo"]


def import_placo():
    """Import placo, silencing the DeprecationWarning its pinocchio build raises ('hppfcl')."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import placo
    return placo


def build_placo_robot(urdf: str):
    """Build a placo ``RobotWrapper`` (pinocchio free-flyer model) from a cleaned URDF string."""
    placo = import_placo()
    return placo.RobotWrapper("", placo.Flags.ignore_collisions, urdf)


@dataclass(frozen=True)
class RobotAssets:
    """Everything built once per process for one robot, and the frames its file names.

    Attributes:
        name: the robot's name (its file's ``name``).
        urdf: the cleaned URDF (see :func:`clean_urdf`).
        contacts: the foot contact patches, keyed by "left" / "right".
        joint_names: the actuated joints, pinocchio order.
        effort_limits: (n_joints,) [N m], pinocchio order.
        q0: (nq,) the initial pinocchio configuration (standing pose).
        spec: the robot file.
    """

    name: str
    urdf: str
    contacts: dict[str, FootContact]
    joint_names: tuple[str, ...]
    effort_limits: np.ndarray
    q0: np.ndarray
    spec: RobotSpec

    @property
    def base_frame(self) -> str:
        """The floating-base link (waist height, pelvis orientation, free joint)."""
        return self.spec.base

    @property
    def hand_frames(self) -> dict[str, str]:
        """Hand side -> palm frame of the hand tasks."""
        return self.spec.hand_frames

    @property
    def frames(self) -> dict[str, str]:
        """The robot file's ``[frames]`` table, key -> frame (``RobotSpec.frames``): the task
        keys of position tasks, each frame with a MuJoCo site."""
        return self.spec.frames

    @property
    def contact_frames(self) -> dict[str, str]:
        """Side -> foot contact frame."""
        return {side: c.frame for side, c in self.contacts.items()}

    @property
    def torso_joints(self) -> tuple[str, str, str]:
        """The torso-like joints (pitch, roll, yaw): recorded, and kept off their stops."""
        return self.spec.torso_joints

    @property
    def site_frames(self) -> tuple[str, ...]:
        """Frames that get a MuJoCo site (base, chest/head, palms, foot contacts)."""
        return self.spec.site_frames

    @property
    def fall_height(self) -> float:
        """A base height below this is a fall [m]."""
        return self.spec.fall_height

    def mujoco_model(
        self,
        *,
        timestep: float = 1e-3,
        friction: float = 1.0,
        markers: dict[str, np.ndarray] | None = None,
    ) -> mujoco.MjModel:
        """:func:`build_mujoco_model` of this robot's cleaned URDF, with its base and sites."""
        return build_mujoco_model(
            self.urdf,
            base=self.base_frame,
            sites=self.site_frames,
            timestep=timestep,
            friction=friction,
            markers=markers,
        )


def assets(robot: str = DEFAULT_ROBOT) -> RobotAssets:
    """Load (once per process) a robot's cleaned URDF, its names checked, and its standing pose.

    Args:
        robot: the name of a shipped robot file
            (:func:`mtof_gym.robots.robot_files.robot_files`) or the path of a robot file.

    Raises:
        RobotError: unknown robot (the message lists the shipped ones), its model not installed
            (the message says what to install), or a name of its file missing from the URDF.
    """
    return _assets(str(robot))


@functools.lru_cache(maxsize=4)
def _assets(robot: str) -> RobotAssets:
    spec = load_robot(robot)
    urdf, contacts = clean_urdf(spec)
    placo_robot = build_placo_robot(urdf)
    joint_names = tuple(placo_robot.joint_names())
    _check_names(spec, placo_robot, joint_names)
    efforts = np.array(placo_robot.model.effortLimit[6:], dtype=float)
    q0 = standing_configuration(placo_robot, spec, contacts, joint_names)
    q0[2] -= spec.initial_sink
    return RobotAssets(spec.name, urdf, contacts, joint_names, efforts, q0, spec)


def _check_names(spec: RobotSpec, robot, joint_names: tuple[str, ...]) -> None:
    """Every joint and frame the robot file names exists in the model."""
    where = spec.where
    joints = list(joint_names)

    def check_joint(name: str, key: str) -> None:
        if name not in joints:
            raise RobotError(
                f"{where}: {key}: {name!r} is not an actuated joint of the URDF; "
                + close_matches(name, joints, "joints")
            )

    for key, table in (("standing.pose", spec.standing_pose), ("standing.lean", spec.lean)):
        for name in table:
            check_joint(name, key)
    for name in spec.torso_joints:
        check_joint(name, "torso_joints")
    for key, _ in spec.torque_limits:
        if not any(key in j for j in joints):
            raise RobotError(
                f"{where}: torque_limits: {key!r} is part of no joint name; "
                + close_matches(key, joints, "joints")
            )
    frames = [robot.model.frames[i].name for i in range(len(robot.model.frames))]
    named = {"base.link": spec.base}
    named.update({f"frames.{s}_hand": f for s, f in spec.hand_frames.items()})
    named.update({f"frames.{role}": f for role, f in spec.extra_frames.items()})
    for key, frame in named.items():
        if frame not in frames:
            raise RobotError(
                f"{where}: {key} = {frame!r} is not a frame of the URDF; "
                + close_matches(frame, frames, "frames")
            )
    # The first body of the MuJoCo tree must be the base (the free joint goes there, and body
    # 1's subtree is read as the whole robot's centre of mass).
    root = robot.model.frames[robot.model.getFrameId(spec.base)]
    if root.parentJoint != 1:
        raise RobotError(
            f"{where}: base.link = {spec.base!r} is not the URDF's root link (the floating base)"
        )
