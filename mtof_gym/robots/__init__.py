"""The robots: robot files (``spec``), the models built from them (``assets``), palm reach.

``spec`` reads a robot file into a :class:`RobotSpec` and builds no model; ``assets`` cleans the
URDF and builds the placo and MuJoCo models and the state maps between them, once per process.
"""

from mtof_gym.robots.spec import (
    COM_KEY,
    DEFAULT_ROBOT,
    SIDES,
    PalmReach,
    RobotSpec,
    load_robot,
    robot_files,
)

__all__ = [
    "COM_KEY",
    "DEFAULT_ROBOT",
    "SIDES",
    "PalmReach",
    "RobotSpec",
    "load_robot",
    "robot_files",
]
