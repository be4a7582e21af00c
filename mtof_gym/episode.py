"""One scenario's episodes: DMPs fitted to the straight-line reaches, references, rollout, cost,
and the one record of an episode.

:class:`EpisodeRunner` is what the Gymnasium env, the evaluators and the benchmarks share: it
builds the simulator once, fits one DMP per task (a palm, another frame or the centre of mass) by
LWR to a minimum-jerk demonstration, and turns a set of DMPs into an :class:`EpisodeResult`, the
one record of an episode: the env's ``info`` is its :meth:`~EpisodeResult.to_record`, a run's
``results.csv`` holds its :meth:`~EpisodeResult.flat` form, and every benchmark reads those.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mtof_gym.control.controller import ControllerConfig
from mtof_gym.cost import (
    FAILURE_PENALTY,
    GOAL_WEIGHT,
    compatibility_cost,
    cost_terms,
    support_margins,
    weighted_cost,
)
from mtof_gym.errors import InvalidArgument
from mtof_gym.robots.assets import assets
from mtof_gym.scenarios.scenario import Scenario
from mtof_gym.scenarios.success import REACHED, episode_success, outcomes
from mtof_gym.sim.recording import Recording
from mtof_gym.sim.simulator import SimulationConfig, Simulator
from mtof_gym.tasks.dmp import DEFAULT_N_BASIS, DMP
from mtof_gym.tasks.minimum_jerk import minimum_jerk

__all__ = [
    "AT_STOP",
    "REACHED",
    "EpisodeResult",
    "EpisodeRunner",
    "flatten_record",
    "torso_margins",
]

_DEMO_DT = 1e-3  # demonstration sampling for the LWR fit [s]

#: The per-task entries of a record (dicts keyed by task name).
TASK_FIELDS = (
    "final_errors",
    "errors_at_end_time",
    "time_to_reach",
    "rule_errors",
    "goals_reached",
    "mean_tracking_errors",
    "deactivated",
)


@dataclass
class EpisodeResult:
    """A scored episode: the one record every consumer reads (task dicts keyed by task name).

    Attributes:
        cost: the scenario's cost, ``sum weight * term + penalty`` (the env's reward is minus
            it).
        cost_terms: each term of the scenario's cost, unweighted (``eq10`` without the failure
            penalty).
        trajectory_cost: eq. 10's tracking part (sum over tasks of the mean squared error).
        goal_cost: eq. 10's goal part (sum over tasks of w times the squared final error).
        penalty: the failure penalty (0 for a complete episode).
        success: the scenario's success rule holds (:mod:`mtof_gym.scenarios.success`).
        compatible: the cost is at most the scenario's "auto" compatibility threshold (the
            paper's sense: every task followed within the margin its tasks leave alone), or
            None when not asked for.
        final_errors: task -> distance of its point to its goal at the end of the episode, or at
            the deactivation tick for a deactivated task [m].
        errors_at_end_time: task -> that distance at t = the task's duration [m].
        time_to_reach: task -> motion time after which the distance stays under 2 cm [s] (None
            if it ends over 2 cm).
        rule_errors: task -> the largest distance the success rule looks at [m]
            (:attr:`~mtof_gym.scenarios.success.TaskOutcome.rule_error`).
        goals_reached: task -> the scenario's rule says the goal is reached.
        mean_tracking_errors: task -> mean distance to the reference over its active ticks [m].
        deactivated: task -> motion time of its deactivation [s], or None.
        recording: the per-tick recording.
    """

    cost: float
    cost_terms: dict[str, float]
    trajectory_cost: float
    goal_cost: float
    penalty: float
    success: bool
    final_errors: dict[str, float]
    errors_at_end_time: dict[str, float]
    time_to_reach: dict[str, float | None]
    rule_errors: dict[str, float]
    goals_reached: dict[str, bool]
    mean_tracking_errors: dict[str, float]
    deactivated: dict[str, float | None]
    recording: Recording
    compatible: bool | None = None

    @property
    def fell(self) -> bool:
        return self.recording.fell

    def to_record(self) -> dict:
        """The episode as JSON data, the one record every consumer reads.

        Keys: the cost and its parts, ``success`` (and ``is_success``, the same, the key
        Stable-Baselines3 and Gymnasium-Robotics read), ``compatible``, how the episode ended,
        balance (waist height error, foot slip, the centre of pressure's smallest margin inside
        the feet ``support_margin`` [m]), the torso (peak |pitch|, |roll|, |yaw| [rad] over the
        motion, :func:`torso_margins`), and the per-task dicts of :data:`TASK_FIELDS`.
        """
        rec = self.recording
        motion = rec.t >= 0
        feet0 = rec.feet[:, :1, :2]
        margins = support_margins(rec)[motion]
        return {
            "cost": self.cost,
            "cost_terms": dict(self.cost_terms),
            "trajectory_cost": self.trajectory_cost,
            "goal_cost": self.goal_cost,
            "penalty": self.penalty,
            "success": self.success,
            "is_success": self.success,
            "compatible": self.compatible,
            "fell": rec.fell,
            "termination_reason": rec.termination_reason,
            "qp_failures": rec.qp_failures,
            "qp_failure_detail": list(rec.qp_failure_detail),
            "joint_limit_relaxations": rec.joint_limit_relaxations,
            "waist_height_error": float(np.abs(rec.waist[:, 2] - rec.waist[0, 2]).max()),
            "foot_slip": float(np.linalg.norm(rec.feet[:, :, :2] - feet0, axis=2).max()),
            "support_margin": float(margins.min()) if margins.size else float("-inf"),
            "peak_torso_pitch": float(np.abs(rec.torso[motion, 0]).max(initial=0.0)),
            "peak_torso_roll": float(np.abs(rec.torso[motion, 1]).max(initial=0.0)),
            "peak_torso_yaw": float(np.abs(rec.torso[motion, 2]).max(initial=0.0)),
            **torso_margins(rec),
            **{key: dict(getattr(self, key)) for key in TASK_FIELDS},
        }

    def flat(self) -> dict:
        """:meth:`to_record` with one level of keys (the form of ``results.csv``)."""
        return flatten_record(self.to_record())


def flatten_record(record: dict) -> dict:
    """One level of keys: a per-task dict ``{"final_errors": {"left_hand": e}}`` becomes
    ``{"final_errors.left_hand": e}`` (pandas' ``json_normalize`` naming); lists are kept.

    The flat form is the one of ``results.csv`` and of data frames of records.
    """
    flat: dict = {}
    for key, value in record.items():
        if isinstance(value, dict):
            for sub, v in value.items():
                flat[f"{key}.{sub}"] = v
        else:
            flat[key] = value
    return flat


#: A torso joint within this distance of a stop counts as at the stop [rad].
AT_STOP = 0.02


def torso_margins(rec: Recording, hold: float = 1.0) -> dict[str, float]:
    """How close the torso comes to its stops, and how still it is at the end.

    Returns:
        ``torso_limit_fraction``: fraction of ticks with any torso joint within :data:`AT_STOP`
        of a stop; ``torso_end_margin`` [rad]: the smallest distance of a torso joint to a stop
        at the last tick; ``hold_drift`` [rad]: the largest change of a torso joint over the
        last ``hold`` seconds of the recording.
    """
    if rec.n_ticks == 0:
        return {"torso_limit_fraction": 0.0, "torso_end_margin": 0.0, "hold_drift": 0.0}
    lo, hi = rec.torso_range[:, 0], rec.torso_range[:, 1]
    margin = np.minimum(rec.torso - lo, hi - rec.torso)  # (n, 3)
    last = rec.torso[rec.t >= rec.t[-1] - hold]
    return {
        "torso_limit_fraction": float(np.mean(margin.min(axis=1) < AT_STOP)),
        "torso_end_margin": float(margin[-1].min()),
        "hold_drift": float(np.ptp(last, axis=0).max()),
    }


class EpisodeRunner:
    """Builds the simulator of a scenario once and scores sets of DMPs on it.

    Args:
        scenario: tasks and options.
        controller: QP gains and weights (the same for every scenario).
        simulation: timing and termination settings.
        n_basis: kernels per DMP dimension.
        goal_weight: w of eq. 10.
        failure_penalty: cost added to an episode that ends early.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        controller: ControllerConfig | None = None,
        simulation: SimulationConfig | None = None,
        n_basis: int = DEFAULT_N_BASIS,
        goal_weight: float = GOAL_WEIGHT,
        failure_penalty: float = FAILURE_PENALTY,
    ) -> None:
        self.scenario = scenario
        self.goal_weight = goal_weight
        self.failure_penalty = failure_penalty
        self.n_basis = n_basis
        self._settings = {
            "controller": controller,
            "simulation": simulation,
            "n_basis": n_basis,
            "goal_weight": goal_weight,
            "failure_penalty": failure_penalty,
        }
        self.simulator = Simulator(
            assets(scenario.robot),
            tuple(t.key for t in scenario.tasks),
            controller=controller,
            config=simulation,
        )
        self.ticks = self.simulator.tick_times(scenario.duration)  # (n_ticks,) motion time [s]
        self._motion = self.ticks >= 0.0
        self.set_scenario(scenario)

    def restricted(self, scenario: Scenario) -> EpisodeRunner:
        """A runner of another scenario (e.g. one task alone) with this one's settings."""
        return EpisodeRunner(scenario, **self._settings)

    def set_scenario(self, scenario: Scenario) -> None:
        """Switch to a scenario with the same tasks but other goals/starts and refit the DMPs."""
        if tuple(t.key for t in scenario.tasks) != self.simulator.tasks:
            raise InvalidArgument("set_scenario needs the same tasks, in the same order")
        if scenario.duration != self.scenario.duration:
            raise InvalidArgument("set_scenario needs the same episode duration")
        self.scenario = scenario
        self.starts = np.array(
            [
                self.simulator.task_start[i] if t.start is None else np.asarray(t.start)
                for i, t in enumerate(scenario.tasks)
            ]
        ).reshape(len(scenario.tasks), 3)
        self.goals = np.array([t.goal for t in scenario.tasks], dtype=float).reshape(-1, 3)
        self.dmps = tuple(self._fit(i, t) for i, t in enumerate(scenario.tasks))

    def _fit(self, i: int, task) -> DMP:
        ts = np.arange(round(task.duration / _DEMO_DT) + 1) * _DEMO_DT
        pos, vel, acc = minimum_jerk(self.starts[i], self.goals[i], task.duration, ts)
        return DMP.fit(ts, pos, n_basis=self.n_basis, yds=vel, ydds=acc)

    def references(self, dmps: tuple[DMP, ...] | list[DMP]) -> np.ndarray:
        """Reference position, velocity, acceleration per task and tick, (n_tasks, n, 3, 3).

        During the settle period (motion time < 0) each reference rests at its DMP's start.
        """
        n = len(self.ticks)
        refs = np.zeros((len(dmps), n, 3, 3))
        ts = self.ticks[self._motion]
        for i, dmp in enumerate(dmps):
            pos, vel, acc = dmp.rollout(ts)
            refs[i, ~self._motion, 0, :] = dmp.y0
            refs[i, self._motion, 0, :] = pos
            refs[i, self._motion, 1, :] = vel
            refs[i, self._motion, 2, :] = acc
        return refs

    def run(
        self, dmps: tuple[DMP, ...] | list[DMP] | None = None, threshold: float | None = None
    ) -> EpisodeResult:
        """Simulate one episode with these DMPs (default: the fitted straight-line reaches);
        ``threshold`` is the compatibility threshold its record is judged against (see
        :meth:`score`)."""
        dmps = self.dmps if dmps is None else tuple(dmps)
        if len(dmps) != len(self.scenario.tasks):
            raise InvalidArgument(f"got {len(dmps)} DMPs, expected {len(self.scenario.tasks)}")
        refs = self.references(dmps)
        sc = self.scenario
        deactivation = (
            {
                t.key: (t.duration, sc.deactivation_margin, self.goals[i])
                for i, t in enumerate(sc.tasks)
            }
            if sc.deactivation
            else None
        )
        rec = self.simulator.rollout(refs, deactivation=deactivation)
        return self.score(rec, threshold)

    def score(self, rec: Recording, threshold: float | None = None) -> EpisodeResult:
        """The record of a recording of this runner's scenario: the one scorer of an episode
        (its cost and terms, success and per-task outcomes, and, given the compatibility
        ``threshold`` (:func:`~mtof_gym.cost.auto_threshold`), whether it is compatible; None
        without one)."""
        sc = self.scenario
        names = {t.key: t.name for t in sc.tasks}
        eq10 = compatibility_cost(
            rec, names, goal_weight=self.goal_weight, penalty=self.failure_penalty
        )
        complete = rec.termination_reason is None
        distances = np.linalg.norm(rec.position - self.goals[:, None, :], axis=2)
        per_task = outcomes(
            rec.t, distances, [t.duration for t in sc.tasks],
            [rec.deactivated_at[t.key] for t in sc.tasks], complete, sc.success_at,
        )  # fmt: skip
        by_name = {t.name: o for t, o in zip(sc.tasks, per_task, strict=True)}
        weights = sc.cost_weights
        terms = cost_terms(
            rec, eq10, list(weights), goals=self.goals,
            durations=[t.duration for t in sc.tasks], goal_weight=self.goal_weight,
            rule_errors=[by_name[n].rule_error for n in sc.success_goals],
        )  # fmt: skip
        tracking = {}
        for i, task in enumerate(sc.tasks):
            mask = rec.active[i] & (rec.t >= 0)
            err = np.linalg.norm(rec.position[i, mask] - rec.reference[i, mask], axis=1)
            tracking[task.name] = float(err.mean()) if err.size else 0.0
        cost = float(weighted_cost(terms, weights, eq10.penalty))
        return EpisodeResult(
            cost=cost,
            cost_terms=terms,
            trajectory_cost=eq10.trajectory,
            goal_cost=eq10.goal,
            penalty=eq10.penalty,
            success=episode_success(by_name, sc.success_goals, complete, sc.success_at),
            final_errors={n: o.final_error for n, o in by_name.items()},
            errors_at_end_time={n: o.error_at_end_time for n, o in by_name.items()},
            time_to_reach={n: o.time_to_reach for n, o in by_name.items()},
            rule_errors={n: o.rule_error for n, o in by_name.items()},
            goals_reached={n: o.reached for n, o in by_name.items()},
            mean_tracking_errors=tracking,
            deactivated={n: o.deactivated for n, o in by_name.items()},
            recording=rec,
            compatible=None if threshold is None else bool(cost <= threshold),
        )
