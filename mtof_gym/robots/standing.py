"""A robot's standing configuration: its file's pose, the base yawed to face +x, the soles'
midpoint at the origin, leaned over the ankles until the CoM is over the feet."""

from __future__ import annotations

import numpy as np

from mtof_gym.robots.spec import RobotSpec

__all__ = ["standing_configuration"]


def _yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``yaw`` [rad] about z, round-off zeros made exact.

    cos(pi / 2) is 6e-17 in floating point: a base yawed by pi must get w = 0 exactly.
    """
    z, w = np.sin(yaw / 2.0), np.cos(yaw / 2.0)
    z, w = (0.0 if abs(v) < 1e-15 else float(v) for v in (z, w))
    return 0.0, 0.0, z, w


def _placed_pose(robot, spec: RobotSpec, contacts, joint_names, lean: float) -> np.ndarray:
    """The standing pose leaned by ``lean`` [rad], base yawed, soles' midpoint at the origin."""
    q = np.array(robot.state.q, dtype=float)
    q[:] = 0.0
    q[3:7] = _yaw_quaternion(spec.base_yaw)
    for name, value in spec.standing_pose.items():
        q[7 + joint_names.index(name)] = value
    for name, coefficient in spec.lean.items():
        q[7 + joint_names.index(name)] += coefficient * lean
    robot.state.q = q
    robot.update_kinematics()
    feet = np.array([robot.get_T_world_frame(c.frame)[:3, 3] for c in contacts.values()])
    q[0:3] -= feet.mean(axis=0)
    robot.state.q = q
    robot.update_kinematics()
    return q


def standing_configuration(robot, spec: RobotSpec, contacts, joint_names) -> np.ndarray:
    """Standing pose, leaned over the ankles until the CoM x-y is over the middle of the feet.

    A CoM that starts off the standing task's target makes the first second of every episode a
    CoM shift, which the free torso takes part in; leaning the pose (a secant search on the CoM's
    forward offset, linear in the lean to a few micrometres) removes that transient.
    """
    lean, q = 0.0, _placed_pose(robot, spec, contacts, joint_names, 0.0)
    offset = robot.com_world()[0]
    step = 0.01
    for _ in range(8):
        if abs(offset) < 1e-5:
            break
        _placed_pose(robot, spec, contacts, joint_names, lean + step)
        slope = (robot.com_world()[0] - offset) / step
        lean -= offset / slope
        q = _placed_pose(robot, spec, contacts, joint_names, lean)
        offset = robot.com_world()[0]
    return q.copy()
