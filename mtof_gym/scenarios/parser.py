"""A scenario file's content checked, field by field, into a
:class:`~mtof_gym.scenarios.scenario.Scenario`.

Every error is a :class:`~mtof_gym.errors.ScenarioError` naming the file, the key, the bad value
and what was expected.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from mtof_gym.cost import DEFAULT_COST, check_cost
from mtof_gym.errors import RobotError, ScenarioError
from mtof_gym.robots.robot_files import load_robot, robot_files
from mtof_gym.robots.spec import COM_KEY, DEFAULT_ROBOT, RobotSpec
from mtof_gym.scenarios import reach
from mtof_gym.scenarios.scenario import (
    INSTANCE_RADIUS,
    SCENARIO_ID_RE,
    TASK_KINDS,
    Scenario,
    TaskSpec,
)
from mtof_gym.scenarios.success import RULES
from mtof_gym.validation import check_keys, finite_number, string, vector3

__all__ = ["SUCCESS_AT", "parse", "parse_scenario"]


def _positive(value, key: str) -> float:
    return finite_number(value, key, ScenarioError, positive=True)


def _text(value, key: str) -> str:
    return string(value, key, ScenarioError)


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


def parse_scenario(
    data: dict, source: str | None = None, default_cost: Mapping[str, float] = DEFAULT_COST
) -> Scenario:
    """Validate a scenario mapping (as read from TOML) and build the :class:`Scenario`.

    ``default_cost`` is the cost of a mapping without a ``cost`` table.

    Warns:
        ReachWarning: a task's goal or explicit start lies beyond its palm's reach
            (:func:`check_reach`).
    """
    scenario = parse(data, source, default_cost)
    reach.warn_unreachable(scenario)
    return scenario


def parse(data: dict, source: str | None, default_cost=DEFAULT_COST) -> Scenario:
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
        goal=vector3(raw["goal"], f"{key}.goal", ScenarioError),
        duration=_positive(raw["duration"], f"{key}.duration"),
        start=None if start == "initial" else vector3(start, f"{key}.start", ScenarioError),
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
        raise ScenarioError(f"{key} must be a table with keys radius, seed_id, accepted")
    check_keys(table, set(), {"radius", "seed_id", "accepted"}, key, ScenarioError)
    radius = table.get("radius", INSTANCE_RADIUS)
    if isinstance(radius, bool) or not isinstance(radius, int | float) or not 0 <= radius < 1:
        raise ScenarioError(f"{key}.radius = {radius!r}: expected a distance in [0, 1) [m]")
    seed = table.get("seed_id")
    if seed is not None:
        seed = _scenario_id(seed, f"{key}.seed_id")
    accepted = table.get("accepted")
    if accepted is not None:
        ok = isinstance(accepted, list) and all(
            isinstance(k, int) and not isinstance(k, bool) and k > 1 for k in accepted
        )
        if not ok or len(set(accepted)) != len(accepted):
            raise ScenarioError(
                f"{key}.accepted = {accepted!r}: expected a list of distinct draw numbers > 1"
            )
        accepted = tuple(accepted)
    return {"instance_radius": float(radius), "instance_seed": seed, "instance_accepted": accepted}


def _cost(table, where: str) -> tuple[tuple[str, float], ...]:
    try:
        return tuple(check_cost(table, f"{where}: [cost]").items())
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
