"""Joint-limit avoidance: one joints task per chosen joint (by default the robot file's torso
joints), silent until the joint comes within ``limit_band`` of a stop; its weight then rises as the
square of the depth into the band, pulling it back to the band's edge. The other joints are left
to the QP's hard joint-limit constraints."""

from __future__ import annotations

import numpy as np

from mtof_gym.control.config import ControllerConfig
from mtof_gym.errors import InvalidArgument
from mtof_gym.robots.assets import RobotAssets

__all__ = ["LimitAvoidance"]


class LimitAvoidance:
    """The avoidance tasks; :meth:`update` sets their weights and targets from ``q``."""

    def __init__(self, solver, placo_robot, robot: RobotAssets, config: ControllerConfig) -> None:
        self._band, self._w_max = config.limit_band, config.limit_weight
        self.entries: list[list] = []  # [name, q index, lower, upper, task, weight]
        self._iq = np.zeros(0, dtype=int)  # each entry's q index, for one gather per tick
        self._labels: list[str] = []
        if not (config.limit_band > 0 and config.limit_weight > 0):
            return
        model = placo_robot.model
        joints = robot.torso_joints if config.limit_joints is None else config.limit_joints
        for name in joints:
            if name not in robot.joint_names:
                raise InvalidArgument(
                    f"limit_joints: unknown joint {name!r}; expected names among "
                    f"{list(robot.joint_names)}"
                )
            i = robot.joint_names.index(name)
            # A silent task stays in the QP at weight 0 rather than leaving it: placo orders its
            # tasks by address, so removing and re-adding one would make the order of the QP's
            # sums, and so its last bits, depend on the heap.
            task = solver.add_joints_task()
            task.set_joint(name, float(robot.q0[7 + i]))
            task.configure(f"limit_{name}", "soft", 0.0)
            task.kp = config.limit_kp
            lo = float(model.lowerPositionLimit[7 + i])
            hi = float(model.upperPositionLimit[7 + i])
            self.entries.append([name, 7 + i, lo, hi, task, 0.0])
        self._iq = np.array([entry[1] for entry in self.entries], dtype=int)
        self._labels = [f"limit_{entry[0]}" for entry in self.entries]

    def reset(self) -> None:
        """Every avoidance task silent."""
        for entry, label in zip(self.entries, self._labels, strict=True):
            entry[4].configure(label, "soft", 0.0)
            entry[5] = 0.0

    def update(self, q: np.ndarray) -> None:
        """Weights and targets for the configuration ``q`` (pinocchio, (nq,))."""
        band, w_max = self._band, self._w_max
        # Python floats: scalar arithmetic on numpy scalars is slower.
        values = q.take(self._iq).tolist()
        for entry, label, value in zip(self.entries, self._labels, values, strict=True):
            name, _, lo, hi, task, weight = entry
            depth_lo, depth_hi = lo + band - value, value - (hi - band)
            if depth_lo > 0:
                target, depth = lo + band, depth_lo
            elif depth_hi > 0:
                target, depth = hi - band, depth_hi
            elif weight == 0.0:
                continue  # silent, and it was: nothing to tell placo
            else:
                target, depth = value, 0.0
            new = w_max * min(depth / band, 1.0) ** 2
            if new != weight:
                task.configure(label, "soft", new)
                entry[5] = new
            if new > 0:
                task.set_joint(name, target)
