"""The outside-client example runs through the plain Gymnasium API (a few episodes)."""

from __future__ import annotations

import json
import sys

from helpers import REPO_ROOT

EXAMPLES = REPO_ROOT / "examples"


def test_gym_pibb_client_lowers_the_cost(capsys, monkeypatch):
    """Two updates of PI^BB on test case 2 through ``gym.make_vec``: the cost of the mean goes
    down (0.0825 -> 0.0771 on the machine the results were made on), no goal is reached yet, so
    the example says it did not solve the scenario (exit status 1)."""
    monkeypatch.syspath_prepend(str(EXAMPLES))
    import gym_pibb_client

    argv = ["--env", "MTOF-Workspace-v1", "--updates", "2", "--popsize", "4", "--json"]
    code = gym_pibb_client.main(argv)
    out = json.loads(capsys.readouterr().out)
    assert out["recommended_sigma"] == 0.05 and out["rollouts"] == 10
    assert set(out["goals_reached_after"]) == {"left_hand", "right_hand"}  # no "_" masks
    assert out["cost_of_mean_after"] < 0.95 * out["cost_of_mean_before"]
    assert not any(out["goals_reached_after"].values()) and code == 1
    sys.modules.pop("gym_pibb_client", None)
