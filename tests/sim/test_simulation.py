"""Tests of mtof_gym.sim.simulator: the per-tick rollout, its recording, terminations, deactivation.

Short episodes (settle 0.1 s, about 1 s of motion) share module-scoped simulators; the 10 s
standing runs (one per robot) are the longest ones of the default run (about 2 s each). The tests
that take ``each_robot`` run for every shipped robot.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import mtof_gym.sim.simulator as simulation
from mtof_gym.cost import compatibility_cost
from mtof_gym.sim.recording import MAX_CONTACTS, TORSO_COLUMNS, Recording, TickBuffer
from mtof_gym.sim.simulator import SimulationConfig, Simulator

SHORT = SimulationConfig(settle=0.1)
LEFT_GOAL = np.array([0.30, 0.15, 0.70])  # reachable: 10 cm forward and up of the left palm
RIGHT_GOAL = np.array([0.28, -0.20, 0.68])
G = 9.81


@pytest.fixture(scope="module")
def standing_sim(robot_assets) -> Simulator:
    return Simulator(robot_assets, tasks=())


@pytest.fixture(scope="module")
def each_standing_sim(each_robot) -> Simulator:
    return Simulator(each_robot, tasks=())


@pytest.fixture(scope="module")
def left_sim(robot_assets) -> Simulator:
    return Simulator(robot_assets, tasks=("left_hand",), config=SHORT)


@pytest.fixture(scope="module")
def fresh_sim(robot_assets) -> Simulator:
    """Simulates every settle period: fault injections count physics steps from the start."""
    config = SimulationConfig(settle=0.1, reuse_settle=False)
    return Simulator(robot_assets, tasks=("left_hand",), config=config)


@pytest.fixture(scope="module")
def two_sim(robot_assets) -> Simulator:
    return Simulator(robot_assets, tasks=("left_hand", "right_hand"), config=SHORT)


@pytest.fixture(scope="module")
def two_refs(two_sim, min_jerk_references) -> np.ndarray:
    return min_jerk_references(two_sim, [LEFT_GOAL, RIGHT_GOAL], [0.6, 0.4], 0.8)


@pytest.fixture(scope="module")
def two_rec(two_sim, two_refs) -> Recording:
    return two_sim.rollout(two_refs)


class StepCounter:
    """Counts the physics steps of the simulation module: whole ones (``mujoco.mj_step``) and
    those a tick closes with ``mujoco.mj_step2`` after its ``mj_step1``; ``before`` / ``after``
    run around each, with the count so far."""

    def __init__(self, before=None, after=None):
        self.calls = 0
        self.before, self.after = before, after

    def install(self, monkeypatch) -> StepCounter:
        for name in ("mj_step", "mj_step2"):
            monkeypatch.setattr(simulation.mujoco, name, self._counted(getattr(mujoco, name)))
        return self

    def _counted(self, step):
        def counted(model, data):
            self.calls += 1
            if self.before is not None:
                self.before(self.calls, model, data)
            step(model, data)
            if self.after is not None:
                self.after(self.calls, model, data)

        return counted


def assert_recordings_equal(a: Recording, b: Recording) -> None:
    for name in (
        "t",
        "position",
        "reference",
        "active",
        "torso",
        "com",
        "waist",
        "feet",
        "contact_force",
        "qpos",
    ):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.deactivated_at == b.deactivated_at
    assert (a.fell, a.qp_failures, a.termination_reason) == (
        b.fell,
        b.qp_failures,
        b.termination_reason,
    )


# ---------------------------------------------------------------------- standing
def test_standing_10s_stays_up(each_standing_sim):
    sim = each_standing_sim
    n = sim.n_ticks(10.0 - sim.config.settle)
    rec = sim.rollout(np.zeros((0, n, 3, 3)))
    assert rec.n_ticks == n == 5000
    assert rec.termination_reason is None and not rec.fell and rec.qp_failures == 0
    assert rec.t[-1] == pytest.approx(10.0 - sim.config.settle - sim.config.control_period)
    slip = np.linalg.norm(rec.feet[:, :, :2] - rec.feet[:, :1, :2], axis=2).max()
    assert slip < 5e-3
    assert np.abs(rec.feet[:, :, 2]).max() < 2e-3  # feet stay flat on the floor
    assert np.abs(rec.waist[:, 2] - rec.waist[0, 2]).max() < 0.01
    # The feet carry the robot's weight, shared between them (last second, on average).
    last = rec.t > rec.t[-1] - 1.0
    force = rec.contact_force[last]
    mass = float(sim.model.body_subtreemass[1])
    assert force.sum(axis=1).mean() == pytest.approx(mass * G, rel=0.05)
    assert np.all(force.mean(axis=0) > 0.25 * mass * G)
    # CoM stays over the feet.
    assert np.abs(rec.com[:, :2]).max() < 0.05


def test_recorded_contact_forces_match_mujoco(standing_sim):
    """The vectorised gather equals MuJoCo's per-contact normal forces, summed per foot."""
    sim = standing_sim
    m, d = sim.model, sim.data
    n = sim.n_ticks(0.2 - sim.config.settle)
    sim.rollout(np.zeros((0, n, 3, 3)))
    assert d.ncon > 0
    expected = np.zeros(2)
    force = np.zeros(6)
    feet = [m.site_bodyid[i] for i in sim._foot_sites]
    for i in range(d.ncon):
        con = d.contact[i]
        bodies = {m.geom_bodyid[con.geom1], m.geom_bodyid[con.geom2]}
        for k, body in enumerate(feet):
            if body in bodies:
                mujoco.mj_contactForce(m, d, i, force)
                expected[k] += force[0]
    buf = TickBuffer(sim, 1)
    buf.read_contacts(d, 0)
    rec = buf.recording(sim, np.zeros((0, 1, 3, 3)), 1)
    got = rec.contact_force[0]
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    assert np.all(got > 0)
    # Each contact's normal force, foot contacts first, sums to the same per-foot totals.
    assert rec.contacts[0, :, 2].sum() == pytest.approx(got.sum(), rel=1e-12)
    assert np.count_nonzero(rec.contacts[0, :, 2]) == min(d.ncon, MAX_CONTACTS)


# ---------------------------------------------------------------------- determinism, reset
def test_rollout_bit_identical_when_repeated(two_sim, two_refs, two_rec):
    again = two_sim.rollout(two_refs)
    assert_recordings_equal(again, two_rec)
    assert two_rec.termination_reason is None


def test_rollout_bit_identical_on_second_simulator(robot_assets, two_refs, two_rec):
    other = Simulator(robot_assets, tasks=("left_hand", "right_hand"), config=SHORT)
    assert_recordings_equal(other.rollout(two_refs), two_rec)


def test_rollout_after_other_rollout_is_unaffected(left_sim, min_jerk_references):
    """A rollout does not depend on what ran before it on the same simulator (reset is full)."""
    near = min_jerk_references(left_sim, [LEFT_GOAL], [0.5], 0.6)
    first = left_sim.rollout(near)
    far = min_jerk_references(left_sim, [[0.15, 0.35, 0.55]], [0.3], 0.6)
    left_sim.rollout(far)
    assert_recordings_equal(left_sim.rollout(near), first)


def test_reset_rebuilds_nothing(two_sim, two_refs, two_rec, monkeypatch):
    sim = two_sim
    model, data, controller, robot = sim.model, sim.data, sim.controller, sim.controller.robot
    solver = sim.controller.solver

    def forbidden(*args, **kwargs):
        raise AssertionError("a model was rebuilt")

    import mtof_gym.control.controller
    import mtof_gym.robots.assets

    monkeypatch.setattr(mtof_gym.robots.assets, "build_mujoco_model", forbidden)
    monkeypatch.setattr(mtof_gym.control.controller, "build_placo_robot", forbidden)
    monkeypatch.setattr(mtof_gym.robots.assets, "build_placo_robot", forbidden)
    monkeypatch.setattr(mujoco, "MjModel", forbidden)
    monkeypatch.setattr(mujoco, "MjData", forbidden)
    monkeypatch.setattr(mujoco.MjSpec, "from_string", forbidden)
    monkeypatch.setattr(mujoco.MjSpec, "compile", forbidden)
    sim.reset()
    assert sim.data.time == 0.0
    np.testing.assert_array_equal(sim.data.qvel, 0.0)
    rec = sim.rollout(two_refs)
    assert_recordings_equal(rec, two_rec)
    assert sim.model is model and sim.data is data
    assert sim.controller is controller and sim.controller.robot is robot
    assert sim.controller.solver is solver


def test_reset_restores_standing_state(left_sim, robot_assets, min_jerk_references):
    sim = left_sim
    sim.rollout(min_jerk_references(sim, [LEFT_GOAL], [0.3], 0.3))
    assert sim.data.time > 0
    sim.reset()
    d = sim.data
    assert d.time == 0.0
    np.testing.assert_array_equal(d.qvel, 0.0)
    np.testing.assert_array_equal(d.ctrl, 0.0)
    np.testing.assert_array_equal(d.xfrc_applied, 0.0)
    q = np.zeros(sim.model.nq)
    sim.smap.to_mujoco(robot_assets.q0, np.zeros(sim.model.nv), q, np.zeros(sim.model.nv))
    np.testing.assert_array_equal(d.qpos, q)
    palm = sim.model.site(robot_assets.hand_frames["left"]).id
    np.testing.assert_allclose(sim.task_start[0], d.site_xpos[palm])


# ---------------------------------------------------------------------- input validation
@pytest.mark.parametrize(
    "shape",
    [(2, 50, 3, 3), (1, 50, 3), (1, 50, 3, 2), (1, 50, 2, 3), (0, 50, 3, 3), (50, 3, 3)],
)
def test_wrong_reference_shape_raises_before_simulating(left_sim, monkeypatch, shape):
    counter = StepCounter().install(monkeypatch)
    left_sim.reset()
    with pytest.raises(ValueError, match=r"expected \(n_tasks=1, n_ticks, 3, 3\)"):
        left_sim.rollout(np.zeros(shape))
    assert counter.calls == 0
    assert left_sim.data.time == 0.0


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("where", [(0, 0, 0, 0), (0, 37, 1, 2), (0, -1, 2, 1)])
def test_non_finite_reference_raises_before_simulating(left_sim, monkeypatch, bad, where):
    counter = StepCounter().install(monkeypatch)
    left_sim.reset()
    refs = np.zeros((1, 50, 3, 3))
    refs[where] = bad
    with pytest.raises(ValueError, match="non-finite"):
        left_sim.rollout(refs)
    assert counter.calls == 0
    assert left_sim.data.time == 0.0


def test_deactivation_of_unknown_hand_raises(left_sim, monkeypatch):
    counter = StepCounter().install(monkeypatch)
    with pytest.raises(ValueError, match="right"):
        left_sim.rollout(
            np.zeros((1, 10, 3, 3)), deactivation={"right_hand": (0.1, 0.02, LEFT_GOAL)}
        )
    assert counter.calls == 0


def test_unknown_task_key_raises(robot_assets):
    match = r"unknown task 'middle'.*\['left_hand', 'right_hand', 'chest', 'head', 'com'\]"
    with pytest.raises(ValueError, match=match):
        Simulator(robot_assets, tasks=("middle",), config=SHORT)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"physics_dt": 0.0},
        {"physics_dt": -1e-3},
        {"control_period": np.nan},
        {"control_period": 1.5e-3},
        {"control_period": 5e-4},
        {"settle": -0.1},
        {"settle": np.inf},
    ],
)
def test_bad_simulation_config_raises(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        SimulationConfig(**kwargs)


def test_tick_times(left_sim):
    cfg = left_sim.config
    t = left_sim.tick_times(1.0)
    assert len(t) == left_sim.n_ticks(1.0) == round((cfg.settle + 1.0) / cfg.control_period)
    assert t[0] == -cfg.settle
    np.testing.assert_allclose(np.diff(t), cfg.control_period)
    assert np.count_nonzero(t < 0) == round(cfg.settle / cfg.control_period)
    assert cfg.substeps == 2


# ---------------------------------------------------------------------- recording
def test_recording_tracks_reachable_reaches(two_rec, two_refs, two_sim):
    rec = two_rec
    n = two_refs.shape[1]
    assert rec.n_ticks == n
    assert rec.position.shape == rec.reference.shape == (2, n, 3)
    assert rec.active.shape == (2, n) and rec.active.all()
    assert rec.qpos.shape == (n, two_sim.model.nq)
    np.testing.assert_array_equal(rec.reference, two_refs[:, :, 0, :])
    # Recorded positions are the palm sites at each tick: the first one is the standing palm.
    np.testing.assert_allclose(rec.position[:, 0], two_sim.task_start, atol=1e-12)
    err = np.linalg.norm(rec.position - rec.reference, axis=2)  # (2, n)
    assert err.max() < 0.03
    assert err[:, -1].max() < 0.01  # both goals reached after the hold
    np.testing.assert_allclose(rec.position[:, -1], [LEFT_GOAL, RIGHT_GOAL], atol=0.01)
    assert set(rec.timing) == {"qp", "physics", "glue"}
    assert all(v >= 0 for v in rec.timing.values()) and rec.wall_time > 0


def test_recorded_qpos_replays_positions(two_rec, two_sim):
    """qpos rows reproduce the recorded palm positions (recorded when the QP measures them)."""
    m = two_sim.model
    data = mujoco.MjData(m)
    for k in (0, two_rec.n_ticks // 2, two_rec.n_ticks - 1):
        data.qpos[:] = two_rec.qpos[k]
        mujoco.mj_kinematics(m, data)
        for i, key in enumerate(two_rec.tasks):
            pos = data.site_xpos[m.site(two_sim.robot.frames[key]).id]
            np.testing.assert_allclose(pos, two_rec.position[i, k], atol=1e-12)


def test_to_dataframe_one_row_per_tick(two_rec):
    df = two_rec.to_dataframe()
    assert len(df) == two_rec.n_ticks
    expected = ["t"]
    for key in ("left_hand", "right_hand"):
        expected += [f"{key}_{a}" for a in "xyz"] + [f"{key}_ref_{a}" for a in "xyz"]
        expected.append(f"{key}_active")
    expected += list(TORSO_COLUMNS)
    expected += [f"com_{a}" for a in "xyz"] + [f"waist_{a}" for a in "xyz"]
    for side in ("left", "right"):
        expected += [f"{side}_foot_{a}" for a in "xyz"] + [f"{side}_foot_force"]
    assert sorted(df.columns) == sorted(expected)
    assert len(set(df.columns)) == len(df.columns)
    np.testing.assert_array_equal(df["t"], two_rec.t)
    np.testing.assert_array_equal(df["right_hand_ref_y"], two_rec.reference[1, :, 1])
    np.testing.assert_array_equal(df["left_hand_z"], two_rec.position[0, :, 2])
    np.testing.assert_array_equal(df["torso_roll"], two_rec.torso[:, 1])
    np.testing.assert_array_equal(df["waist_z"], two_rec.waist[:, 2])
    np.testing.assert_array_equal(df["right_foot_force"], two_rec.contact_force[:, 1])
    assert df["left_hand_active"].dtype == bool
    assert np.isfinite(df.drop(columns=["left_hand_active", "right_hand_active"]).to_numpy()).all()


def test_recording_with_no_hands_has_hand_free_dataframe(standing_sim):
    sim = standing_sim
    rec = sim.rollout(np.zeros((0, 25, 3, 3)))
    assert rec.position.shape == (0, 25, 3)
    df = rec.to_dataframe()
    assert len(df) == 25 and "left_hand_x" not in df.columns and "left_foot_x" in df.columns
    assert compatibility_cost(rec).total == 0.0


# ---------------------------------------------------------------------- deactivation
@pytest.fixture(scope="module")
def deactivated(left_sim, min_jerk_references):
    end_time = 0.5
    refs = min_jerk_references(left_sim, [LEFT_GOAL], [end_time], 1.0)
    rec = left_sim.rollout(refs, deactivation={"left_hand": (end_time, 0.02, LEFT_GOAL)})
    return rec, refs, end_time


def test_deactivation_after_end_time_within_margin(deactivated):
    rec, _, end_time = deactivated
    assert rec.termination_reason is None
    k = rec.deactivated_at["left_hand"]
    assert k is not None
    assert rec.t[k] >= end_time - 1e-12
    assert np.linalg.norm(rec.position[0, k] - LEFT_GOAL) < 0.02
    # The first tick at or after end_time within the margin, not later.
    for j in range(k):
        if rec.t[j] >= end_time - 1e-12:
            assert np.linalg.norm(rec.position[0, j] - LEFT_GOAL) >= 0.02
    assert rec.active[0, : k + 1].all()  # the deactivation tick is the task's last tick
    assert not rec.active[0, k + 1 :].any()
    assert k + 1 < rec.n_ticks


def test_deactivated_task_stops_counting_in_cost(deactivated):
    rec, _, _ = deactivated
    k = rec.deactivated_at["left_hand"]
    cost = compatibility_cost(rec)
    mask = (rec.t >= 0) & (np.arange(rec.n_ticks) <= k)
    sq = np.sum((rec.position[0, mask] - rec.reference[0, mask]) ** 2, axis=1)
    traj, goal = cost.per_task["left_hand"]
    assert traj == pytest.approx(sq.mean(), rel=1e-12)
    assert goal == pytest.approx(10.0 * sq[-1], rel=1e-12)
    assert cost.end_tracking_errors["left_hand"] == pytest.approx(np.sqrt(sq[-1]))


def test_deactivated_task_released_robot_stays_up(deactivated):
    """After the ramp-out the palm is free: no fall, no QP failure; it stays near where it was."""
    rec, _, _ = deactivated
    assert not rec.fell and rec.qp_failures == 0
    k = rec.deactivated_at["left_hand"]
    drift = np.linalg.norm(rec.position[0, k:] - rec.position[0, k], axis=1).max()
    assert drift < 0.1


def test_no_deactivation_when_goal_not_within_margin(left_sim, min_jerk_references):
    refs = min_jerk_references(left_sim, [LEFT_GOAL], [0.3], 0.5)
    far_goal = LEFT_GOAL + np.array([0.0, 0.0, 0.2])  # the palm never gets there
    rec = left_sim.rollout(refs, deactivation={"left_hand": (0.3, 0.02, far_goal)})
    assert rec.deactivated_at == {"left_hand": None}
    assert rec.active.all()


def test_no_deactivation_before_end_time(left_sim, min_jerk_references):
    """A palm already at its goal is not deactivated before the task's end time."""
    refs = min_jerk_references(left_sim, [left_sim.task_start[0]], [0.3], 0.5)
    start = left_sim.task_start[0]
    rec = left_sim.rollout(refs, deactivation={"left_hand": (0.2, 0.02, start)})
    k = rec.deactivated_at["left_hand"]
    assert k is not None
    assert rec.active[0, : k + 1].all() and not rec.active[0, k + 1 :].any()
    # At the end time's tick (t = 0.2 s up to round-off: tick times are k * dt - settle, so the
    # exact tick may read a hair below 0.2 and be taken one tick later).
    period = left_sim.config.control_period
    assert 0.2 - 1e-9 <= rec.t[k] <= 0.2 + period + 1e-9
    assert rec.t[k - 1] < 0.2 + 1e-9  # not deactivated before the end time


# ---------------------------------------------------------------------- failures
def far_reach(sim, min_jerk_references, motion=1.0):
    """A left-hand reference 1.3 m in front of the palm, to be covered in 0.5 s: impossible."""
    return min_jerk_references(sim, [[1.5, 0.0, 0.6]], [0.5], motion)


def assert_failed_finite(rec: Recording, penalty: float = 1.0) -> None:
    assert rec.termination_reason in ("fall", "qp_failure", "non_finite")
    cost = compatibility_cost(rec, penalty=penalty)
    lost = (rec.n_planned - rec.n_ticks) / rec.n_planned
    assert rec.n_planned > rec.n_ticks
    assert np.isfinite(cost.total) and cost.penalty > 0
    assert cost.penalty == pytest.approx(penalty * (1 + lost))
    assert cost.total == pytest.approx(cost.trajectory + cost.goal + cost.penalty)
    n = rec.n_ticks
    assert len(rec.t) == n and rec.active.shape[1] == n
    assert rec.position.shape[1] == rec.reference.shape[1] == rec.feet.shape[1] == n
    for name in ("position", "reference", "torso", "com", "waist", "feet", "contact_force", "qpos"):
        array = getattr(rec, name)
        assert np.isfinite(array).all(), name
        assert array.shape[1 if name in ("position", "reference", "feet") else 0] == n, name


def test_impossible_reach_ends_with_finite_penalised_cost(left_sim, min_jerk_references):
    refs = far_reach(left_sim, min_jerk_references)
    rec = left_sim.rollout(refs)
    assert_failed_finite(rec)
    assert rec.n_ticks < refs.shape[1]  # cut at the last tick run
    assert rec.t[-1] >= 0  # the settle went fine; the motion failed
    if rec.termination_reason == "qp_failure":
        assert rec.qp_failures == 1 and not rec.fell


def test_fall_ends_episode(robot_assets, min_jerk_references):
    """A waist below the fall height is a fall at once (here: a threshold above the waist)."""
    sim = Simulator(
        robot_assets, tasks=("left_hand",), config=SimulationConfig(settle=0.1, fall_height=0.7)
    )
    rec = sim.rollout(min_jerk_references(sim, [LEFT_GOAL], [0.3], 0.3))
    assert rec.fell and rec.termination_reason == "fall" and rec.qp_failures == 0
    assert rec.n_ticks == 0
    assert_failed_finite(rec)


def test_push_ends_episode_finite(fresh_sim, min_jerk_references, monkeypatch):
    """A large lateral push on the waist (through xfrc_applied, between physics steps)."""

    def push(calls, model, data):
        data.xfrc_applied[1, :3] = (0.0, 2000.0, 0.0) if 250 <= calls < 350 else 0.0

    StepCounter(before=push).install(monkeypatch)
    refs = min_jerk_references(fresh_sim, [fresh_sim.task_start[0]], [0.5], 1.5)
    rec = fresh_sim.rollout(refs)
    assert_failed_finite(rec)
    assert rec.t[-1] > 0.025  # nothing went wrong before the push (step 250 = t 0.025 s)


def test_non_finite_state_ends_episode(fresh_sim, min_jerk_references, monkeypatch):
    """A NaN in the state after a step (past MuJoCo's own checks) ends the episode."""

    def poison(calls, model, data):
        if calls == 120:
            data.qvel[7] = np.nan

    StepCounter(after=poison).install(monkeypatch)
    refs = min_jerk_references(fresh_sim, [LEFT_GOAL], [0.3], 0.5)
    rec = fresh_sim.rollout(refs)
    assert rec.termination_reason == "non_finite"
    assert not rec.fell and rec.qp_failures == 0
    # Poisoned at the end of the 120th step (tick 59): the NaN state is seen at tick 60, not kept.
    assert rec.n_ticks == 60
    assert_failed_finite(rec)


def test_diverged_physics_reported_as_non_finite(fresh_sim, min_jerk_references, monkeypatch):
    """A NaN that MuJoCo itself sees (in mj_step) is not auto-reset away: it ends the episode."""

    def poison(calls, model, data):
        if calls == 120:
            data.qvel[7] = np.nan

    StepCounter(before=poison).install(monkeypatch)
    refs = min_jerk_references(fresh_sim, [LEFT_GOAL], [0.3], 0.5)
    rec = fresh_sim.rollout(refs)
    assert_failed_finite(rec)
    assert rec.termination_reason == "non_finite" and not rec.fell
    assert fresh_sim.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_AUTORESET


def test_failed_episode_costs_more_than_any_complete_one(left_sim, min_jerk_references, two_rec):
    failed = compatibility_cost(left_sim.rollout(far_reach(left_sim, min_jerk_references)))
    complete = compatibility_cost(two_rec)
    assert complete.penalty == 0.0
    assert failed.total > complete.total + 0.5


@pytest.mark.slow
def test_standing_task_alone_holds_10s_for_every_regularisation(robot_assets):
    from mtof_gym.control.controller import REGULARISATIONS, ControllerConfig

    for reg in REGULARISATIONS:
        sim = Simulator(robot_assets, tasks=(), controller=ControllerConfig(regularisation=reg))
        n = sim.n_ticks(10.0)
        rec = sim.rollout(np.zeros((0, n, 3, 3)))
        assert rec.termination_reason is None, reg
        assert np.abs(rec.waist[:, 2] - rec.waist[0, 2]).max() < 0.01, reg


def test_reaches_with_deactivation_both_hands(two_sim, two_refs):
    deact = {"left_hand": (0.6, 0.02, LEFT_GOAL), "right_hand": (0.4, 0.02, RIGHT_GOAL)}
    rec = two_sim.rollout(two_refs, deactivation=deact)
    assert rec.termination_reason is None
    assert (
        rec.deactivated_at["right_hand"] is not None and rec.deactivated_at["left_hand"] is not None
    )
    assert rec.deactivated_at["right_hand"] < rec.deactivated_at["left_hand"]


def test_single_reach_ends_at_its_goal(each_robot, min_jerk_references):
    """One palm, 8 cm forward and 5 cm up of where it stands in 0.6 s: reached within 1 cm, the
    robot standing (every shipped robot, same controller)."""
    sim = Simulator(each_robot, tasks=("left_hand",), config=SHORT)
    goal = sim.task_start[0] + np.array([0.08, 0.0, 0.05])
    rec = sim.rollout(min_jerk_references(sim, [goal], [0.6], 1.0))
    assert rec.termination_reason is None and rec.qp_failures == 0
    assert np.linalg.norm(rec.position[0, -1] - goal) < 0.01
    assert np.linalg.norm(rec.feet[:, :, :2] - rec.feet[:, :1, :2], axis=2).max() < 5e-3


def test_fall_height_defaults_to_the_robot_file(each_robot):
    assert SimulationConfig().fall_height is None
    sim = Simulator(each_robot, tasks=(), config=SHORT)
    assert sim.fall_height == each_robot.spec.fall_height
    assert 0.5 * sim.data.site_xpos[sim._waist_site][2] < sim.fall_height
    assert sim.fall_height < 0.9 * sim.data.site_xpos[sim._waist_site][2]
    explicit = Simulator(each_robot, tasks=(), config=SimulationConfig(settle=0.1, fall_height=0.3))
    assert explicit.fall_height == 0.3


# ---------------------------------------------------------------------- the settle, once
def test_settle_reused_gives_the_same_recording(robot_assets, two_refs, min_jerk_references):
    """An episode started from the kept settle state equals one that simulates its settle, to
    the bit, and a second set of starts gets a settle of its own."""
    fresh = Simulator(
        robot_assets,
        ("left_hand", "right_hand"),
        config=SimulationConfig(settle=0.1, reuse_settle=False),
    )
    reused = Simulator(robot_assets, ("left_hand", "right_hand"), config=SHORT)
    expected = fresh.rollout(two_refs)
    first = reused.rollout(two_refs)  # simulates the settle and keeps its end
    again = reused.rollout(two_refs)  # starts from it
    assert not first.settle_reused and again.settle_reused and not expected.settle_reused
    for rec in (first, again):
        assert_recordings_equal(rec, expected)
        np.testing.assert_array_equal(rec.tau, expected.tau)
        np.testing.assert_array_equal(rec.contacts, expected.contacts)
    # Other references with the same starts reuse it too, and still equal a fresh rollout.
    other = min_jerk_references(reused, [LEFT_GOAL, RIGHT_GOAL], [0.3, 0.5], 0.8)
    rec = reused.rollout(other)
    assert rec.settle_reused
    assert_recordings_equal(rec, fresh.rollout(other))
    # Other starts: a settle of their own.
    shifted = other.copy()
    shifted[:, :, 0, :] += 0.01
    assert not reused.rollout(shifted).settle_reused
