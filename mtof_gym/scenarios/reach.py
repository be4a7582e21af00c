"""Whether a scenario's palm tasks can succeed at all: goals or explicit starts within reach.

Loading a scenario whose goal (or explicit start) lies beyond its palm's reach warns with a
:class:`~mtof_gym.errors.ReachWarning` (see :func:`check_reach`); it builds no model and costs
microseconds.
"""

from __future__ import annotations

import warnings

import numpy as np

from mtof_gym.errors import ReachWarning
from mtof_gym.robots.robot_files import load_robot
from mtof_gym.scenarios.scenario import Scenario

__all__ = ["check_reach", "warn_unreachable"]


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


def warn_unreachable(scenario: Scenario) -> None:
    for message in check_reach(scenario):
        # Points at the code that asked for the scenario, past load_scenario / parse_scenario.
        warnings.warn(message, ReachWarning, stacklevel=3)
