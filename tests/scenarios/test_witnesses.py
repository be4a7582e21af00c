"""Every witness replays: its action, on its id's own env, meets the scenario's success rule.

A witness was accepted with a margin (needed goals within 1.5 cm where the rule looks, centre of
pressure 1 cm inside the feet), so a replay on another CPU, whose floats differ in their last
digits, still succeeds. An id without a witness is reported open, and one whose action 0
succeeds is a tutorial.
"""

from __future__ import annotations

import json
import warnings

import gymnasium as gym
import numpy as np
import pytest
from helpers import REPO_ROOT

import mtof_gym
from mtof_gym.scenarios.witness import (
    MARGIN_SUPPORT,
    load_witness,
    meets_margin,
    misaligned,
    status,
)

WITNESSED = [i for i in mtof_gym.SCENARIO_IDS if load_witness(i) is not None]


def test_every_id_has_a_status():
    for env_id in mtof_gym.SCENARIO_IDS:
        witness = load_witness(env_id)
        expected = (
            "open" if witness is None else ("tutorial" if witness["action0_success"] else "graded")
        )
        if expected == "graded" and env_id in misaligned():
            expected = "misaligned"
        assert status(env_id) == expected


def test_the_misaligned_ids_are_those_the_held_out_measurement_failed():
    """envs/verdicts.json holds exactly the scenarios benchmarks/alignment.py --judge failed."""
    path = REPO_ROOT / "benchmarks/results/alignment/alignment.json"
    judged = json.loads(path.read_text())["scenarios"]
    assert set(misaligned()) == {i for i, v in judged.items() if not v["passes"]}
    for env_id in misaligned():
        assert load_witness(env_id) is not None and status(env_id) == "misaligned"


@pytest.mark.parametrize("env_id", WITNESSED)
def test_the_witness_replays(env_id):
    from helpers import robot_or_skip

    robot_or_skip(mtof_gym.load_scenario(env_id).robot)
    witness = load_witness(env_id)
    assert witness["id"] == env_id and witness["found_by"]["how"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mtof_gym.OutdatedScenarioWarning)
        env = gym.make(env_id, compatibility=False)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.asarray(witness["action"], dtype=float))
    env.close()
    assert info["success"], info["rule_errors"]
    assert info["termination_reason"] is None and info["support_margin"] >= MARGIN_SUPPORT / 2
    needed = mtof_gym.load_scenario(env_id).success_goals
    # Its record, on any machine: the margins it was accepted with, to within a millimetre, and
    # the errors it was recorded with, to within 0.1 mm. The cost only within 2 %: a balance
    # term (the shortfall of the centre of pressure's margin) moves with the contacts' last
    # digits. MTOF-Configuration-v1's witness costs 0.7 % less on an AMD EPYC with AVX-512 than
    # where it was found (margin 1.05 against 1.02 cm), its errors equal to 0.01 mm.
    assert all(info["rule_errors"][n] <= 0.016 for n in needed)
    assert info["rule_errors"] == pytest.approx(witness["record"]["rule_errors"], abs=1e-4)
    assert info["cost"] == pytest.approx(witness["record"]["cost"], rel=2e-2)
    assert meets_margin(witness["record"], list(needed)) == []


def test_the_rule_term_is_0_for_a_witness_and_largest_for_the_fitted_reaches():
    """``cost={"rule": ...}`` measures the success rule: 0 for test case 1's witness (its goals
    within the witnesses' 1.5 cm where the rule looks), 1 per needed goal for the fitted reaches
    (both end more than 5 cm away)."""
    env_id = "MTOF-Configuration-v1"
    env = gym.make(env_id, compatibility=False, cost={"eq10": 1.0, "rule": 1.0})
    env.reset(seed=0)
    _, _, _, _, witness = env.step(np.asarray(load_witness(env_id)["action"], dtype=float))
    _, _, _, _, fitted = env.step(np.zeros(env.action_space.shape))
    env.close()
    assert witness["success"] and witness["cost_terms"]["rule"] == 0.0
    assert witness["cost"] == pytest.approx(witness["cost_terms"]["eq10"])
    assert not fitted["success"] and fitted["cost_terms"]["rule"] == pytest.approx(2.0)
