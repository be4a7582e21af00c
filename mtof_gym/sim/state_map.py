"""Moving a state between the simulator (MuJoCo) and the controller (pinocchio, through placo).

Both models have the same joints (they come from one cleaned URDF) but order them and their
floating base differently; :class:`StateMap` holds the index maps, looked up by name once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

__all__ = ["StateMap", "initial_state", "state_map"]


@dataclass
class StateMap:
    """Name-based index maps between MuJoCo and pinocchio (placo) state vectors, looked up once.

    Pinocchio free flyer: ``q = [p (3), quat x y z w (4), joints]``,
    ``v = [v_local (3), w_local (3), joints]`` with linear and angular velocity in the base frame.
    MuJoCo free joint: ``qpos = [p (3), quat w x y z (4), joints]``,
    ``qvel = [v_world (3), w_local (3), joints]``.
    """

    joint_names: tuple[str, ...]  # pinocchio order
    mj_qpos: np.ndarray  # (n_joints,) MuJoCo qpos index of each pinocchio joint
    mj_qvel: np.ndarray  # (n_joints,) MuJoCo qvel index of each pinocchio joint
    mj_ctrl: np.ndarray  # (n_joints,) MuJoCo actuator index of each pinocchio joint
    _quat: np.ndarray = field(default_factory=lambda: np.zeros(4), repr=False)
    # Whole-vector gathers: pinocchio's q from qpos (the quaternion reordered), and v past its
    # linear part from qvel; one numpy call each per control tick.
    _q_from_qpos: np.ndarray = field(init=False, repr=False)
    _v_from_qvel: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._q_from_qpos = np.concatenate([np.arange(3), _XYZW, self.mj_qpos]).astype(np.intp)
        self._v_from_qvel = np.concatenate([np.arange(3, 6), self.mj_qvel]).astype(np.intp)

    def to_pinocchio(
        self,
        qpos: np.ndarray,
        qvel: np.ndarray,
        q: np.ndarray,
        v: np.ndarray,
        base_xmat: np.ndarray | None = None,
    ):
        """Write the pinocchio configuration ``q`` (nq,) and velocity ``v`` (nv,) in place.

        Args:
            base_xmat: the base body's rotation matrix as MuJoCo computed it for this ``qpos``
                (``MjData.xmat[1]``, (9,)), if at hand; else it comes from the quaternion.
        """
        qpos.take(self._q_from_qpos, out=q)
        # Rotate the world-frame linear velocity into the base frame: R^T v.
        if base_xmat is None:
            base_xmat = _quat_to_matrix(*qpos[3:7]).reshape(9)
        mujoco.mju_mulMatTVec3(v[0:3], base_xmat, qvel[0:3])
        qvel.take(self._v_from_qvel, out=v[3:])

    def to_mujoco(self, q: np.ndarray, v: np.ndarray, qpos: np.ndarray, qvel: np.ndarray):
        """Inverse of :meth:`to_pinocchio`, writing MuJoCo ``qpos`` / ``qvel`` in place."""
        qpos[0:3] = q[0:3]
        x, y, z, w = q[3:7]
        qpos[3:7] = (w, x, y, z)
        qpos[self.mj_qpos] = q[7:]
        qvel[0:3] = _quat_to_matrix(w, x, y, z) @ v[0:3]
        qvel[3:6] = v[3:6]
        qvel[self.mj_qvel] = v[6:]


#: MuJoCo's free-joint quaternion (w, x, y, z) entries in pinocchio's order (x, y, z, w).
_XYZW = np.array([4, 5, 6, 3])


def _quat_to_matrix(w: float, x: float, y: float, z: float) -> np.ndarray:
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def initial_state(model: mujoco.MjModel, data: mujoco.MjData, smap: StateMap, q0: np.ndarray):
    """Reset MuJoCo ``data`` to the standing configuration ``q0`` at rest."""
    mujoco.mj_resetData(model, data)
    smap.to_mujoco(q0, np.zeros(model.nv), data.qpos, data.qvel)
    mujoco.mj_forward(model, data)


def state_map(model: mujoco.MjModel, joint_names: tuple[str, ...]) -> StateMap:
    """Look up, by name, the MuJoCo indices of the pinocchio-ordered joints."""
    qpos = np.array([model.joint(n).qposadr[0] for n in joint_names], dtype=int)
    qvel = np.array([model.joint(n).dofadr[0] for n in joint_names], dtype=int)
    ctrl = np.array([model.actuator(n).id for n in joint_names], dtype=int)
    return StateMap(joint_names, qpos, qvel, ctrl)
