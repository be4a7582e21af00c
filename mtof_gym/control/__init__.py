"""The whole-body controller: the weighted-sum QP on ``placo.DynamicsSolver``."""

from mtof_gym.control.controller import CONSTRAINT_FAMILIES, ControllerConfig, WholeBodyController

__all__ = ["CONSTRAINT_FAMILIES", "ControllerConfig", "WholeBodyController"]
