"""The settle period simulated once per simulator and task starts, and restored exactly: the end
state (MuJoCo's whole data, the controller's memory) and the settle's recorded rows."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mtof_gym.sim.recording import TickBuffer

__all__ = ["SETTLED_KEPT", "Settled"]

#: Settle end states kept per simulator (one per set of task starts; a scenario has one).
SETTLED_KEPT = 4


@dataclass
class Settled:
    """The end of a settle period: MuJoCo's whole data, the controller's memory from tick to
    tick, and the settle's recorded rows."""

    data: mujoco.MjData
    tau_prev: np.ndarray
    relaxations: int
    rows: dict[str, np.ndarray]

    _ROWS = ("sites", "com", "qpos", "tau", "geoms", "address", "force", "xy")

    @classmethod
    def take(cls, sim, buf: TickBuffer) -> Settled:
        n = int(np.count_nonzero(buf.t < 0.0))
        data = mujoco.MjData(sim.model)
        mujoco.mj_copyData(data, sim.model, sim.data)
        rows = {name: getattr(buf, name)[:n].copy() for name in cls._ROWS}
        ctrl = sim.controller
        return cls(data, ctrl.torque_memory.copy(), ctrl.joint_limit_relaxations, rows)

    def restore(self, sim, buf: TickBuffer) -> int:
        """Put the simulator and the buffers at the end of the settle; returns its tick count."""
        mujoco.mj_copyData(sim.data, sim.model, self.data)
        sim.controller.torque_memory[:] = self.tau_prev
        sim.controller.joint_limit_relaxations = self.relaxations
        for name, rows in self.rows.items():
            getattr(buf, name)[: len(rows)] = rows
        return len(self.rows["com"])
