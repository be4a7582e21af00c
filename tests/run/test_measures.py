"""COCO's anytime measures (mtof_gym.run.measures) against answers worked by hand."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from mtof_gym.errors import InvalidArgument
from mtof_gym.run.measures import auc, ecdf, ert, holm, target_runtimes


def test_runtimes_follow_the_best_so_far_and_skip_repeats():
    run = pd.DataFrame(
        {
            "evaluation": [1, 2, 3, 2, 4],
            "cost": [1.0, 0.5, 0.7, 0.5, 0.2],
            "repeated": [False, False, False, True, False],
        }
    )
    out = target_runtimes(run, [1.0, 0.6, 0.5, 0.3, 0.1])
    assert out["runtime"].tolist()[:4] == [1.0, 2.0, 2.0, 4.0]
    assert math.isnan(out["runtime"].iloc[4]) and (out["rollouts"] == 4).all()
    with pytest.raises(InvalidArgument, match="columns 'evaluation' and 'cost'"):
        target_runtimes(pd.DataFrame({"cost": [1.0]}), [0.5])


def test_ecdf_counts_pairs_and_auc_is_its_log_area():
    runtimes = [1, 10, np.nan, 100]
    np.testing.assert_allclose(ecdf(runtimes, [1, 9, 10, 100, 1000]), [0.25, 0.25, 0.5, 0.75, 0.75])
    assert auc([1, 1], 100) == 1.0 and auc([np.nan], 100) == 0.0
    assert 0.0 < auc([50], 100) < 0.2  # reached late on the log axis
    with pytest.raises(InvalidArgument):
        ecdf([], [1])


def test_ert_by_hand_and_its_interval():
    # Two runs reach the target at 10 and 30; one spends 100 and does not: (10 + 30 + 100) / 2.
    out = ert([10, 30, np.nan], [50, 60, 100], boot=2000)
    assert out["ert"] == 70.0 and out["successes"] == 2 and out["runs"] == 3
    assert out["low"] <= 70.0 and out["high"] is None  # some resamples hold no success
    assert ert([np.nan], [100])["ert"] is None
    same = ert([10, 10, 10], [10, 10, 10])
    assert same["ert"] == same["low"] == same["high"] == 10.0
    with pytest.raises(InvalidArgument, match="equal, non-empty"):
        ert([1, 2], [1])


def test_holm():
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert holm([0.5, 0.9]) == [1.0, 1.0]
