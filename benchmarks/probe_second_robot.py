"""Probe: can a second humanoid (Unitree G1, 29 dof, from ``example-robot-data``) stand and reach
under the shipped controller design?

Research script, not the integration. It builds the G1 from its own URDF with robot-specific data
written here (the would-be "robot file", :data:`G1`), drives the package's public classes
(``build_placo_robot``, ``build_mujoco_model``, ``state_map``, ``RobotAssets``,
``WholeBodyController`` through ``Simulator``, ``ControllerConfig``, ``minimum_jerk``) with it, and
measures:

1. model agreement: total mass and CoM (pinocchio vs MuJoCo), frame poses and velocities under
   the state conversion both ways, the round trip, mass matrices;
2. the standing pose: feet flat on the floor, only the soles touching it, CoM over the feet;
3. 10 s standing (no hand task): fall, waist height error, foot slip, joint drift, QP failures;
4. a single palm reach (minimum-jerk reference) to a goal ``--reach`` metres in front of the
   palm's start: final palm error, fall, slip, torso-like (waist) joint margins.

The package hard-codes iCub names in a few module constants and string literals. Rather than
change the package, the probe (a) names the G1's base link ``root_link`` in the cleaned URDF and
(b) swaps the module constants for the G1's inside :func:`robot_constants` (restored afterwards).
Every such place is listed in :data:`ICUB_SPECIFIC` and in the JSON output.

Run: ``python benchmarks/probe_second_robot.py --json benchmarks/results/probe_second_robot.json``
(about 22 s on one core: 10 s standing, 10 s with both palms held, the reach; then the extras,
``--no-extras`` to skip them: standing with the soles exactly on the floor, three more reaches, an
impossible reach, and 10 s standing for each of ``CONTROLLER_VARIANTS``). Deterministic: the
random states of the agreement checks come from ``--seed``; the episodes have no randomness (two
runs give the same JSON but for the wall times). Needs ``pip install example-robot-data``.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.metadata
import json
import os
import sys
import time
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

import mtof_gym.robot as robot_mod
import mtof_gym.simulation as sim_mod
from mtof_gym.controller import CONTROLLER_VARIANTS, ControllerConfig
from mtof_gym.dmp import minimum_jerk
from mtof_gym.robot import (
    FootContact,
    RobotAssets,
    build_mujoco_model,
    build_placo_robot,
    initial_state,
    state_map,
)
from mtof_gym.simulation import SimulationConfig, Simulator

G = 9.81

#: The robot data the package would need from a "robot file" (TOML in the integration). Every
#: value is either read from the URDF or chosen and justified here (see the probe's report).
G1: dict = {
    "name": "g1_29dof_rev_1_0",
    # Path inside example-robot-data's share folder (``package://`` resolves to ``share/``).
    "urdf": "example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf",
    # Floating-base link; the package expects it to be called "root_link" (renamed on cleaning).
    "base_link": "pelvis",
    # Palm frames of the hand tasks: the rubber hands' link frames (at the wrist yaw link's
    # tip, 4.15 cm past the wrist; no frame at the palm's centre exists in the URDF).
    "hand_frames": {"left": "left_rubber_hand", "right": "right_rubber_hand"},
    # Foot links: each carries four r = 5 mm collision spheres at x in {-0.05, 0.12},
    # y = +-0.025 (heel) / +-0.03 (toe), z = -0.03 (the sole corners). They are replaced by one
    # box whose bottom face is the sole: x -0.05 to 0.12 (length 0.17), y +-0.025 (width 0.05,
    # the heel width, so the rectangle lies inside the four corners), bottom at z = -0.035.
    "foot_links": {"left": "left_ankle_roll_link", "right": "right_ankle_roll_link"},
    "sole": {"x": (-0.05, 0.12), "half_width": 0.025, "bottom": -0.035, "thickness": 0.01},
    "contact_frames": {"left": "l_foot_contact", "right": "r_foot_contact"},
    # Extra MuJoCo sites (the package's "chest" frame).
    "chest": "torso_link",
    # Torso-like joints (recording + limit avoidance): pitch, roll, yaw order as in the package.
    "torso_joints": ("waist_pitch_joint", "waist_roll_joint", "waist_yaw_joint"),
    # The URDF's effort limits are Unitree's motor ratings (hip 88/139, knee 139, ankle 35,
    # waist 88/35, arms 25, wrist pitch/yaw 5 N m), not placeholders: kept as they are.
    "effort_limits": {},
    # The G1's pelvis x axis already points forward: no yaw (the iCub needs pi).
    "base_yaw": 0.0,
    # Standing pose: knees bent (hip + knee + ankle pitch = 0 keeps the soles parallel to the
    # pelvis, all three axes are the pelvis y axis at zero roll/yaw). At the zero pose the
    # G1's forearms already point forward (elbow 0 = 90 degrees), palms at waist height.
    "standing_pose": {
        "left_hip_pitch_joint": -0.3,
        "left_knee_joint": 0.6,
        "left_ankle_pitch_joint": -0.3,
        "right_hip_pitch_joint": -0.3,
        "right_knee_joint": 0.6,
        "right_ankle_pitch_joint": -0.3,
    },
    # Lean over the ankles: hip pitch +d and ankle pitch -d rotate each leg rigidly about its
    # ankle (feet and pelvis stay level). Signed, unlike the iCub's LEAN_JOINTS (same sign).
    # Start the soles this far into the floor [m]. Placed exactly on it (the G1's box bottoms land
    # at z = 1e-16), MuJoCo finds no contact at the first tick: the QP's static torques, computed
    # with the foot wrenches, then act on a robot in free fall for one tick, and the landing
    # swings the waist pitch by 0.1 rad in the settle. 20 um (the iCub's geometry starts 13 um
    # deep by round-off) gives contact from the first tick; the soles then sink 0.73 mm.
    "initial_sink": 2e-5,
    "lean_joints": {
        "left_hip_pitch_joint": 1.0,
        "right_hip_pitch_joint": 1.0,
        "left_ankle_pitch_joint": -1.0,
        "right_ankle_pitch_joint": -1.0,
    },
}

#: Every iCub-specific place in the package and what a second robot needs there.
ICUB_SPECIFIC: list[dict[str, str]] = [
    {
        "where": "robot.py DEFAULT_MODEL, assets()/_assets()",
        "what": "robots are icub_models names only; the URDF path comes from "
        "icub_models.get_model_file",
        "change": "look a robot file up by name (urdf path relative to a package share folder)",
        "probe": "builds RobotAssets itself (g1_assets)",
    },
    {
        "where": "robot.py clean_urdf, _FOOT_LINKS",
        "what": "keeps only <box> collisions of links l_foot/r_foot and places the contact frame "
        "with the sole frames' (l_sole/r_sole) rpy; resolves package://iCub/",
        "change": "robot file: foot links + sole rectangle (or 'use the URDF box'); generic "
        "package:// resolution; remove all other collisions",
        "probe": "clean_g1_urdf replaces the G1's 4 corner spheres per foot by a box",
    },
    {
        "where": "robot.py EFFORT_LIMITS, _effort_limit",
        "what": "iCub substrings torso_/neck_/shoulder_/elbow/wrist_ (replace the 5e4 "
        "placeholders)",
        "change": "robot file: effort_limits table (empty for the G1, whose URDF limits are real)",
        "probe": "not applied (G1 URDF limits kept)",
    },
    {
        "where": "robot.py HAND_FRAMES (also imported by controller.py, simulation.py, "
        "analysis.py)",
        "what": "l_hand / r_hand",
        "change": "robot file: hand_frames; pass through RobotAssets instead of a module constant",
        "probe": "dict updated in place (robot_constants)",
    },
    {
        "where": "robot.py CONTACT_FRAMES (also controller.py, simulation.py, analysis.py, "
        "reach.py)",
        "what": "l_foot_contact / r_foot_contact names, created by clean_urdf",
        "change": "already in RobotAssets.contacts[side].frame: use that everywhere",
        "probe": "G1 uses the same names, so nothing to patch",
    },
    {
        "where": "robot.py STANDING_POSE, LEAN_JOINTS, _placed_pose, _standing_configuration",
        "what": "iCub joint names; lean adds the same value to all 4 joints (iCub's hip and "
        "ankle pitch have the same sign); _placed_pose hard-codes base yaw pi (q[5] = 1)",
        "change": "robot file: standing_pose, lean_joints with signs {joint: coefficient}, "
        "base_yaw; _placed_pose takes them as arguments",
        "probe": "placed_pose/standing_configuration re-implemented with the G1 data",
    },
    {
        "where": "robot.py _SITE_FRAMES",
        "what": "root_link, chest, l_hand, r_hand, l_foot_contact, r_foot_contact",
        "change": "derive from the robot file (base, chest, hands, contacts)",
        "probe": "module tuple rebound (robot_constants)",
    },
    {
        "where": "robot.py build_mujoco_model: spec.body('root_link'); controller.py waist and "
        "pelvis tasks, reset(); simulation.py site 'root_link'; analysis.static_ik; tests",
        "what": "the floating-base link name as a string literal",
        "change": "robot file: base_link; RobotAssets.base_frame used by all four modules",
        "probe": "G1 'pelvis' renamed 'root_link' in the cleaned URDF",
    },
    {
        "where": "simulation.py _TORSO; analysis.py TORSO; Recording.torso/torso_range; "
        "episode.py peak_torso_* / torso_margins; to_dataframe columns",
        "what": "torso_pitch, torso_roll, torso_yaw",
        "change": "robot file: torso_joints (pitch, roll, yaw order); column names stay generic",
        "probe": "simulation._TORSO rebound (robot_constants)",
    },
    {
        "where": "controller.py ControllerConfig.limit_joints default",
        "what": "torso_pitch, torso_roll, torso_yaw",
        "change": "default from the robot file's torso_joints",
        "probe": "passed explicitly: ControllerConfig(limit_joints=G1 torso_joints)",
    },
    {
        "where": "simulation.py SimulationConfig.fall_height 0.45",
        "what": "absolute waist height tuned for the iCub (waist at 0.611 m)",
        "change": "a fraction of the standing waist height, or per robot",
        "probe": "kept 0.45 m (G1 waist ~0.73 m: a fall still trips it)",
    },
    {
        "where": "scenario.py robot default 'iCubGazeboV2_5', FRAMES {'l_hand','r_hand'}",
        "what": "task frames map to sides by iCub frame names",
        "change": "frames from the robot file's hand_frames",
        "probe": "not exercised (Simulator driven directly)",
    },
    {
        "where": "reach.py PALM_REACH",
        "what": "table keyed by iCub model; robots without an entry are not checked",
        "change": "add an entry per robot (measure_palm_reach already generic except "
        "CONTACT_FRAMES)",
        "probe": "not exercised",
    },
    {
        "where": "render.py",
        "what": "icub_models.get_model_file + clean_urdf(keep_visual=True)",
        "change": "robot file urdf + generic package:// resolution",
        "probe": "not exercised",
    },
    {
        "where": "docs/model.md, docs/controller.md, tests (33.06 kg, 32 joints, 0.611 m waist, "
        "palm positions, torque table)",
        "what": "iCub numbers",
        "change": "parametrise the physics tests over robots",
        "probe": "numbers reported in the JSON",
    },
]


def share_folder() -> str:
    """example-robot-data's ``share`` folder (what ``package://`` resolves to)."""
    dist = importlib.metadata.distribution("example-robot-data")
    return str(dist.locate_file("cmeel.prefix/share"))


def _xyz(v) -> str:
    return " ".join(repr(float(x)) for x in v)


def clean_g1_urdf(path: str, data: dict) -> tuple[str, dict[str, FootContact]]:
    """The G1 URDF without visuals and collisions, one box per sole and a contact frame under it.

    The base link is renamed ``root_link`` (a name the package hard-codes). Effort limits are
    replaced only for joints matching ``data['effort_limits']`` (none for the G1).
    """
    root = ET.parse(path).getroot()
    for tag in ("gazebo", "sensor", "transmission", "mujoco"):
        for element in root.findall(tag):
            root.remove(element)
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    base = data["base_link"]
    for link in root.findall("link"):
        if link.get("name") == base:
            link.set("name", "root_link")
    for joint in root.findall("joint"):
        for tag in ("parent", "child"):
            element = joint.find(tag)
            if element is not None and element.get("link") == base:
                element.set("link", "root_link")
        limit = joint.find("limit")
        if joint.get("type") in ("revolute", "prismatic") and limit is not None:
            for key, value in data["effort_limits"].items():
                if key in joint.get("name"):
                    limit.set("effort", repr(float(value)))
    links = {link.get("name"): link for link in root.findall("link")}
    sole = data["sole"]
    x0, x1 = sole["x"]
    length, width, thick = x1 - x0, 2.0 * sole["half_width"], sole["thickness"]
    centre = np.array([(x0 + x1) / 2.0, 0.0, sole["bottom"] + thick / 2.0])
    contacts = {}
    for side, foot in data["foot_links"].items():
        collision = ET.SubElement(links[foot], "collision")
        ET.SubElement(collision, "origin", xyz=_xyz(centre), rpy="0 0 0")
        ET.SubElement(
            ET.SubElement(collision, "geometry"), "box", size=_xyz([length, width, thick])
        )
        frame = data["contact_frames"][side]
        ET.SubElement(root, "link", name=frame)
        joint = ET.SubElement(root, "joint", name=f"{frame}_fixed_joint", type="fixed")
        ET.SubElement(joint, "origin", xyz=_xyz([centre[0], 0.0, sole["bottom"]]), rpy="0 0 0")
        ET.SubElement(joint, "parent", link=foot)
        ET.SubElement(joint, "child", link=frame)
        contacts[side] = FootContact(frame, float(length), float(width))
    return ET.tostring(root, encoding="unicode"), contacts


@contextlib.contextmanager
def robot_constants(data: dict):
    """Swap the package's iCub module constants for the robot's, restoring them afterwards."""
    saved_hands = dict(robot_mod.HAND_FRAMES)
    saved_contacts = dict(robot_mod.CONTACT_FRAMES)
    saved_sites, saved_torso = robot_mod._SITE_FRAMES, sim_mod._TORSO
    robot_mod.HAND_FRAMES.clear()
    robot_mod.HAND_FRAMES.update(data["hand_frames"])  # same dict object as controller's import
    robot_mod.CONTACT_FRAMES.clear()
    robot_mod.CONTACT_FRAMES.update(data["contact_frames"])
    robot_mod._SITE_FRAMES = (
        "root_link",
        data["chest"],
        *data["hand_frames"].values(),
        *data["contact_frames"].values(),
    )
    sim_mod._TORSO = tuple(data["torso_joints"])
    try:
        yield
    finally:
        robot_mod.HAND_FRAMES.clear()
        robot_mod.HAND_FRAMES.update(saved_hands)
        robot_mod.CONTACT_FRAMES.clear()
        robot_mod.CONTACT_FRAMES.update(saved_contacts)
        robot_mod._SITE_FRAMES, sim_mod._TORSO = saved_sites, saved_torso


def placed_pose(robot, data, contacts, joint_names, lean: float) -> np.ndarray:
    """Standing pose leaned by ``lean`` along the signed lean joints, base yawed, feet centred."""
    q = np.zeros(robot.model.nq)
    yaw = data["base_yaw"]
    q[3:7] = (0.0, 0.0, np.sin(yaw / 2.0), np.cos(yaw / 2.0))
    for name, value in data["standing_pose"].items():
        q[7 + joint_names.index(name)] = value
    for name, sign in data["lean_joints"].items():
        q[7 + joint_names.index(name)] += sign * lean
    robot.state.q = q
    robot.update_kinematics()
    feet = np.array([robot.get_T_world_frame(c.frame)[:3, 3] for c in contacts.values()])
    q[0:3] -= feet.mean(axis=0)
    robot.state.q = q
    robot.update_kinematics()
    return q


def standing_configuration(robot, data, contacts, joint_names) -> tuple[np.ndarray, float]:
    """The pose leaned until the CoM x is over the feet's midpoint (secant, as the package)."""
    lean, q = 0.0, placed_pose(robot, data, contacts, joint_names, 0.0)
    offset, step = robot.com_world()[0], 0.01
    for _ in range(8):
        if abs(offset) < 1e-5:
            break
        placed_pose(robot, data, contacts, joint_names, lean + step)
        slope = (robot.com_world()[0] - offset) / step
        lean -= offset / slope
        q = placed_pose(robot, data, contacts, joint_names, lean)
        offset = robot.com_world()[0]
    return q.copy(), float(lean)


def g1_assets(data: dict) -> tuple[RobotAssets, dict]:
    path = os.path.join(share_folder(), data["urdf"])
    t0 = time.perf_counter()
    urdf, contacts = clean_g1_urdf(path, data)
    robot = build_placo_robot(urdf)
    joint_names = tuple(robot.joint_names())
    efforts = np.array(robot.model.effortLimit[6:], dtype=float)
    q0, lean = standing_configuration(robot, data, contacts, joint_names)
    q0[2] -= data["initial_sink"]
    info = {
        "urdf": path,
        "load_time_s": time.perf_counter() - t0,
        "n_joints": len(joint_names),
        "lean_rad": lean,
        "contact_patch_m": {s: [c.length, c.width] for s, c in contacts.items()},
        "effort_limits": {n: float(e) for n, e in zip(joint_names, efforts, strict=True)},
    }
    return RobotAssets(data["name"], urdf, contacts, joint_names, efforts, q0), info


# ---------------------------------------------------------------------- model agreement
def agreement(assets: RobotAssets, data: dict, rng: np.random.Generator, n: int = 8) -> dict:
    """Largest pinocchio-MuJoCo disagreements over ``n`` random states (both directions)."""
    robot = build_placo_robot(assets.urdf)
    model = build_mujoco_model(assets.urdf)
    d = mujoco.MjData(model)
    smap = state_map(model, assets.joint_names)
    pin = robot.model
    out = {"mass_pinocchio": float(robot.total_mass())}
    out["mass_mujoco"] = float(model.body_subtreemass[model.body("root_link").id])
    out["mass_mujoco_sum_bodies"] = float(np.sum(model.body_mass))
    out["body1_is_root"] = model.body(1).name == "root_link"
    out["free_joint_on_root"] = bool(
        model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
        and model.body(model.jnt_bodyid[0]).name == "root_link"
    )
    err = dict.fromkeys(
        ("com", "frame_pos", "frame_rot", "frame_lin_vel", "frame_ang_vel", "mass_matrix_rel"), 0.0
    )
    round_trip = 0.0
    vel = np.zeros(6)
    for k in range(n):
        q = np.zeros(pin.nq)
        q[0:3] = rng.uniform(-1.0, 1.0, 3)
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        q[7:] = rng.uniform(pin.lowerPositionLimit[7:], pin.upperPositionLimit[7:])
        v = rng.normal(0.0, 1.0, pin.nv)
        mujoco.mj_resetData(model, d)
        smap.to_mujoco(q, v, d.qpos, d.qvel)
        if k % 2:  # odd states: the simulator's direction, MuJoCo -> pinocchio
            q, v = np.zeros(pin.nq), np.zeros(pin.nv)
            smap.to_pinocchio(d.qpos, d.qvel, q, v)
        mujoco.mj_forward(model, d)
        robot.state.q, robot.state.qd = q, v
        robot.update_kinematics()
        err["com"] = max(err["com"], float(np.abs(d.subtree_com[1] - robot.com_world()).max()))
        for frame in robot_mod._SITE_FRAMES:
            sid = model.site(frame).id
            pose = robot.get_T_world_frame(frame)
            err["frame_pos"] = max(
                err["frame_pos"], float(np.abs(d.site_xpos[sid] - pose[:3, 3]).max())
            )
            rot = d.site_xmat[sid].reshape(3, 3)
            err["frame_rot"] = max(err["frame_rot"], float(np.abs(rot - pose[:3, :3]).max()))
            mujoco.mj_objectVelocity(model, d, mujoco.mjtObj.mjOBJ_SITE, sid, vel, 0)
            twist = robot.frame_jacobian(frame, "local_world_aligned") @ v
            err["frame_lin_vel"] = max(
                err["frame_lin_vel"], float(np.abs(vel[3:] - twist[:3]).max())
            )
            err["frame_ang_vel"] = max(
                err["frame_ang_vel"], float(np.abs(vel[:3] - twist[3:]).max())
            )
        m_pin = robot.mass_matrix()
        m_mj = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, d, m_mj)
        # v_pin = P qvel (base linear velocity in base vs world axes): M_mj = P^T M_pin P.
        p = np.zeros((model.nv, model.nv))
        p[0:3, 0:3] = d.xmat[model.body("root_link").id].reshape(3, 3).T
        p[3:6, 3:6] = np.eye(3)
        p[6 + np.arange(len(smap.mj_qvel)), smap.mj_qvel] = 1.0
        err["mass_matrix_rel"] = max(
            err["mass_matrix_rel"],
            float(np.abs(p.T @ m_pin @ p - m_mj).max() / np.abs(m_pin).max()),
        )
        qpos, qvel = np.zeros(model.nq), np.zeros(model.nv)
        smap.to_mujoco(q, v, qpos, qvel)
        q2, v2 = np.zeros(pin.nq), np.zeros(pin.nv)
        smap.to_pinocchio(qpos, qvel, q2, v2)
        round_trip = max(round_trip, float(np.abs(q2 - q).max()), float(np.abs(v2 - v).max()))
    out["max_abs_error"] = err
    out["round_trip_error"] = round_trip
    out["joint_orders_differ"] = list(smap.mj_qpos) != sorted(smap.mj_qpos)
    ids = np.array([model.joint(nm).id for nm in assets.joint_names])
    out["joint_limits_agree"] = bool(
        np.allclose(model.jnt_range[ids, 0], pin.lowerPositionLimit[7:])
        and np.allclose(model.jnt_range[ids, 1], pin.upperPositionLimit[7:])
    )
    out["effort_limits_agree"] = bool(
        np.allclose(model.actuator_ctrlrange[smap.mj_ctrl, 1], assets.effort_limits)
    )

    # Standing pose in MuJoCo.
    initial_state(model, d, smap, assets.q0)
    floor = model.geom("floor").id
    feet = {model.site_bodyid[model.site(f).id] for f in data["contact_frames"].values()}
    others = [
        int(model.geom_bodyid[c.geom2 if c.geom1 == floor else c.geom1])
        for c in (d.contact[i] for i in range(d.ncon))
    ]

    def site(name):
        return d.site_xpos[model.site(name).id]

    contact_z = [float(site(f)[2]) for f in data["contact_frames"].values()]
    out["standing_pose"] = {
        "n_floor_contacts": int(d.ncon),
        "only_feet_touch": bool(others) and all(b in feet for b in others),
        "min_contact_dist": (
            float(min(d.contact[i].dist for i in range(d.ncon))) if d.ncon else None
        ),
        "contact_frame_z": contact_z,
        "soles_level": bool(
            all(
                abs(d.site_xmat[model.site(f).id][8] - 1.0) < 1e-6
                for f in data["contact_frames"].values()
            )
        ),
        "waist_height": float(site("root_link")[2]),
        "waist_x_axis": d.site_xmat[model.site("root_link").id].reshape(3, 3)[:, 0].tolist(),
        "com": d.subtree_com[1].tolist(),
        "palms": {s: site(f).tolist() for s, f in data["hand_frames"].items()},
        "feet": {s: site(f).tolist() for s, f in data["contact_frames"].items()},
        "joints": {
            n: float(assets.q0[7 + i])
            for i, n in enumerate(assets.joint_names)
            if assets.q0[7 + i] != 0.0
        },
    }
    return out


# ---------------------------------------------------------------------- episodes
def episode_metrics(sim: Simulator, rec) -> dict:
    slip = np.linalg.norm(rec.feet[:, :, :2] - rec.feet[:, :1, :2], axis=2).max()
    joints = rec.qpos[:, rec.joint_qpos]
    drift = np.abs(joints - joints[:1]).max(axis=0)
    hinge_names = [
        sim.model.joint(j).name
        for j in np.flatnonzero(sim.model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE)
    ]
    worst = int(np.argmax(drift))
    lo, hi = rec.torso_range[:, 0], rec.torso_range[:, 1]
    torso_margin = np.minimum(rec.torso - lo, hi - rec.torso).min(axis=1)
    ratio = np.abs(rec.tau).max(axis=0) / rec.torque_limit  # MuJoCo actuator order
    busiest = int(np.argmax(ratio))
    last = rec.t > rec.t[-1] - 1.0
    force = rec.contact_force[last].mean(axis=0)
    mass = float(sim.model.body_subtreemass[1])
    return {
        "n_ticks": int(rec.n_ticks),
        "n_planned": int(rec.n_planned),
        "termination_reason": rec.termination_reason,
        "fell": bool(rec.fell),
        "qp_failures": int(rec.qp_failures),
        "qp_failure_detail": list(rec.qp_failure_detail),
        "joint_limit_relaxations": int(rec.joint_limit_relaxations),
        "waist_height_error_max": float(np.abs(rec.waist[:, 2] - rec.waist[0, 2]).max()),
        "foot_slip_max": float(slip),
        "foot_z_max": float(np.abs(rec.feet[:, :, 2]).max()),
        "com_xy_max": float(np.abs(rec.com[:, :2]).max()),
        "max_joint_drift": float(drift[worst]),
        "max_joint_drift_joint": hinge_names[worst],
        "torso_drift_max": float(np.abs(rec.torso - rec.torso[:1]).max()),
        "torso_min_margin_to_stop": float(torso_margin.min()),
        "torso_end": rec.torso[-1].tolist(),
        "max_torque_over_limit": float(ratio[busiest]),
        "max_torque_over_limit_joint": sim.model.actuator(busiest).name,
        "foot_force_last_second": force.tolist(),
        "weight_share_of_mg": float(force.sum() / (mass * G)),
        "wall_time_s": float(rec.wall_time),
    }


def standing_run(assets, data, duration: float, options: dict | None = None) -> dict:
    """Standing alone for ``duration`` [s] in all (settle included), no hand task."""
    cfg = ControllerConfig(**{"limit_joints": tuple(data["torso_joints"]), **(options or {})})
    sim = Simulator(assets, (), cfg, SimulationConfig())
    n = sim.n_ticks(duration - sim.config.settle)
    rec = sim.rollout(np.zeros((0, n, 3, 3)))
    return episode_metrics(sim, rec)


def held_run(assets, data, duration: float) -> dict:
    """Both palm tasks holding the palms where they start, no settle (as tests/test_controller)."""
    cfg = ControllerConfig(limit_joints=tuple(data["torso_joints"]))
    sim = Simulator(assets, ("left", "right"), cfg, SimulationConfig(settle=0.0))
    n = sim.n_ticks(duration)
    refs = np.zeros((2, n, 3, 3))
    refs[:, :, 0, :] = sim.hand_start[:, None, :]
    rec = sim.rollout(refs)
    out = episode_metrics(sim, rec)
    out["palm_drift_end"] = float(
        np.linalg.norm(rec.position[:, -1] - rec.position[:, 0], axis=1).max()
    )
    return out


def impossible_reach(assets, data) -> dict:
    """A left-palm reference 1.3 m ahead in 0.5 s (as tests/test_simulation's far reach): must end
    early and explained, with finite records."""
    cfg = ControllerConfig(limit_joints=tuple(data["torso_joints"]))
    sim = Simulator(assets, ("left",), cfg, SimulationConfig(settle=0.2))
    start = sim.hand_start[0].copy()
    goal = start + np.array([1.3, 0.0, 0.0])
    t = sim.tick_times(1.0)
    refs = np.zeros((1, len(t), 3, 3))
    refs[0, :, 0], refs[0, :, 1], refs[0, :, 2] = minimum_jerk(start, goal, 0.5, t)
    rec = sim.rollout(refs)
    return {
        "termination_reason": rec.termination_reason,
        "qp_failure_detail": list(rec.qp_failure_detail),
        "ended_at_motion_time": float(rec.t[-1]) if rec.n_ticks else None,
        "n_ticks": int(rec.n_ticks),
        "n_planned": int(rec.n_planned),
        "records_finite": bool(np.isfinite(rec.qpos).all() and np.isfinite(rec.position).all()),
    }


def reach_run(assets, data, side: str, offset: np.ndarray, duration: float, hold: float) -> dict:
    cfg = ControllerConfig(limit_joints=tuple(data["torso_joints"]))
    sim = Simulator(assets, (side,), cfg, SimulationConfig())
    start = sim.hand_start[0].copy()
    goal = start + offset
    t = sim.tick_times(duration + hold)
    refs = np.zeros((1, len(t), 3, 3))
    refs[0, :, 0], refs[0, :, 1], refs[0, :, 2] = minimum_jerk(start, goal, duration, t)
    rec = sim.rollout(refs)
    out = episode_metrics(sim, rec)
    err = np.linalg.norm(rec.position[0] - goal, axis=1)
    at_end = rec.t >= duration - 1e-9
    track = np.linalg.norm(rec.position[0] - rec.reference[0], axis=1)
    out.update(
        {
            "side": side,
            "palm_start": start.tolist(),
            "goal": goal.tolist(),
            "reach_duration_s": duration,
            "hold_s": hold,
            "final_palm_error": float(err[-1]),
            "palm_error_at_duration": float(err[at_end][0]) if at_end.any() else None,
            "max_tracking_error": float(track.max()),
            "final_palm_position": rec.position[0, -1].tolist(),
            "reached_2cm": bool(rec.termination_reason is None and err[-1] < 0.02),
        }
    )
    return out


#: Further single reaches of the extras: (side, offset [m]) from the palm's start.
EXTRA_REACHES = (
    ("right", (0.12, 0.0, 0.0)),
    ("left", (0.15, 0.0, 0.0)),
    ("left", (0.10, 0.0, 0.05)),
)


def extras(assets: RobotAssets, data: dict, args) -> dict:
    """Comparison runs: standing with the soles placed exactly on the floor, other reaches."""
    out = {}
    q0 = assets.q0.copy()
    q0[2] += data["initial_sink"]  # back to the soles exactly on the floor
    no_sink = RobotAssets(
        assets.name, assets.urdf, assets.contacts, assets.joint_names, assets.effort_limits, q0
    )
    out["standing_without_sink"] = standing_run(no_sink, data, args.standing)
    out["reaches"] = [
        reach_run(assets, data, side, np.array(offset), args.reach_duration, args.hold)
        for side, offset in EXTRA_REACHES
    ]
    out["impossible_reach"] = impossible_reach(assets, data)
    # The controller variants of docs/controller.md on the G1 (standing alone): does the design
    # rule ("every low-weight term has its optimum at rest") carry over?
    keys = ("termination_reason", "torso_drift_max", "max_joint_drift", "max_joint_drift_joint")
    keys += ("waist_height_error_max", "foot_slip_max", "joint_limit_relaxations", "qp_failures")
    out["variants_standing"] = {}
    for name, options in CONTROLLER_VARIANTS.items():
        run = standing_run(assets, data, args.standing, options)
        out["variants_standing"][name] = {k: run[k] for k in keys}
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", help="write the results to this file")
    parser.add_argument("--seed", type=int, default=0, help="seed of the agreement checks")
    parser.add_argument("--standing", type=float, default=10.0, help="standing episode [s]")
    parser.add_argument(
        "--reach", type=float, nargs=3, default=(0.12, 0.0, 0.0), help="palm goal offset [m]"
    )
    parser.add_argument("--side", default="left", choices=("left", "right"))
    parser.add_argument("--reach-duration", type=float, default=1.0)
    parser.add_argument("--hold", type=float, default=2.0)
    parser.add_argument("--skip-episodes", action="store_true", help="model checks only")
    parser.add_argument(
        "--no-extras",
        action="store_true",
        help="skip the comparison runs (standing without the sink, other reaches)",
    )
    parser.add_argument(
        "--sink", type=float, default=None, help="override the initial sink of the soles [m]"
    )
    args = parser.parse_args(argv)

    rng = np.random.default_rng(args.seed)
    result: dict = {"robot": G1["name"], "seed": args.seed}
    data = dict(G1)
    if args.sink is not None:
        data["initial_sink"] = args.sink
    result["robot_data"] = {k: (list(v) if isinstance(v, tuple) else v) for k, v in data.items()}
    result["icub_specific"] = ICUB_SPECIFIC
    with robot_constants(data):
        assets, info = g1_assets(G1)
        result["assets"] = info
        result["agreement"] = agreement(assets, data, rng)
        if not args.skip_episodes:
            result["standing"] = standing_run(assets, data, args.standing)
            print("standing", json.dumps(result["standing"]), file=sys.stderr)
            result["held_palms"] = held_run(assets, data, args.standing)
            result["reach"] = reach_run(
                assets, data, args.side, np.array(args.reach), args.reach_duration, args.hold
            )
            print("reach", json.dumps(result["reach"]), file=sys.stderr)
            if not args.no_extras:
                result["extras"] = extras(assets, data, args)
    text = json.dumps(result, indent=2)
    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, "w") as f:
            f.write(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
