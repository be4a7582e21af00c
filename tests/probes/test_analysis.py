"""The probes' analysis of scenarios and goals (benchmarks/probes/analysis.py): the criteria on
synthetic records with known answers, the goal grids, the static IK and the standing episode
(short runs)."""

from __future__ import annotations

import numpy as np
import pytest
from analysis import (
    END_MARGIN,
    HOLD_DRIFT,
    NOT_REACHED,
    STANDING_WAIST,
    goal_grid,
    interference_kind,
    interference_margin,
    interferes,
    jointly_reachable,
    meets_single_task_criteria,
    opposing_torso,
    reached,
    scenario_criteria,
    standing_episode,
    torso_at,
    torso_drift,
    torso_settled_off_stops,
)

from mtof_gym.episode import REACHED


def record(*errors: float, reason: str | None = None, margin: float = 0.1, drift: float = 0.0):
    """A synthetic episode record: final errors of tasks "t0", "t1", ... [m]."""
    return {
        "final_errors": {f"t{i}": e for i, e in enumerate(errors)},
        "termination_reason": reason,
        "fell": reason == "fall",
        "torso_end_margin": margin,
        "hold_drift": drift,
        "waist_height_error": 0.001,
    }


def test_goal_grid_is_the_box_x_slowest():
    grid = goal_grid((0.1, 0.2), (-0.1, 0.1), (0.7,))
    assert grid == [(0.1, -0.1, 0.7), (0.1, 0.1, 0.7), (0.2, -0.1, 0.7), (0.2, 0.1, 0.7)]
    assert len(goal_grid((0, 1, 2), (0, 1), (0, 1, 2, 3))) == 24


@pytest.mark.parametrize(
    ("name", "kind"),
    [
        ("MTOF-Configuration-v1", "configuration"),
        ("configuration_v2_fine", "configuration"),
        ("MTOF-Workspace-v1", "workspace"),
        ("MTOF-WorkspaceDeactivation-v1", "workspace"),
        ("workspace_v2", "workspace"),
    ],
)
def test_interference_kind(name, kind):
    assert interference_kind(name) == kind


def test_interference_kind_rejects_other_names():
    with pytest.raises(ValueError, match="configuration/workspace"):
        interference_kind("MTOF-Short-v0")


def test_reached_needs_a_complete_episode_under_2cm():
    assert reached(record(0.019))
    assert reached(record(0.005, 0.0199))
    assert not reached(record(REACHED))
    assert not reached(record(0.005, 0.03))
    assert not reached(record(0.005, reason="qp_failure"))


def test_torso_settled_off_stops_thresholds():
    assert torso_settled_off_stops(record(0.0, margin=END_MARGIN, drift=HOLD_DRIFT - 1e-6))
    assert not torso_settled_off_stops(record(0.0, margin=END_MARGIN - 1e-6))
    assert not torso_settled_off_stops(record(0.0, drift=HOLD_DRIFT))


def test_single_task_criteria_are_both():
    assert meets_single_task_criteria(record(0.01))
    assert not meets_single_task_criteria(record(0.03))
    assert not meets_single_task_criteria(record(0.01, margin=0.0))  # torso on a stop
    assert not meets_single_task_criteria(record(0.01, drift=0.05))  # still moving


def test_interferes_by_kind():
    one_off, both_off = record(0.06, 0.01), record(0.06, 0.055)
    assert interferes(one_off, "configuration") and not interferes(one_off, "workspace")
    assert interferes(both_off, "configuration") and interferes(both_off, "workspace")
    assert not interferes(record(0.04, 0.045), "configuration")
    assert not interferes(
        record(NOT_REACHED, 0.3, reason="fall"), "configuration"
    )  # not an end state


def test_jointly_reachable():
    assert jointly_reachable({"left": 0.002, "right": 0.0099})
    assert not jointly_reachable({"left": 0.002, "right": 0.01})


def test_interference_margin_known_values():
    # alone 1.5 cm at worst: 0.5 cm under 2 cm; together the worse hand 6 cm: 1 cm over 5 cm.
    assert interference_margin([0.01, 0.015], [0.06, 0.03], "configuration") == pytest.approx(0.005)
    # workspace counts the better hand: 3 cm, 2 cm under 5 cm.
    assert interference_margin([0.01, 0.015], [0.06, 0.03], "workspace") == pytest.approx(-0.02)


def test_opposing_torso_compares_roll_and_yaw_signs():
    assert opposing_torso([0.5, -0.4, 0.7], [0.1, 0.4, 0.6]) == {"roll": True, "yaw": False}
    assert opposing_torso([0.0, 0.1, -0.2], [0.0, 0.2, 0.3]) == {"roll": False, "yaw": True}


def hold(*errors: float, reason: str | None = None) -> dict:
    """A synthetic ``hold_configuration`` result: final errors of tasks "t0", "t1" [m]."""
    return {
        "final_errors": {f"t{i}": e for i, e in enumerate(errors)},
        "termination_reason": reason,
    }


def _good(kind: str) -> dict:
    """Records of a scenario whose goals meet every criterion of ``kind``."""
    both = record(0.06, 0.01) if kind == "configuration" else record(0.06, 0.07)
    ik = {"left": 0.001, "right": 0.002}
    return {
        "standing": record(),
        "left": record(0.01),
        "right": record(0.012),
        "both": both,
        **(
            {"ik": ik, "ik_torso_margin": ik, "hold": hold(0.012, 0.019)}
            if kind == "configuration"
            else {}
        ),
    }


@pytest.mark.parametrize("kind", ["configuration", "workspace"])
def test_scenario_criteria_all_hold_for_good_goals(kind):
    crit = scenario_criteria(kind, **_good(kind))
    extra = (
        {
            "both_at_least_one_not_reached",
            "jointly_reachable",
            "jointly_reachable_torso_off_stops",
            "jointly_holdable",
        }
        if kind == "configuration"
        else {"both_neither_reached"}
    )
    assert set(crit) == {
        "never_falls",
        "standing_waist_within_1cm",
        "left_alone_reaches",
        "right_alone_reaches",
        "singles_hold_drift_below_0.02",
        "singles_torso_end_margin_at_least_0.05",
        *extra,
    }
    assert all(crit.values())


@pytest.mark.parametrize(
    ("change", "fails"),
    [
        (
            {"standing": {**record(), "waist_height_error": STANDING_WAIST}},
            "standing_waist_within_1cm",
        ),
        ({"right": record(0.025)}, "right_alone_reaches"),
        ({"left": record(0.01, drift=0.03)}, "singles_hold_drift_below_0.02"),
        ({"right": record(0.01, margin=0.01)}, "singles_torso_end_margin_at_least_0.05"),
        ({"both": record(0.04, 0.03)}, "both_at_least_one_not_reached"),
        ({"ik": {"left": 0.02, "right": 0.0}}, "jointly_reachable"),
        ({"ik_torso_margin": {"left": 0.0, "right": 0.03}}, "jointly_reachable_torso_off_stops"),
        ({"hold": hold(0.01, 0.021)}, "jointly_holdable"),
        ({"hold": hold(0.01, 0.01, reason="qp_failure")}, "jointly_holdable"),
    ],
)
def test_scenario_criteria_each_failure_is_named(change, fails):
    crit = scenario_criteria("configuration", **{**_good("configuration"), **change})
    assert [k for k, ok in crit.items() if not ok] == [fails]


def test_scenario_criteria_a_fall_fails_never_falls():
    crit = scenario_criteria(
        "workspace", **{**_good("workspace"), "both": record(0.3, 0.3, reason="fall")}
    )
    assert not crit["never_falls"] and not crit["both_neither_reached"]


def test_scenario_criteria_configuration_needs_the_ik():
    with pytest.raises(ValueError, match="static IK"):
        scenario_criteria("configuration", **{**_good("configuration"), "ik": None})


def test_standing_episode_alone_stands_still():
    result = standing_episode(0.3)
    rec = result.to_record()
    assert not rec["fell"] and rec["termination_reason"] is None
    assert rec["waist_height_error"] < 0.1 * STANDING_WAIST and rec["foot_slip"] < 1e-3
    assert rec["final_errors"] == {} and rec["cost"] == 0.0
    assert torso_drift(result.recording) < 0.01
    assert rec["torso_end_margin"] > 0.3  # the standing pose is far from the torso stops


def test_standing_episode_holds_the_palms():
    from mtof_gym.sim.simulator import SimulationConfig

    result = standing_episode(0.3, ("left", "right"), simulation=SimulationConfig(settle=0.0))
    rec = result.to_record()
    assert set(rec["final_errors"]) == {"left_hand", "right_hand"}
    assert max(rec["final_errors"].values()) < 1e-3  # a held palm stays where it started
    assert all(rec["goals_reached"].values()) and rec["deactivated"] == dict.fromkeys(
        ("left_hand", "right_hand")
    )
    assert rec["final_errors"] == rec["errors_at_end_time"]
    assert result.recording.t[0] == 0.0  # no settle


def test_torso_at_and_drift_read_the_recording():
    rec = standing_episode(0.2).recording
    assert torso_at(rec, -1e9) == rec.torso[0].tolist()
    assert torso_at(rec, 1e9) == rec.torso[-1].tolist()
    k = int(np.searchsorted(rec.t, 0.1))
    assert torso_at(rec, 0.1) == rec.torso[k].tolist()
    assert torso_drift(rec) == pytest.approx(np.abs(rec.torso - rec.torso[0]).max())
