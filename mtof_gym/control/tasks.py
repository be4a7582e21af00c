"""The scenario's tasks: PD tracking of the DMP references, weight 1.0 each, with position,
velocity and acceleration fed forward (``xdd* = xdd_ref + kp e + kd de``): a position task on a
frame of the robot file's ``[frames]`` (the palms, the chest, the head), or a 3-D CoM task
(docs/model.md, "Task kinds"), each keyed by its task key (the frame's ``[frames]`` key, or
"com")."""

from __future__ import annotations

import numpy as np

from mtof_gym.errors import InvalidArgument
from mtof_gym.robots.assets import RobotAssets
from mtof_gym.robots.spec import COM_KEY

__all__ = ["ScenarioTasks", "check_task_keys"]


class ScenarioTasks:
    """The position and CoM tasks of one scenario, in a fixed order."""

    def __init__(self, solver, placo_robot, robot: RobotAssets, config, keys: tuple[str, ...]):
        self._robot, self._frames = placo_robot, dict(robot.frames)
        self._weight = config.hand_weight
        self.tasks = {}
        for key in keys:
            if key == COM_KEY:
                task = solver.add_com_task(np.zeros(3))
            else:
                task = solver.add_position_task(self._frames[key], np.zeros(3))
            task.configure(key, "soft", config.hand_weight)
            task.kp = config.hand_kp
            if config.hand_kd is not None:
                task.kd = config.hand_kd
            self.tasks[key] = task
        self._weights = dict.fromkeys(keys, config.hand_weight)
        self._ordered = list(self.tasks.values())

    def set_references(self, references, frozen: list[bool] | None = None) -> None:
        """Every task's reference, in task order (see ``WholeBodyController.set_references``)."""
        for i, (task, ref) in enumerate(zip(self._ordered, references, strict=True)):
            if frozen is None or not frozen[i]:
                task.target_world = ref[0]
                task.dtarget_world = ref[1]
                task.ddtarget_world = ref[2]

    def set_reference(self, key: str, position, velocity, acceleration) -> None:
        task = self.tasks[key]
        task.target_world = position
        task.dtarget_world = velocity
        task.ddtarget_world = acceleration

    def set_weight(self, key: str, weight: float) -> None:
        if weight != self._weights[key]:
            self.tasks[key].configure(key, "soft", float(weight))
            self._weights[key] = weight

    def reset_weights(self) -> None:
        for key in self.tasks:
            self.set_weight(key, self._weight)

    def position(self, key: str) -> np.ndarray:
        """A task's point (its frame's origin, or the CoM) (3,) [m] at the last state set."""
        if key == COM_KEY:
            return np.asarray(self._robot.com_world(), dtype=float)
        return self._robot.get_T_world_frame(self._frames[key])[:3, 3]

    def hold_here(self) -> None:
        """Each task holds its point where it is until its next reference."""
        for key in self.tasks:
            self.set_reference(key, self.position(key), np.zeros(3), np.zeros(3))


def check_task_keys(robot: RobotAssets, keys: tuple[str, ...]) -> None:
    """Every key names a frame of the robot file's ``[frames]`` or the CoM, each once.

    Raises:
        ValueError: the message names the bad key and the valid ones.
    """
    valid = [*robot.frames, COM_KEY]
    for key in keys:
        if key not in valid:
            raise InvalidArgument(f"unknown task {key!r}; expected one of {valid}")
    if len(set(keys)) != len(keys):
        raise InvalidArgument(f"task keys must be unique, got {list(keys)}")
