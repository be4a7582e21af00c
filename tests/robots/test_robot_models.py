"""Tests of mtof_gym.robots.assets: the placo (pinocchio) and MuJoCo models of one cleaned URDF.

Both models must describe the same robot: frame poses and velocities under the state conversion,
total mass, CoM, mass matrix and limits agree to round-off (docs/model.md, "Robot"). Every test
that takes ``each_robot`` runs for every shipped robot (the G1's skip, naming what to install,
without ``example-robot-data``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from mtof_gym.errors import RobotError
from mtof_gym.robots.assets import assets, build_placo_robot
from mtof_gym.robots.robot_files import robot_files
from mtof_gym.robots.spec import DEFAULT_ROBOT
from mtof_gym.sim.state_map import initial_state, state_map

TOL = 1e-9
N_STATES = 8

#: Per robot, the numbers its model and standing pose must show (docs/model.md).
EXPECTED = {
    "iCubGazeboV2_5": {
        "mass": 33.06,
        "n_joints": 32,
        "waist_height": 0.611,
        "palms": {"left": [0.24, 0.16, 0.65], "right": [0.24, -0.16, 0.65]},
        "base_x_axis": [-1.0, 0.0, 0.0],  # root_link's x points backwards: yawed by pi
        "joint_orders_differ": True,
    },
    "g1": {
        "mass": 33.34,
        "n_joints": 29,
        "waist_height": 0.763,
        "palms": {"left": [0.20, 0.15, 0.86], "right": [0.20, -0.15, 0.86]},
        "base_x_axis": [1.0, 0.0, 0.0],
        "joint_orders_differ": False,
    },
}


def test_every_shipped_robot_has_expected_numbers():
    assert set(EXPECTED) == set(robot_files())


@pytest.fixture(scope="module")
def models(each_robot):
    """(placo robot, MuJoCo model, MuJoCo data, state map, assets), built once per robot."""
    robot = build_placo_robot(each_robot.urdf)
    model = each_robot.mujoco_model()
    data = mujoco.MjData(model)
    return robot, model, data, state_map(model, each_robot.joint_names), each_robot


def random_state(robot, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random pinocchio (q, v): base anywhere, any orientation, joints within their limits."""
    model = robot.model
    q = np.zeros(model.nq)
    q[0:3] = rng.uniform(-1.0, 1.0, 3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    q[7:] = rng.uniform(model.lowerPositionLimit[7:], model.upperPositionLimit[7:])
    v = rng.normal(0.0, 1.0, model.nv)
    return q, v


def set_placo(robot, q, v) -> None:
    robot.state.q = q
    robot.state.qd = v
    robot.update_kinematics()


def site_velocity(model, data, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(linear, angular) velocity of a site, both in world orientation."""
    out = np.zeros(6)
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, model.site(name).id, out, 0)
    return out[3:], out[:3]


def velocity_map(model, data, smap, base: str) -> np.ndarray:
    """P with v_pinocchio = P qvel_mujoco at the current MuJoCo state, (nv, nv)."""
    p = np.zeros((model.nv, model.nv))
    p[0:3, 0:3] = data.xmat[model.body(base).id].reshape(3, 3).T
    p[3:6, 3:6] = np.eye(3)
    p[6 + np.arange(len(smap.mj_qvel)), smap.mj_qvel] = 1.0
    return p


def check_frames_agree(robot, model, data, v_pin, frames) -> None:
    """Every site frame (base, chest, head, palms, foot contacts): pose and velocity agree."""
    assert len(frames) >= 6
    for frame in frames:
        sid = model.site(frame).id
        pose = robot.get_T_world_frame(frame)
        np.testing.assert_allclose(data.site_xpos[sid], pose[:3, 3], atol=TOL, err_msg=frame)
        np.testing.assert_allclose(
            data.site_xmat[sid].reshape(3, 3), pose[:3, :3], atol=TOL, err_msg=frame
        )
        linear, angular = site_velocity(model, data, frame)
        twist = robot.frame_jacobian(frame, "local_world_aligned") @ v_pin  # (linear, angular)
        np.testing.assert_allclose(linear, twist[:3], atol=TOL, err_msg=f"{frame} linear")
        np.testing.assert_allclose(angular, twist[3:], atol=TOL, err_msg=f"{frame} angular")


# ---------------------------------------------------------------------- state conversion
def test_pinocchio_state_to_mujoco_gives_same_frames(models):
    robot, model, data, smap, a = models
    rng = np.random.default_rng(0)
    for _ in range(N_STATES):
        q, v = random_state(robot, rng)
        mujoco.mj_resetData(model, data)
        smap.to_mujoco(q, v, data.qpos, data.qvel)
        mujoco.mj_forward(model, data)
        set_placo(robot, q, v)
        check_frames_agree(robot, model, data, v, a.site_frames)


def test_mujoco_state_to_pinocchio_gives_same_frames(models):
    """The direction the simulator uses each tick: measured MuJoCo state -> QP state."""
    robot, model, data, smap, a = models
    rng = np.random.default_rng(1)
    lo, hi = model.jnt_range[smap_joint_ids(model, smap)].T
    for _ in range(N_STATES):
        mujoco.mj_resetData(model, data)
        data.qpos[0:3] = rng.uniform(-1.0, 1.0, 3)
        quat = rng.normal(size=4)
        data.qpos[3:7] = quat / np.linalg.norm(quat)
        data.qpos[smap.mj_qpos] = rng.uniform(lo, hi)
        data.qvel[:] = rng.normal(0.0, 1.0, model.nv)
        mujoco.mj_forward(model, data)
        q, v = np.zeros(robot.model.nq), np.zeros(robot.model.nv)
        smap.to_pinocchio(data.qpos, data.qvel, q, v)
        # The quaternion keeps its sign and only changes order (w, x, y, z) -> (x, y, z, w).
        np.testing.assert_array_equal(q[3:7], data.qpos[[4, 5, 6, 3]])
        set_placo(robot, q, v)
        check_frames_agree(robot, model, data, v, a.site_frames)


def smap_joint_ids(model, smap) -> np.ndarray:
    return np.array([model.joint(n).id for n in smap.joint_names])


def test_to_mujoco_inverts_to_pinocchio(models):
    robot, model, _, smap, _ = models
    rng = np.random.default_rng(2)
    for _ in range(N_STATES):
        q, v = random_state(robot, rng)
        qpos, qvel = np.zeros(model.nq), np.zeros(model.nv)
        smap.to_mujoco(q, v, qpos, qvel)
        q2, v2 = np.full_like(q, np.nan), np.full_like(v, np.nan)
        smap.to_pinocchio(qpos, qvel, q2, v2)
        np.testing.assert_allclose(q2, q, atol=1e-15)
        np.testing.assert_allclose(v2, v, atol=1e-12)
        qpos2, qvel2 = np.full_like(qpos, np.nan), np.full_like(qvel, np.nan)
        smap.to_mujoco(q2, v2, qpos2, qvel2)
        np.testing.assert_allclose(qpos2, qpos, atol=1e-15)
        np.testing.assert_allclose(qvel2, qvel, atol=1e-12)


def test_state_map_is_by_name(models):
    robot, model, _, smap, a = models
    assert smap.joint_names == a.joint_names == tuple(robot.joint_names())
    for i, name in enumerate(smap.joint_names):
        joint = model.joint(name)
        assert smap.mj_qpos[i] == joint.qposadr[0]
        assert smap.mj_qvel[i] == joint.dofadr[0]
        assert model.actuator(smap.mj_ctrl[i]).name == name
        assert model.actuator_trnid[smap.mj_ctrl[i], 0] == joint.id
    # Every actuated joint is mapped once. The iCub's orders really differ, so the map matters
    # (the G1's URDF lists its joints depth-first, as MuJoCo does).
    assert sorted(smap.mj_qpos) == list(range(7, model.nq))
    assert sorted(smap.mj_ctrl) == list(range(model.nu))
    differ = list(smap.mj_qpos) != sorted(smap.mj_qpos)
    assert differ == EXPECTED[a.name]["joint_orders_differ"]


# ---------------------------------------------------------------------- dynamics
@pytest.fixture(scope="module")
def random_states(models):
    robot = models[0]
    rng = np.random.default_rng(3)
    return [random_state(robot, rng) for _ in range(4)]


def test_total_mass_and_com_agree(models, random_states):
    robot, model, data, smap, a = models
    mass_mj = float(model.body_subtreemass[model.body(a.base_frame).id])
    assert mass_mj == pytest.approx(float(np.sum(model.body_mass)), abs=1e-12)
    assert robot.total_mass() == pytest.approx(mass_mj, abs=1e-9)
    assert mass_mj == pytest.approx(EXPECTED[a.name]["mass"], abs=0.01)
    assert model.body(1).name == a.base_frame  # body 1's subtree is the whole robot
    for q, v in random_states:
        smap.to_mujoco(q, v, data.qpos, data.qvel)
        mujoco.mj_forward(model, data)
        set_placo(robot, q, v)
        np.testing.assert_allclose(data.subtree_com[1], robot.com_world(), atol=TOL)


def test_mass_matrices_agree(models, random_states):
    robot, model, data, smap, a = models
    rng = np.random.default_rng(4)
    n = len(smap.joint_names)
    for q, v in random_states:
        smap.to_mujoco(q, v, data.qpos, data.qvel)
        mujoco.mj_forward(model, data)
        set_placo(robot, q, v)
        m_pin = robot.mass_matrix()
        m_mj = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, m_mj)
        scale = np.abs(m_pin).max()
        # Joint-joint block: same coordinates, only permuted.
        block = m_mj[np.ix_(smap.mj_qvel, smap.mj_qvel)]
        np.testing.assert_allclose(block, m_pin[6:, 6:], atol=1e-12 * scale)
        # Full matrix: the free-flyer's linear velocity is in world (MuJoCo) vs base (pinocchio)
        # coordinates, v_pin = P qvel, so M_mj = P^T M_pin P.
        p = velocity_map(model, data, smap, a.base_frame)
        np.testing.assert_allclose(p.T @ m_pin @ p, m_mj, atol=1e-12 * scale)
        # Kinetic energy of random velocities under the conversion.
        for _ in range(3):
            qvel = rng.normal(size=model.nv)
            v_pin = np.zeros(model.nv)
            smap.to_pinocchio(data.qpos, qvel, np.zeros(robot.model.nq), v_pin)
            e_mj = 0.5 * qvel @ m_mj @ qvel
            e_pin = 0.5 * v_pin @ m_pin @ v_pin
            assert e_pin == pytest.approx(e_mj, rel=1e-12)
        assert m_pin.shape == (6 + n, 6 + n)


def test_no_passive_dynamics_in_mujoco(models):
    """Pinocchio (the QP's model) has no joint damping, friction or armature: neither may MuJoCo."""
    _, model, _, _, a = models
    hinges = model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE
    dofs = model.jnt_dofadr[hinges]
    assert np.all(model.dof_damping[dofs] == 0)
    assert np.all(model.dof_frictionloss[dofs] == 0)
    assert np.all(model.dof_armature[dofs] == 0)
    assert model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert model.body(model.jnt_bodyid[0]).name == a.base_frame


# ---------------------------------------------------------------------- limits
def urdf_efforts(a) -> dict[str, float]:
    """The effort limits of the robot's original URDF, by joint."""
    root = ET.parse(a.spec.urdf_path()).getroot()
    return {
        j.get("name"): float(j.find("limit").get("effort"))
        for j in root.findall("joint")
        if j.find("limit") is not None
    }


def test_effort_limits_from_the_robot_file_and_same_in_both_models(models):
    """Each joint takes the robot file's first matching torque limit, else the URDF's own."""
    robot, model, _, smap, a = models
    pin_limits = np.asarray(robot.model.effortLimit)[6:]
    np.testing.assert_array_equal(pin_limits, a.effort_limits)
    original = urdf_efforts(a)
    overridden = set()
    for i, name in enumerate(smap.joint_names):
        lo, hi = model.actuator_ctrlrange[smap.mj_ctrl[i]]
        assert model.actuator_ctrllimited[smap.mj_ctrl[i]]
        assert model.actuator_gainprm[smap.mj_ctrl[i], 0] == 1.0  # ctrl is the torque [N m]
        assert lo == -hi, name
        assert hi == pin_limits[i], name
        expected = next((v for k, v in a.spec.torque_limits if k in name), None)
        if expected is None:
            expected = original[name]
        else:
            overridden.add(expected)
        assert hi == expected, name
        assert 1.0 < hi < 200.0, name  # nothing is left at a placeholder (the iCub's 5e4)
    # Every entry of the table applies to some joint.
    assert overridden == {v for _, v in a.spec.torque_limits}


def test_icub_torque_limits_by_group(robot_assets):
    """docs/model.md, "Torque limits": the iCub's placeholders replaced, the legs' kept."""
    by_group = {"torso": 36.0, "shoulder": 30.0, "elbow": 20.0, "wrist": 5.0, "neck": 10.0}
    original = urdf_efforts(robot_assets)
    for name, limit in zip(robot_assets.joint_names, robot_assets.effort_limits, strict=True):
        group = next((g for g in by_group if g in name), None)
        if group is None:
            assert "_hip_" in name or "_knee" in name or "_ankle_" in name, name
            assert limit == original[name] < 100.0, name
        else:
            assert limit == by_group[group] and original[name] == 5e4, name


def test_joint_limits_same_in_both_models(models):
    robot, model, _, smap, _ = models
    ids = smap_joint_ids(model, smap)
    assert np.all(model.jnt_limited[ids])
    np.testing.assert_allclose(model.jnt_range[ids, 0], robot.model.lowerPositionLimit[7:])
    np.testing.assert_allclose(model.jnt_range[ids, 1], robot.model.upperPositionLimit[7:])


# ---------------------------------------------------------------------- assets
def test_unknown_robot_lists_valid_names():
    with pytest.raises(RobotError, match="unknown robot 'iCubNowhere'") as err:
        assets("iCubNowhere")
    for name in robot_files():
        assert name in str(err.value)
    assert isinstance(err.value, ValueError)


def test_assets_cached_and_urdf_clean(robot_assets, each_robot):
    assert assets() is robot_assets and robot_assets.name == DEFAULT_ROBOT
    a = each_robot
    assert assets(a.name) is a
    urdf = a.urdf
    for tag in ("<visual", "<gazebo", "<sensor", "<transmission", "<mujoco"):
        assert tag not in urdf
    assert set(a.contacts) == {"left", "right"}
    for side, contact in a.contacts.items():
        assert contact.frame == a.spec.feet[side].contact_frame == a.contact_frames[side]
        assert 0.05 < contact.length < 0.3 and 0.03 < contact.width < 0.15
        assert contact.length > contact.width
    assert len(a.joint_names) == EXPECTED[a.name]["n_joints"]
    assert a.site_frames[0] == a.base_frame
    assert set(a.hand_frames.values()) <= set(a.site_frames)


def test_only_feet_collide(models):
    """The cleaned model keeps the two soles (and the floor) as its only collision geoms."""
    _, model, _, _, a = models
    colliding = [
        g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]
    ]
    bodies = sorted(model.geom_bodyid[g] for g in colliding)
    # The massless foot links are fused into the ankles; the contact sites ride on them.
    feet = sorted(model.site_bodyid[model.site(f).id] for f in a.contact_frames.values())
    assert bodies == [0, *feet]
    shapes = {int(mujoco.mjtGeom.mjGEOM_BOX), int(mujoco.mjtGeom.mjGEOM_PLANE)}
    assert {int(model.geom_type[g]) for g in colliding} == shapes  # box soles on a plane
    assert model.ngeom - len(colliding) == 0  # no visual geoms in the physics model


# ---------------------------------------------------------------------- standing pose
@pytest.fixture(scope="module")
def standing(models):
    """MuJoCo model, data at the standing configuration, and the assets."""
    _, model, data, smap, a = models
    initial_state(model, data, smap, a.q0)
    return model, data, a


def test_standing_pose_joint_values(each_robot):
    """The standing pose, leaned over the ankles (each lean joint by its coefficient times one
    lean, a few hundredths of a radian) so that the CoM is over the middle of the feet."""
    a = each_robot
    pose, lean = a.spec.standing_pose, a.spec.lean
    q0 = a.q0
    leans = []
    for i, name in enumerate(a.joint_names):
        if name in lean:
            leans.append((q0[7 + i] - pose.get(name, 0.0)) / lean[name])
        else:
            assert q0[7 + i] == pose.get(name, 0.0), name
    assert len(leans) == len(lean) and np.ptp(leans) < 1e-12 and 0 < abs(leans[0]) < 0.1
    # The base yawed so that the robot faces world +x, the quaternion exact (x, y, z, w).
    yaw = a.spec.base_yaw
    expected = [0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)]
    np.testing.assert_allclose(q0[3:7], expected, atol=1e-15)
    assert np.count_nonzero(q0[3:7]) == np.count_nonzero(np.abs(expected) > 1e-15)


def test_standing_pose_geometry(standing):
    model, data, a = standing
    expected = EXPECTED[a.name]

    def site(name):
        return data.site_xpos[model.site(name).id]

    assert site(a.base_frame)[2] == pytest.approx(expected["waist_height"], abs=2e-3)
    feet = np.array([site(f) for f in a.contact_frames.values()])
    np.testing.assert_allclose(feet.mean(axis=0)[:2], 0.0, atol=1e-9)
    # Both soles on the floor, sunk by the file's initial sink (the iCub's 0, the G1's 20 um).
    np.testing.assert_allclose(feet[:, 2], -a.spec.initial_sink, atol=1e-4)
    assert feet[0, 1] > 0.05 and feet[1, 1] < -0.05  # left foot on +y
    for frame in a.contact_frames.values():  # soles level
        rot = data.site_xmat[model.site(frame).id].reshape(3, 3)
        assert rot[2, 2] == pytest.approx(1.0, abs=1e-6)
    for side, frame in a.hand_frames.items():
        np.testing.assert_allclose(site(frame), expected["palms"][side], atol=0.01)
    waist_x_axis = data.site_xmat[model.site(a.base_frame).id].reshape(3, 3)[:, 0]
    np.testing.assert_allclose(waist_x_axis, expected["base_x_axis"], atol=1e-12)
    # CoM over the support polygon, between the feet.
    com = data.subtree_com[1]
    assert abs(com[0]) < 0.05 and abs(com[1]) < 0.01


def test_standing_pose_touches_floor_with_feet_only(standing):
    model, data, a = standing
    assert data.ncon > 0
    floor = model.geom("floor").id
    feet = {model.site_bodyid[model.site(f).id] for f in a.contact_frames.values()}
    for i in range(data.ncon):
        con = data.contact[i]
        other = con.geom2 if con.geom1 == floor else con.geom1
        assert floor in (con.geom1, con.geom2)
        assert model.geom_bodyid[other] in feet
        assert con.dist > -1e-4  # barely touching, not sunk into the floor
