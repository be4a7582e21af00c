"""Whether two palm goals can be held at once by the shipped controller.

Configuration interference (test case 1) needs goals that the tasks *could* reach together: a
reactive execution misses them, yet some posture holds both. Whether such a posture exists is
decided here in two steps:

1. :func:`joint_ik`: a whole-body IK from several starting postures with the standing task's
   own constraints (feet fixed, CoM x-y over the feet, waist height, and the pelvis orientation
   that the controller's standing task holds); the best start wins.
2. :func:`hold_configuration`: the simulator starts at that posture, at rest, with the palm
   references fixed on the goals; the pair is *holdable* when the controller keeps both palms
   within :data:`~mtof_gym.episode.REACHED` of their goals to the end.

Only a holdable pair can be solved by reshaping the references: the hold at the end of an
episode settles into an equilibrium of the controller, and if none has both palms on their
goals, no reference leads there. An IK that lets the pelvis turn finds postures the controller
does not keep (it holds the pelvis orientation): for test case 1's goals of the first releases
it turned the pelvis by 70 degrees on the hip yaws (``benchmarks/probes/joint_reach.py``).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from analysis import jointly_holdable, static_ik

from mtof_gym.control.controller import ControllerConfig
from mtof_gym.robots.assets import assets
from mtof_gym.robots.spec import DEFAULT_ROBOT
from mtof_gym.sim.simulator import SimulationConfig, Simulator

__all__ = ["hold_configuration", "holdable", "joint_ik", "pelvis_turn", "upper_body_joints"]


def upper_body_joints(robot: str = DEFAULT_ROBOT) -> tuple[str, ...]:
    """The actuated joints that are not on a chain from the base to a foot (torso, arms, head).

    Args:
        robot: the robot (a robot file's name).
    """
    return _upper_body(robot)[0]


@functools.cache
def _upper_body(robot: str) -> tuple[tuple[str, ...], np.ndarray]:
    """:func:`upper_body_joints` and their ranges [rad], (n, 2), from one compiled model."""
    a = assets(robot)
    m = a.mujoco_model()
    legs: set[int] = set()
    for frame in a.contact_frames.values():
        body = m.site_bodyid[m.site(frame).id]
        while body > 0:
            legs.add(int(body))
            body = int(m.body_parentid[body])
    names = tuple(n for n in a.joint_names if int(m.jnt_bodyid[m.joint(n).id]) not in legs)
    ranges = np.array([m.jnt_range[m.joint(n).id] for n in names], dtype=float)
    ranges.setflags(write=False)
    return names, ranges


def pelvis_turn(q: Sequence[float], robot: str = DEFAULT_ROBOT) -> float:
    """The rotation angle of the base between the standing pose and ``q`` [rad].

    Args:
        q: a configuration, pinocchio order (base quaternion x, y, z, w at 3:7).
        robot: the robot (a robot file's name).
    """
    q0 = assets(robot).q0
    a, b = np.asarray(q0[3:7], float), np.asarray(q[3:7], float)
    dot = abs(float(np.dot(a / np.linalg.norm(a), b / np.linalg.norm(b))))
    return float(2.0 * np.arccos(min(dot, 1.0)))


def joint_ik(
    left: Sequence[float],
    right: Sequence[float],
    *,
    starts: int = 16,
    seed: int = 0,
    spread: float = 0.8,
    pelvis_weight: float = 1.0,
    torso_margin: float = 0.0,
    iterations: int = 300,
    robot: str = DEFAULT_ROBOT,
    others: Mapping[str, Sequence[float]] | None = None,
) -> dict[str, Any]:
    """The best of :func:`~analysis.static_ik` from several starting postures.

    Start 0 is the standing pose; each other start moves the upper-body joints
    (:func:`upper_body_joints`) a fraction ``spread`` of the way to a uniformly drawn point of
    their range (seeded). The legs always start in the standing pose.

    Args:
        left: the left palm's goal (3,) [m].
        right: the right palm's goal (3,) [m].
        starts: number of starting postures (>= 1).
        seed: seed of the drawn starts.
        spread: how far the drawn starts are from the standing pose, in (0, 1].
        pelvis_weight: weight of holding the pelvis orientation (0: free; see ``static_ik``).
        torso_margin: the torso ranges shrunk by this at both ends [rad].
        iterations: IK iterations per start.
        robot: the robot (a robot file's name).
        others: further goals for ``static_ik`` (e.g. {"head": goal}).

    Returns:
        The best start's ``static_ik`` result (smallest largest error, palms and others) with
        ``start`` (its index), ``pelvis_turn`` [rad] and ``per_start``: each start's
        ``[left, right, *others]`` errors [m].

    Raises:
        ValueError: ``starts`` < 1 or ``spread`` outside (0, 1].
    """
    if int(starts) < 1:
        raise ValueError(f"starts={starts!r} must be an integer >= 1")
    if not 0.0 < spread <= 1.0:
        raise ValueError(f"spread={spread!r} must be in (0, 1]")
    a = assets(robot)
    rng = np.random.default_rng(seed)
    index = {n: 7 + i for i, n in enumerate(a.joint_names)}
    upper, ranges = _upper_body(robot)
    cols = np.array([index[n] for n in upper])
    left, right = np.asarray(left, float), np.asarray(right, float)
    best, per_start = None, []
    for k in range(int(starts)):
        q = a.q0.copy()
        if k:
            drawn = rng.uniform(ranges[:, 0], ranges[:, 1])
            q[cols] = q[cols] + spread * (drawn - q[cols])
        res = static_ik(
            left,
            right,
            iterations=iterations,
            torso_margin=torso_margin,
            robot=robot,
            pelvis_weight=pelvis_weight,
            start=q,
            others=others,
        )
        per_start.append([res["left"], res["right"], *res["others"].values()])
        if best is None or _worst(res) < _worst(best):
            best = dict(res, start=k)
    assert best is not None
    best["pelvis_turn"] = pelvis_turn(best["q"], robot)
    best["per_start"] = per_start
    return best


def _worst(res: Mapping[str, Any]) -> float:
    return max(res["left"], res["right"], *res["others"].values())


def hold_configuration(
    q: Sequence[float],
    goals: Mapping[str, Sequence[float]],
    *,
    duration: float = 3.0,
    controller: ControllerConfig | None = None,
    simulation: SimulationConfig | None = None,
    robot: str = DEFAULT_ROBOT,
) -> dict[str, Any]:
    """Start the simulator at rest in ``q`` with each task's reference fixed on its goal.

    The standing task's targets are the standing pose's (as in every episode), so a posture
    whose pelvis is turned is pulled back.

    Args:
        q: the starting configuration, pinocchio order (nq,).
        goals: task key (e.g. "left_hand") -> its goal (3,) [m].
        duration: motion time after the settle [s].
        controller: QP gains and weights (default: the shipped controller).
        simulation: timing and termination settings (default: the scenarios').
        robot: the robot (a robot file's name).

    Returns:
        ``start_errors`` and ``final_errors`` (task key -> distance to its goal [m]),
        ``termination_reason`` (None for a complete run), ``torso_end`` [rad] and
        ``pelvis_turn_end`` [rad]. A posture that is already a fall gives infinite errors,
        its ``termination_reason`` and None angles.
    """
    keys = tuple(goals)
    sim = Simulator(assets(robot), keys, controller=controller, config=simulation)
    target = np.array([goals[k] for k in keys], dtype=float)
    refs = np.zeros((len(keys), sim.n_ticks(duration), 3, 3))
    refs[:, :, 0, :] = target[:, None, :]
    rec = sim.rollout(refs, start=np.asarray(q, float))
    if rec.t.size == 0:  # the posture itself is a fall (or not finite): a result, not an error
        inf = dict.fromkeys(keys, float("inf"))
        return {
            "start_errors": inf,
            "final_errors": dict(inf),
            "termination_reason": rec.termination_reason or "no_tick",
            "torso_end": None,
            "pelvis_turn_end": None,
        }
    err = np.linalg.norm(rec.position - target[:, None, :], axis=2)
    q_end, v_end = np.zeros(sim.model.nq), np.zeros(sim.model.nv)
    sim.smap.to_pinocchio(rec.qpos[-1], np.zeros(sim.model.nv), q_end, v_end)
    return {
        "start_errors": {k: float(err[i, 0]) for i, k in enumerate(keys)},
        "final_errors": {k: float(err[i, -1]) for i, k in enumerate(keys)},
        "termination_reason": rec.termination_reason,
        "torso_end": [float(x) for x in rec.torso[-1]],
        "pelvis_turn_end": pelvis_turn(q_end, robot),
    }


#: Whether a :func:`hold_configuration` result kept every palm within ``REACHED`` (the
#: criterion of ``analysis``).
holdable = jointly_holdable
