"""The per-tick rollout: MuJoCo physics driven by the placo QP, recorded for the cost.

Timeline of an episode (docs/model.md, "Timeline of an episode"): a settle period (tasks hold
their start, not part of the cost), then the motion, where motion time t = 0 is the start of
every task, then a hold period after the longest task. Physics runs every ``physics_dt``; the
QP runs every ``control_period`` (zero-order hold of torques in between); the state is recorded
at every control tick, at the instant the controller measures it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from mtof_gym.control.controller import ControllerConfig, WholeBodyController, check_task_keys
from mtof_gym.robots.assets import RobotAssets
from mtof_gym.robots.spec import COM_KEY, SIDES
from mtof_gym.sim.state_map import state_map

__all__ = [
    "MAX_CONTACTS",
    "TORSO_COLUMNS",
    "Recording",
    "SimulationConfig",
    "Simulator",
]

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
        reuse_settle: simulate the settle period once per set of task starts and start later
            episodes from a copy of its end state (the same recording to the bit, faster).
    """

    physics_dt: float = 1e-3
    control_period: float = 2e-3
    settle: float = 0.5
    fall_height: float | None = None
    fall_tilt: float = 0.7
    friction: float = 1.0
    reuse_settle: bool = True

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
        settle_reused: the settle period was not simulated: the episode started from the
            kept end state of an earlier one (``SimulationConfig.reuse_settle``).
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
    settle_reused: bool = False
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
        robot: assets from :func:`mtof_gym.robots.assets.assets`.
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
        # One gather per tick reads every site the recording needs: the frame tasks' (in task
        # order), the two feet, the waist (last).
        frame_ids = [m.site(frames[key]).id for key in self.tasks if key != COM_KEY]
        self._site_ids = np.array([*frame_ids, *self._foot_sites, self._waist_site], dtype=int)
        rows = iter(range(len(frame_ids)))
        #: Per task, its row in the site gather, or -1 for the CoM.
        self._point_rows = [-1 if key == COM_KEY else next(rows) for key in self.tasks]
        self._settled: dict[bytes, _Settled] = {}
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

    def rollout(
        self,
        references: np.ndarray,
        *,
        deactivation: dict[str, tuple[float, float, np.ndarray]] | None = None,
        start: np.ndarray | None = None,
    ) -> Recording:
        """Run one episode from the standing pose (or from ``start``, see :meth:`reset`).

        The settle period (motion time < 0) is the same for every episode whose references
        rest at the same starts: it is simulated once, and later episodes start from a copy of
        its end state (MuJoCo's whole ``MjData`` and the controller's torque memory), which
        gives the same recording to the bit (``SimulationConfig.reuse_settle``).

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
        n = refs.shape[1]
        buf = _Ticks(self, n)
        clock = time.perf_counter()
        self.reset(start)
        n_settle = int(np.count_nonzero(buf.t < 0.0))
        key = None
        if start is None and self.config.reuse_settle and 0 < n_settle < n:
            key = refs[:, :n_settle].tobytes()
        first = 0
        saved = self._settled.get(key) if key is not None else None
        if saved is not None:
            first = saved.restore(self, buf)
            buf.settle_reused = True
        last = self._run(buf, refs, deactivation, first, n_settle if key and saved is None else n)
        if key is not None and saved is None and last == n_settle and buf.reason is None:
            self._remember(key, _Settled.take(self, buf))
            last = self._run(buf, refs, deactivation, n_settle, n)
        buf.wall = time.perf_counter() - clock
        return buf.recording(self, refs, last)

    def _remember(self, key: bytes, settled: _Settled) -> None:
        if len(self._settled) >= _SETTLED_KEPT:
            self._settled.pop(next(iter(self._settled)))
        self._settled[key] = settled

    def _run(self, buf: _Ticks, refs, deactivation: dict, first: int, stop: int) -> int:
        """Control ticks ``first`` to ``stop - 1``; returns the number of ticks recorded."""
        m, d, smap, ctrl = self.model, self.data, self.smap, self.controller
        q, v = self._q, self._v
        deact = [deactivation.get(key) for key in self.tasks]
        watched = any(entry is not None for entry in deact)
        substeps = self.config.substeps
        cos_tilt, fall_height = np.cos(self.config.fall_tilt), self.fall_height
        sites, site_ids = buf.sites, self._site_ids
        waist_row, waist_site = len(site_ids) - 1, self._waist_site
        # MjData's fixed-size arrays, looked up once: views that stay valid for the whole
        # rollout (a step, a reset or a copy of the data writes into them, never moves them).
        qpos, qvel, ctrl_in = d.qpos, d.qvel, d.ctrl
        site_xpos, site_xmat, com, base_xmat = d.site_xpos, d.site_xmat, d.subtree_com[1], d.xmat[1]
        mj_ctrl, set_references, solve = smap.mj_ctrl, ctrl.set_references, ctrl.solve
        step1, step2, step = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_step
        perf, t_qp, t_physics = time.perf_counter, 0.0, 0.0
        try:
            for k in range(first, stop):
                buf.read_contacts(d, k)  # those of the last physics step, with their forces
                # mj_step leaves positions computed before its integration: mj_step1 brings
                # frames and CoM up to date with qpos (so the recording matches the state the
                # QP sees) as the first half of the next physics step, which mj_step2 ends once
                # the torques are set (the two halves are mj_step, to the bit).
                t0 = perf()
                step1(m, d)
                t_physics += perf() - t0
                site_xpos.take(site_ids, axis=0, out=sites[k])
                buf.com[k] = com
                buf.qpos[k] = qpos
                # A finite velocity integrates to a finite configuration: one check covers both.
                if not math.isfinite(qvel @ qvel):
                    buf.reason = "non_finite"
                    return k
                if sites[k, waist_row, 2] < fall_height or site_xmat[waist_site, 8] < cos_tilt:
                    buf.reason = "fall"
                    return k
                smap.to_pinocchio(qpos, qvel, q, v, base_xmat)
                set_references(
                    refs[:, k], self._deactivation_tick(buf, k, deact) if watched else None
                )
                t0 = perf()
                tau = solve(q, v)
                t1 = perf()
                t_qp += t1 - t0
                if tau is None:
                    buf.reason = "qp_failure"
                    buf.failure = ctrl.last_failure
                    return k + 1
                ctrl_in[mj_ctrl] = tau
                buf.tau[k] = ctrl_in
                step2(m, d)
                for _ in range(substeps - 1):
                    step(m, d)
                t_physics += perf() - t1
            return stop
        finally:
            buf.t_qp += t_qp
            buf.t_physics += t_physics

    def _deactivation_tick(self, buf: _Ticks, k: int, deact: list) -> list[bool]:
        """Deactivation at tick ``k``: ramp out the tasks already deactivated, and deactivate
        those that meet their condition now. Returns, per task, whether it keeps its last
        reference (ramping out since an earlier tick)."""
        frozen = [start is not None for start in buf.ramp_start]
        ctrl, cfg, t = self.controller, self.controller_config, buf.t[k]
        for i, key in enumerate(self.tasks):
            if frozen[i]:
                # Ramping out: the task no longer counts in the cost from its deactivation.
                buf.active[i, k] = False
                frac = min((t - buf.ramp_start[i]) / max(cfg.deactivation_ramp, 1e-9), 1.0)
                ctrl.set_task_weight(key, cfg.hand_weight * (1.0 - frac))
            elif deact[i] is not None:
                end_time, margin, goal = deact[i]
                row = self._point_rows[i]
                point = buf.sites[k, row] if row >= 0 else self.data.subtree_com[1]
                if t >= end_time - 1e-9 and np.linalg.norm(point - goal) < margin:
                    # This tick stays active: it is the task's last one in the cost, and its
                    # reference is this tick's.
                    buf.ramp_start[i] = t
                    buf.deactivated_at[key] = k
        return frozen


#: Settle end states kept per simulator (one per set of task starts; a scenario has one).
_SETTLED_KEPT = 4
#: Contacts read per tick (a box sole on the floor makes 4; the recording keeps MAX_CONTACTS).
_RAW_CONTACTS = 2 * MAX_CONTACTS


class _Ticks:
    """The per-tick buffers of one rollout, filled with as few operations per tick as possible
    and turned into a :class:`Recording` once at the end."""

    def __init__(self, sim: Simulator, n: int) -> None:
        cfg, n_tasks = sim.config, len(sim.tasks)
        self.t = np.arange(n) * cfg.control_period - cfg.settle
        self.sites = np.zeros((n, len(sim._site_ids), 3))
        self.com = np.zeros((n, 3))
        self.qpos = np.zeros((n, sim.model.nq))
        self.tau = np.zeros((n, sim.model.nu))
        self.active = np.ones((n_tasks, n), dtype=bool)
        # Raw contacts: both geoms (a sentinel geom id with no foot for unused slots), the
        # constraint row of the normal force, its value, and the contact point's x, y.
        self.sentinel = sim.model.ngeom
        self.geoms = np.full((n, _RAW_CONTACTS, 2), self.sentinel, dtype=int)
        self.address = np.full((n, _RAW_CONTACTS), -1, dtype=int)
        self.force = np.zeros((n, _RAW_CONTACTS))
        self.xy = np.zeros((n, _RAW_CONTACTS, 2))
        self.ramp_start: list[float | None] = [None] * n_tasks
        self.deactivated_at: dict[str, int | None] = dict.fromkeys(sim.tasks)
        self.reason: str | None = None
        self.failure: tuple[str, ...] = ()
        self.t_qp = self.t_physics = self.wall = 0.0
        self.settle_reused = False

    def read_contacts(self, d: mujoco.MjData, k: int) -> None:
        """The contacts of the last physics step and their normal forces, at tick ``k``
        (elliptic cones: a contact's first constraint row is its normal force)."""
        nc = d.ncon
        if nc == 0:
            return
        if nc > _RAW_CONTACTS:
            nc = _RAW_CONTACTS
        con = d.contact
        address = con.efc_address[:nc]
        d.efc_force.take(address, out=self.force[k, :nc])
        self.address[k, :nc] = address
        self.geoms[k, :nc] = con.geom[:nc]
        self.xy[k, :nc] = con.pos[:nc, :2]

    def recording(self, sim: Simulator, refs: np.ndarray, n: int) -> Recording:
        """The recording of the first ``n`` ticks of references ``refs``."""
        n_planned = len(self.t)
        sites = self.sites[:n]
        n_frames = len(sim._site_ids) - 3
        position = np.zeros((len(sim.tasks), n, 3))
        for i, row in enumerate(sim._point_rows):
            position[i] = sites[:, row] if row >= 0 else self.com[:n]
        foot_of_geom = np.append(sim._foot_of_geom, -1)  # the sentinel geom: no foot
        foot = foot_of_geom[self.geoms[:n]].max(axis=2)  # (n, raw)
        ok = (foot >= 0) & (self.address[:n] >= 0)
        force = np.where(ok, self.force[:n], 0.0)
        contact_force = np.stack([(force * (foot == s)).sum(axis=1) for s in (0, 1)], axis=1)
        order = np.argsort(~ok, axis=1, kind="stable")[:, :MAX_CONTACTS]
        contacts = np.zeros((n, MAX_CONTACTS, 3))
        contacts[:, :, :2] = np.take_along_axis(self.xy[:n], order[..., None], axis=1)
        contacts[:, :, 2] = np.take_along_axis(force, order, axis=1)
        qpos = self.qpos[:n]
        wall = self.wall
        return Recording(
            t=self.t[:n].copy(),
            tasks=sim.tasks,
            position=position,
            reference=refs[:, :n, 0, :].copy(),
            active=self.active[:, :n].copy(),
            deactivated_at=dict(self.deactivated_at),
            torso=qpos[:, sim._torso_qpos],
            com=self.com[:n].copy(),
            waist=sites[:, -1].copy(),
            feet=sites[:, n_frames : n_frames + 2].transpose(1, 0, 2).copy(),
            contact_force=contact_force,
            qpos=qpos.copy(),
            contacts=contacts,
            tau=self.tau[:n].copy(),
            torque_limit=sim._torque_limit.copy(),
            joint_qpos=sim._joint_qpos.copy(),
            joint_range=sim._joint_range.copy(),
            n_planned=n_planned,
            fell=self.reason == "fall",
            qp_failures=int(self.reason == "qp_failure"),
            termination_reason=self.reason,
            qp_failure_detail=self.failure,
            joint_limit_relaxations=sim.controller.joint_limit_relaxations,
            torso_range=sim.torso_range.copy(),
            settle_reused=self.settle_reused,
            wall_time=wall,
            timing={
                "qp": self.t_qp,
                "physics": self.t_physics,
                "glue": wall - self.t_qp - self.t_physics,
            },
        )


@dataclass
class _Settled:
    """The end of a settle period: MuJoCo's whole data, the controller's memory from tick to
    tick, and the settle's recorded rows."""

    data: mujoco.MjData
    tau_prev: np.ndarray
    relaxations: int
    rows: dict[str, np.ndarray]

    _ROWS = ("sites", "com", "qpos", "tau", "geoms", "address", "force", "xy")

    @classmethod
    def take(cls, sim: Simulator, buf: _Ticks) -> _Settled:
        n = int(np.count_nonzero(buf.t < 0.0))
        data = mujoco.MjData(sim.model)
        mujoco.mj_copyData(data, sim.model, sim.data)
        rows = {name: getattr(buf, name)[:n].copy() for name in cls._ROWS}
        ctrl = sim.controller
        return cls(data, ctrl.torque_memory.copy(), ctrl.joint_limit_relaxations, rows)

    def restore(self, sim: Simulator, buf: _Ticks) -> int:
        """Put the simulator and the buffers at the end of the settle; returns its tick count."""
        mujoco.mj_copyData(sim.data, sim.model, self.data)
        sim.controller.torque_memory[:] = self.tau_prev
        sim.controller.joint_limit_relaxations = self.relaxations
        for name, rows in self.rows.items():
            getattr(buf, name)[: len(rows)] = rows
        return len(self.rows["com"])
