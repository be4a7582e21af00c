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
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import mujoco
import numpy as np

from mtof_gym.errors import RobotError
from mtof_gym.robots.spec import DEFAULT_ROBOT, RobotSpec, SoleRectangle, close_matches, load_robot

__all__ = [
    "DEFAULT_ROBOT",
    "FootContact",
    "RobotAssets",
    "StateMap",
    "assets",
    "build_mujoco_model",
    "build_placo_robot",
    "clean_urdf",
    "import_placo",
    "initial_state",
]

#: URDF elements that neither model needs (simulator plugins, sensors, drive trains).
_DROPPED = ("gazebo", "sensor", "transmission", "mujoco")


@dataclass(frozen=True)
class FootContact:
    """A foot's rectangular contact patch.

    Attributes:
        frame: contact frame name (bottom centre of the sole, z out of the sole).
        length: patch size along the frame's x axis [m].
        width: patch size along the frame's y axis [m].
    """

    frame: str
    length: float
    width: float


def _rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _floats(text: str | None, n: int = 3) -> np.ndarray:
    return np.array([float(v) for v in (text or " ".join(["0"] * n)).split()])


def _xyz(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _effort_limit(spec: RobotSpec, joint: str, urdf_value: float) -> float:
    for key, value in spec.torque_limits:
        if key in joint:
            return value
    return urdf_value


def _add_contact_frame(root: ET.Element, foot: str, frame: str, xyz: str, rpy: str) -> None:
    ET.SubElement(root, "link", name=frame)
    joint = ET.SubElement(root, "joint", name=f"{frame}_fixed_joint", type="fixed")
    ET.SubElement(joint, "origin", xyz=xyz, rpy=rpy)
    ET.SubElement(joint, "parent", link=foot)
    ET.SubElement(joint, "child", link=frame)


def clean_urdf(spec: RobotSpec, *, keep_visual: bool = False) -> tuple[str, dict[str, FootContact]]:
    """Read a robot's URDF and return a lean copy plus the foot contact patches.

    Removes ``<visual>``, ``<gazebo>``, ``<sensor>``, ``<transmission>`` and ``<mujoco>``
    elements and every collision but the soles (reading the meshes is what makes loading the
    raw URDF slow), replaces effort limits by the file's ``torque_limits``, and adds a fixed contact
    frame per foot at the bottom centre of its sole. A "urdf_box" sole is the foot link's own
    ``<box>`` collision; a rectangle sole replaces the foot link's collisions by a box.

    Args:
        spec: the robot file.
        keep_visual: keep the visual meshes (for rendering only), with ``package://`` paths
            resolved to the folder the file's ``model.urdf`` lies in (``spec.package_root()``).

    Returns:
        The cleaned URDF as a string, and the foot contacts keyed by "left" / "right".

    Raises:
        RobotError: the URDF lacks a foot link, a box sole or a sole orientation frame.
    """
    root_dir = str(spec.package_root())
    root = ET.parse(spec.urdf_path()).getroot()
    for tag in _DROPPED:
        for element in root.findall(tag):
            root.remove(element)
    links = {link.get("name"): link for link in root.findall("link")}
    for side, foot in spec.feet.items():
        if foot.link not in links:
            raise RobotError(
                f"{spec.where}: feet.{side}.link = {foot.link!r} is not a link of the URDF; "
                + close_matches(foot.link, list(links), "links")
            )
    foot_links = {foot.link for foot in spec.feet.values()}
    keep_boxes = spec.sole == "urdf_box"
    if keep_visual:
        # MuJoCo's URDF reader drops visuals unless the URDF itself says otherwise.
        ET.SubElement(ET.SubElement(root, "mujoco"), "compiler", discardvisual="false")
    for name, link in links.items():
        for visual in link.findall("visual"):
            if not keep_visual:
                link.remove(visual)
                continue
            mesh = visual.find("geometry/mesh")
            if mesh is not None:
                filename = mesh.get("filename").replace("package://", root_dir + os.sep)
                mesh.set("filename", filename)
        for collision in link.findall("collision"):
            keep = keep_boxes and name in foot_links and collision.find("geometry/box") is not None
            if not keep:
                link.remove(collision)
    for joint in root.findall("joint"):
        limit = joint.find("limit")
        if joint.get("type") in ("revolute", "prismatic") and limit is not None:
            effort = _effort_limit(spec, joint.get("name"), float(limit.get("effort")))
            limit.set("effort", repr(effort))

    if isinstance(spec.sole, SoleRectangle):
        contacts = _rectangle_soles(spec, spec.sole, root, links)
    else:
        contacts = _box_soles(spec, root, links)
    return ET.tostring(root, encoding="unicode"), contacts


def _box_soles(spec: RobotSpec, root: ET.Element, links: dict) -> dict[str, FootContact]:
    """Contact frames at the bottom face of each foot link's collision box."""
    joints_by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
    contacts: dict[str, FootContact] = {}
    for side, foot in spec.feet.items():
        boxes = links[foot.link].findall("collision")
        if len(boxes) != 1:
            raise RobotError(
                f'{spec.where}: feet.sole = "urdf_box": link {foot.link!r} has {len(boxes)} '
                "<box> collisions, expected one (declare a [feet.sole] rectangle instead)"
            )
        box = boxes[0]
        origin = box.find("origin")
        centre = _floats(origin.get("xyz") if origin is not None else None)
        size = _floats(box.find("geometry/box").get("size"))
        rpy_text = "0 0 0"
        if foot.orientation is not None:
            joint = joints_by_child.get(foot.orientation)
            if joint is None or joint.find("parent").get("link") != foot.link:
                raise RobotError(
                    f"{spec.where}: feet.{side}.orientation = {foot.orientation!r} is not a frame "
                    f"fixed to link {foot.link!r}"
                )
            sole_origin = joint.find("origin")
            rpy_text = sole_origin.get("rpy") if sole_origin is not None else rpy_text
        # The sole frame's -z (down) expressed in the foot frame points to the box's bottom face.
        down = _rpy_matrix(_floats(rpy_text)) @ np.array([0.0, 0.0, -1.0])
        bottom = centre + 0.5 * size[2] * down
        _add_contact_frame(root, foot.link, foot.contact_frame, _xyz(bottom), rpy_text)
        # Box axes align with the foot frame; a sole frame rolled by pi about x (the iCub's)
        # keeps x (length) and y (width) along the box's first two sizes.
        contacts[side] = FootContact(foot.contact_frame, float(size[0]), float(size[1]))
    return contacts


def _rectangle_soles(
    spec: RobotSpec, sole: SoleRectangle, root: ET.Element, links: dict
) -> dict[str, FootContact]:
    """One collision box per foot link whose bottom face is the declared sole rectangle."""
    length, width = sole.x[1] - sole.x[0], sole.y[1] - sole.y[0]
    centre = np.array(
        [
            (sole.x[0] + sole.x[1]) / 2.0,
            (sole.y[0] + sole.y[1]) / 2.0,
            sole.bottom + sole.thickness / 2.0,
        ]
    )
    contacts: dict[str, FootContact] = {}
    for side, foot in spec.feet.items():
        collision = ET.SubElement(links[foot.link], "collision")
        ET.SubElement(collision, "origin", xyz=_xyz(centre), rpy="0 0 0")
        geometry = ET.SubElement(collision, "geometry")
        ET.SubElement(geometry, "box", size=_xyz([length, width, sole.thickness]))
        bottom = [centre[0], centre[1], sole.bottom]
        _add_contact_frame(root, foot.link, foot.contact_frame, _xyz(bottom), "0 0 0")
        contacts[side] = FootContact(foot.contact_frame, float(length), float(width))
    return contacts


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


def build_mujoco_model(
    urdf: str,
    *,
    base: str,
    sites: tuple[str, ...] | list[str],
    timestep: float = 1e-3,
    friction: float = 1.0,
    markers: dict[str, np.ndarray] | None = None,
) -> mujoco.MjModel:
    """Compile the MuJoCo scene: floating-base robot, flat floor, one torque motor per joint.

    Args:
        urdf: cleaned URDF string (see :func:`clean_urdf`).
        base: the floating-base link, which gets the free joint (``RobotAssets.base_frame``).
        sites: frames that get a MuJoCo site of the same name (``RobotAssets.site_frames``).
        timestep: physics step [s].
        friction: sliding friction coefficient of the feet on the floor.
        markers: optional goal markers (name -> world position (3,)), drawn as spheres.

    Returns:
        The compiled model. Each frame of ``sites`` is a site of the same name.

    Raises:
        RobotError: a site frame or the base is not a link of the URDF.
    """
    spec = mujoco.MjSpec.from_string(urdf)
    # Keep every link as a body while sites are attached, then fuse the massless fixed links away.
    spec.compiler.fusestatic = False
    spec.compiler.discardvisual = False
    bodies = [b.name for b in spec.bodies]
    for frame in (*sites, base):
        if spec.body(frame) is None:
            raise RobotError(
                f"frame {frame!r} is not a link of the URDF; "
                + close_matches(frame, bodies, "links")
            )
    for frame in sites:
        spec.body(frame).add_site(name=frame, size=[0.005, 0, 0], rgba=[0, 0, 1, 0.5])
    spec.body(base).add_freejoint(name="floating_base")
    spec.compiler.fusestatic = True

    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    # A diverging simulation must stay visible (non-finite state -> episode ends with a reason),
    # not be silently reset to the model's zero pose.
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET

    world = spec.worldbody
    world.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[5.0, 5.0, 0.1],
        rgba=[0.8, 0.8, 0.8, 1.0],
        friction=[friction, 0.005, 0.0001],
        contype=1,
        conaffinity=1,
    )
    world.add_light(
        pos=[0.0, 0.0, 3.0], dir=[0.0, 0.0, -1.0], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    )
    for geom in spec.geoms:
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH:  # render model only: visuals never collide
            geom.contype, geom.conaffinity = 0, 0
        elif geom.name != "floor":
            geom.friction = [friction, 0.005, 0.0001]
            geom.contype, geom.conaffinity = 1, 1
    for name, position in (markers or {}).items():
        world.add_geom(
            name=f"marker_{name}",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[0.025, 0, 0],
            pos=np.asarray(position, float),
            rgba=[0.9, 0.1, 0.1, 0.6] if "left" in name else [0.1, 0.8, 0.1, 0.6],
            contype=0,
            conaffinity=0,
        )
    for joint in spec.joints:
        if joint.type != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        # No passive damping or friction: pinocchio's model (and so placo's QP) has none either.
        joint.damping = [0.0, 0.0, 0.0]
        joint.frictionloss = 0.0
        joint.armature = 0.0
        effort = float(joint.actfrcrange[1])  # the URDF effort limit, already cleaned
        actuator = spec.add_actuator(name=joint.name, target=joint.name)
        actuator.trntype = mujoco.mjtTrn.mjTRN_JOINT
        actuator.gainprm[0] = 1.0
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.ctrlrange = [-effort, effort]
    return spec.compile()


@dataclass
class StateMap:
    """Name-based index maps between MuJoCo and pinocchio (placo) state vectors, looked up once.

    Pinocchio free flyer: ``q = [p (3), quat x y z w (4), joints]``,
    ``v = [v_local (3), w_local (3), joints]`` with linear and angular velocity in the base frame.
    MuJoCo free joint: ``qpos = [p (3), quat w x y z (4), joints]``,
    ``qvel = [v_world (3), w_local (3), joints]``.
    """

    joint_names: tuple[str, ...]  # pinocchio order
    mj_qpos: np.ndarray  # (n_joints,) MuJoCo qpos index of each pinocchio joint
    mj_qvel: np.ndarray  # (n_joints,) MuJoCo qvel index of each pinocchio joint
    mj_ctrl: np.ndarray  # (n_joints,) MuJoCo actuator index of each pinocchio joint
    _quat: np.ndarray = field(default_factory=lambda: np.zeros(4), repr=False)
    # Whole-vector gathers: pinocchio's q from qpos (the quaternion reordered), and v past its
    # linear part from qvel; one numpy call each per control tick.
    _q_from_qpos: np.ndarray = field(init=False, repr=False)
    _v_from_qvel: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._q_from_qpos = np.concatenate([np.arange(3), _XYZW, self.mj_qpos]).astype(np.intp)
        self._v_from_qvel = np.concatenate([np.arange(3, 6), self.mj_qvel]).astype(np.intp)

    def to_pinocchio(
        self,
        qpos: np.ndarray,
        qvel: np.ndarray,
        q: np.ndarray,
        v: np.ndarray,
        base_xmat: np.ndarray | None = None,
    ):
        """Write the pinocchio configuration ``q`` (nq,) and velocity ``v`` (nv,) in place.

        Args:
            base_xmat: the base body's rotation matrix as MuJoCo computed it for this ``qpos``
                (``MjData.xmat[1]``, (9,)), if at hand; else it comes from the quaternion.
        """
        qpos.take(self._q_from_qpos, out=q)
        # Rotate the world-frame linear velocity into the base frame: R^T v.
        if base_xmat is None:
            base_xmat = _quat_to_matrix(*qpos[3:7]).reshape(9)
        mujoco.mju_mulMatTVec3(v[0:3], base_xmat, qvel[0:3])
        qvel.take(self._v_from_qvel, out=v[3:])

    def to_mujoco(self, q: np.ndarray, v: np.ndarray, qpos: np.ndarray, qvel: np.ndarray):
        """Inverse of :meth:`to_pinocchio`, writing MuJoCo ``qpos`` / ``qvel`` in place."""
        qpos[0:3] = q[0:3]
        x, y, z, w = q[3:7]
        qpos[3:7] = (w, x, y, z)
        qpos[self.mj_qpos] = q[7:]
        qvel[0:3] = _quat_to_matrix(w, x, y, z) @ v[0:3]
        qvel[3:6] = v[3:6]
        qvel[self.mj_qvel] = v[6:]


#: MuJoCo's free-joint quaternion (w, x, y, z) entries in pinocchio's order (x, y, z, w).
_XYZW = np.array([4, 5, 6, 3])


def _quat_to_matrix(w: float, x: float, y: float, z: float) -> np.ndarray:
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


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
        robot: the name of a shipped robot file (:func:`mtof_gym.robots.spec.robot_files`) or the
            path of a robot file.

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
    q0 = _standing_configuration(placo_robot, spec, contacts, joint_names)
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


def _yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``yaw`` [rad] about z, round-off zeros made exact.

    cos(pi / 2) is 6e-17 in floating point: a base yawed by pi must get w = 0 exactly.
    """
    z, w = np.sin(yaw / 2.0), np.cos(yaw / 2.0)
    z, w = (0.0 if abs(v) < 1e-15 else float(v) for v in (z, w))
    return 0.0, 0.0, z, w


def _placed_pose(robot, spec: RobotSpec, contacts, joint_names, lean: float) -> np.ndarray:
    """The standing pose leaned by ``lean`` [rad], base yawed, soles' midpoint at the origin."""
    q = np.array(robot.state.q, dtype=float)
    q[:] = 0.0
    q[3:7] = _yaw_quaternion(spec.base_yaw)
    for name, value in spec.standing_pose.items():
        q[7 + joint_names.index(name)] = value
    for name, coefficient in spec.lean.items():
        q[7 + joint_names.index(name)] += coefficient * lean
    robot.state.q = q
    robot.update_kinematics()
    feet = np.array([robot.get_T_world_frame(c.frame)[:3, 3] for c in contacts.values()])
    q[0:3] -= feet.mean(axis=0)
    robot.state.q = q
    robot.update_kinematics()
    return q


def _standing_configuration(robot, spec: RobotSpec, contacts, joint_names) -> np.ndarray:
    """Standing pose, leaned over the ankles until the CoM x-y is over the middle of the feet.

    A CoM that starts off the standing task's target makes the first second of every episode a
    CoM shift, which the free torso takes part in; leaning the pose (a secant search on the CoM's
    forward offset, linear in the lean to a few micrometres) removes that transient.
    """
    lean, q = 0.0, _placed_pose(robot, spec, contacts, joint_names, 0.0)
    offset = robot.com_world()[0]
    step = 0.01
    for _ in range(8):
        if abs(offset) < 1e-5:
            break
        _placed_pose(robot, spec, contacts, joint_names, lean + step)
        slope = (robot.com_world()[0] - offset) / step
        lean -= offset / slope
        q = _placed_pose(robot, spec, contacts, joint_names, lean)
        offset = robot.com_world()[0]
    return q.copy()


def initial_state(model: mujoco.MjModel, data: mujoco.MjData, smap: StateMap, q0: np.ndarray):
    """Reset MuJoCo ``data`` to the standing configuration ``q0`` at rest."""
    mujoco.mj_resetData(model, data)
    smap.to_mujoco(q0, np.zeros(model.nv), data.qpos, data.qvel)
    mujoco.mj_forward(model, data)


def state_map(model: mujoco.MjModel, joint_names: tuple[str, ...]) -> StateMap:
    """Look up, by name, the MuJoCo indices of the pinocchio-ordered joints."""
    qpos = np.array([model.joint(n).qposadr[0] for n in joint_names], dtype=int)
    qvel = np.array([model.joint(n).dofadr[0] for n in joint_names], dtype=int)
    ctrl = np.array([model.actuator(n).id for n in joint_names], dtype=int)
    return StateMap(joint_names, qpos, qvel, ctrl)
