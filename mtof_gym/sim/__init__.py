"""The simulation: the per-tick rollout of MuJoCo physics driven by the QP, and its recording."""

from mtof_gym.sim.recording import Recording
from mtof_gym.sim.simulator import SimulationConfig, Simulator

__all__ = ["Recording", "SimulationConfig", "Simulator"]
