"""The controller variants the probes compare the shipped controller with."""

from __future__ import annotations

import numpy as np
from variants import CONTROLLER_VARIANTS

from mtof_gym.control.controller import ControllerConfig
from mtof_gym.sim.simulator import SimulationConfig, Simulator

NO_SETTLE = SimulationConfig(settle=0.0)


def _hold(sim: Simulator, duration: float):
    n = sim.n_ticks(duration)
    refs = np.zeros((len(sim.tasks), n, 3, 3))
    refs[:, :, 0, :] = sim.task_start[:, None, :]
    return sim.rollout(refs)


def test_torque_cost_with_stiff_feet_folds_the_idle_torso(robot_assets):
    """The comparison the shipped controller was chosen by: placo's ||tau||^2 cost with stiff
    feet lets gravity fold the idle torso (> 0.3 rad within 2 s); the shipped one does not."""
    old = ControllerConfig(**CONTROLLER_VARIANTS["torque_cost_stiff_feet"])
    rec = _hold(Simulator(robot_assets, tasks=(), controller=old, config=NO_SETTLE), 2.0)
    assert np.abs(rec.torso[:, 0] - rec.torso[0, 0]).max() > 0.3


def test_every_variant_is_a_valid_config():
    for name, options in CONTROLLER_VARIANTS.items():
        assert isinstance(ControllerConfig(**options), ControllerConfig), name
