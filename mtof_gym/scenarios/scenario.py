"""Scenarios as data: a scenario's frozen, validated dataclasses (:class:`Scenario`,
:class:`TaskSpec`).

A scenario declares its robot, its tasks (kind, frame, start, goal, duration, optimised or not)
and its options. A task's ``kind`` is "position" (the default: the position of a frame the robot
file's ``[frames]`` table names, a palm, the chest or the head) or "com" (the centre of mass, no
frame); each is a 3-D DMP, optimised the same way (docs/model.md, "Task kinds"). Every scenario
also has the standing task (waist height, CoM x-y, pelvis orientation; a scenario's com task
replaces its CoM x-y part); it is never optimised and is the same everywhere, so it is not
declared per file. Coordinates are in the world frame: +x forward, +y left, +z up, the midpoint
of the feet at the origin.

The files are read by :mod:`mtof_gym.scenarios.files` (by id or path) and checked by
:mod:`mtof_gym.scenarios.parser`; :mod:`mtof_gym.scenarios.reach` checks goals against the
robot's reach.
"""

from __future__ import annotations

import re
import zlib
from dataclasses import dataclass, field, fields

import numpy as np

from mtof_gym.cost import DEFAULT_COST
from mtof_gym.errors import ScenarioError
from mtof_gym.robots.spec import DEFAULT_ROBOT, SIDES
from mtof_gym.scenarios.success import SETTLE_WINDOW
from mtof_gym.validation import vector3

__all__ = ["INSTANCE_RADIUS", "SCENARIO_ID_RE", "TASK_KINDS", "Scenario", "TaskSpec"]


#: How far a seeded instance moves each optimised goal at most, unless the file says [m].
INSTANCE_RADIUS = 0.03

#: A scenario id: Gymnasium's id pattern (``gymnasium.envs.registration.ENV_ID_RE``: an optional
#: ``namespace/``, a name of word characters, ``:``, ``.`` and ``-``) with its version suffix
#: ``-v<k>`` required, since scenarios are versioned like Gymnasium's envs.
SCENARIO_ID_RE = re.compile(r"^(?:[\w:-]+/)?[\w:.-]+?-v\d+$")

#: The kinds of task a scenario may declare (a ``[[tasks]]`` table's ``kind``; docs/model.md,
#: "Task kinds"): the position of a named frame, or the centre of mass.
TASK_KINDS = ("position", "com")


@dataclass(frozen=True)
class TaskSpec:
    """One task: a straight-line minimum-jerk move of a point of the robot, learnt by a DMP.

    Attributes:
        name: task name used in results (e.g. "left_hand").
        frame: the frame whose position the task drives, one of the robot file's ``[frames]``
            (``RobotSpec.task_frames``), or None for a "com" task.
        goal: goal position [m], (3,).
        duration: movement duration [s] (the DMP's tau).
        start: start position [m], (3,), or None for the point's position in the standing pose.
        optimised: whether the optimiser changes this task's DMP.
        key: the task's key through the pipeline (controller task, simulator record,
            deactivation), keyword only: the frame's ``[frames]`` key ("left_hand",
            "right_hand", "chest", "head") or :data:`COM_KEY`.
        kind: "position" or "com" (:data:`TASK_KINDS`), keyword only.
    """

    name: str
    frame: str | None
    goal: tuple[float, float, float]
    duration: float
    start: tuple[float, float, float] | None = None
    optimised: bool = True
    key: str = field(kw_only=True)
    kind: str = field(default="position", kw_only=True)

    @property
    def hand(self) -> str | None:
        """The hand side ("left" or "right") of a palm task, else None."""
        side = self.key.removesuffix("_hand")
        return side if side != self.key and side in SIDES else None


@dataclass(frozen=True)
class Scenario:
    """A set of simultaneous tasks and the options of their execution.

    Attributes:
        id: Gymnasium id (e.g. "MTOF-Configuration-v2").
        description: one line for humans.
        tasks: the tasks, in optimiser-vector order.
        robot: the robot's name (a robot file, :func:`mtof_gym.robots.robot_files.robot_files`).
        hold: time after the longest task before the episode ends [s].
        deactivation: remove a task from the QP once its duration is over and its point (palm,
            frame or CoM) is within ``deactivation_margin`` of the goal (test case 2, second
            variant).
        deactivation_margin: see ``deactivation`` [m].
        success: the tasks whose goals must be reached for the episode to succeed (the
            ``[success]`` table's ``goals``; default every optimised task).
        success_at: the success rule (the ``[success]`` table's ``at``), one of
            :data:`~mtof_gym.scenarios.success.RULES`: "settled" and "attained" for the v1
            scenarios, "end" and "end_time" as the v0 ones had them (see
            :mod:`mtof_gym.scenarios.success`).
        instance_radius: how far :meth:`instance` moves each optimised goal at most [m] (the
            ``[instances]`` table's ``radius``).
        instance_seed: the id whose seeded instances these are (the ``[instances]`` table's
            ``seed_id``; default :attr:`id`): a new version that keeps an old one's instances
            names the old id.
        instance_accepted: the instance numbers (draws ``k > 1``) that passed THE INSTANCE
            RULE (``mtof_gym.run.instances``; the ``[instances]`` table's ``accepted``), or None:
            every ``k >= 1`` is an instance. With it, :meth:`instance` refuses a draw the rule
            rejected, and :attr:`instances` lists 1 and the accepted ones.
        cost: the cost's terms and weights (the ``[cost]`` table; default
            :data:`~mtof_gym.cost.DEFAULT_COST`), see :data:`~mtof_gym.cost.COST_TERMS`.
        recommended_sigma: the Gaussian step (in action units) an optimiser should start with:
            the largest scale at which most episodes around action 0 still complete, measured
            by ``benchmarks/difficulty.py`` for the shipped scenarios (its rule: 90 %).
        source: the file it was loaded from, if any.
    """

    id: str
    description: str
    tasks: tuple[TaskSpec, ...]
    robot: str = DEFAULT_ROBOT
    hold: float = 1.0
    deactivation: bool = False
    deactivation_margin: float = 0.02
    recommended_sigma: float = 0.05
    cost: tuple[tuple[str, float], ...] = tuple(DEFAULT_COST.items())
    success: tuple[str, ...] | None = None
    success_at: str = "end"
    instance_radius: float = INSTANCE_RADIUS
    instance_seed: str | None = None
    instance_accepted: tuple[int, ...] | None = None
    source: str | None = None

    @property
    def success_goals(self) -> tuple[str, ...]:
        """The tasks whose goals the success criterion needs (default: every optimised task)."""
        return (
            self.success
            if self.success is not None
            else tuple(t.name for t in self.optimised_tasks)
        )

    @property
    def success_criterion(self) -> str:
        """The success criterion in words, e.g. "left_hand, right_hand reached at the end"."""
        when = {
            "settled": f"within 2 cm from {SETTLE_WINDOW:g} s after each end time to the end",
            "attained": "within 2 cm at each task's end time",
            "end": "at the end",
            "end_time": "at each task's end time",
        }[self.success_at]
        return f"{', '.join(self.success_goals)} reached {when}"

    @property
    def cost_weights(self) -> dict[str, float]:
        """The cost's terms and weights, term name -> weight."""
        return dict(self.cost)

    @property
    def duration(self) -> float:
        """Motion time of an episode: the longest task plus the hold [s]."""
        return max(t.duration for t in self.tasks) + self.hold

    @property
    def optimised_tasks(self) -> tuple[TaskSpec, ...]:
        return tuple(t for t in self.tasks if t.optimised)

    def task(self, name: str) -> TaskSpec:
        for t in self.tasks:
            if t.name == name:
                return t
        raise ScenarioError(f"no task {name!r}; tasks: {[t.name for t in self.tasks]}")

    def with_tasks(self, names: list[str] | tuple[str, ...]) -> Scenario:
        """The same scenario restricted to some tasks (e.g. one hand alone with the standing)."""
        chosen = tuple(self.task(n) for n in names)
        success = self.success
        if success is not None:
            success = tuple(g for g in success if g in names) or None
        return Scenario(**{**_asdict(self), "tasks": chosen, "success": success})

    def alone(self) -> dict[str, Scenario]:
        """Each optimised task alone (with the standing task, as every scenario has it): the
        episodes whose costs the "auto" compatibility threshold sums
        (:func:`mtof_gym.cost.auto_threshold`)."""
        return {t.name: self.with_tasks([t.name]) for t in self.optimised_tasks}

    def instance(self, k: int) -> Scenario:
        """The scenario's seeded instance ``k`` (in the manner of COCO's function instances).

        Instance 1 is the scenario itself. Instance ``k > 1`` moves each optimised task's goal
        by a point drawn uniformly in a ball of radius :attr:`instance_radius`, from a generator
        seeded by the scenario's id (or its :attr:`instance_seed`) and ``k`` alone: the same on
        every machine and run, and never chosen by how any optimiser does on it.

        Raises:
            ScenarioError: ``k`` is not an integer >= 1, or not one of :attr:`instances` when
                the scenario lists its accepted draws.
        """
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
            raise ScenarioError(f"instance {k!r}: expected an integer >= 1 (1: the shipped one)")
        if self.instance_accepted is not None and k not in self.instances:
            raise ScenarioError(
                f"{self.id}: instance {k!r} is a draw its instance rule rejected; its instances: "
                f"{list(self.instances)}"
            )
        return self.draw(int(k))

    @property
    def instances(self) -> tuple[int, ...] | None:
        """The scenario's instances when it lists its accepted draws (1 first), else None."""
        if self.instance_accepted is None:
            return None
        return (1, *self.instance_accepted)

    def draw(self, k: int) -> Scenario:
        """Draw ``k`` of :meth:`instance`, whatever the instance rule said of it (``k >= 1``;
        draw 1 is the scenario itself): what the rule judges."""
        if k == 1:
            return self
        seed_id = self.instance_seed or self.id
        rng = np.random.default_rng([zlib.crc32(seed_id.encode()), int(k)])
        goals = {}
        for task in self.optimised_tasks:
            direction = rng.normal(size=3)
            direction /= np.linalg.norm(direction)
            radius = self.instance_radius * rng.uniform() ** (1.0 / 3.0)
            goals[task.name] = np.asarray(task.goal) + radius * direction
        return self.with_goals(goals)

    def with_goals(self, goals: dict[str, np.ndarray]) -> Scenario:
        """The same scenario with some tasks' goals replaced (task name -> (3,) [m])."""
        unknown = sorted(set(goals) - {t.name for t in self.tasks})
        if unknown:
            raise ScenarioError(
                f"goals for unknown task(s) {unknown}; tasks: {[t.name for t in self.tasks]}"
            )
        tasks = tuple(
            TaskSpec(
                **{**_asdict(t), "goal": vector3(goals[t.name], f"{t.name}.goal", ScenarioError)}
            )
            if t.name in goals
            else t
            for t in self.tasks
        )
        return Scenario(**{**_asdict(self), "tasks": tasks})


def _asdict(obj) -> dict:
    return {f.name: getattr(obj, f.name) for f in fields(obj)}
