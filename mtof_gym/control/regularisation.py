"""The low-weight regularisations of the QP (footnote 3 of the paper; not part of the cost).

- :class:`TorqueRate`: ``w ||tau - tau_prev||^2``, the change of torque from one tick to the
  next (zero at any static equilibrium, so gravity cannot fold an idle robot), or placo's own
  ``w ||tau||^2`` with ``torque_reference="zero"``;
- :class:`JointDamping`: a joints task with kp 0 that damps joint velocities without an
  attractor (``regularisation="damping"``), or pulls back to the initial posture ("posture").
"""

from __future__ import annotations

import collections

import numpy as np

from mtof_gym.control.config import ControllerConfig

__all__ = ["JointDamping", "TorqueRate"]


class TorqueRate:
    """The torque regularisation and its memory, the only state the QP carries between ticks.

    Attributes:
        memory: the torques of the last solve, pinocchio joint order (n_joints,) [N m]: the
            torque-rate cost's reference at the next one.
    """

    def __init__(self, solver, joint_names: tuple[str, ...], config: ControllerConfig) -> None:
        self._solver, self._weight, self._joints = solver, config.torque_cost, joint_names
        self.task = None
        self.memory = np.zeros(len(joint_names))
        if config.torque_reference == "zero":
            solver.torque_cost = config.torque_cost
        else:
            solver.torque_cost = 0.0
            if config.torque_cost > 0:
                self.task = solver.add_torque_task()
                self.task.configure("torque_rate", "soft", config.torque_cost)
                self._set_torque = self.task.set_torque

    def set_reference(self, tau: np.ndarray) -> None:
        """The torques the next solve is pulled towards (n_joints,) [N m]."""
        # One placo call per joint (its only setter); map keeps the Python around them thin.
        collections.deque(map(self._set_torque, self._joints, tau.tolist()), maxlen=0)

    def before_solve(self) -> None:
        if self.task is not None:
            self.set_reference(self.memory)

    def start_static(self) -> None:
        """Start the memory from the torques that hold the current state (two solves: placo's
        ``||tau||^2`` cost in place of the torque-rate cost, then the torque-rate cost from that
        solution; at a static state both are close to gravity compensation)."""
        if self.task is None:
            return
        solver, task, weight = self._solver, self.task, self._weight
        task.configure("torque_rate", "soft", 0.0)
        solver.torque_cost = weight
        result = solver.solve(False)
        solver.torque_cost = 0.0
        task.configure("torque_rate", "soft", weight)
        if not result.success:
            self.memory[:] = 0.0
            return
        tau = np.asarray(result.tau)[6:]
        self.set_reference(tau)
        result = solver.solve(False)
        self.memory[:] = np.asarray(result.tau)[6:] if result.success else tau


class JointDamping:
    """A joints task damping every joint (kp 0), or a posture attractor."""

    def __init__(self, solver, joint_names: tuple[str, ...], config: ControllerConfig) -> None:
        self._joints = joint_names
        self.task = None
        if config.regularisation in ("damping", "posture"):
            self.task = solver.add_joints_task()
            self.task.configure("regularisation", "soft", config.regularisation_weight)
            self.task.kp = config.posture_kp if config.regularisation == "posture" else 0.0
            self.task.kd = config.joint_kd

    def reset(self, q: np.ndarray) -> None:
        """The posture to pull back to (with "posture"): ``q`` (pinocchio, (nq,))."""
        if self.task is not None:
            self.task.set_joints({name: float(q[7 + i]) for i, name in enumerate(self._joints)})
