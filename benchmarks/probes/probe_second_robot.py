"""Probe: does a robot stand and reach under the shipped controller design? (any robot file)

Written to answer whether a second humanoid (the Unitree G1 of ``example-robot-data``) works under
the same controller; since then the G1 is a robot file (``envs/robots/g1.toml``) and this is a
thin script over the package's public API: ``assets(robot)``, ``Simulator``, ``ControllerConfig``,
``minimum_jerk``. For the robot named by ``--robot`` it measures:

1. model agreement: total mass and CoM (pinocchio vs MuJoCo), frame poses and velocities under
   the state conversion both ways, the round trip, mass matrices;
2. the standing pose: feet flat on the floor, only the soles touching it, CoM over the feet;
3. 10 s standing (no hand task): fall, waist height error, foot slip, joint drift, QP failures;
4. a single palm reach (minimum-jerk reference) to a goal ``--reach`` metres in front of the
   palm's start: final palm error, fall, slip, torso-like joint margins.

Its record as first run (``probe_second_robot.json``, since deleted: stale) predated the
integration: the G1's data then lived in this script (its ``robot_data``, now the robot
file) and the package's iCub-specific places were patched (its ``icub_specific`` list: each one
now reads the robot file; docs/model.md, "Robot files"). This script reproduces its numbers:
the base link is no longer renamed, which changes none of them.

Run: ``python benchmarks/probes/probe_second_robot.py --robot g1 --json out.json`` (about 22 s on
one core: 10 s standing, 10 s with both palms held, the reach; then the extras, ``--no-extras`` to
skip them: standing with the soles exactly on the floor, three more reaches, an impossible
reach, and 10 s standing for each of ``CONTROLLER_VARIANTS``). Deterministic: the random states
of the agreement checks come from ``--seed``; the episodes have no randomness (two runs give the
same JSON but for the wall times). The G1 needs ``pip install 'mtof-gym[g1]'``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time

import mujoco
import numpy as np
from variants import CONTROLLER_VARIANTS

from mtof_gym.control.controller import ControllerConfig
from mtof_gym.robots.assets import RobotAssets, assets, build_placo_robot
from mtof_gym.robots.robot_files import robot_files
from mtof_gym.sim.simulator import SimulationConfig, Simulator
from mtof_gym.sim.state_map import initial_state, state_map
from mtof_gym.tasks.minimum_jerk import minimum_jerk

G = 9.81


def load(robot: str) -> tuple[RobotAssets, dict]:
    """The robot's assets and what loading them showed."""
    t0 = time.perf_counter()
    a = assets(robot)
    info = {
        "urdf": str(a.spec.urdf_path()),
        "load_time_s": time.perf_counter() - t0,
        "n_joints": len(a.joint_names),
        "contact_patch_m": {s: [c.length, c.width] for s, c in a.contacts.items()},
        "effort_limits": {n: float(e) for n, e in zip(a.joint_names, a.effort_limits, strict=True)},
    }
    return a, info


# ---------------------------------------------------------------------- model agreement
def agreement(assets: RobotAssets, rng: np.random.Generator, n: int = 8) -> dict:
    """Largest pinocchio-MuJoCo disagreements over ``n`` random states (both directions)."""
    robot = build_placo_robot(assets.urdf)
    model = assets.mujoco_model()
    base = assets.base_frame
    d = mujoco.MjData(model)
    smap = state_map(model, assets.joint_names)
    pin = robot.model
    out = {"mass_pinocchio": float(robot.total_mass())}
    out["mass_mujoco"] = float(model.body_subtreemass[model.body(base).id])
    out["mass_mujoco_sum_bodies"] = float(np.sum(model.body_mass))
    out["body1_is_root"] = model.body(1).name == base
    out["free_joint_on_root"] = bool(
        model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
        and model.body(model.jnt_bodyid[0]).name == base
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
        for frame in assets.site_frames:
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
        p[0:3, 0:3] = d.xmat[model.body(base).id].reshape(3, 3).T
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
    feet = {model.site_bodyid[model.site(f).id] for f in assets.contact_frames.values()}
    others = [
        int(model.geom_bodyid[c.geom2 if c.geom1 == floor else c.geom1])
        for c in (d.contact[i] for i in range(d.ncon))
    ]

    def site(name):
        return d.site_xpos[model.site(name).id]

    contact_z = [float(site(f)[2]) for f in assets.contact_frames.values()]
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
                for f in assets.contact_frames.values()
            )
        ),
        "waist_height": float(site(base)[2]),
        "waist_x_axis": d.site_xmat[model.site(base).id].reshape(3, 3)[:, 0].tolist(),
        "com": d.subtree_com[1].tolist(),
        "palms": {s: site(f).tolist() for s, f in assets.hand_frames.items()},
        "feet": {s: site(f).tolist() for s, f in assets.contact_frames.items()},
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


def standing_run(assets, duration: float, options: dict | None = None) -> dict:
    """Standing alone for ``duration`` [s] in all (settle included), no hand task."""
    cfg = ControllerConfig(**(options or {}))
    sim = Simulator(assets, (), cfg, SimulationConfig())
    n = sim.n_ticks(duration - sim.config.settle)
    rec = sim.rollout(np.zeros((0, n, 3, 3)))
    return episode_metrics(sim, rec)


def held_run(assets, duration: float) -> dict:
    """Both palm tasks holding the palms where they start, no settle (as
    tests/control/test_controller.py)."""
    cfg = ControllerConfig()
    sim = Simulator(assets, ("left_hand", "right_hand"), cfg, SimulationConfig(settle=0.0))
    n = sim.n_ticks(duration)
    refs = np.zeros((2, n, 3, 3))
    refs[:, :, 0, :] = sim.task_start[:, None, :]
    rec = sim.rollout(refs)
    out = episode_metrics(sim, rec)
    out["palm_drift_end"] = float(
        np.linalg.norm(rec.position[:, -1] - rec.position[:, 0], axis=1).max()
    )
    return out


def impossible_reach(assets) -> dict:
    """A left-palm reference 1.3 m ahead in 0.5 s (as tests/sim/test_simulation.py's far reach):
    must end early and explained, with finite records."""
    cfg = ControllerConfig()
    sim = Simulator(assets, ("left_hand",), cfg, SimulationConfig(settle=0.2))
    start = sim.task_start[0].copy()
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


def reach_run(assets, side: str, offset: np.ndarray, duration: float, hold: float) -> dict:
    """One palm to ``offset`` [m] from its start in ``duration`` [s], then ``hold`` [s]."""
    cfg = ControllerConfig()
    sim = Simulator(assets, (f"{side}_hand",), cfg, SimulationConfig())
    start = sim.task_start[0].copy()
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


def extras(assets: RobotAssets, args) -> dict:
    """Comparison runs: standing with the soles placed exactly on the floor, other reaches."""
    out = {}
    q0 = assets.q0.copy()
    q0[2] += assets.spec.initial_sink  # back to the soles exactly on the floor
    no_sink = dataclasses.replace(assets, q0=q0)
    out["standing_without_sink"] = standing_run(no_sink, args.standing)
    out["reaches"] = [
        reach_run(assets, side, np.array(offset), args.reach_duration, args.hold)
        for side, offset in EXTRA_REACHES
    ]
    out["impossible_reach"] = impossible_reach(assets)
    # The controller variants of docs/controller.md on the G1 (standing alone): does the design
    # rule ("every low-weight term has its optimum at rest") carry over?
    keys = ("termination_reason", "torso_drift_max", "max_joint_drift", "max_joint_drift_joint")
    keys += ("waist_height_error_max", "foot_slip_max", "joint_limit_relaxations", "qp_failures")
    out["variants_standing"] = {}
    for name, options in CONTROLLER_VARIANTS.items():
        run = standing_run(assets, args.standing, options)
        out["variants_standing"][name] = {k: run[k] for k in keys}
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robot", default="g1", choices=sorted(robot_files()))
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
    args = parser.parse_args(argv)

    rng = np.random.default_rng(args.seed)
    result: dict = {"robot": args.robot, "seed": args.seed}
    a, info = load(args.robot)
    result["robot_file"] = a.spec.source
    result["assets"] = info
    result["agreement"] = agreement(a, rng)
    if not args.skip_episodes:
        result["standing"] = standing_run(a, args.standing)
        print("standing", json.dumps(result["standing"]), file=sys.stderr)
        result["held_palms"] = held_run(a, args.standing)
        result["reach"] = reach_run(
            a, args.side, np.array(args.reach), args.reach_duration, args.hold
        )
        print("reach", json.dumps(result["reach"]), file=sys.stderr)
        if not args.no_extras:
            result["extras"] = extras(a, args)
    text = json.dumps(result, indent=2)
    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, "w") as f:
            f.write(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
