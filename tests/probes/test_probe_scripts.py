"""The research probes (benchmarks/probes/): their scripts' logic on small inputs.

The probes import their shared modules (``analysis``, ``variants``) from their own
folder, which ``conftest.py`` puts on ``sys.path`` as running a probe script does.
"""

from __future__ import annotations

import json
from pathlib import Path
from types import ModuleType

import pytest
from helpers import BENCH
from helpers import load_script as load_from

PROBES = BENCH / "probes"


def load_script(name: str) -> ModuleType:
    """A probe script imported as a module from its file."""
    return load_from(name, PROBES)


def _candidate(alone, together, interferes=True, **extra) -> dict:
    return {
        "left_goal": [0.3, 0.1, 0.7],
        "right_goal": [0.3, -0.1, 0.7],
        "alone": alone,
        "together": together,
        "interferes": interferes,
        "torso_final_left_alone": [0.1, -0.3, 0.5],
        "torso_final_right_alone": [0.1, 0.3, 0.6],
        "static_ik": {"left": 0.001, "right": 0.002},
        **extra,
    }


def test_interference_criteria_of_a_short_scenario(short_scenario_file):
    """The short scenario's goals are easy: every hand reaches, so nothing interferes."""
    from mtof_gym.scenarios.files import load_scenario

    interference = load_script("interference")
    res = interference.run_scenario(
        "MTOF-Configuration-v1", scenario=load_scenario(short_scenario_file)
    )
    crit = res["criteria"]
    assert crit["never_falls"] and crit["standing_waist_within_1cm"]
    assert crit["left_alone_reaches"] and crit["right_alone_reaches"]
    assert crit["jointly_reachable"] and crit["jointly_reachable_torso_off_stops"]
    assert not crit["both_at_least_one_not_reached"] and not res["all_criteria_hold"]
    assert max(h["final_error"] for h in res["both"]["hands"].values()) < 0.02
    assert res["standing"]["hands"] == {} and res["standing"]["waist_height_error"] < 0.01
    assert set(res["opposing_torso_at_end"]) == {"roll", "yaw"}


def test_find_goals_episode_is_a_record_the_criteria_read(short_scenario_file):
    find_goals = load_script("find_goals")
    goal = [0.26, 0.20, 0.70]
    run = find_goals._episode(("torque_rate", str(short_scenario_file), ["left_hand"], [goal]))
    assert run["tasks"] == ["left_hand"] and run["goals"] == [goal]
    assert run["final_errors"]["left_hand"] < 0.02 and run["termination_reason"] is None
    assert len(run["torso_mid"]) == 3 and len(run["torso_final"]) == 3
    good = {**run, "hold_drift": 0.0}  # the short scenario's hold is too short to settle
    bad = {**good, "torso_end_margin": 0.0}
    assert find_goals._reached_alone([good, bad, run], "left_hand") == [goal]
    assert find_goals._reached_alone([good], "right_hand") == []


def _find_goals_result(tmp_path: Path, scenario: str, candidates: list[dict]) -> Path:
    path = tmp_path / f"find_goals_{scenario}.json"
    data = {"scenario": scenario, "regularisations": {"torque_rate": {"candidates": candidates}}}
    path.write_text(json.dumps(data))
    return path


def test_rank_goals_keeps_and_orders_the_qualifying_pairs(tmp_path, capsys):
    rank_goals = load_script("rank_goals")
    candidates = [
        _candidate([0.01, 0.01], [0.06, 0.01]),  # score min(1, 1) cm
        _candidate([0.005, 0.005], [0.08, 0.02]),  # score min(1.5, 3) cm: best
        _candidate([0.025, 0.01], [0.09, 0.01]),  # a hand alone misses: dropped
        _candidate([0.01, 0.01], [0.03, 0.02], interferes=False),  # dropped
        _candidate([0.01, 0.01], [0.09, 0.01], static_ik={"left": 0.05, "right": 0.0}),  # dropped
    ]
    path = _find_goals_result(tmp_path, "configuration_test", candidates)
    assert rank_goals.main([str(path)]) == 0
    ranked = json.loads((tmp_path / "find_goals_configuration_test_ranked.json").read_text())
    assert [round(c["score"], 6) for c in ranked] == [0.015, 0.01]
    assert all(c["regularisation"] == "torque_rate" for c in ranked)
    assert ranked[0]["opposing_roll"] is True and ranked[0]["opposing_yaw"] is False
    assert "2 candidates meet every criterion" in capsys.readouterr().out


def test_rank_goals_workspace_scores_the_better_hand(tmp_path):
    rank_goals = load_script("rank_goals")
    data = {
        "scenario": "workspace_test",
        "regularisations": {"r": {"candidates": [_candidate([0.01, 0.01], [0.09, 0.06])]}},
    }
    (ranked,) = rank_goals.rank(data)
    assert ranked["score"] == pytest.approx(0.01)  # min(2 - 1, 6 - 5) cm
    assert "opposing_roll" not in ranked


def test_screen_goals_qualifying_and_scenario_file(tmp_path):
    from mtof_gym.scenarios.files import load_scenario

    screen_goals = load_script("screen_goals")
    margins = {"torso_end_margin_alone": [0.1, 0.1]}
    reachable = _candidate([0.01, 0.015], [0.06, 0.03], **margins)
    far = {**_candidate([0.01, 0.01], [0.08, 0.03], **margins), "left_goal": [1.0, 0.1, 0.7]}
    on_stop = {**_candidate([0.01, 0.01], [0.09, 0.03]), "torso_end_margin_alone": [0.01, 0.1]}
    path = _find_goals_result(tmp_path, "configuration_test", [reachable, far, on_stop])
    (kept,) = screen_goals.qualifying([path], torso_margin=0.05)
    assert kept["left_goal"] == reachable["left_goal"] and kept["source"] == path.name
    assert kept["score"] == pytest.approx(0.005)  # min(2 - 1.5, 6 - 5) cm
    assert (
        max(kept["static_ik_torso_margin"]["left"], kept["static_ik_torso_margin"]["right"]) < 0.01
    )

    toml = screen_goals.scenario_file(
        "MTOF-Configuration-v1", [0.3, 0.1, 0.7], [0.2, -0.1, 0.8], tmp_path
    )
    sc = load_scenario(toml)
    base = load_scenario("MTOF-Configuration-v1")
    assert [t.goal for t in sc.tasks] == [(0.3, 0.1, 0.7), (0.2, -0.1, 0.8)]
    assert sc.duration == base.duration and sc.recommended_sigma == base.recommended_sigma


def test_regularisation_stand_short():
    regularisation = load_script("regularisation")
    r = regularisation.stand("torque_rate", ("left", "right"), 0.5)
    assert not r["fell"] and set(r["torso_final"]) == {"pitch", "roll", "yaw"}
    assert r["torso_max_drift"] < 0.01 and r["waist_height_error"] < 0.005
    assert len(r["hand_drift"]) == 2 and max(r["hand_drift"]) < 0.005
    assert r["termination_reason"] is None and r["foot_slip"] < 0.005


@pytest.mark.slow
def test_interference_of_the_shipped_workspace_scenario():
    res = load_script("interference").run_scenario("MTOF-Workspace-v1")
    assert res["all_criteria_hold"], res["criteria"]
    assert min(h["final_error"] for h in res["both"]["hands"].values()) > 0.05
    assert res["left"]["hands"]["left"]["final_error"] < 0.02


def test_joint_reach_keeps_interfering_pairs_and_basin_probe_ranks_by_margin(tmp_path):
    joint_reach, basin_probe = load_script("joint_reach"), load_script("basin_probe")
    cand = {
        "left_goal": [0.3, 0.0, 0.8],
        "right_goal": [-0.1, -0.1, 0.8],
        "alone": [0.01, 0.015],
        "together": [0.06, 0.03],
        "together_reason": None,
        "interferes": True,
        "torso_end_margin_alone": [0.1, 0.1],
    }
    results = {
        "regularisations": {
            "torque_rate": {
                "candidates": [
                    cand,
                    {**cand, "left_goal": [0.4, 0.0, 0.8], "alone": [0.01, 0.025]},  # fails alone
                    {
                        **cand,
                        "left_goal": [0.5, 0.0, 0.8],
                        "together_reason": "qp_failure",
                        "interferes": False,
                    },
                    {  # reached
                        **cand,
                        "left_goal": [0.6, 0.0, 0.8],
                        "together": [0.04, 0.03],
                        "interferes": False,
                    },
                ]
            }
        }
    }
    path = tmp_path / "find_goals_x.json"
    path.write_text(json.dumps(results))
    pairs = joint_reach.interfering_pairs([path])
    assert [p["left_goal"] for p in pairs] == [[0.3, 0.0, 0.8]]
    held = {**pairs[0], "pelvis_held": {"hold_final_errors": [0.012, 0.018]}}
    # margins: alone 2 - 1.5 = 0.5 cm, together 6 - 5 = 1 cm, hold 2 - 1.8 = 0.2 cm
    assert basin_probe.margin(held) == pytest.approx(0.002)


def test_end_equilibrium_measures_a_short_scenario(short_scenario_file):
    """The short scenario's palms reach alone and together: small errors, every episode kept."""
    res = load_script("end_equilibrium").probe(str(short_scenario_file), n=1)
    assert res["needed"] == ["left_hand", "right_hand"]
    assert set(res["records"]) == {"action 0", "random 0"} and res["complete_episodes"] == 2
    for name in res["needed"]:
        t = res["tasks"][name]
        assert t["alone_action_0"] < 0.02 and t["final_min"] <= t["final_max"] < 0.05
        assert t["rule_min"] == min(r["rule_errors"][name] for r in res["records"].values())
