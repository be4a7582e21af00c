"""THE INSTANCE RULE: whether drawn goals make a fair instance of a scenario.

An instance (``Scenario.instance``) moves each optimised goal; it is kept only when, with the
fitted reaches (action 0) and no optimiser consulted:

1. **each task alone reaches its goal** by the scenario's own success rule (the task with the
   standing task only: ``Scenario.alone``), in a complete episode;
2. **the tasks together fail** the scenario's success rule at action 0 (the interference is
   there to be removed);
3. **the goals the rule needs can be held together** (:func:`holding_check`): a whole-body IK
   that keeps the pelvis as the standing task does puts the palms on those goals
   (:func:`mtof_gym.sim.holding.joint_ik`), and started there at rest with the references on
   the goals the controller keeps every one within 2 cm to the end
   (:func:`mtof_gym.sim.holding.hold_configuration`). A rule that needs one palm (the workspace
   scenarios) asks this of that palm alone.

Check 3 is what makes a success possible at all: the hold at the end of an episode settles into
an equilibrium of the controller, and if none has the needed palms on their goals, no reference
leads there.
"""

from __future__ import annotations

from typing import Any

from mtof_gym.errors import InvalidArgument
from mtof_gym.run.compatibility import scenario_env
from mtof_gym.run.evaluators import Evaluator
from mtof_gym.scenarios.scenario import Scenario
from mtof_gym.sim.holding import hold_configuration, holdable, joint_ik

__all__ = ["HOLD_DURATION", "IK_STARTS", "holding_check", "instance_checks"]

#: How long the controller must keep the goals after starting on them [s].
HOLD_DURATION = 3.0
#: Starting postures of the joint IK (start 0: the standing pose).
IK_STARTS = 16


def holding_check(scenario: Scenario, *, seed: int = 0) -> dict[str, Any]:
    """Check 3 of the rule: can the controller hold the goals the success rule needs at once?

    Args:
        scenario: the scenario (an instance: its goals are the ones checked).
        seed: seed of the IK's drawn starting postures.

    Returns:
        ``goals`` (task name -> goal), ``ik_errors`` (task name -> the IK's distance [m]),
        ``pelvis_turn`` [rad], ``hold_errors`` (task name -> distance at the hold's end [m]),
        ``termination_reason`` of the hold (None: complete) and ``holdable``.

    Raises:
        InvalidArgument: a needed task is neither a palm nor a position task of a robot frame.
    """
    needed = scenario.success or tuple(t.name for t in scenario.optimised_tasks)
    tasks = [scenario.task(n) for n in needed]
    palms: dict[str, Any] = {"left": None, "right": None}
    others = {}
    for t in tasks:
        if t.hand is not None:
            palms[t.hand] = t.goal
        elif t.kind == "position":
            others[t.key] = t.goal
        else:
            raise InvalidArgument(f"task {t.name!r} of kind {t.kind!r}: expected a position task")
    ik = joint_ik(
        palms["left"], palms["right"], starts=IK_STARTS, seed=seed, robot=scenario.robot,
        others=others,
    )  # fmt: skip
    hold = hold_configuration(
        ik["q"], {t.key: t.goal for t in tasks}, duration=HOLD_DURATION, robot=scenario.robot
    )
    names = {t.key: t.name for t in tasks}
    ik_errors = {t.name: ik[t.hand] if t.hand else ik["others"][t.key] for t in tasks}
    return {
        "goals": {t.name: list(t.goal) for t in tasks},
        "ik_errors": ik_errors,
        "pelvis_turn": ik["pelvis_turn"],
        "hold_errors": {names[k]: e for k, e in hold["final_errors"].items()},
        "termination_reason": hold["termination_reason"],
        "holdable": holdable(hold),
    }


def instance_checks(evaluator: Evaluator, scenario: Scenario, *, seed: int = 0) -> dict[str, Any]:
    """THE INSTANCE RULE's three checks of ``scenario`` (see the module docstring).

    Args:
        evaluator: runs the action-0 episodes (its spec's robot and settings; the scenario is
            given through the generic id, as :mod:`mtof_gym.run.compatibility` does).
        scenario: the instance to check (its goals already moved).
        seed: seed of the joint IK's drawn starts.

    Returns:
        ``alone`` (task name -> its rule error alone [m]), ``alone_reached`` (task name ->
        bool), ``together_success`` (bool), ``together_rule_errors`` (task name -> [m]),
        ``hold`` (:func:`holding_check`) and ``accepted``: checks 1 and 3 hold and check 2's
        failure is there.
    """
    singles = scenario.alone()
    jobs = [(scenario_env(evaluator.spec, s), None) for s in singles.values()]
    records = evaluator.run([*jobs, (scenario_env(evaluator.spec, scenario), None)])
    alone, together = records[:-1], records[-1]
    reached = {
        n: bool(r["termination_reason"] is None and r["goals_reached"][n])
        for n, r in zip(singles, alone, strict=True)
    }
    hold = holding_check(scenario, seed=seed)
    return {
        "alone": {n: float(r["rule_errors"][n]) for n, r in zip(singles, alone, strict=True)},
        "alone_reached": reached,
        "together_success": bool(together["success"]),
        "together_rule_errors": {k: float(v) for k, v in together["rule_errors"].items()},
        "hold": hold,
        "accepted": all(reached.values()) and not together["success"] and hold["holdable"],
    }
