"""The outside-client example runs through the plain Gymnasium API (a few episodes)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_gym_pibb_client_smoke(capsys, monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))
    import gym_pibb_client

    code = gym_pibb_client.main(["--updates", "1", "--popsize", "2", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert out["recommended_sigma"] == 0.1 and out["rollouts"] == 4
    assert set(out["goals_reached_after"]) == {"left_hand", "right_hand"}  # no "_" masks
    assert set(out["final_errors_after"]) == {"left_hand", "right_hand"}
    assert out["cost_of_mean_before"] > 0 and out["cost_of_mean_after"] > 0
    assert code in (0, 1)
    sys.modules.pop("gym_pibb_client", None)
