"""The task model: DMPs fitted by LWR to minimum-jerk reaches, and the action <-> parameter map."""

from mtof_gym.tasks.dmp import DMP, PARAM_GROUPS
from mtof_gym.tasks.kernels import default_kernels
from mtof_gym.tasks.minimum_jerk import minimum_jerk
from mtof_gym.tasks.params import ParameterSpace

__all__ = ["DMP", "PARAM_GROUPS", "ParameterSpace", "default_kernels", "minimum_jerk"]
