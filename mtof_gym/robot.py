"""iCub assets and models: one cleaned URDF, a placo (pinocchio) and a MuJoCo model from it.

Both models come from the same cleaned URDF string so that their kinematics and inertias agree
to round-off (checked by the tests). Everything expensive is built once per process and cached.

World frame (docs/model.md, "World frame"): +x is the robot's forward direction, +y its left,
+z up, the origin at the midpoint of the feet. The iCub's ``root_link`` has x backward and y
right, so the floating base starts yawed by pi.
"""

from __future__ import annotations

import functools
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import mujoco
import numpy as np

__all__ = [
    "CONTACT_FRAMES",
    "DEFAULT_MODEL",
    "EFFORT_LIMITS",
    "HAND_FRAMES",
    "STANDING_POSE",
    "FootContact",
    "RobotAssets",
    "StateMap",
    "assets",
    "build_mujoco_model",
    "build_placo_robot",
    "import_placo",
    "initial_state",
]

DEFAULT_MODEL = "iCubGazeboV2_5"

#: Realistic iCub joint torque limits [N m] replacing the URDF's 5e4 placeholders, applied in the
#: QP and in MuJoCo alike (docs/model.md, "Torque limits").
#: Keys are joint-name substrings; the legs keep the URDF's own limits.
EFFORT_LIMITS: dict[str, float] = {
    "torso_": 36.0,
    "neck_": 10.0,
    "shoulder_": 30.0,
    "elbow": 20.0,
    "wrist_": 5.0,
}

#: Palm frames of the hand tasks, keyed by task side.
HAND_FRAMES = {"left": "l_hand", "right": "r_hand"}

#: Frames added to the URDF at the bottom centre of each foot's collision box (same orientation as
#: the sole frame). Placo's planar contacts and MuJoCo's foot boxes share them.
CONTACT_FRAMES = {"left": "l_foot_contact", "right": "r_foot_contact"}

#: Initial standing posture [rad], before the lean (docs/model.md, "Standing posture"); every
#: other joint starts at 0.
STANDING_POSE: dict[str, float] = {
    **{f"{s}_hip_pitch": 0.3 for s in "lr"},
    **{f"{s}_knee": -0.6 for s in "lr"},
    **{f"{s}_ankle_pitch": -0.3 for s in "lr"},
    **{f"{s}_shoulder_pitch": -0.5 for s in "lr"},
    **{f"{s}_shoulder_roll": 0.4 for s in "lr"},
    **{f"{s}_elbow": 1.0 for s in "lr"},
}

#: Joints that lean the body over the ankles with the pelvis and the soles kept level (the iCub's
#: hip and ankle pitch axes are parallel with the same sign, so equal changes keep the feet flat).
#: The standing pose is leaned along them until the CoM lies over the middle of the feet.
LEAN_JOINTS = ("l_hip_pitch", "r_hip_pitch", "l_ankle_pitch", "r_ankle_pitch")

_FOOT_LINKS = {"left": ("l_foot", "l_sole"), "right": ("r_foot", "r_sole")}
#: Frames that get a MuJoCo site (positions read from the simulation without placo).
_SITE_FRAMES = ("root_link", "chest", "l_hand", "r_hand", "l_foot_contact", "r_foot_contact")


@dataclass(frozen=True)
class FootContact:
    """A foot's rectangular contact patch.

    Attributes:
        frame: contact frame name (bottom centre of the collision box, sole orientation).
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


def _effort_limit(joint: str, urdf_value: float) -> float:
    for key, value in EFFORT_LIMITS.items():
        if key in joint:
            return value
    return urdf_value


def clean_urdf(path: str, *, keep_visual: bool = False) -> tuple[str, dict[str, FootContact]]:
    """Read an iCub URDF and return a lean copy plus the foot contact patches.

    Removes ``<visual>``, ``<gazebo>``, ``<sensor>`` and ``<transmission>`` elements and every
    collision except the two foot boxes (loading drops from about 2.5 s to about 20 ms), replaces
    the placeholder effort limits by :data:`EFFORT_LIMITS`, and adds a fixed contact frame per foot
    at the bottom centre of its collision box.

    Args:
        path: URDF file of an ``icub-models`` robot.
        keep_visual: keep the visual meshes (for rendering only), with ``package://`` paths
            resolved to the installed ``icub-models`` share folder.

    Returns:
        The cleaned URDF as a string, and the foot contacts keyed by "left" / "right".
    """
    root = ET.parse(path).getroot()
    for tag in ("gazebo", "sensor", "transmission"):
        for element in root.findall(tag):
            root.remove(element)
    links = {link.get("name"): link for link in root.findall("link")}
    foot_links = {foot for foot, _ in _FOOT_LINKS.values()}
    share = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(path))))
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
                filename = mesh.get("filename").replace("package://iCub/", share + os.sep)
                mesh.set("filename", filename)
        for collision in link.findall("collision"):
            if name not in foot_links or collision.find("geometry/box") is None:
                link.remove(collision)
    for joint in root.findall("joint"):
        limit = joint.find("limit")
        if joint.get("type") in ("revolute", "prismatic") and limit is not None:
            limit.set("effort", repr(_effort_limit(joint.get("name"), float(limit.get("effort")))))

    joints_by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
    contacts: dict[str, FootContact] = {}
    for side, (foot, sole) in _FOOT_LINKS.items():
        box = links[foot].find("collision")
        origin = box.find("origin")
        centre = _floats(origin.get("xyz") if origin is not None else None)
        size = _floats(box.find("geometry/box").get("size"))
        sole_origin = joints_by_child[sole].find("origin")
        sole_rpy = _floats(sole_origin.get("rpy"))
        # The sole frame's -z (down) expressed in the foot frame points to the box's bottom face.
        down = _rpy_matrix(sole_rpy) @ np.array([0.0, 0.0, -1.0])
        bottom = centre + 0.5 * size[2] * down
        frame = CONTACT_FRAMES[side]
        ET.SubElement(root, "link", name=frame)
        joint = ET.SubElement(root, "joint", name=f"{frame}_fixed_joint", type="fixed")
        ET.SubElement(
            joint,
            "origin",
            xyz=" ".join(repr(float(v)) for v in bottom),
            rpy=sole_origin.get("rpy"),
        )
        ET.SubElement(joint, "parent", link=foot)
        ET.SubElement(joint, "child", link=frame)
        # Box axes align with the foot frame; the sole frame is the foot frame rolled by pi, so its
        # x (length) and y (width) axes are the box's first two sizes.
        contacts[side] = FootContact(frame, float(size[0]), float(size[1]))
    return ET.tostring(root, encoding="unicode"), contacts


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
    timestep: float = 1e-3,
    friction: float = 1.0,
    markers: dict[str, np.ndarray] | None = None,
) -> mujoco.MjModel:
    """Compile the MuJoCo scene: floating-base iCub, flat floor, one torque motor per joint.

    Args:
        urdf: cleaned URDF string (see :func:`clean_urdf`).
        timestep: physics step [s].
        friction: sliding friction coefficient of the feet on the floor.
        markers: optional goal markers (name -> world position (3,)), drawn as spheres.

    Returns:
        The compiled model. Each frame of ``_SITE_FRAMES`` is a site of the same name.
    """
    spec = mujoco.MjSpec.from_string(urdf)
    # Keep every link as a body while sites are attached, then fuse the massless fixed links away.
    spec.compiler.fusestatic = False
    spec.compiler.discardvisual = False
    for frame in _SITE_FRAMES:
        spec.body(frame).add_site(name=frame, size=[0.005, 0, 0], rgba=[0, 0, 1, 0.5])
    base = spec.body("root_link")
    base.add_freejoint(name="floating_base")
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

    def to_pinocchio(self, qpos: np.ndarray, qvel: np.ndarray, q: np.ndarray, v: np.ndarray):
        """Write the pinocchio configuration ``q`` (nq,) and velocity ``v`` (nv,) in place."""
        q[0:3] = qpos[0:3]
        w, x, y, z = qpos[3:7]
        q[3], q[4], q[5], q[6] = x, y, z, w
        q[7:] = qpos[self.mj_qpos]
        # Rotate the world-frame linear velocity into the base frame: R^T v.
        rot = _quat_to_matrix(w, x, y, z)
        v[0:3] = rot.T @ qvel[0:3]
        v[3:6] = qvel[3:6]
        v[6:] = qvel[self.mj_qvel]

    def to_mujoco(self, q: np.ndarray, v: np.ndarray, qpos: np.ndarray, qvel: np.ndarray):
        """Inverse of :meth:`to_pinocchio`, writing MuJoCo ``qpos`` / ``qvel`` in place."""
        qpos[0:3] = q[0:3]
        x, y, z, w = q[3:7]
        qpos[3:7] = (w, x, y, z)
        qpos[self.mj_qpos] = q[7:]
        qvel[0:3] = _quat_to_matrix(w, x, y, z) @ v[0:3]
        qvel[3:6] = v[3:6]
        qvel[self.mj_qvel] = v[6:]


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
    """Everything built once per process for one robot model."""

    name: str
    urdf: str
    contacts: dict[str, FootContact]
    joint_names: tuple[str, ...]  # pinocchio order
    effort_limits: np.ndarray  # (n_joints,) [N m], pinocchio order
    q0: np.ndarray  # (nq,) initial pinocchio configuration (standing pose)


def assets(name: str = DEFAULT_MODEL) -> RobotAssets:
    """Load (once per process) the cleaned URDF of an ``icub-models`` robot and its standing pose.

    Args:
        name: robot name from ``icub_models.get_robot_names()``.

    Raises:
        ValueError: unknown robot name (the message lists the valid ones).
    """
    return _assets(name)


@functools.lru_cache(maxsize=4)
def _assets(name: str) -> RobotAssets:
    import icub_models

    valid = sorted(icub_models.get_robot_names())
    if name not in valid:
        raise ValueError(f"unknown robot {name!r}; expected one of {valid}")
    path = str(icub_models.get_model_file(name))
    if not os.path.exists(path):
        raise ValueError(f"robot {name!r}: URDF not found at {path}")
    urdf, contacts = clean_urdf(path)
    robot = build_placo_robot(urdf)
    joint_names = tuple(robot.joint_names())
    model = robot.model
    efforts = np.array(model.effortLimit[6:], dtype=float)
    q0 = _standing_configuration(robot, contacts, joint_names)
    return RobotAssets(name, urdf, contacts, joint_names, efforts, q0)


def _placed_pose(robot, contacts, joint_names, lean: float) -> np.ndarray:
    """The standing pose leaned by ``lean`` [rad], base yawed by pi, soles' midpoint at origin."""
    q = np.array(robot.state.q, dtype=float)
    q[:] = 0.0
    q[5] = 1.0  # quaternion (x, y, z, w) = (0, 0, 1, 0): yaw pi
    for name, value in STANDING_POSE.items():
        q[7 + joint_names.index(name)] = value
    for name in LEAN_JOINTS:
        q[7 + joint_names.index(name)] += lean
    robot.state.q = q
    robot.update_kinematics()
    feet = np.array([robot.get_T_world_frame(c.frame)[:3, 3] for c in contacts.values()])
    q[0:3] -= feet.mean(axis=0)
    robot.state.q = q
    robot.update_kinematics()
    return q


def _standing_configuration(robot, contacts, joint_names) -> np.ndarray:
    """Standing pose, leaned over the ankles until the CoM x-y is over the middle of the feet.

    A CoM that starts off the standing task's target makes the first second of every episode a
    CoM shift, which the free torso takes part in; leaning the pose (a secant search on the CoM's
    forward offset, linear in the lean to a few micrometres) removes that transient.
    """
    lean, q = 0.0, _placed_pose(robot, contacts, joint_names, 0.0)
    offset = robot.com_world()[0]
    step = 0.01
    for _ in range(8):
        if abs(offset) < 1e-5:
            break
        _placed_pose(robot, contacts, joint_names, lean + step)
        slope = (robot.com_world()[0] - offset) / step
        lean -= offset / slope
        q = _placed_pose(robot, contacts, joint_names, lean)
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
