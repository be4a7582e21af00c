"""The MuJoCo scene of a robot: its cleaned URDF compiled through ``MjSpec``, with a floor, a
light, a free joint at its base, torque actuators and a site per named frame."""

from __future__ import annotations

import mujoco
import numpy as np

from mtof_gym.errors import RobotError
from mtof_gym.validation import close_matches

__all__ = ["build_mujoco_model"]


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
