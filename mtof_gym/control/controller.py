"""Weighted-sum QP whole-body controller (TBRC, paper eq. 1 to 3) on ``placo.DynamicsSolver``.

The QP's parts live one family per module: :mod:`~mtof_gym.control.feet` (contacts),
:mod:`~mtof_gym.control.standing`, :mod:`~mtof_gym.control.tasks` (the scenario's tasks),
:mod:`~mtof_gym.control.regularisation` (torque rate, joint damping),
:mod:`~mtof_gym.control.limits` (joint-limit avoidance); this one composes them and solves.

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

What holds the idle robot up (measured by ``benchmarks/probes/regularisation.py``): every low-weight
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
- leaves the QP's strict convexity to placo's own regularisation (``1e-8 ||.||^2`` over the
  directions the hard equalities leave free, the contact wrenches' split among them);
- pushes the torso joints away from their stops, only within 0.15 rad of them.
"""

from __future__ import annotations

from contextlib import contextmanager, nullcontext

import numpy as np

from mtof_gym.control.config import (
    CONSTRAINT_FAMILIES,
    REGULARISATIONS,
    TORQUE_REFERENCES,
    ControllerConfig,
)
from mtof_gym.control.feet import Feet
from mtof_gym.control.limits import LimitAvoidance
from mtof_gym.control.regularisation import JointDamping, TorqueRate
from mtof_gym.control.standing import Standing
from mtof_gym.control.tasks import ScenarioTasks, check_task_keys
from mtof_gym.errors import InvalidArgument
from mtof_gym.robots.assets import RobotAssets, build_placo_robot, import_placo
from mtof_gym.robots.spec import COM_KEY

__all__ = [
    "CONSTRAINT_FAMILIES",
    "REGULARISATIONS",
    "TORQUE_REFERENCES",
    "ControllerConfig",
    "WholeBodyController",
    "check_task_keys",
]


class WholeBodyController:
    """The weighted-sum QP for one robot and one set of tasks, built once and reused.

    Args:
        robot: assets from :func:`mtof_gym.robots.assets.assets`.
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
        self.config = config
        self.tasks = tuple(tasks)
        self.robot = build_placo_robot(robot.urdf)
        self._state = self.robot.state  # a reference to the robot's state, looked up once
        self.robot.state.q = robot.q0
        self.robot.update_kinematics()
        solver = placo.DynamicsSolver(self.robot)
        solver.dt = dt
        solver.problem.rewrite_equalities = config.eliminate_equalities
        solver.enable_joint_limits(config.joint_limits)
        solver.enable_torque_limits(config.torque_limits)
        for name in robot.joint_names:
            solver.set_qdd_safe(name, config.qdd_safe)
        self.solver = solver
        # The order the parts enter the QP is part of its numerics: keep it.
        self._torque = TorqueRate(solver, robot.joint_names, config)
        self._feet = Feet(solver, self.robot, robot, config)
        self._standing = Standing(solver, self.robot, robot.base_frame, config, COM_KEY in tasks)
        self._joints = JointDamping(solver, robot.joint_names, config)
        self._tasks = ScenarioTasks(solver, self.robot, robot, config, self.tasks)
        self._limits = LimitAvoidance(solver, self.robot, robot, config)
        #: Constraint families whose relaxation alone made the last failed QP feasible.
        self.last_failure: tuple[str, ...] = ()
        #: QPs solved without joint limits since the last reset (see ``relax_joint_limits``).
        self.joint_limit_relaxations = 0

    @property
    def torque_memory(self) -> np.ndarray:
        """The torques of the last solve (n_joints,) [N m]: the torque-rate cost's reference at
        the next one, the only state the QP carries from tick to tick."""
        return self._torque.memory

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Set the initial state and freeze the standing targets at their initial values.

        The waist height and pelvis orientation are held where they start; the CoM x-y target is
        the midpoint of the two foot contact frames (without a CoM task); the feet are held in
        place; each task holds its point where it is until its first reference.
        """
        self._set_state(q, v)
        self._limits.reset()
        self._feet.reset()
        self._standing.reset(self._feet.positions())
        self._joints.reset(q)
        self._tasks.reset_weights()
        # The static torque must not see the previous episode's last targets.
        self._hold_here()
        self.last_failure = ()
        self.joint_limit_relaxations = 0

    def restart_from(self, q: np.ndarray, v: np.ndarray) -> None:
        """Move the controller to another state, keeping the standing targets of :meth:`reset`.

        Each task holds its point where it now is until its next reference, and the torque-rate
        cost starts from the torques that hold this state (used to test whether a configuration
        is an equilibrium of the controller).

        Args:
            q: pinocchio configuration (nq,).
            v: pinocchio velocity (nv,).
        """
        self._set_state(q, v)
        self._hold_here()

    def _hold_here(self) -> None:
        self._tasks.hold_here()
        self._torque.start_static()

    def set_task_weight(self, key: str, weight: float) -> None:
        """Change a task's QP weight (used to ramp a deactivated task out)."""
        self._tasks.set_weight(key, weight)

    def task_position(self, key: str) -> np.ndarray:
        """A task's point (its frame's origin, or the CoM) (3,) [m] in the controller's model at
        the last state set."""
        return self._tasks.position(key)

    def set_references(self, references: np.ndarray, frozen: list[bool] | None = None) -> None:
        """Every task's reference at once, in task order: (n_tasks, 3, 3), per task its
        position [m], velocity [m/s] and acceleration [m/s^2] rows; a task whose ``frozen``
        entry is True keeps its last reference (a task ramping out after its deactivation)."""
        self._tasks.set_references(references, frozen)

    def _set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        state = self._state
        state.q = q
        state.qd = v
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
        self._torque.before_solve()
        self._limits.update(q)
        result = self.solver.solve(False)
        if not result.success:
            self.last_failure = self.diagnose_failure()
            if not (self.config.relax_joint_limits and "joint_limits" in self.last_failure):
                return None
            result = self._solve_relaxed("joint_limits")
            self.joint_limit_relaxations += 1
        tau = result.tau[6:]  # a new array at each access
        self._torque.memory[:] = tau
        return tau

    @contextmanager
    def _relaxed(self, families: tuple[str, ...]):
        """Relax constraint families of the QP for the ``with`` block, then put them back."""
        unknown = sorted(set(families) - set(CONSTRAINT_FAMILIES))
        if unknown:
            raise InvalidArgument(
                f"unknown constraint family {unknown}; expected among {list(CONSTRAINT_FAMILIES)}"
            )
        solver, cfg = self.solver, self.config
        if "joint_limits" in families:
            solver.enable_joint_limits(False)
        if "torque_limits" in families:
            solver.enable_torque_limits(False)
        try:
            with self._feet.relaxed() if "contacts" in families else nullcontext():
                yield
        finally:
            solver.enable_joint_limits(cfg.joint_limits)
            solver.enable_torque_limits(cfg.torque_limits)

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
