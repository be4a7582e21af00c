"""The success rules on synthetic distance curves with known answers (scenarios.success)."""

from __future__ import annotations

import numpy as np
import pytest

from mtof_gym.scenarios.success import RULES, SETTLE_WINDOW, episode_success, outcomes

T = np.round(np.arange(0.0, 6.0 + 1e-9, 0.01), 2)  # motion time of the ticks [s]


def _ramp(under_at: float, level: float = 0.01, far: float = 0.10) -> np.ndarray:
    """A distance that falls from ``far`` to ``level`` at ``under_at`` and stays there [m]."""
    return np.where(T < under_at, far, level)


def _one(dist, rule, duration=4.0, deactivated=None, complete=True):
    (out,) = outcomes(T, np.asarray([dist]), [duration], [deactivated], complete, rule)
    return out


def test_settled_within_half_a_second_of_the_end_time():
    on_time = _one(_ramp(4.3), "settled")
    assert on_time.reached and on_time.time_to_reach == pytest.approx(4.3)
    assert on_time.rule_error == pytest.approx(0.01)
    assert SETTLE_WINDOW == 0.5
    late = _one(_ramp(4.6), "settled")  # under 2 cm only from 4.6 s: 0.1 s too late
    assert not late.reached and late.time_to_reach == pytest.approx(4.6)
    assert late.rule_error == pytest.approx(0.10)  # the window from 4.5 s sees the 10 cm
    # Under 2 cm at 4 s but out again in the window: not reached, though at the end it is.
    leaves = _ramp(3.0)
    leaves[(T > 5.0) & (T < 5.2)] = 0.03
    out = _one(leaves, "settled")
    assert not out.reached and out.final_error == pytest.approx(0.01)
    assert out.time_to_reach == pytest.approx(5.2) and out.rule_error == pytest.approx(0.03)
    # Never under 2 cm: no time to reach.
    assert _one(np.full(T.size, 0.05), "settled").time_to_reach is None


def test_an_incomplete_episode_reaches_nothing_by_the_v1_rules():
    for rule in ("settled", "attained"):
        assert not _one(_ramp(1.0), rule, complete=False).reached


def test_a_deactivated_task_counts_only_if_the_episode_completes():
    k = int(np.searchsorted(T, 3.0))
    dist = _ramp(2.9, level=0.012)
    reached = _one(dist, "settled", duration=3.0, deactivated=k)
    assert reached.reached and reached.deactivated == pytest.approx(3.0)
    assert reached.rule_error == pytest.approx(0.012)  # its error at the deactivation
    assert not _one(dist, "settled", duration=3.0, deactivated=k, complete=False).reached
    # v0 kept its rule: a deactivated task counts even if the episode fails later.
    assert _one(dist, "end", duration=3.0, deactivated=k, complete=False).reached


def test_attained_looks_at_the_end_time_only():
    lost = np.where(T < 3.0, 0.10, 0.01)
    lost[T > 3.5] = 0.08  # attained at 3 s, lost afterwards: test case 2 without deactivation
    out = _one(lost, "attained", duration=3.0)
    assert out.reached and out.rule_error == pytest.approx(0.01)
    assert not _one(lost, "settled", duration=3.0).reached
    assert out.error_at_end_time == pytest.approx(0.01) and out.final_error == pytest.approx(0.08)


def test_episode_success_needs_every_needed_task():
    a, b = _one(_ramp(4.1), "settled"), _one(_ramp(5.0), "settled")
    assert episode_success({"a": a, "b": b}, ["a"], True, "settled")
    assert not episode_success({"a": a, "b": b}, ["a", "b"], True, "settled")
    with pytest.raises(ValueError, match="unknown success rule 'soon'"):
        outcomes(T, np.zeros((1, T.size)), [1.0], [None], True, "soon")
    assert set(RULES) == {"settled", "attained", "end", "end_time"}
