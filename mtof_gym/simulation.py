"""The per-tick rollout: MuJoCo physics driven by the placo QP, recorded for the cost.

Timeline of an episode (docs/model.md, "Timeline of an episode"): a settle period (tasks hold
their start, not part of the cost), then the motion, where motion time t = 0 is the start of
every task, then a hold period after the longest task. Physics runs every ``physics_dt``; the
QP runs every ``control_period`` (zero-order hold of torques in between); the state is recorded
at every control tick, at the instant the controller measures it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from .controller import ControllerConfig, WholeBodyController, check_task_keys
from .robot import RobotAssets, state_map
from .robots import COM_KEY, SIDES

__all__ = ["MAX_CONTACTS", "TORSO_COLUMNS", "Recording", "SimulationConfig", "Simulator"]

#: Column names of the recorded torso angles: the robot file's ``torso_joints`` (the iCub's
#: torso, the G1's waist), always in the order pitch, roll, yaw.
TORSO_COLUMNS = ("torso_pitch", "torso_roll", "torso_yaw")


@dataclass(frozen=True)
class SimulationConfig:
    """Timing and termination settings.

    Attributes:
        physics_dt: MuJoCo time step [s].
        control_period: QP period [s], a multiple of ``physics_dt``.
        settle: initial settle time before the motion [s] (not part of the cost).
        fall_height: a waist (the robot's base link) height below this ends the episode as a
            fall [m]; None: the robot file's ``fall_height`` (the iCub's 0.45 m).
        fall_tilt: a waist tilt from vertical beyond this ends the episode as a fall [rad].
        friction: foot-floor friction coefficient in MuJoCo.
    """

    physics_dt: float = 1e-3
    control_period: float = 2e-3
    settle: float = 0.5
    fall_height: float | None = None
    fall_tilt: float = 0.7
    friction: float = 1.0

    def __post_init__(self) -> None:
        for name in ("physics_dt", "control_period"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name}={value!r} must be a positive finite time [s]")
        ratio = self.control_period / self.physics_dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(
                f"control_period={self.control_period!r} must be a positive multiple of "
                f"physics_dt={self.physics_dt!r}"
            )
        if not (np.isfinite(self.settle) and self.settle >= 0):
            raise ValueError(f"settle={self.settle!r} must be a finite time >= 0 [s]")
        if self.fall_height is not None and not np.isfinite(self.fall_height):
            raise ValueError(
                f"fall_height={self.fall_height!r} must be a finite height [m] or None"
            )

    @property
    def substeps(self) -> int:
        """Physics steps per control tick."""
        return round(self.control_period / self.physics_dt)


#: Foot-floor contacts recorded per tick (a box sole on the floor makes 4).
MAX_CONTACTS = 16


@dataclass
class Recording:
    """What one rollout recorded, one row per control tick (arrays cut at the last tick run).

    Attributes:
        t: motion time of each tick [s], (n,); negative during the settle period.
        tasks: task keys in array order (the frames' ``[frames]`` keys, e.g. "left_hand",
            "head", or "com"; see :class:`Simulator`).
        position: each task's recorded point (its frame's origin, or the CoM) [m],
            (n_tasks, n, 3).
        reference: each task's reference position [m], (n_tasks, n, 3).
        active: whether each task was in the QP (and the cost) at each tick, (n_tasks, n).
        deactivated_at: per task key, the tick index of its deactivation, or None.
        torso: the torso-like joints (robot file's ``torso_joints``: pitch, roll, yaw) [rad],
            (n, 3).
        com: centre of mass [m], (n, 3).
        waist: waist (the robot's base link) position [m], (n, 3).
        feet: foot contact frame positions [m], (2, n, 3) (left, right).
        contact_force: total normal contact force per foot [N], (n, 2).
        contacts: each foot-floor contact's x, y [m] and normal force [N], (n, MAX_CONTACTS, 3);
            unused slots are zero (force 0).
        tau: the torques applied in the tick, MuJoCo actuator order [N m], (n, nu); zero in a
            tick whose QP failed.
        torque_limit: each actuator's torque limit [N m], (nu,).
        joint_qpos: the qpos index of each actuated (hinge) joint, (nj,).
        joint_range: its stops [rad], (nj, 2).
        qpos: MuJoCo configuration (n, nq), for replays and renders.
        n_planned: ticks the episode would have had had it not ended early.
        fell: the robot fell (waist too low or too tilted).
        qp_failures: number of failed QP solves (a failure ends the episode).
        termination_reason: None for a complete episode, else "fall", "qp_failure" or "non_finite".
        qp_failure_detail: for a "qp_failure", the constraint families whose relaxation alone
            made the failed QP feasible (see ``WholeBodyController.diagnose_failure``), else ().
        joint_limit_relaxations: control ticks solved without the QP's joint-limit constraints
            (``ControllerConfig.relax_joint_limits``).
        torso_range: the torso joints' stops [rad], (3, 2) (pitch, roll, yaw; lower, upper).
        wall_time: wall-clock time of the rollout [s].
        timing: seconds spent in the QP, the physics and everything else.
    """

    t: np.ndarray
    tasks: tuple[str, ...]
    position: np.ndarray
    reference: np.ndarray
    active: np.ndarray
    deactivated_at: dict[str, int | None]
    torso: np.ndarray
    com: np.ndarray
    waist: np.ndarray
    feet: np.ndarray
    contact_force: np.ndarray
    qpos: np.ndarray
    contacts: np.ndarray = field(default_factory=lambda: np.zeros((0, MAX_CONTACTS, 3)))
    tau: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    torque_limit: np.ndarray = field(default_factory=lambda: np.zeros(0))
    joint_qpos: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    joint_range: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    n_planned: int = 0
    fell: bool = False
    qp_failures: int = 0
    termination_reason: str | None = None
    qp_failure_detail: tuple[str, ...] = ()
    joint_limit_relaxations: int = 0
    torso_range: np.ndarray = field(default_factory=lambda: np.full((3, 2), np.nan))
    wall_time: float = 0.0
    timing: dict[str, float] = field(default_factory=dict)

    @property
    def n_ticks(self) -> int:
        return len(self.t)

    def to_dataframe(self):
        """One row per tick, one column per recorded scalar (e.g. ``left_hand_x``,
        ``left_hand_ref_x``, ``com_x``; a CoM task's ``com_x`` is the recorded CoM's)."""
        import pandas as pd

        columns: dict[str, np.ndarray] = {"t": self.t}
        for i, key in enumerate(self.tasks):
            for j, axis in enumerate("xyz"):
                columns[f"{key}_{axis}"] = self.position[i, :, j]
                columns[f"{key}_ref_{axis}"] = self.reference[i, :, j]
            columns[f"{key}_active"] = self.active[i]
        for j, name in enumerate(TORSO_COLUMNS):
            columns[name] = self.torso[:, j]
        for j, axis in enumerate("xyz"):
            columns[f"com_{axis}"] = self.com[:, j]
            columns[f"waist_{axis}"] = self.waist[:, j]
        for i, side in enumerate(SIDES):
            for j, axis in enumerate("xyz"):
                columns[f"{side}_foot_{axis}"] = self.feet[i, :, j]
            columns[f"{side}_foot_force"] = self.contact_force[:, i]
        return pd.DataFrame(columns)


class Simulator:
    """A MuJoCo robot and its QP controller, built once; :meth:`rollout` runs one episode.

    Args:
        robot: assets from :func:`mtof_gym.robot.assets`.
        tasks: task keys, in array order: keys of the robot file's ``[frames]`` ("left_hand",
            "right_hand", "chest", "head"; recorded at the frame's MuJoCo site) or "com" (the
            centre of mass, MuJoCo's ``subtree_com`` of the base, as ``Recording.com``).
        controller: QP gains and weights.
        config: timing and termination settings.
    """

    def __init__(
        self,
        robot: RobotAssets,
        tasks: tuple[str, ...],
        controller: ControllerConfig | None = None,
        config: SimulationConfig | None = None,
    ) -> None:
        check_task_keys(robot, tuple(tasks))
        self.robot = robot
        self.tasks = tuple(tasks)
        self.config = config or SimulationConfig()
        self.controller_config = controller or ControllerConfig()
        self.model = robot.mujoco_model(
            timestep=self.config.physics_dt, friction=self.config.friction
        )
        #: The waist height below which the episode is a fall [m].
        self.fall_height = (
            robot.fall_height if self.config.fall_height is None else self.config.fall_height
        )
        self.data = mujoco.MjData(self.model)
        self.smap = state_map(self.model, robot.joint_names)
        self.controller = WholeBodyController(
            robot, self.controller_config, self.tasks, self.config.control_period
        )
        m = self.model
        frames, contact_frames = robot.frames, robot.contact_frames
        # Rows of the recording: frame tasks read their site, a CoM task the base's subtree CoM.
        self._frame_rows = np.array(
            [i for i, key in enumerate(self.tasks) if key != COM_KEY], dtype=int
        )
        self._com_rows = np.array(
            [i for i, key in enumerate(self.tasks) if key == COM_KEY], dtype=int
        )
        self._task_sites = np.array(
            [m.site(frames[key]).id for key in self.tasks if key != COM_KEY], dtype=int
        )
        self._foot_sites = np.array([m.site(contact_frames[s]).id for s in SIDES])
        self._waist_site = m.site(robot.base_frame).id
        self._torso_qpos = np.array([m.joint(n).qposadr[0] for n in robot.torso_joints])
        self.torso_range = np.array([m.joint(n).range for n in robot.torso_joints], dtype=float)
        foot_bodies = [m.site_bodyid[i] for i in self._foot_sites]
        self._foot_of_geom = np.full(m.ngeom, -1, dtype=int)  # geom id -> 0 left, 1 right, -1
        for k, body in enumerate(foot_bodies):
            self._foot_of_geom[m.geom_bodyid == body] = k
        hinges = np.flatnonzero(m.jnt_type == mujoco.mjtJoint.mjJNT_HINGE)
        self._joint_qpos = m.jnt_qposadr[hinges].astype(int)
        self._joint_range = m.jnt_range[hinges].astype(float)
        self._torque_limit = np.abs(m.actuator_ctrlrange[:, 1]).astype(float)
        self._q = np.zeros(m.nq)
        self._v = np.zeros(m.nv)
        self.reset()
        #: Each task's point in the standing pose [m], (n_tasks, 3).
        self.task_start = np.zeros((len(self.tasks), 3))
        self._read_points(self.task_start)

    def _read_points(self, out: np.ndarray) -> None:
        """Write each task's current point (site or CoM) into ``out`` (n_tasks, 3)."""
        d = self.data
        out[self._frame_rows] = d.site_xpos[self._task_sites]
        if self._com_rows.size:
            out[self._com_rows] = d.subtree_com[1]

    def reset(self, start: np.ndarray | None = None) -> None:
        """Put the robot back in its standing pose at rest (no model is rebuilt).

        Args:
            start: None, or a configuration (pinocchio order, (nq,)) to start from at rest
                instead; the standing task's targets (waist height, pelvis orientation, CoM
                over the feet, feet) stay the standing pose's.
        """
        d = self.data
        mujoco.mj_resetData(self.model, d)
        self.smap.to_mujoco(self.robot.q0, np.zeros(self.model.nv), d.qpos, d.qvel)
        mujoco.mj_forward(self.model, d)
        self.smap.to_pinocchio(d.qpos, d.qvel, self._q, self._v)
        self.controller.reset(self._q, self._v)
        if start is not None:
            start = np.asarray(start, dtype=float)
            if start.shape != self._q.shape or not np.all(np.isfinite(start)):
                raise ValueError(
                    f"start has shape {start.shape} (finite: {bool(np.all(np.isfinite(start)))}),"
                    f" expected a finite configuration of shape {self._q.shape}"
                )
            self.smap.to_mujoco(start, np.zeros(self.model.nv), d.qpos, d.qvel)
            mujoco.mj_forward(self.model, d)
            self.smap.to_pinocchio(d.qpos, d.qvel, self._q, self._v)
            self.controller.restart_from(self._q, self._v)

    def n_ticks(self, duration: float) -> int:
        """Control ticks in an episode whose motion lasts ``duration`` [s] after the settle."""
        return round((self.config.settle + duration) / self.config.control_period)

    def tick_times(self, duration: float) -> np.ndarray:
        """Motion time [s] of each control tick, (n_ticks,); negative during the settle."""
        n = self.n_ticks(duration)
        return np.arange(n) * self.config.control_period - self.config.settle

    def _contact_forces(self, out: np.ndarray, contacts: np.ndarray) -> None:
        # Elliptic cones: a contact's first constraint row is its normal force, so the per-foot
        # totals come from one gather instead of a mj_contactForce call per contact.
        d = self.data
        out[:] = 0.0
        if d.ncon == 0:
            return
        con = d.contact
        foot = np.maximum(self._foot_of_geom[con.geom1], self._foot_of_geom[con.geom2])
        ok = (foot >= 0) & (con.efc_address >= 0)
        force = d.efc_force[con.efc_address[ok]]
        np.add.at(out, foot[ok], force)
        m = min(len(force), MAX_CONTACTS)
        contacts[:m, :2] = con.pos[ok, :2][:m]
        contacts[:m, 2] = force[:m]

    def _check_references(
        self, references: np.ndarray, deactivation: dict | None
    ) -> tuple[np.ndarray, dict]:
        """The references as a float array and the deactivations, checked (see :meth:`rollout`)."""
        refs = np.asarray(references, dtype=float)
        n_tasks = len(self.tasks)
        if refs.ndim != 4 or refs.shape[0] != n_tasks or refs.shape[2:] != (3, 3):
            raise ValueError(
                f"references have shape {refs.shape}, expected (n_tasks={n_tasks}, n_ticks, 3, 3)"
            )
        if not np.all(np.isfinite(refs)):
            bad = np.argwhere(~np.isfinite(refs))[0]
            raise ValueError(f"references contain a non-finite value at index {tuple(bad)}")
        deactivation = deactivation or {}
        unknown = sorted(set(deactivation) - set(self.tasks))
        if unknown:
            raise ValueError(f"deactivation for unknown task(s) {unknown}; tasks: {self.tasks}")
        return refs, deactivation

    def _new_recording(self, refs: np.ndarray) -> Recording:
        """An empty recording for these references (n_tasks, n_ticks, 3, 3)."""
        n_tasks, n = refs.shape[:2]
        cfg = self.config
        return Recording(
            t=np.arange(n) * cfg.control_period - cfg.settle,
            tasks=self.tasks,
            position=np.zeros((n_tasks, n, 3)),
            reference=refs[:, :, 0, :].copy(),
            active=np.ones((n_tasks, n), dtype=bool),
            deactivated_at=dict.fromkeys(self.tasks),
            torso=np.zeros((n, 3)),
            com=np.zeros((n, 3)),
            waist=np.zeros((n, 3)),
            feet=np.zeros((2, n, 3)),
            contact_force=np.zeros((n, 2)),
            qpos=np.zeros((n, self.model.nq)),
            contacts=np.zeros((n, MAX_CONTACTS, 3)),
            tau=np.zeros((n, self.model.nu)),
            torque_limit=self._torque_limit.copy(),
            joint_qpos=self._joint_qpos.copy(),
            joint_range=self._joint_range.copy(),
            n_planned=n,
            torso_range=self.torso_range.copy(),
        )

    def rollout(
        self,
        references: np.ndarray,
        *,
        deactivation: dict[str, tuple[float, float, np.ndarray]] | None = None,
        start: np.ndarray | None = None,
    ) -> Recording:
        """Run one episode from the standing pose (or from ``start``, see :meth:`reset`).

        Args:
            references: per task, per tick, position, velocity and acceleration [m, m/s, m/s^2],
                shape (n_tasks, n_ticks, 3, 3) (last axis: x, y, z; third axis: p, v, a).
            deactivation: per task key, ``(end_time, margin, goal)``: once motion time >=
                end_time [s] and the task's point is within margin [m] of goal (3,) [m], the task
                ramps out of the QP and stops counting in the cost.
            start: None, or the configuration to start from (see :meth:`reset`).

        Returns:
            The recording (cut at the last tick run if the episode ended early).

        Raises:
            ValueError: wrong shape or non-finite references (before anything is simulated).
        """
        refs, deactivation = self._check_references(references, deactivation)
        n_tasks, n = refs.shape[:2]
        cfg = self.config
        rec = self._new_recording(refs)
        t = rec.t
        self.reset(start)
        m, d, smap, ctrl = self.model, self.data, self.smap, self.controller
        q, v = self._q, self._v
        deact = [deactivation.get(key) for key in self.tasks]
        ramp_start = [None] * n_tasks
        ramp = max(self.controller_config.deactivation_ramp, 1e-9)
        weight = self.controller_config.hand_weight
        substeps = cfg.substeps
        cos_tilt = np.cos(cfg.fall_tilt)
        fall_height = self.fall_height
        t_qp = t_phys = 0.0
        start = time.perf_counter()
        last = n
        for k in range(n):
            # mj_step leaves positions computed before its integration: bring frames and CoM up
            # to date with qpos, so the recording matches the state the QP sees.
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            smap.to_pinocchio(d.qpos, d.qvel, q, v)
            points = rec.position[:, k]
            self._read_points(points)
            rec.torso[k] = d.qpos[self._torso_qpos]
            rec.com[k] = d.subtree_com[1]
            rec.waist[k] = d.site_xpos[self._waist_site]
            rec.feet[:, k] = d.site_xpos[self._foot_sites]
            rec.qpos[k] = d.qpos
            self._contact_forces(rec.contact_force[k], rec.contacts[k])
            if not (np.isfinite(q).all() and np.isfinite(v).all()):
                rec.termination_reason = "non_finite"
                last = k
                break
            waist_z = rec.waist[k, 2]
            if waist_z < fall_height or d.site_xmat[self._waist_site][8] < cos_tilt:
                rec.fell = True
                rec.termination_reason = "fall"
                last = k
                break
            for i, key in enumerate(self.tasks):
                if ramp_start[i] is not None:
                    # Ramping out: the task no longer counts in the cost from its deactivation tick.
                    rec.active[i, k] = False
                    frac = min((t[k] - ramp_start[i]) / ramp, 1.0)
                    ctrl.set_task_weight(key, weight * (1.0 - frac))
                    continue
                if deact[i] is not None:
                    end_time, margin, goal = deact[i]
                    if t[k] >= end_time - 1e-9 and np.linalg.norm(points[i] - goal) < margin:
                        # This tick stays active: it is the task's last one in the cost.
                        ramp_start[i] = t[k]
                        rec.deactivated_at[key] = k
                ctrl.set_task_reference(key, refs[i, k, 0], refs[i, k, 1], refs[i, k, 2])
            t0 = time.perf_counter()
            tau = ctrl.solve(q, v)
            t1 = time.perf_counter()
            t_qp += t1 - t0
            if tau is None:
                rec.qp_failures += 1
                rec.termination_reason = "qp_failure"
                rec.qp_failure_detail = ctrl.last_failure
                last = k + 1
                break
            d.ctrl[smap.mj_ctrl] = tau
            rec.tau[k] = d.ctrl
            for _ in range(substeps):
                mujoco.mj_step(m, d)
            t_phys += time.perf_counter() - t1
        wall = time.perf_counter() - start
        rec.joint_limit_relaxations = ctrl.joint_limit_relaxations
        if last < n:
            _truncate(rec, last)
        rec.wall_time = wall
        rec.timing = {"qp": t_qp, "physics": t_phys, "glue": wall - t_qp - t_phys}
        return rec


def _truncate(rec: Recording, n: int) -> None:
    rec.t = rec.t[:n]
    rec.position = rec.position[:, :n]
    rec.reference = rec.reference[:, :n]
    rec.active = rec.active[:, :n]
    rec.torso = rec.torso[:n]
    rec.com = rec.com[:n]
    rec.waist = rec.waist[:n]
    rec.feet = rec.feet[:, :n]
    rec.contact_force = rec.contact_force[:n]
    rec.qpos = rec.qpos[:n]
    rec.contacts = rec.contacts[:n]
    rec.tau = rec.tau[:n]
