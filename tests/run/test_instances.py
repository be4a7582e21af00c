"""THE INSTANCE RULE (``mtof_gym.run.instances``): known answers on test case 2's goals.

- the shipped goals pass: each palm alone reaches its goal, together the rule fails, and the
  right palm's goal (the only one the rule needs) is held;
- a right goal moved out of the palm's reach fails checks 1 and 3, so the draw is rejected.
"""

from __future__ import annotations

import numpy as np
import pytest

from mtof_gym.run.backends import make_evaluator
from mtof_gym.run.evaluators import EnvSpec
from mtof_gym.run.instances import holding_check, instance_checks
from mtof_gym.scenarios.files import load_scenario

ID = "MTOF-Workspace-v2"


@pytest.fixture(scope="module")
def evaluator():
    with make_evaluator("serial", EnvSpec(ID, {})) as ev:
        yield ev


def test_the_shipped_goals_pass_the_rule(evaluator):
    checks = instance_checks(evaluator, load_scenario(ID))
    assert checks["alone_reached"] == {"left_hand": True, "right_hand": True}
    assert max(checks["alone"].values()) < 0.02
    assert checks["together_success"] is False
    assert checks["together_rule_errors"]["right_hand"] > 0.02
    hold = checks["hold"]
    assert set(hold["goals"]) == {"right_hand"} and hold["holdable"]
    assert hold["termination_reason"] is None and hold["hold_errors"]["right_hand"] < 0.02
    assert checks["accepted"]


def test_a_goal_out_of_reach_is_rejected(evaluator):
    sc = load_scenario(ID)
    far = sc.with_goals({"right_hand": np.add(sc.task("right_hand").goal, (0.0, -0.15, 0.0))})
    checks = instance_checks(evaluator, far)
    assert not checks["alone_reached"]["right_hand"] and not checks["hold"]["holdable"]
    assert not checks["accepted"]


def test_holding_check_holds_both_palms_of_test_case_1():
    hold = holding_check(load_scenario("MTOF-Configuration-v2"))
    assert set(hold["hold_errors"]) == {"left_hand", "right_hand"}
    assert hold["holdable"] and max(hold["ik_errors"].values()) < 0.03
    assert hold["pelvis_turn"] < 0.05
