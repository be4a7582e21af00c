"""Named controller variants the research probes compare with the shipped controller.

Each is a set of :class:`mtof_gym.control.ControllerConfig` options that differ from the
defaults; the shipped controller is the empty set (docs/controller.md explains the choice).
"""

from __future__ import annotations

import numpy as np

__all__ = ["CONTROLLER_VARIANTS", "SHIPPED_VARIANT"]

#: Named controller variants compared by ``regularisation.py`` (options of
#: :class:`~mtof_gym.control.ControllerConfig` that differ from the defaults).
#: :data:`SHIPPED_VARIANT` is the default;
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
