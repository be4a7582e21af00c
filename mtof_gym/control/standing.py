"""The standing task, in three parts with the same weights in every scenario: the waist (the
robot file's base link) height, the CoM x-y over the middle of the feet, the pelvis orientation;
a scenario's CoM task replaces the CoM x-y part."""

from __future__ import annotations

import numpy as np

from mtof_gym.control.config import ControllerConfig

__all__ = ["Standing"]


class Standing:
    """The standing task's parts, their targets frozen at :meth:`reset`."""

    def __init__(self, solver, placo_robot, base: str, config: ControllerConfig, com_task: bool):
        self._robot, self._base = placo_robot, base
        self.waist = solver.add_position_task(base, np.zeros(3))
        self.waist.mask.set_axises("z")
        self.waist.configure("waist_height", "soft", config.waist_weight)
        self.waist.kp = config.standing_kp
        self.com = None
        if not com_task:
            self.com = solver.add_com_task(np.zeros(3))
            self.com.mask.set_axises("xy")
            self.com.configure("com_xy", "soft", config.com_weight)
            self.com.kp = config.standing_kp
        self.pelvis = None
        if config.pelvis_weight > 0:
            self.pelvis = solver.add_orientation_task(base, np.eye(3))
            self.pelvis.configure("pelvis_orientation", "soft", config.pelvis_weight)
            self.pelvis.kp = config.standing_kp

    def reset(self, feet: list) -> None:
        """Hold the waist height and pelvis orientation where they are; the CoM x-y target is
        the midpoint of the foot contact frames ``feet`` ((3,) [m] each)."""
        robot = self._robot
        base = robot.get_T_world_frame(self._base)
        self.waist.target_world = base[:3, 3]
        if self.com is not None:
            com_target = robot.com_world()
            com_target[:2] = np.mean(feet, axis=0)[:2]
            self.com.target_world = com_target
        if self.pelvis is not None:
            self.pelvis.R_world_frame = base[:3, :3]
