"""Scenarios as data: a TOML file per scenario, loaded into frozen, validated dataclasses.

A scenario declares its robot, its tasks (kind, frame, start, goal, duration, optimised or not)
and its options. A task's ``kind`` is "position" (the default: the position of a frame the robot
file's ``[frames]`` table names, a palm, the chest or the head) or "com" (the centre of mass, no
frame); each is a 3-D DMP, optimised the same way (docs/model.md, "Task kinds"). Every scenario
also has the standing task (waist height, CoM x-y, pelvis orientation; a scenario's com task
replaces its CoM x-y part); it is never optimised and is the same everywhere, so it is not
declared per file. Coordinates are in the world frame: +x forward, +y left, +z up, the midpoint
of the feet at the origin.

Loading a scenario whose goal (or explicit start) lies beyond its palm's reach warns with a
:class:`ReachWarning` (see :func:`check_reach`); it builds no model and costs microseconds.

Example (``envs/configuration.toml``, installed as ``mtof_gym/envs/``)::

    id = "MTOF-Configuration-v2"
    description = "Test case 1: configuration interferences"
    robot = "iCubGazeboV2_5"
    hold = 1.0
    deactivation = false

    [[tasks]]
    name = "left_hand"
    frame = "l_hand"
    goal = [0.45, 0.0, 0.81]
    duration = 4.0
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import warnings
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path

import numpy as np

from mtof_gym.cost import DEFAULT_COST, check_cost
from mtof_gym.errors import ReachWarning, RobotError, ScenarioError
from mtof_gym.robots.spec import COM_KEY, DEFAULT_ROBOT, SIDES, RobotSpec, load_robot, robot_files
from mtof_gym.scenarios.success import RULES, SETTLE_WINDOW
from mtof_gym.validation import check_keys, read_toml

__all__ = [
    "COM_KEY",
    "TASK_KINDS",
    "ReachWarning",
    "Scenario",
    "ScenarioError",
    "TaskSpec",
    "check_reach",
    "load_scenario",
    "parse_scenario",
    "scenario_data",
    "scenario_files",
]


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
        robot: the robot's name (a robot file, :func:`mtof_gym.robots.spec.robot_files`).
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

    def instance(self, k: int) -> Scenario:
        """The scenario's seeded instance ``k`` (in the manner of COCO's function instances).

        Instance 1 is the scenario itself. Instance ``k > 1`` moves each optimised task's goal
        by a point drawn uniformly in a ball of radius :attr:`instance_radius`, from a generator
        seeded by the scenario's id (or its :attr:`instance_seed`) and ``k`` alone: the same on
        every machine and run, and never chosen by how any optimiser does on it.

        Raises:
            ScenarioError: ``k`` is not an integer >= 1.
        """
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
            raise ScenarioError(f"instance {k!r}: expected an integer >= 1 (1: the shipped one)")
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
            TaskSpec(**{**_asdict(t), "goal": _vec3(goals[t.name], f"{t.name}.goal")})
            if t.name in goals
            else t
            for t in self.tasks
        )
        return Scenario(**{**_asdict(self), "tasks": tasks})


def _asdict(obj) -> dict:
    return {f.name: getattr(obj, f.name) for f in fields(obj)}


def _vec3(value, key: str) -> tuple[float, float, float]:
    arr = np.asarray(value, dtype=float) if not isinstance(value, str) else np.array([])
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ScenarioError(f"{key} = {value!r}: expected 3 finite numbers [m] (x, y, z)")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def _positive(value, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{key} = {value!r}: expected a number")
    if not (np.isfinite(value) and value > 0):
        raise ScenarioError(f"{key} = {value!r}: expected a positive finite number")
    return float(value)


def _text(value, key: str) -> str:
    if not isinstance(value, str):
        raise ScenarioError(f"{key} = {value!r}: expected a string (in quotes)")
    return value


def _scenario_id(value, where: str) -> str:
    if not isinstance(value, str) or not SCENARIO_ID_RE.match(value):
        raise ScenarioError(
            f"{where}: id = {value!r}: expected a Gymnasium id with a version, "
            "[namespace/]Name-v<k> (letters, digits, '_', '-', '.', ':'), e.g. 'MTOF-MyTask-v0'"
        )
    return value


def _sigma(value, where: str) -> float:
    number = isinstance(value, int | float) and not isinstance(value, bool)
    if not (number and 0 < value <= 1):
        raise ScenarioError(
            f"{where}: recommended_sigma = {value!r}: expected a number in (0, 1] (a step in "
            "action units; the action box is [-1, 1])"
        )
    return float(value)


def _fmt_point(point: tuple[float, float, float] | np.ndarray) -> str:
    return "(" + ", ".join(f"{float(v):.2f}" for v in point) + ")"


def check_reach(scenario: Scenario) -> list[str]:
    """Why some palm tasks cannot succeed: goals or explicit starts beyond their palm's reach.

    A palm's reach (the robot file's ``[reach]`` table) bounds its distance from the world origin,
    the midpoint of the feet, in any configuration that keeps a foot where it stands: the leg,
    the torso and the arm stretched out in a line (docs/model.md, "Reach"). A point beyond it is
    clearly unreachable; a point within it may still be out of reach. Robots without reach data,
    and tasks other than the palms', are not checked.

    Args:
        scenario: the scenario to check.

    Returns:
        One message per point beyond reach, naming the task, the point, its distance from the
        midpoint of the feet, the reach and the distance from the task's start; empty if none.
    """
    reach = load_robot(scenario.robot).reach
    where = scenario.source or f"scenario {scenario.id!r}"
    problems = []
    for task in scenario.tasks:
        palm = reach.get(task.hand)
        if palm is None:
            continue
        start = palm.standing if task.start is None else task.start
        points = [("goal", task.goal)] + ([] if task.start is None else [("start", task.start)])
        for what, point in points:
            distance = float(np.linalg.norm(point))
            if distance <= palm.radius:
                continue
            message = (
                f"{where}: task {task.name!r} ({task.frame}): its {what} {_fmt_point(point)} "
                f"is {distance:.2f} m from the midpoint of the feet, beyond the palm's reach of "
                f"{palm.radius:.2f} m (leg, torso and arm stretched out from a foot on the floor)"
            )
            if what == "goal":
                travel = float(np.linalg.norm(np.subtract(point, start)))
                origin = _fmt_point(start)
                if task.start is None:
                    origin = f"(the palm in the standing pose, {origin})"
                message += f"; it lies {travel:.2f} m from the task's start {origin}"
            problems.append(message + ". No episode can reach it.")
    return problems


def _warn_unreachable(scenario: Scenario) -> None:
    for message in check_reach(scenario):
        # Points at the code that asked for the scenario, past load_scenario / parse_scenario.
        warnings.warn(message, ReachWarning, stacklevel=3)


def parse_scenario(
    data: dict, source: str | None = None, default_cost: Mapping[str, float] = DEFAULT_COST
) -> Scenario:
    """Validate a scenario mapping (as read from TOML) and build the :class:`Scenario`.

    ``default_cost`` is the cost of a mapping without a ``cost`` table.

    Warns:
        ReachWarning: a task's goal or explicit start lies beyond its palm's reach
            (:func:`check_reach`).
    """
    scenario = _parse(data, source, default_cost)
    _warn_unreachable(scenario)
    return scenario


def _parse(data: dict, source: str | None, default_cost=DEFAULT_COST) -> Scenario:
    where = source or "scenario"
    check_keys(
        data,
        {"id", "tasks"},
        {
            "description",
            "robot",
            "hold",
            "deactivation",
            "deactivation_margin",
            "recommended_sigma",
            "cost",
            "success",
            "instances",
        },
        where,
        ScenarioError,
    )
    robot = _robot(data.get("robot", DEFAULT_ROBOT), where)
    tasks = _tasks(data["tasks"], robot, where)
    names = [t.name for t in tasks]
    hold = data.get("hold", 1.0)
    if isinstance(hold, bool) or not isinstance(hold, (int, float)) or not 0 <= hold < np.inf:
        raise ScenarioError(f"{where}: hold = {hold!r}: expected a number >= 0 [s]")
    deactivation = data.get("deactivation", False)
    if not isinstance(deactivation, bool):
        raise ScenarioError(f"{where}: deactivation = {deactivation!r}: expected true or false")
    return Scenario(
        id=_scenario_id(data["id"], where),
        description=_text(data.get("description", ""), f"{where}: description"),
        tasks=tuple(tasks),
        robot=robot.name,
        hold=float(hold),
        deactivation=deactivation,
        deactivation_margin=_positive(
            data.get("deactivation_margin", 0.02), f"{where}: deactivation_margin"
        ),
        recommended_sigma=_sigma(data.get("recommended_sigma", 0.05), where),
        cost=_cost(data.get("cost", default_cost), where),
        **_success(data.get("success", {}), names, where),
        **_instances(data.get("instances", {}), where),
        source=source,
    )


def _tasks(raw_tasks, robot: RobotSpec, where: str) -> list[TaskSpec]:
    """The ``[[tasks]]`` tables, checked: one task per frame, unique names."""
    if not isinstance(raw_tasks, list) or not raw_tasks:
        raise ScenarioError(f"{where}: 'tasks' must be a non-empty list of [[tasks]] tables")
    tasks = [_task(raw, robot, f"{where}: tasks[{i}]") for i, raw in enumerate(raw_tasks)]
    names = [t.name for t in tasks]
    if len(set(names)) != len(names):
        raise ScenarioError(f"{where}: task names must be unique, got {names}")
    keys = [t.key for t in tasks]
    if len(set(keys)) != len(keys):
        targets = [t.frame or f"({COM_KEY})" for t in tasks]
        raise ScenarioError(
            f"{where}: one task per frame and at most one {COM_KEY!r} task, got {targets}"
        )
    return tasks


def _task(raw, robot: RobotSpec, key: str) -> TaskSpec:
    if not isinstance(raw, dict):
        raise ScenarioError(f"{key} must be a table")
    check_keys(
        raw, {"name", "goal", "duration"}, {"kind", "frame", "start", "optimised"}, key,
        ScenarioError,
    )  # fmt: skip
    kind, frame, task_key = _kind_and_frame(raw, robot, key)
    optimised = raw.get("optimised", True)
    if not isinstance(optimised, bool):
        raise ScenarioError(f"{key}.optimised = {optimised!r}: expected true or false")
    start = raw.get("start", "initial")
    return TaskSpec(
        name=_text(raw["name"], f"{key}.name"),
        frame=frame,
        goal=_vec3(raw["goal"], f"{key}.goal"),
        duration=_positive(raw["duration"], f"{key}.duration"),
        start=None if start == "initial" else _vec3(start, f"{key}.start"),
        optimised=optimised,
        key=task_key,
        kind=kind,
    )


def _kind_and_frame(raw: dict, robot: RobotSpec, key: str) -> tuple[str, str | None, str]:
    """A task table's kind, frame (None for the CoM) and task key, checked."""
    kind = raw.get("kind", "position")
    if kind not in TASK_KINDS:
        raise ScenarioError(
            f"{key}.kind = {kind!r}: unknown task kind; valid kinds: {list(TASK_KINDS)}"
        )
    frames = robot.task_frames
    if kind == COM_KEY:
        if "frame" in raw:
            raise ScenarioError(
                f"{key}.frame = {raw['frame']!r}: a {COM_KEY!r} task drives the centre of mass "
                f"and names no frame; remove 'frame', or use kind = 'position' with one of "
                f"robot {robot.name!r}'s frames: {sorted(frames)}"
            )
        return kind, None, COM_KEY
    if "frame" not in raw:
        raise ScenarioError(
            f"{key}: missing key(s) ['frame']; required keys of a 'position' task: "
            f"['duration', 'frame', 'goal', 'name']; valid frames of robot {robot.name!r}: "
            f"{sorted(frames)}"
        )
    frame = raw["frame"]
    if not isinstance(frame, str) or frame not in frames:
        raise ScenarioError(
            f"{key}.frame = {frame!r}: unknown frame of robot {robot.name!r}; "
            f"valid frames: {sorted(frames)}"
        )
    return kind, frame, frames[frame]


#: When a scenario's success criterion looks at the goals (``[success]`` table, key ``at``).
SUCCESS_AT = RULES


def _robot(name, where: str) -> RobotSpec:
    """The scenario's robot: the name of a shipped robot file."""
    shipped = robot_files()
    if not isinstance(name, str) or name not in shipped:
        raise ScenarioError(
            f"{where}: robot = {name!r}: unknown robot; valid robots: {sorted(shipped)}"
        )
    try:
        return load_robot(name)
    except RobotError as exc:
        raise ScenarioError(f"{where}: robot = {name!r}: {exc}") from None


def _success(table, names: list[str], where: str) -> dict:
    key = f"{where}: [success]"
    if not isinstance(table, dict):
        raise ScenarioError(f"{key} must be a table with keys goals, at")
    check_keys(table, set(), {"goals", "at"}, key, ScenarioError)
    at = table.get("at", "end")
    if at not in SUCCESS_AT:
        raise ScenarioError(f"{key}.at = {at!r}; valid choices: {', '.join(SUCCESS_AT)}")
    goals = table.get("goals")
    if goals is not None:
        if not isinstance(goals, list) or not goals or not all(isinstance(g, str) for g in goals):
            raise ScenarioError(f"{key}.goals must be a non-empty list of task names")
        unknown = [g for g in goals if g not in names]
        if unknown:
            raise ScenarioError(f"{key}.goals: unknown task(s) {unknown}; tasks: {names}")
        goals = tuple(goals)
    return {"success": goals, "success_at": at}


def _instances(table, where: str) -> dict:
    key = f"{where}: [instances]"
    if not isinstance(table, dict):
        raise ScenarioError(f"{key} must be a table with keys radius, seed_id")
    check_keys(table, set(), {"radius", "seed_id"}, key, ScenarioError)
    radius = table.get("radius", INSTANCE_RADIUS)
    if isinstance(radius, bool) or not isinstance(radius, int | float) or not 0 <= radius < 1:
        raise ScenarioError(f"{key}.radius = {radius!r}: expected a distance in [0, 1) [m]")
    seed = table.get("seed_id")
    if seed is not None:
        seed = _scenario_id(seed, f"{key}.seed_id")
    return {"instance_radius": float(radius), "instance_seed": seed}


def _cost(table, where: str) -> tuple[tuple[str, float], ...]:
    try:
        return tuple(check_cost(table, f"{where}: [cost]").items())
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None


#: The data packages holding scenario files: the current versions, then the frozen older ones.
SCENARIO_PACKAGES = ("mtof_gym.envs", "mtof_gym.envs.v1", "mtof_gym.envs.v0")


def scenario_files() -> dict[str, Path]:
    """The scenario files shipped with the package, keyed by their id (every version)."""
    out = {}
    for package in SCENARIO_PACKAGES:
        for entry in resources.files(package).iterdir():  # folders (robots/, v0/) are skipped
            if entry.name.endswith(".toml"):
                path = Path(str(entry))
                out[read_toml(path, ScenarioError)["id"]] = path
    return dict(sorted(out.items()))


def _scenario_path(path_or_id: str | os.PathLike) -> Path:
    """The file of a shipped scenario's id, or the file named."""
    shipped = scenario_files()
    key = str(path_or_id)
    if key in shipped:
        return shipped[key]
    path = Path(path_or_id)
    if not path.is_file():
        raise ScenarioError(
            f"scenario {key!r} is neither a shipped id ({sorted(shipped)}) nor a file"
        )
    return path


def scenario_data(scenario: str | os.PathLike | Scenario) -> dict:
    """A scenario's full content, as JSON data (what a run records to be reproduced).

    Args:
        scenario: a shipped scenario's id or a TOML file (its parsed TOML data: what the file
            says, defaults left out), or a :class:`Scenario` (its fields, but ``source``, which
            says where it was read from, not what it is).

    Raises:
        ScenarioError: unknown id, unreadable file or invalid TOML.
    """
    if isinstance(scenario, Scenario):
        data = {k: v for k, v in dataclasses.asdict(scenario).items() if k != "source"}
    else:
        data = read_toml(_scenario_path(scenario), ScenarioError)
    return json.loads(json.dumps(data, default=str))  # tuples become lists


def load_scenario(
    path_or_id: str | Path, default_cost: Mapping[str, float] = DEFAULT_COST
) -> Scenario:
    """Load a scenario from a TOML file, or by the id of a shipped scenario.

    ``default_cost`` is the cost of a file without a ``[cost]`` table (every shipped file has
    one).

    Raises:
        ScenarioError: unknown id (the message lists the shipped ids), unreadable file, invalid
            content.

    Warns:
        ReachWarning: a task's goal or explicit start lies beyond its palm's reach
            (:func:`check_reach`).
    """
    path = _scenario_path(path_or_id)
    scenario = _parse(read_toml(path, ScenarioError), str(path), default_cost)
    _warn_unreachable(scenario)
    return scenario
