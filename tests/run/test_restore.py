"""The restore step: tasks whose optimised changes the cost does not need go back to their fits."""

from __future__ import annotations

import numpy as np
import pytest

from mtof_gym.run.restore import restore_unneeded

SLICES = {"needed": slice(0, 3), "flat": slice(3, 6), "unsafe": slice(6, 9)}
OPTIMISED = np.array([0.5, -0.2, 0.1, 0.7, 0.7, -0.3, 0.2, 0.0, 0.0])


def fake_evaluate(calls: list):
    """Cost 1 + |x_needed - optimum|^2 - 1e-4 |x_flat|; x_unsafe at 0 makes the episode fail.

    Restoring "flat" costs 1.7e-4 (relative), "needed" 0.3, "unsafe" a failed episode.
    """

    def evaluate(actions):
        out = []
        for a in actions:
            calls.append(np.array(a))
            cost = 1.0 + float(np.sum((a[0:3] - OPTIMISED[0:3]) ** 2)) - 1e-4 * np.abs(a[3:6]).sum()
            failed = not np.any(a[6:9])
            out.append(
                {
                    "cost": cost + (0.5 if failed else 0.0),
                    "termination_reason": "qp_failure" if failed else None,
                }
            )
        return out

    return evaluate


def test_restores_only_the_task_the_cost_does_not_need():
    calls: list = []
    result = restore_unneeded(fake_evaluate(calls), OPTIMISED, SLICES, tolerance=0.01)
    assert result.restored == ("flat",)
    np.testing.assert_array_equal(result.action[3:6], 0.0)
    np.testing.assert_array_equal(result.action[[0, 1, 2, 6, 7, 8]], OPTIMISED[[0, 1, 2, 6, 7, 8]])
    assert result.initial_cost == pytest.approx(1.0 - 1.7e-4)
    assert result.cost == pytest.approx(1.0)
    # Round 0 tries the three tasks in one batch, round 1 the two left; restoring "unsafe"
    # makes the episode fail, so it is never accepted.
    rows = [(t["round"], t["task"], t["accepted"], t["complete"]) for t in result.trials]
    assert rows == [
        (0, "needed", False, True),
        (0, "flat", True, True),
        (0, "unsafe", False, False),
        (1, "needed", False, True),
        (1, "unsafe", False, False),
    ]
    assert len(calls) == 1 + 3 + 2  # the optimised action once, then one batch per round


def test_tolerance_decides_what_is_needed():
    result = restore_unneeded(fake_evaluate([]), OPTIMISED, SLICES, tolerance=1e-6)
    assert result.restored == ()
    np.testing.assert_array_equal(result.action, OPTIMISED)
    loose = restore_unneeded(fake_evaluate([]), OPTIMISED, SLICES, tolerance=10.0)
    assert set(loose.restored) == {"flat", "needed"}  # never into a failure, whatever the tolerance
    np.testing.assert_array_equal(loose.action[6:9], OPTIMISED[6:9])


def test_tasks_already_at_their_fit_are_not_tried_and_the_given_record_is_used():
    calls: list = []
    action = OPTIMISED.copy()
    action[0:3] = 0.0
    record = {"cost": 1.0 + float(np.sum(OPTIMISED[0:3] ** 2)) - 1.7e-4, "termination_reason": None}
    result = restore_unneeded(fake_evaluate(calls), action, SLICES, initial_record=record)
    assert {t["task"] for t in result.trials} == {"flat", "unsafe"}
    assert result.initial_record is record and len(calls) == 2 + 1


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"tolerance": -0.1}, "tolerance=-0.1: expected a finite number >= 0"),
        ({"tolerance": float("nan")}, "expected a finite number"),
        ({"slices": {"x": slice(5, 12)}}, "task 'x': slice"),
    ],
)
def test_bad_input_raises_naming_the_value(kwargs, match):
    args = {"slices": SLICES, **kwargs}
    slices = args.pop("slices")
    with pytest.raises(ValueError, match=match):
        restore_unneeded(fake_evaluate([]), OPTIMISED, slices, **args)
