"""Scenario files (and robot files), shipped inside the package as ``mtof_gym.envs``."""
