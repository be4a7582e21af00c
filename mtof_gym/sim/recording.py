"""What a rollout records, one row per control tick (:class:`Recording`), and the per-tick
buffers it is filled from (:class:`TickBuffer`).

The buffers read the simulator they are made for (``sim``: a
:class:`~mtof_gym.sim.simulator.Simulator`) by its attributes only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from mtof_gym.robots.spec import SIDES

__all__ = ["MAX_CONTACTS", "TORSO_COLUMNS", "Recording", "TickBuffer"]

#: Column names of the recorded torso angles: the robot file's ``torso_joints`` (the iCub's
#: torso, the G1's waist), always in the order pitch, roll, yaw.
TORSO_COLUMNS = ("torso_pitch", "torso_roll", "torso_yaw")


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


#: Contacts read per tick (a box sole on the floor makes 4; the recording keeps MAX_CONTACTS).
_RAW_CONTACTS = 2 * MAX_CONTACTS


class TickBuffer:
    """The per-tick buffers of one rollout, filled with as few operations per tick as possible
    and turned into a :class:`Recording` once at the end."""

    def __init__(self, sim, n: int) -> None:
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

    def recording(self, sim, refs: np.ndarray, n: int) -> Recording:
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
