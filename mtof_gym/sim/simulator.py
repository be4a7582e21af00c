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
from dataclasses import dataclass

import mujoco
import numpy as np

from mtof_gym.control.controller import ControllerConfig, WholeBodyController, check_task_keys
from mtof_gym.errors import InvalidArgument
from mtof_gym.robots.assets import RobotAssets
from mtof_gym.robots.spec import COM_KEY, SIDES
from mtof_gym.sim.recording import Recording, TickBuffer
from mtof_gym.sim.settle import SETTLED_KEPT, Settled
from mtof_gym.sim.state_map import state_map

__all__ = ["SimulationConfig", "Simulator"]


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
                raise InvalidArgument(f"{name}={value!r} must be a positive finite time [s]")
        ratio = self.control_period / self.physics_dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise InvalidArgument(
                f"control_period={self.control_period!r} must be a positive multiple of "
                f"physics_dt={self.physics_dt!r}"
            )
        if not (np.isfinite(self.settle) and self.settle >= 0):
            raise InvalidArgument(f"settle={self.settle!r} must be a finite time >= 0 [s]")
        if self.fall_height is not None and not np.isfinite(self.fall_height):
            raise InvalidArgument(
                f"fall_height={self.fall_height!r} must be a finite height [m] or None"
            )

    @property
    def substeps(self) -> int:
        """Physics steps per control tick."""
        return round(self.control_period / self.physics_dt)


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
        self._settled: dict[bytes, Settled] = {}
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
                raise InvalidArgument(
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
            raise InvalidArgument(
                f"references have shape {refs.shape}, expected (n_tasks={n_tasks}, n_ticks, 3, 3)"
            )
        if not np.all(np.isfinite(refs)):
            bad = np.argwhere(~np.isfinite(refs))[0]
            raise InvalidArgument(f"references contain a non-finite value at index {tuple(bad)}")
        deactivation = deactivation or {}
        unknown = sorted(set(deactivation) - set(self.tasks))
        if unknown:
            raise InvalidArgument(
                f"deactivation for unknown task(s) {unknown}; tasks: {self.tasks}"
            )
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
        buf = TickBuffer(self, n)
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
            self._remember(key, Settled.take(self, buf))
            last = self._run(buf, refs, deactivation, n_settle, n)
        buf.wall = time.perf_counter() - clock
        return buf.recording(self, refs, last)

    def _remember(self, key: bytes, settled: Settled) -> None:
        if len(self._settled) >= SETTLED_KEPT:
            self._settled.pop(next(iter(self._settled)))
        self._settled[key] = settled

    def _run(self, buf: TickBuffer, refs, deactivation: dict, first: int, stop: int) -> int:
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

    def _deactivation_tick(self, buf: TickBuffer, k: int, deact: list) -> list[bool]:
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
