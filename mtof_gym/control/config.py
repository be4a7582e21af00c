"""The controller's gains and weights: one :class:`ControllerConfig`, the same in every scenario."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from mtof_gym.errors import InvalidArgument

__all__ = [
    "CONSTRAINT_FAMILIES",
    "REGULARISATIONS",
    "TORQUE_REFERENCES",
    "ControllerConfig",
]

#: Valid joint-space regularisations; see :class:`ControllerConfig`.
REGULARISATIONS = ("damping", "posture", "torque")
#: What the torque regularisation pulls the torques towards; see :class:`ControllerConfig`.
TORQUE_REFERENCES = ("zero", "previous")
#: Constraint families of the QP, as named in failure diagnoses (``Recording.qp_failure_detail``).
CONSTRAINT_FAMILIES = ("joint_limits", "torque_limits", "contacts")


@dataclass(frozen=True)
class ControllerConfig:
    """Gains and weights of the QP; the same for every scenario (docs/controller.md).

    Attributes:
        hand_kp: stiffness of the scenario's tasks (palms, other frames, CoM; the name is the
            palms') [1/s^2]; kd = 2 sqrt(kp) unless ``hand_kd`` is given.
        hand_kd: their damping [1/s], or None for critical damping.
        hand_weight: weight of each of the scenario's tasks (1.0: the point of the method).
        waist_weight: weight of the waist-height part of the standing task.
        com_weight: weight of the CoM x-y part of the standing task (absent when the scenario
            has a CoM task).
        pelvis_weight: weight of the pelvis-orientation part (0 disables it).
        standing_kp: stiffness of the standing parts [1/s^2] (kd critical).
        regularisation: "damping" (joint task, kp 0: damps joint velocities, no attractor),
            "posture" (joint task pulling back to the initial posture with ``posture_kp``) or
            "torque" (placo's torque cost only).
        regularisation_weight: weight of the joint task.
        posture_kp: stiffness of the "posture" attractor [1/s^2].
        joint_kd: damping of the joint task [1/s].
        torque_cost: weight of the squared-torque regularisation ``||tau - tau_ref||^2``.
        torque_reference: ``tau_ref``: "zero" (placo's own torque cost, ``||tau||^2``) or
            "previous" (the torque applied at the previous control tick: a torque-rate cost,
            whose optimum is any static equilibrium, so gravity cannot fold the idle robot).
        contact_regularisation: weight of an extra squared contact forces and moments term
            (0: none). placo's problem already adds ``1e-8 ||.||^2`` over the directions the
            hard equalities leave free (the wrenches' split between the feet among them), which
            keeps the QP strictly convex and that split unique; the previous default (1e-8)
            added as much again on the wrenches.
        eliminate_equalities: placo's ``Problem.rewrite_equalities``: True (placo's default and
            ours) eliminates the hard equalities (floating base, feet) by a QR decomposition
            before the QP; False passes them to the QP solver, which solves the same problem
            faster but did not pass the rates rule as a default (docs/controller.md, "The QP,
            and where its time goes"; ``benchmarks/results/qp_settings/``).
        feet_kp: stiffness of the foot frame tasks [1/s^2]; 0 holds the feet with zero
            acceleration (the contact constraint itself) and no position feedback.
        friction: friction coefficient of the foot contacts in the QP.
        deactivation_ramp: time over which a deactivated task's weight ramps to 0 [s].
        limit_band: joint-limit avoidance acts on a joint of ``limit_joints`` only within this
            distance of one of its stops [rad] (0 disables it).
        limit_weight: weight of the avoidance at the stop; it rises as the square of the depth
            into the band, from 0 at its edge, so that the term is silent elsewhere.
        limit_kp: stiffness pulling a joint inside the band back to the band's edge [1/s^2]
            (kd critical).
        limit_joints: joints with limit avoidance, or None for the robot's torso-like joints
            (its file's ``torso_joints``; the other joints are left to the QP's hard joint-limit
            constraints).
        relax_joint_limits: when the QP is infeasible and dropping placo's joint-limit
            constraints alone makes it feasible (a joint too fast to brake before its stop with
            ``qdd_safe`` and the torque limits), solve it again without them and let the
            simulator's joint stop act, as a real controller with soft joint limits would;
            counted in ``joint_limit_relaxations``. Failures that need more than that stay
            failures (they stand for a fall that has not happened yet).
        feet_weight: None for hard foot tasks, else the weight of soft ones.
    """

    hand_kp: float = 200.0
    hand_kd: float | None = None
    hand_weight: float = 1.0
    waist_weight: float = 1.0
    com_weight: float = 1.0
    pelvis_weight: float = 1.0
    standing_kp: float = 100.0
    regularisation: str = "damping"
    regularisation_weight: float = 1e-3
    posture_kp: float = 50.0
    joint_kd: float = 10.0
    torque_cost: float = 1e-2
    torque_reference: str = "previous"
    contact_regularisation: float = 0.0
    eliminate_equalities: bool = True
    feet_kp: float = 0.0
    friction: float = 0.9
    deactivation_ramp: float = 0.3
    feet_weight: float | None = None
    joint_limits: bool = True
    torque_limits: bool = True
    qdd_safe: float = 1.0
    relax_joint_limits: bool = True
    limit_band: float = 0.15
    limit_weight: float = 1.0
    limit_kp: float = 50.0
    limit_joints: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if self.regularisation not in REGULARISATIONS:
            raise InvalidArgument(
                f"regularisation={self.regularisation!r} is not valid; expected one of "
                f"{list(REGULARISATIONS)}"
            )
        if self.torque_reference not in TORQUE_REFERENCES:
            raise InvalidArgument(
                f"torque_reference={self.torque_reference!r} is not valid; expected one of "
                f"{list(TORQUE_REFERENCES)}"
            )
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, float) and not np.isfinite(value):
                raise InvalidArgument(f"{f.name}={value!r} must be finite")
            if isinstance(value, float) and value < 0:
                raise InvalidArgument(f"{f.name}={value!r} must be >= 0")

    @classmethod
    def from_dict(cls, values: dict) -> ControllerConfig:
        """Build from a mapping, rejecting unknown keys (the message lists the valid ones)."""
        valid = [f.name for f in fields(cls)]
        unknown = sorted(set(values) - set(valid))
        if unknown:
            raise InvalidArgument(f"unknown controller option(s) {unknown}; valid options: {valid}")
        return cls(
            **{
                k: float(v) if isinstance(v, int) and not isinstance(v, bool) else v
                for k, v in values.items()
            }
        )
