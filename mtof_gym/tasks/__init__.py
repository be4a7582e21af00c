"""The task model: DMPs fitted by LWR to minimum-jerk reaches, and the action <-> parameter map."""

from mtof_gym.tasks.dmp import DMP, PARAM_GROUPS, default_kernels, minimum_jerk
from mtof_gym.tasks.params import ParameterSpace

__all__ = ["DMP", "PARAM_GROUPS", "ParameterSpace", "default_kernels", "minimum_jerk"]
