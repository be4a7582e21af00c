"""Tests of mtof_gym.cost: eq. 10 against hand-computed values on synthetic recordings."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import recording

from mtof_gym.cost import FAILURE_PENALTY, compatibility_cost

# Two hands, five ticks; the first tick is in the settle period (t < 0) and never counts.
T = np.array([-0.002, 0.0, 0.002, 0.004, 0.006])
REF = np.zeros((2, 5, 3))
# Left errors per tick: (9, 0, 0) at t < 0, then
# (0.1, 0, 0), (0, 0.2, 0), (0, 0, 0.3), (0.1, 0.1, 0).
LEFT = np.array([[9.0, 0, 0], [0.1, 0, 0], [0, 0.2, 0], [0, 0, 0.3], [0.1, 0.1, 0]])
# Right errors: constant (0.05, 0, 0) except 1.0 at the settle tick.
RIGHT = np.array([[1.0, 0, 0], *[[0.05, 0, 0]] * 4])
POS = np.stack([LEFT, RIGHT]) + REF


def test_trajectory_and_goal_parts_by_hand():
    rec = recording(POS, REF, T)
    cost = compatibility_cost(rec)
    left_sq = [0.01, 0.04, 0.09, 0.02]
    left = (np.mean(left_sq), 10.0 * 0.02)
    right = (0.0025, 10.0 * 0.0025)
    assert cost.per_task["left_hand"] == pytest.approx(left, rel=1e-12)
    assert cost.per_task["right_hand"] == pytest.approx(right, rel=1e-12)
    assert cost.trajectory == pytest.approx(left[0] + right[0], rel=1e-12)
    assert cost.goal == pytest.approx(left[1] + right[1], rel=1e-12)
    assert cost.penalty == 0.0
    assert cost.total == pytest.approx(sum(left) + sum(right), rel=1e-12)
    assert cost.end_tracking_errors["left_hand"] == pytest.approx(np.sqrt(0.02))
    assert cost.end_tracking_errors["right_hand"] == pytest.approx(0.05)
    assert all(isinstance(v, float) for v in (cost.total, cost.trajectory, cost.goal))


def test_reference_offset_is_what_counts():
    """Errors are recorded minus reference: shifting both by the same amount changes nothing."""
    shift = np.array([0.3, -0.2, 0.7])
    base = compatibility_cost(recording(POS, REF, T))
    shifted = compatibility_cost(recording(POS + shift, REF + shift, T))
    assert shifted.total == pytest.approx(base.total, rel=1e-12)
    moved = compatibility_cost(recording(POS, REF + shift, T))
    assert moved.total != pytest.approx(base.total)


def test_goal_weight():
    rec = recording(POS, REF, T)
    base = compatibility_cost(rec)
    for w in (0.0, 1.0, 3.5):
        cost = compatibility_cost(rec, goal_weight=w)
        assert cost.trajectory == pytest.approx(base.trajectory, rel=1e-12)
        assert cost.goal == pytest.approx(w / 10.0 * base.goal, rel=1e-12)
    assert compatibility_cost(rec, goal_weight=0.0).total == pytest.approx(base.trajectory)


@pytest.mark.parametrize("w", [-1.0, -1e-12, np.nan, np.inf, -np.inf])
def test_invalid_goal_weight_raises(w):
    with pytest.raises(ValueError, match="goal_weight"):
        compatibility_cost(recording(POS, REF, T), goal_weight=w)


def test_inactive_ticks_do_not_count_and_goal_is_last_active_tick():
    """A deactivated task: its mean runs over its active ticks, its goal part at the last one."""
    active = np.ones((2, 5), bool)
    active[0, 3:] = False  # left deactivated after tick 2
    cost = compatibility_cost(recording(POS, REF, T, active))
    left_sq = [0.01, 0.04]
    assert cost.per_task["left_hand"] == pytest.approx((np.mean(left_sq), 0.4), rel=1e-12)
    assert cost.per_task["right_hand"] == pytest.approx((0.0025, 0.025), rel=1e-12)
    assert cost.end_tracking_errors["left_hand"] == pytest.approx(0.2)


def test_task_with_no_counted_tick_costs_nothing():
    active = np.ones((2, 5), bool)
    active[0, 1:] = False  # only the settle tick is active: nothing counts
    cost = compatibility_cost(recording(POS, REF, T, active))
    assert cost.per_task["left_hand"] == (0.0, 0.0)
    assert cost.total == pytest.approx(0.0025 + 0.025, rel=1e-12)


def test_settle_ticks_never_count():
    """Changing anything before t = 0 leaves the cost alone."""
    base = compatibility_cost(recording(POS, REF, T)).total
    pos = POS.copy()
    pos[:, 0] += 100.0
    assert compatibility_cost(recording(pos, REF, T)).total == base
    pos = POS.copy()
    pos[0, 2] += 0.1  # a counted tick does change it
    assert compatibility_cost(recording(pos, REF, T)).total > base


def test_task_names_and_hand_order():
    names = {"left_hand": "front", "right_hand": "back"}
    cost = compatibility_cost(recording(POS, REF, T), names)
    assert set(cost.per_task) == set(cost.end_tracking_errors) == {"front", "back"}
    # Hands in the other order: the same per-task parts, keyed by side.
    swapped = recording(POS[::-1], REF[::-1], T, tasks=("right_hand", "left_hand"))
    other = compatibility_cost(swapped)
    base = compatibility_cost(recording(POS, REF, T))
    for name, parts in base.per_task.items():
        assert other.per_task[name] == pytest.approx(parts, rel=1e-12)


def test_single_hand():
    cost = compatibility_cost(recording(POS[1:], REF[1:], T, tasks=("right_hand",)))
    assert set(cost.per_task) == {"right_hand"}
    assert cost.total == pytest.approx(0.0025 + 0.025, rel=1e-12)


@pytest.mark.parametrize("reason", ["fall", "qp_failure", "non_finite"])
def test_early_termination_adds_penalty(reason):
    complete = compatibility_cost(recording(POS, REF, T))
    failed = compatibility_cost(recording(POS, REF, T, reason=reason))
    assert failed.penalty == FAILURE_PENALTY > 0
    assert failed.trajectory == complete.trajectory and failed.goal == complete.goal
    assert failed.total == pytest.approx(complete.total + FAILURE_PENALTY, rel=1e-12)
    custom = compatibility_cost(recording(POS, REF, T, reason=reason), penalty=5.0)
    assert custom.penalty == 5.0
    assert custom.total == pytest.approx(complete.total + 5.0, rel=1e-12)


def test_failure_ranks_below_a_bad_complete_episode():
    """A complete episode missing by 10 cm all along still beats one that fell at once."""
    t = np.arange(100) * 0.01
    miss = np.zeros((1, 100, 3))
    miss[0, :, 0] = 0.1
    bad = compatibility_cost(recording(miss, np.zeros_like(miss), t, tasks=("left_hand",)))
    fell = compatibility_cost(
        recording(np.zeros((1, 0, 3)), np.zeros((1, 0, 3)), [], tasks=("left_hand",), reason="fall")
    )
    assert np.isfinite(fell.total) and fell.total == 2 * FAILURE_PENALTY  # lost it all
    assert bad.total < fell.total


def test_empty_recording_is_finite():
    rec = recording(np.zeros((2, 0, 3)), np.zeros((2, 0, 3)), [], reason="fall")
    cost = compatibility_cost(rec)
    assert cost.total == 2 * FAILURE_PENALTY  # nothing run: the whole episode lost
    assert cost.trajectory == cost.goal == 0.0


def test_earlier_failure_costs_more():
    """The penalty grows with the share of the episode lost, so failing at once never pays."""
    early = recording(POS, REF, T, reason="fall")
    early.n_planned = 4 * len(T)  # ended after a quarter of the episode
    late = recording(POS, REF, T, reason="fall")
    late.n_planned = len(T) + 1
    c_early, c_late = compatibility_cost(early), compatibility_cost(late)
    assert c_early.penalty == pytest.approx(FAILURE_PENALTY * (1 + 0.75), rel=1e-12)
    assert c_late.penalty == pytest.approx(FAILURE_PENALTY * (1 + 1 / 6), rel=1e-12)
    assert c_early.total > c_late.total


# --- named cost terms ------------------------------------------------------------------------

from mtof_gym.cost import (  # noqa: E402
    COST_TERMS,
    balance,
    check_cost,
    cost_terms,
    energy,
    joint_limits,
    punctuality,
    support_margins,
    weighted_cost,
)


def test_check_cost_names_the_bad_term_and_the_valid_ones():
    assert check_cost({"eq10": 1, "energy": 0.5}) == {"eq10": 1.0, "energy": 0.5}
    valid = "eq10, punctuality, energy, joint_limits, balance"
    with pytest.raises(ValueError, match=rf"unknown term 'nonsense'; valid terms: {valid}"):
        check_cost({"nonsense": 1})
    for bad in (-1, float("nan"), float("inf"), "1", True):
        with pytest.raises(ValueError, match=r"cost\.energy must be"):
            check_cost({"energy": bad})
    with pytest.raises(ValueError, match="every weight is 0"):
        check_cost({"eq10": 0})
    with pytest.raises(ValueError, match="non-empty mapping"):
        check_cost({})


def test_punctuality_is_the_distance_to_the_goal_at_each_task_end_time():
    rec = recording(POS, REF, T)
    goals = np.array([[0.1, 0.0, 0.0], [0.0, 0.0, 0.0]])
    # Left ends at t = 0.002 (palm (0, 0.2, 0), 0.1 off in x too), right at 0.006 ((0.05, 0, 0)).
    value = punctuality(rec, goals, [0.002, 0.006], w=10.0)
    assert value == pytest.approx(10.0 * (0.01 + 0.04) + 10.0 * 0.0025, rel=1e-12)
    # An end time past the recording: the last tick.
    assert punctuality(rec, goals, [1.0, 1.0], w=1.0) == pytest.approx(0.01 + 0.0025)


def test_energy_is_the_mean_squared_relative_torque_over_the_motion():
    rec = recording(POS, REF, T)
    rec.torque_limit = np.array([10.0, 20.0])
    rec.tau = np.tile([5.0, -20.0], (5, 1))
    rec.tau[0] = 1e3  # the settle tick does not count
    assert energy(rec) == pytest.approx(0.25 + 1.0)


def test_joint_limit_barrier():
    rec = recording(POS, REF, T)
    rec.joint_qpos = np.array([7, 8])
    rec.joint_range = np.array([[-1.0, 1.0], [0.0, 2.0]])
    rec.qpos[:, 7] = [5.0, 0.0, 0.0, 0.95, 1.0]  # 1, 1, 0.05 and 0 rad from a stop
    rec.qpos[:, 8] = 1.0  # always 1 rad away
    # Barrier (1 - d / 0.1)^2: 0, 0, 0.25, 1 over the 4 motion ticks.
    assert joint_limits(rec) == pytest.approx((0.25 + 1.0) / 4)


def _rectangle_contacts(n: int, cop: tuple[float, float]) -> np.ndarray:
    """Four corners of a 0.2 x 0.1 m rectangle centred at 0, loaded so that the CoP is ``cop``."""
    corners = np.array([[-0.1, -0.05], [0.1, -0.05], [0.1, 0.05], [-0.1, 0.05]])
    # Bilinear weights put the CoP at any point inside.
    u, v = (cop[0] + 0.1) / 0.2, (cop[1] + 0.05) / 0.1
    w = np.array([(1 - u) * (1 - v), u * (1 - v), u * v, (1 - u) * v]) * 100.0
    contacts = np.zeros((n, 16, 3))
    contacts[:, :4, :2] = corners
    contacts[:, :4, 2] = w
    return contacts


def test_support_margin_and_balance_against_a_rectangle():
    rec = recording(POS, REF, T)
    rec.contacts = _rectangle_contacts(5, (0.0, 0.0))
    np.testing.assert_allclose(support_margins(rec), 0.05)  # the nearer edge, 5 cm
    assert balance(rec) == 0.0  # more than 3 cm inside
    rec.contacts = _rectangle_contacts(5, (0.08, 0.0))
    np.testing.assert_allclose(support_margins(rec), 0.02)
    assert balance(rec) == pytest.approx((1 - 0.02 / 0.03) ** 2)
    rec.contacts[:, 2:, 2] = 0.0  # two contacts left: no polygon
    assert np.all(support_margins(rec) == -np.inf) and balance(rec) == 4.0


def test_support_margins_of_contact_sets_that_come_back():
    """Ticks whose loaded contacts recur after others share their first tick's polygon, as
    when every tick's polygon is computed anew (here the same rectangle, so the same margins)."""
    n = 9
    rec = recording(np.zeros((2, n, 3)), np.zeros((2, n, 3)), np.arange(n) * 0.002)
    rec.contacts = _rectangle_contacts(n, (0.08, 0.0))
    rec.contacts[3:6, 2:, 2] = 0.0  # ticks 3 to 5: two contacts only, no polygon
    margins = support_margins(rec)
    np.testing.assert_allclose(margins[[0, 1, 2, 6, 7, 8]], 0.02)
    assert np.all(margins[3:6] == -np.inf)


def test_weighted_cost_adds_the_penalty_once():
    rec = recording(POS, REF, T, reason="fall")
    eq10 = compatibility_cost(rec)
    terms = cost_terms(rec, eq10, ["eq10"], goals=np.zeros((2, 3)), durations=[0, 0],
                       goal_weight=10.0)  # fmt: skip
    assert weighted_cost(terms, {"eq10": 1.0}, eq10.penalty) == eq10.total
    assert weighted_cost(terms, {"eq10": 2.0}, eq10.penalty) == pytest.approx(
        2 * (eq10.trajectory + eq10.goal) + eq10.penalty
    )
    assert set(COST_TERMS) == {"eq10", "punctuality", "energy", "joint_limits", "balance", "rule"}


def test_rule_shortfall_against_known_answers():
    from mtof_gym.cost import RULE_FREE, RULE_WORST, rule_shortfall
    from mtof_gym.scenarios.witness import MARGIN_ERROR

    assert RULE_FREE == MARGIN_ERROR  # free within the witnesses' margin
    assert rule_shortfall([0.0, 0.01, RULE_FREE], complete=True) == 0.0
    # Just over the rule's 2 cm: (0.5 / 3.5)^2; at "not reached" (5 cm) and beyond: 1.
    assert rule_shortfall([0.02], complete=True) == pytest.approx((0.005 / 0.035) ** 2)
    assert rule_shortfall([RULE_WORST, 0.3, np.inf], complete=True) == pytest.approx(3.0)
    # A fall or a failed QP is the worst, whatever the distances.
    assert rule_shortfall([0.0, 0.0], complete=False) == 2.0
    # Continuous at the free edge, and growing with the miss.
    assert rule_shortfall([RULE_FREE - 1e-9], True) == 0.0
    assert 0.0 < rule_shortfall([RULE_FREE + 1e-6], True) < 1e-8
    errors = np.linspace(0.0, 0.06, 61)
    values = [rule_shortfall([e], True) for e in errors]
    assert np.all(np.diff(values) >= 0)


def test_rule_term_needs_the_rule_errors():
    rec = recording(POS, REF, T)
    eq10 = compatibility_cost(rec)
    with pytest.raises(ValueError, match="'rule' term needs"):
        cost_terms(rec, eq10, ["rule"], goals=np.zeros((2, 3)), durations=[0, 0], goal_weight=10)
    terms = cost_terms(
        rec, eq10, ["rule"], goals=np.zeros((2, 3)), durations=[0, 0], goal_weight=10,
        rule_errors=[0.05, 0.0],
    )  # fmt: skip
    assert terms == {"rule": 1.0}
