"""Smoke runs of the benchmark scripts (a few rollouts each): they run end to end and write what
they promise. The full experiments are benchmarks, not tests (see the README for their commands).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCH))


def test_speed_measure_splits_a_tick():
    import speed

    res = speed.measure(episodes=1)
    parts = res["qp_share"] + res["physics_share"] + res["glue_share"]
    assert parts == pytest.approx(1.0, abs=1e-9)
    assert res["ticks_per_episode"] > 0 and res["faster_than_real_time"] > 0
    assert 0 < res["dmp_share_of_episode"] < 1


def test_fuzz_env_few_episodes(tmp_path):
    import fuzz_env

    out = tmp_path / "rows.json"
    assert fuzz_env.main(["--episodes", "3", "--workers", "1", "--out", str(out)]) == 0
    rows = json.loads(out.read_text())
    assert len(rows) == 3 and all(r["error"] is None and r["finite"] for r in rows)


def test_interference_one_scenario():
    import interference

    res = interference.run_scenario("MTOF-Workspace-v0")
    assert set(res) >= {"standing", "left", "right", "both", "criteria"}
    assert set(res["both"]["hands"]) == {"left", "right"}
    assert all(isinstance(v, bool) for v in res["criteria"].values())


def test_static_ik_reaches_reachable_goals():
    from mtof_gym.analysis import static_ik

    ik = static_ik(np.array([0.30, 0.15, 0.70]), np.array([0.30, -0.15, 0.70]), iterations=200)
    assert ik["qp_error"] is None and max(ik["left"], ik["right"]) < 0.01


def test_static_ik_torso_margin_keeps_the_torso_off_its_stops():
    """A pair that the IK reaches only with the torso on its stops: with a margin the torso
    stays 0.05 rad inside them."""
    from mtof_gym.analysis import static_ik

    left, right = np.array([0.36, -0.20, 0.90]), np.array([-0.05, -0.15, 0.78])
    free = static_ik(left, right, iterations=200)
    kept = static_ik(left, right, iterations=200, torso_margin=0.05)
    limits = np.array([[-0.3491, 1.2217], [-0.5236, 0.5236], [-0.8727, 0.8727]])
    torso = np.array(kept["torso"])
    assert np.all(torso >= limits[:, 0] + 0.05 - 1e-6) and np.all(
        torso <= limits[:, 1] - 0.05 + 1e-6
    )
    assert np.min(np.abs(np.array(free["torso"])[:, None] - limits)) < 1e-3  # free: on a stop


def test_regularisation_stand_short():
    import regularisation

    r = regularisation.stand("torque_rate", ("left", "right"), 0.5)
    assert not r["fell"] and set(r["torso_final"]) == {"pitch", "roll", "yaw"}
    assert r["torso_max_drift"] < 0.01 and r["waist_height_error"] < 0.005
    assert len(r["hand_drift"]) == 2 and max(r["hand_drift"]) < 0.005


def test_action_scale_counts_completed_episodes():
    import action_scale

    summary = action_scale.measure(["MTOF-Configuration-v0"], "torque_rate", [0.05], 2, 0, 1)
    cell = summary["MTOF-Configuration-v0"]["0.05"]
    assert cell["samples"] == 2 and sum(cell["reasons"].values()) == 2
    assert cell["completed_fraction"] == cell["reasons"].get("complete", 0) / 2
    assert action_scale.recommended(summary["MTOF-Configuration-v0"], 0.0) == 0.05


def test_compare_optimizers_smoke(tmp_path):
    import compare_optimizers

    argv = [
        "--budget",
        "11",
        "--seeds",
        "0",
        "--optimizers",
        "random",
        "--scenarios",
        "MTOF-Configuration-v0",
        "--workers",
        "1",
        "--out",
        str(tmp_path / "cmp"),
        "--figures",
        str(tmp_path / "fig"),
    ]
    assert compare_optimizers.main(argv) == 0
    assert (tmp_path / "cmp" / "compare_optimizers.csv").exists()
    assert (tmp_path / "cmp" / "summary.md").read_text().startswith("| scenario")
    restored = pd.read_csv(tmp_path / "cmp" / "restore.csv")
    assert len(restored) == 1 and restored.cost[0] <= restored.cost_before[0] * 1.01
    assert (tmp_path / "fig" / "compare_optimizers.png").stat().st_size > 0


def test_reproduce_paper_smoke(tmp_path):
    import reproduce_paper

    argv = [
        "--updates",
        "1",
        "--popsize",
        "2",
        "--workers",
        "1",
        "--quiet",
        "--scenarios",
        "MTOF-Configuration-v0",
        "--out",
        str(tmp_path / "paper"),
        "--figures",
        str(tmp_path / "fig"),
    ]
    assert reproduce_paper.main(argv) == 0
    summaries = json.loads((tmp_path / "paper" / "summaries.json").read_text())
    assert set(summaries["MTOF-Configuration-v0"]) == {
        "fitted",
        "optimised",
        "restored",
        "left_alone",
        "right_alone",
    }
    assert (tmp_path / "paper" / "trajectories" / "configuration__optimised.csv").exists()


def test_workspace_timing_smoke(tmp_path):
    import workspace_timing

    out = tmp_path / "timing.json"
    assert workspace_timing.main(["--runs", "--delays", "0", "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    (row,) = result["sequences"]
    assert row["in_box"] and row["max_abs_action"] < 1e-6  # delay 0 is the fitted reach
    assert result["flatness"] == []
    assert row["right_error_at_3s_cm"] > 2.0  # together, the right hand does not attain its goal


def test_time_to_threshold_smoke(tmp_path):
    import time_to_threshold

    argv = ["--optimizers", "random", "--updates", "1", "--popsize", "2", "--workers", "1"]
    assert time_to_threshold.main([*argv, "--out", str(tmp_path)]) == 0
    (row,) = json.loads((tmp_path / "summary.json").read_text())
    assert row["optimizer"] == "random" and row["rollouts"] == 4  # mean, 2 samples, mean
    assert set(row["first_under"]) == {"1x", "2x", "4x", "8x", "16x"}
    assert row["threshold"] > 0 and row["final"]["cost_of_mean"] > 0
