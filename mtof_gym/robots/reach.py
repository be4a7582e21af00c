"""How far a palm can get from the robot's feet: a bound cheap enough to check at scenario load.

Every joint of a humanoid's legs, torso and arms is revolute (checked), and each joint's origin
lies on its axis. The distance
between two consecutive joint origins along a kinematic chain (and from the last one to the palm
frame) is therefore the same in every configuration, and by the triangle inequality the palm is
never farther from a foot's contact frame than the sum of these distances along the chain foot,
ankle, knee, hip, torso, shoulder, elbow, wrist, palm: the leg, torso and arm stretched out in a
line, whatever the joint limits. While a foot stands where it starts, the palm stays within
``|contact| + chain`` of the world origin (the midpoint of the feet); the reach of a palm is the
larger of the two feet's values. A goal beyond it cannot be reached by any episode; goals within
it may still be out of reach (the bound ignores joint limits and balance): docs/model.md, "Reach".

The bounds are stored as data (the robot file's ``[reach]`` table) so that loading a scenario
builds no model; :func:`measure_palm_reach` derives them from the model, and the tests check one
against the other.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mtof_gym.errors import InvalidArgument
from mtof_gym.robots.spec import PalmReach

if TYPE_CHECKING:
    from mtof_gym.robots.assets import RobotAssets

__all__ = ["measure_palm_reach"]


def measure_palm_reach(robot: RobotAssets, frame: str) -> PalmReach:
    """Derive a palm's reach from the robot model (builds a placo model: about 0.1 s).

    Args:
        robot: assets from :func:`mtof_gym.robots.assets.assets`.
        frame: the palm frame, e.g. "l_hand" (``robot.hand_frames[side]``).

    Returns:
        The exact bound (not rounded) and the standing palm position.
    """
    from mtof_gym.robots.assets import build_placo_robot

    contact_frames = tuple(robot.contact_frames.values())

    wrapper = build_placo_robot(robot.urdf)
    wrapper.state.q = robot.q0
    wrapper.update_kinematics()
    model = wrapper.model

    def position(name: str) -> np.ndarray:
        return np.asarray(wrapper.get_T_world_frame(name)[:3, 3], dtype=float)

    def joints_above(name: str) -> list[int]:
        """Joint indices from the frame's parent joint up to the floating base (excluded)."""
        out, joint = [], model.frames[model.getFrameId(name)].parentJoint
        while joint > 1:  # 0 is the universe, 1 the floating base
            out.append(joint)
            joint = model.parents[joint]
        return out

    palm_chain = joints_above(frame)
    for contact in contact_frames:
        for joint in (*palm_chain, *joints_above(contact)):
            if not model.joints[joint].shortname().startswith("JointModelR"):
                raise InvalidArgument(
                    f"joint {model.names[joint]!r} is not revolute: the chain bound needs every "
                    "joint's origin on its axis"
                )
    radius = 0.0
    for contact in contact_frames:
        foot_chain = joints_above(contact)
        # Up the leg to the base, then down the torso and the arm: the two branches meet on the
        # base body, to which the hip's and the torso's first joint origins are both fixed.
        names = [
            contact,
            *(model.names[j] for j in foot_chain),
            *(model.names[j] for j in reversed(palm_chain)),
            frame,
        ]
        points = np.array([position(n) for n in names])
        chain = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
        radius = max(radius, float(np.linalg.norm(position(contact))) + chain)
    standing = position(frame)
    return PalmReach(radius, (float(standing[0]), float(standing[1]), float(standing[2])))
