"""The robots: robot files (``spec``), the models built from them (``assets``), palm reach.

``spec`` reads a robot file into a :class:`RobotSpec` and builds no model; ``urdf`` cleans its
URDF, ``scene`` compiles the MuJoCo scene, ``standing`` places the standing pose, and ``assets``
builds them and the placo model once per process. The state map between the two models'
vectors is the simulator's (:mod:`mtof_gym.sim.state_map`).
"""

from mtof_gym.robots.robot_files import load_robot, robot_files
from mtof_gym.robots.spec import COM_KEY, DEFAULT_ROBOT, SIDES, PalmReach, RobotSpec

__all__ = [
    "COM_KEY",
    "DEFAULT_ROBOT",
    "SIDES",
    "PalmReach",
    "RobotSpec",
    "load_robot",
    "robot_files",
]
