"""Weighted-sum QP whole-body controller (TBRC, paper eq. 1 to 3) on ``placo.DynamicsSolver``.

One call per control tick maps the measured state and the references of the active tasks to
joint torques. The QP (placo) has as decision variables the accelerations, the contact wrenches of
both feet and, implicitly through the equation of motion, the torques; it enforces joint and
torque limits and unilateral, friction-coned, rectangular foot contacts.

Tasks, all soft (weighted) except the feet:
- the scenario's tasks, weight 1.0 each, PD tracking of the DMP references with position,
  velocity and acceleration fed forward: ``xdd* = xdd_ref + kp e + kd de``; a position task on
  a frame of the robot file's ``[frames]`` (the palms, the chest, the head), or a 3-D CoM task
  (docs/model.md, "Task kinds"), each keyed by its task key (the frame's ``[frames]`` key, or
  "com");
- the standing task, in three parts with the same weights in every scenario: waist (the robot
  file's base link, the iCub's ``root_link``) height, CoM x-y over the middle of the feet,
  pelvis orientation; a scenario's CoM task replaces the CoM x-y part;
- a low-weight joint-space regularisation (footnote 3 of the paper; not part of the cost);
- both feet: hard frame tasks holding the initial contact poses, each carrying a planar contact.

What holds the idle robot up (measured by ``benchmarks/regularisation.py``): every low-weight
term of the QP must have its optimum at rest, or the joints that no task constrains (torso, arms)
drift in proportion to its gradient. placo's default torque cost ``||tau||^2`` does not (an idle
robot lowers its joint torques by folding the torso onto a stop); nor do stiff foot tasks
(MuJoCo's soft floor lets the soles sink a fraction of a millimetre, and a stiff foot task turns
that into a persistent acceleration demand); nor does a contact-force regularisation heavier
than about 1e-7 (it asks the CoM to sink). So the shipped controller:

- penalises the *change* of torque from one tick to the next (``torque_reference="previous"``):
  zero at any static equilibrium, and it spreads new accelerations by inertia, as a torque cost
  does;
- damps the joints without an attractor (path dependence, as in the paper);
- holds the feet with zero-acceleration (damping-only) contact tasks;
- regularises the contact wrenches with a tiny weight, so that the QP stays strictly convex;
- pushes the torso joints away from their stops, only within 0.15 rad of them.
"""

from __future__ import annotations

import collections
from contextlib import contextmanager
from dataclasses import dataclass, fields

import numpy as np

from .robot import RobotAssets, build_placo_robot, import_placo
from .robots import COM_KEY

__all__ = [
    "CONSTRAINT_FAMILIES",
    "CONTROLLER_VARIANTS",
    "REGULARISATIONS",
    "SHIPPED_VARIANT",
    "TORQUE_REFERENCES",
    "ControllerConfig",
    "WholeBodyController",
]

#: Valid joint-space regularisations; see :class:`ControllerConfig`.
REGULARISATIONS = ("damping", "posture", "torque")
#: What the torque regularisation pulls the torques towards; see :class:`ControllerConfig`.
TORQUE_REFERENCES = ("zero", "previous")
#: Constraint families of the QP, as named in failure diagnoses (``Recording.qp_failure_detail``).
CONSTRAINT_FAMILIES = ("joint_limits", "torque_limits", "contacts")


@dataclass(frozen=True)
class ControllerConfig:
    """Gains and weights of the QP; the same for every scenario (docs/controller.md).

    Attributes:
        hand_kp: stiffness of the scenario's tasks (palms, other frames, CoM; the name is the
            palms') [1/s^2]; kd = 2 sqrt(kp) unless ``hand_kd`` is given.
        hand_kd: their damping [1/s], or None for critical damping.
        hand_weight: weight of each of the scenario's tasks (1.0: the point of the method).
        waist_weight: weight of the waist-height part of the standing task.
        com_weight: weight of the CoM x-y part of the standing task (absent when the scenario
            has a CoM task).
        pelvis_weight: weight of the pelvis-orientation part (0 disables it).
        standing_kp: stiffness of the standing parts [1/s^2] (kd critical).
        regularisation: "damping" (joint task, kp 0: damps joint velocities, no attractor),
            "posture" (joint task pulling back to the initial posture with ``posture_kp``) or
            "torque" (placo's torque cost only).
        regularisation_weight: weight of the joint task.
        posture_kp: stiffness of the "posture" attractor [1/s^2].
        joint_kd: damping of the joint task [1/s].
        torque_cost: weight of the squared-torque regularisation ``||tau - tau_ref||^2``.
        torque_reference: ``tau_ref``: "zero" (placo's own torque cost, ``||tau||^2``) or
            "previous" (the torque applied at the previous control tick: a torque-rate cost,
            whose optimum is any static equilibrium, so gravity cannot fold the idle robot).
        contact_regularisation: weight of the squared contact forces and moments (uniqueness of
            the wrench distribution between the two feet; tiny, it moves nothing).
        feet_kp: stiffness of the foot frame tasks [1/s^2]; 0 holds the feet with zero
            acceleration (the contact constraint itself) and no position feedback.
        friction: friction coefficient of the foot contacts in the QP.
        deactivation_ramp: time over which a deactivated task's weight ramps to 0 [s].
        limit_band: joint-limit avoidance acts on a joint of ``limit_joints`` only within this
            distance of one of its stops [rad] (0 disables it).
        limit_weight: weight of the avoidance at the stop; it rises as the square of the depth
            into the band, from 0 at its edge, so that the term is silent elsewhere.
        limit_kp: stiffness pulling a joint inside the band back to the band's edge [1/s^2]
            (kd critical).
        limit_joints: joints with limit avoidance, or None for the robot's torso-like joints
            (its file's ``torso_joints``; the other joints are left to the QP's hard joint-limit
            constraints).
        relax_joint_limits: when the QP is infeasible and dropping placo's joint-limit
            constraints alone makes it feasible (a joint too fast to brake before its stop with
            ``qdd_safe`` and the torque limits), solve it again without them and let the
            simulator's joint stop act, as a real controller with soft joint limits would;
            counted in ``joint_limit_relaxations``. Failures that need more than that stay
            failures (they stand for a fall that has not happened yet).
        feet_weight: None for hard foot tasks, else the weight of soft ones.
    """

    hand_kp: float = 200.0
    hand_kd: float | None = None
    hand_weight: float = 1.0
    waist_weight: float = 1.0
    com_weight: float = 1.0
    pelvis_weight: float = 1.0
    standing_kp: float = 100.0
    regularisation: str = "damping"
    regularisation_weight: float = 1e-3
    posture_kp: float = 50.0
    joint_kd: float = 10.0
    torque_cost: float = 1e-2
    torque_reference: str = "previous"
    contact_regularisation: float = 1e-8
    feet_kp: float = 0.0
    friction: float = 0.9
    deactivation_ramp: float = 0.3
    feet_weight: float | None = None
    joint_limits: bool = True
    torque_limits: bool = True
    qdd_safe: float = 1.0
    relax_joint_limits: bool = True
    limit_band: float = 0.15
    limit_weight: float = 1.0
    limit_kp: float = 50.0
    limit_joints: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if self.regularisation not in REGULARISATIONS:
            raise ValueError(
                f"regularisation={self.regularisation!r} is not valid; expected one of "
                f"{list(REGULARISATIONS)}"
            )
        if self.torque_reference not in TORQUE_REFERENCES:
            raise ValueError(
                f"torque_reference={self.torque_reference!r} is not valid; expected one of "
                f"{list(TORQUE_REFERENCES)}"
            )
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, float) and not np.isfinite(value):
                raise ValueError(f"{f.name}={value!r} must be finite")
            if isinstance(value, float) and value < 0:
                raise ValueError(f"{f.name}={value!r} must be >= 0")

    @classmethod
    def from_dict(cls, values: dict) -> ControllerConfig:
        """Build from a mapping, rejecting unknown keys (the message lists the valid ones)."""
        valid = [f.name for f in fields(cls)]
        unknown = sorted(set(values) - set(valid))
        if unknown:
            raise ValueError(f"unknown controller option(s) {unknown}; valid options: {valid}")
        return cls(
            **{
                k: float(v) if isinstance(v, int) and not isinstance(v, bool) else v
                for k, v in values.items()
            }
        )


#: Named controller variants compared by ``benchmarks/regularisation.py`` (options of
#: :class:`ControllerConfig` that differ from the defaults). :data:`SHIPPED_VARIANT` is the default;
#: the others are the alternatives it is compared with (docs/controller.md).
CONTROLLER_VARIANTS: dict[str, dict] = {
    "torque_rate": {},
    # placo's defaults: its ||tau||^2 cost and stiff feet; no wrench term, no limit avoidance,
    # failed QPs never relaxed (the standing pose is the leaned one, as for every variant).
    "torque_cost_stiff_feet": {
        "torque_reference": "zero",
        "torque_cost": 1e-3,
        "feet_kp": 1e3,
        "contact_regularisation": 0.0,
        "limit_band": 0.0,
        "relax_joint_limits": False,
    },
    # Absolute torque cost made small, heavy joint damping against gravity instead.
    "torque_cost_1e-5_kd50": {"torque_reference": "zero", "torque_cost": 1e-5, "joint_kd": 50.0},
    # Torque-rate cost with a weak posture attractor (not re-anchored).
    "torque_rate_posture_kp2": {"regularisation": "posture", "posture_kp": 2.0},
    # Torque-rate cost with three times the joint damping.
    "torque_rate_kd30": {"joint_kd": 30.0},
    # Torque-rate cost at the weight of placo's default torque cost.
    "torque_rate_1e-3": {"torque_cost": 1e-3},
    # The shipped controller without its joint-limit avoidance on the torso.
    "no_limit_avoidance": {"limit_band": 0.0},
    # Soft feet: the contact tasks weighted instead of hard (the QP may predict a foot moving).
    "soft_feet": {"feet_weight": 1e3},
    # A posture attractor: end states independent of the path, unlike the paper's controller.
    "posture_kp50": {
        "regularisation": "posture",
        "posture_kp": 50.0,
        "joint_kd": 2.0 * float(np.sqrt(50.0)),
    },
}


#: The variant whose options are :class:`ControllerConfig`'s defaults.
SHIPPED_VARIANT = "torque_rate"


class WholeBodyController:
    """The weighted-sum QP for one robot and one set of tasks, built once and reused.

    Args:
        robot: assets from :func:`mtof_gym.robot.assets`.
        config: gains and weights.
        tasks: task keys, in a fixed order: keys of the robot file's ``[frames]`` ("left_hand",
            "right_hand", "chest", "head": a position task on that frame) or "com" (a 3-D CoM
            task, which replaces the standing task's CoM x-y part).
        dt: control period [s] (used by placo's joint-limit constraints).
    """

    def __init__(
        self, robot: RobotAssets, config: ControllerConfig, tasks: tuple[str, ...], dt: float
    ) -> None:
        placo = import_placo()
        check_task_keys(robot, tasks)
        self._base = robot.base_frame
        self._frames = dict(robot.frames)
        self._contact_frames = robot.contact_frames
        self.config = config
        self.tasks = tuple(tasks)
        self.robot = build_placo_robot(robot.urdf)
        self.robot.state.q = robot.q0
        self.robot.update_kinematics()
        solver = placo.DynamicsSolver(self.robot)
        solver.dt = dt
        solver.enable_joint_limits(config.joint_limits)
        solver.enable_torque_limits(config.torque_limits)
        for name in robot.joint_names:
            solver.set_qdd_safe(name, config.qdd_safe)
        self.solver = solver
        self._torque_task = None
        if config.torque_reference == "zero":
            solver.torque_cost = config.torque_cost
        else:
            solver.torque_cost = 0.0
            if config.torque_cost > 0:
                self._torque_task = solver.add_torque_task()
                self._torque_task.configure("torque_rate", "soft", config.torque_cost)
                self._set_torque = self._torque_task.set_torque
        #: The torques of the last solve (the torque-rate cost's reference at the next one):
        #: the only state the controller carries from tick to tick.
        self.torque_memory = np.zeros(len(robot.joint_names))

        self._feet = self._add_feet(robot)

        self._waist = solver.add_position_task(self._base, np.zeros(3))
        self._waist.mask.set_axises("z")
        self._waist.configure("waist_height", "soft", config.waist_weight)
        self._waist.kp = config.standing_kp
        self._com = None
        if COM_KEY not in self.tasks:
            self._com = solver.add_com_task(np.zeros(3))
            self._com.mask.set_axises("xy")
            self._com.configure("com_xy", "soft", config.com_weight)
            self._com.kp = config.standing_kp
        self._pelvis = None
        if config.pelvis_weight > 0:
            self._pelvis = solver.add_orientation_task(self._base, np.eye(3))
            self._pelvis.configure("pelvis_orientation", "soft", config.pelvis_weight)
            self._pelvis.kp = config.standing_kp

        self._joints = None
        if config.regularisation in ("damping", "posture"):
            self._joints = solver.add_joints_task()
            self._joints.configure("regularisation", "soft", config.regularisation_weight)
            self._joints.kp = config.posture_kp if config.regularisation == "posture" else 0.0
            self._joints.kd = config.joint_kd
        self._q0 = np.array(robot.q0)
        self._joint_names = robot.joint_names

        self._tasks = {}
        for key in self.tasks:
            if key == COM_KEY:
                task = solver.add_com_task(np.zeros(3))
            else:
                task = solver.add_position_task(self._frames[key], np.zeros(3))
            task.configure(key, "soft", config.hand_weight)
            task.kp = config.hand_kp
            if config.hand_kd is not None:
                task.kd = config.hand_kd
            self._tasks[key] = task
        self._weights = dict.fromkeys(self.tasks, config.hand_weight)
        self._limits = self._add_limit_avoidance(robot)
        #: Constraint families whose relaxation alone made the last failed QP feasible.
        self.last_failure: tuple[str, ...] = ()
        #: QPs solved without joint limits since the last reset (see ``relax_joint_limits``).
        self.joint_limit_relaxations = 0

    def _add_feet(self, robot: RobotAssets) -> dict:
        """The two foot tasks (damping-only unless ``feet_kp``) with their planar contacts."""
        config, solver = self.config, self.solver
        feet = {}
        for side, contact in robot.contacts.items():
            frame = contact.frame
            task = solver.add_frame_task(frame, self.robot.get_T_world_frame(frame))
            if config.feet_weight is None:
                task.configure(f"{side}_foot", "hard", 1.0, 1.0)
            else:
                task.configure(f"{side}_foot", "soft", config.feet_weight, config.feet_weight)
            task.position().kp = config.feet_kp
            task.orientation().kp = config.feet_kp
            patch = solver.add_planar_contact(task)
            patch.length, patch.width, patch.mu = contact.length, contact.width, config.friction
            patch.weight_forces = config.contact_regularisation
            patch.weight_moments = config.contact_regularisation
            feet[side] = (task, patch)
        return feet

    def _add_limit_avoidance(self, robot: RobotAssets) -> list:
        """One joints task per ``limit_joints`` joint, silent until it comes near a stop."""
        config, solver = self.config, self.solver
        limits = []  # (name, v index, lower, upper, task, weight)
        if config.limit_band > 0 and config.limit_weight > 0:
            model = self.robot.model
            limit_joints = (
                robot.torso_joints if config.limit_joints is None else config.limit_joints
            )
            for name in limit_joints:
                if name not in robot.joint_names:
                    raise ValueError(
                        f"limit_joints: unknown joint {name!r}; expected names among "
                        f"{list(robot.joint_names)}"
                    )
                i = robot.joint_names.index(name)
                task = solver.add_joints_task()
                task.set_joint(name, float(robot.q0[7 + i]))
                task.configure(f"limit_{name}", "soft", 0.0)
                task.kp = config.limit_kp
                lo = float(model.lowerPositionLimit[7 + i])
                hi = float(model.upperPositionLimit[7 + i])
                limits.append([name, 7 + i, lo, hi, task, 0.0])
        return limits

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Set the initial state and freeze the standing targets at their initial values.

        The waist height and pelvis orientation are held where they start; the CoM x-y target is
        the midpoint of the two foot contact frames (without a CoM task); the feet are held in
        place; each task holds its point where it is until its first reference.
        """
        self._set_state(q, v)
        for entry in self._limits:
            entry[4].configure(f"limit_{entry[0]}", "soft", 0.0)
            entry[5] = 0.0
        robot = self.robot
        for side, (task, _) in self._feet.items():
            task.T_world_frame = robot.get_T_world_frame(self._contact_frames[side])
        self._waist.target_world = robot.get_T_world_frame(self._base)[:3, 3]
        if self._com is not None:
            feet = [robot.get_T_world_frame(self._contact_frames[s])[:3, 3] for s in self._feet]
            com_target = robot.com_world()
            com_target[:2] = np.mean(feet, axis=0)[:2]
            self._com.target_world = com_target
        if self._pelvis is not None:
            self._pelvis.R_world_frame = robot.get_T_world_frame(self._base)[:3, :3]
        if self._joints is not None:
            self._joints.set_joints(
                {name: float(q[7 + i]) for i, name in enumerate(self._joint_names)}
            )
        for key in self.tasks:
            self.set_task_weight(key, self.config.hand_weight)
        # The static torque must not see the previous episode's last targets.
        self._hold_here()
        self.last_failure = ()
        self.joint_limit_relaxations = 0

    def restart_from(self, q: np.ndarray, v: np.ndarray) -> None:
        """Move the controller to another state, keeping the standing targets of :meth:`reset`.

        Each task holds its point where it now is until its next reference, and the torque-rate
        cost starts from the torques that hold this state. Used to test whether a configuration
        is an equilibrium of the controller (``mtof_gym.analysis.hold_configuration``).

        Args:
            q: pinocchio configuration (nq,).
            v: pinocchio velocity (nv,).
        """
        self._set_state(q, v)
        self._hold_here()

    def _hold_here(self) -> None:
        """Each task holds its point where it is until its next reference, and the torque-rate
        cost starts from the torques that hold the current state."""
        for key in self.tasks:
            self.set_task_reference(key, self.task_position(key), np.zeros(3), np.zeros(3))
        if self._torque_task is not None:
            self.torque_memory[:] = self._static_torque()

    def _static_torque(self) -> np.ndarray:
        """Torques holding the initial state, for the torque-rate cost's first tick.

        One solve with placo's ``||tau||^2`` cost in place of the torque-rate cost, then one
        with the torque-rate cost from that solution (the standing state is static, so both
        are close to gravity compensation).
        """
        solver, task, weight = self.solver, self._torque_task, self.config.torque_cost
        task.configure("torque_rate", "soft", 0.0)
        solver.torque_cost = weight
        result = solver.solve(False)
        solver.torque_cost = 0.0
        task.configure("torque_rate", "soft", weight)
        if not result.success:
            return np.zeros_like(self.torque_memory)
        tau = np.asarray(result.tau)[6:]
        self._set_torque_reference(tau)
        result = solver.solve(False)
        return np.asarray(result.tau)[6:] if result.success else tau

    def _set_torque_reference(self, tau: np.ndarray) -> None:
        # One placo call per joint (its only setter); map keeps the Python around them thin.
        collections.deque(map(self._set_torque, self._joint_names, tau.tolist()), maxlen=0)

    def set_task_reference(
        self, key: str, position: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray
    ) -> None:
        """Set a task's reference: position [m], velocity [m/s], acceleration [m/s^2], (3,).

        Args:
            key: the task key (see the class).
            position: reference position (3,) [m].
            velocity: reference velocity (3,) [m/s].
            acceleration: reference acceleration (3,) [m/s^2].
        """
        task = self._tasks[key]
        task.target_world = position
        task.dtarget_world = velocity
        task.ddtarget_world = acceleration

    def set_task_weight(self, key: str, weight: float) -> None:
        """Change a task's QP weight (used to ramp a deactivated task out)."""
        if weight != self._weights[key]:
            self._tasks[key].configure(key, "soft", float(weight))
            self._weights[key] = weight

    def _set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        self.robot.state.q = q
        self.robot.state.qd = v
        self.robot.update_kinematics()

    def solve(self, q: np.ndarray, v: np.ndarray) -> np.ndarray | None:
        """Torques for the measured state.

        Args:
            q: pinocchio configuration (nq,).
            v: pinocchio velocity (nv,).

        Returns:
            Joint torques (n_joints,) [N m] in pinocchio joint order, or None if the QP failed.
        """
        self._set_state(q, v)
        if self._torque_task is not None:
            self._set_torque_reference(self.torque_memory)
        if self._limits:
            self._update_limit_avoidance(q)
        result = self.solver.solve(False)
        if not result.success:
            self.last_failure = self.diagnose_failure()
            if not (self.config.relax_joint_limits and "joint_limits" in self.last_failure):
                return None
            result = self._solve_relaxed("joint_limits")
            self.joint_limit_relaxations += 1
        tau = np.asarray(result.tau)[6:]
        self.torque_memory[:] = tau
        return tau

    def _update_limit_avoidance(self, q: np.ndarray) -> None:
        band, w_max = self.config.limit_band, self.config.limit_weight
        for entry in self._limits:
            name, iq, lo, hi, task, weight = entry
            value = q[iq]
            depth_lo, depth_hi = lo + band - value, value - (hi - band)
            if depth_lo > 0:
                target, depth = lo + band, depth_lo
            elif depth_hi > 0:
                target, depth = hi - band, depth_hi
            else:
                target, depth = value, 0.0
            new = w_max * min(depth / band, 1.0) ** 2
            if new != weight:
                task.configure(f"limit_{name}", "soft", new)
                entry[5] = new
            if new > 0:
                task.set_joint(name, target)

    @contextmanager
    def _relaxed(self, families: tuple[str, ...]):
        """Relax constraint families of the QP for the ``with`` block, then put them back."""
        unknown = sorted(set(families) - set(CONSTRAINT_FAMILIES))
        if unknown:
            raise ValueError(
                f"unknown constraint family {unknown}; expected among {list(CONSTRAINT_FAMILIES)}"
            )
        solver, cfg = self.solver, self.config
        saved = [(p.mu, p.length, p.width, p.unilateral) for _, p in self._feet.values()]
        if "joint_limits" in families:
            solver.enable_joint_limits(False)
        if "torque_limits" in families:
            solver.enable_torque_limits(False)
        if "contacts" in families:
            # Friction cones and centre-of-pressure bounds made loose, normal force signed.
            for _, patch in self._feet.values():
                patch.mu, patch.length, patch.width = 1e3, 1e2, 1e2
                patch.unilateral = False
        try:
            yield
        finally:
            solver.enable_joint_limits(cfg.joint_limits)
            solver.enable_torque_limits(cfg.torque_limits)
            for (_, patch), values in zip(self._feet.values(), saved, strict=True):
                patch.mu, patch.length, patch.width, patch.unilateral = values

    def _solve_relaxed(self, *families: str):
        """Solve once with the given constraint families relaxed."""
        with self._relaxed(families):
            return self.solver.solve(False)

    def diagnose_failure(self) -> tuple[str, ...]:
        """Which constraint families make the current QP infeasible.

        Re-solves the QP at the current state with each family of
        :data:`CONSTRAINT_FAMILIES` relaxed in turn. Returns those whose relaxation alone makes
        it feasible, ``("combined",)`` if only relaxing all of them together does, and
        ``("unknown",)`` if even that fails (a numerical failure of the solver).
        """
        alone = tuple(f for f in CONSTRAINT_FAMILIES if self._solve_relaxed(f).success)
        if alone:
            return alone
        return ("combined",) if self._solve_relaxed(*CONSTRAINT_FAMILIES).success else ("unknown",)

    def task_position(self, key: str) -> np.ndarray:
        """A task's point (its frame's origin, or the CoM) (3,) [m] in the controller's model at
        the last state set."""
        if key == COM_KEY:
            return np.asarray(self.robot.com_world(), dtype=float)
        return self.robot.get_T_world_frame(self._frames[key])[:3, 3]


def check_task_keys(robot: RobotAssets, keys: tuple[str, ...]) -> None:
    """Every key names a frame of the robot file's ``[frames]`` or the CoM, each once.

    Raises:
        ValueError: the message names the bad key and the valid ones.
    """
    valid = [*robot.frames, COM_KEY]
    for key in keys:
        if key not in valid:
            raise ValueError(f"unknown task {key!r}; expected one of {valid}")
    if len(set(keys)) != len(keys):
        raise ValueError(f"task keys must be unique, got {list(keys)}")
