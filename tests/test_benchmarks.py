"""The benchmark scripts: they are scripts over the package's public API, each runs, and their
pieces compute what they claim.

The default run checks every script's ``--help`` and the scripts' own logic on small inputs
(short scenarios, synthetic result files). The end-to-end smoke runs (full shipped episodes, a
few rollouts each) are marked ``slow``. The full experiments are benchmarks, not tests (see the
README for their commands). The shared analysis (criteria, static IK) is tested in
``test_analysis.py``.
"""

from __future__ import annotations

import ast
import functools
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pandas as pd
import pytest
from helpers import recording

import mtof_gym
import mtof_gym.cost

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"
SCRIPTS = sorted(p.stem for p in BENCH.glob("*.py"))


@functools.cache
def load_script(name: str) -> ModuleType:
    """A benchmark script imported as a module from its file (``sys.path`` left alone)."""
    spec = importlib.util.spec_from_file_location(f"_bench_{name}", BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def run_script(name: str, *args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    """Run a benchmark script as a command, with this checkout's package importable."""
    package_root = str(Path(mtof_gym.__file__).resolve().parents[1])
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [package_root, env.get("PYTHONPATH")]))
    return subprocess.run(
        [sys.executable, str(BENCH / f"{name}.py"), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        check=False,
    )


# --- every script: public API only, and it runs ---------------------------------------------


def _imported_modules(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def test_scripts_import_the_package_not_each_other_nor_edit_sys_path():
    for name in SCRIPTS:
        path = BENCH / f"{name}.py"
        assert "sys.path" not in path.read_text(), name
        assert not (_imported_modules(path) & set(SCRIPTS)), name
    for path in (ROOT / "mtof_gym").rglob("*.py"):
        assert "benchmarks" not in _imported_modules(path), path


@pytest.mark.parametrize("name", SCRIPTS)
def test_script_help(name):
    proc = run_script(name, "--help", timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("usage:")


# --- the scripts' logic on small inputs ------------------------------------------------------


def test_action_scale_recommended_is_the_largest_sigma_on_target():
    action_scale = load_script("action_scale")
    summary = {
        "0.05": {"completed_fraction": 1.0},
        "0.1": {"completed_fraction": 0.92},
        "0.2": {"completed_fraction": 0.6},
        "0.3": {"completed_fraction": 0.95},  # the largest on target, even after a dip
    }
    assert action_scale.recommended(summary, 0.9) == 0.3
    assert action_scale.recommended(summary, 0.99) == 0.05
    assert action_scale.recommended(summary, 1.01) is None


def test_action_scale_recommended_is_where_most_samples_succeed():
    action_scale = load_script("action_scale")
    summary = {
        "0.05": {"completed_fraction": 1.0, "success_fraction": 0.0},
        "0.1": {"completed_fraction": 0.7, "success_fraction": 0.08},
        "0.2": {"completed_fraction": 0.2, "success_fraction": 0.08},  # a tie: the smaller
        "0.3": {"completed_fraction": 0.02, "success_fraction": 0.0},
    }
    assert action_scale.recommended(summary, 0.9) == 0.1
    none = {k: {**v, "success_fraction": 0.0} for k, v in summary.items()}
    assert action_scale.recommended(none, 0.9) == 0.05


def test_compare_optimizers_success_and_markdown():
    compare = load_script("compare_optimizers")
    row = {
        "final_error_left_hand": 0.01,
        "final_error_right_hand": 0.03,
        "error_at_end_left_hand": 0.2,
        "error_at_end_right_hand": 0.015,
    }
    assert not compare.success(row, "MTOF-Configuration-v1")  # the right hand ends 3 cm off
    assert compare.success(row, "MTOF-Workspace-v1")  # the right hand attains at its end time
    table = compare.markdown(pd.DataFrame({"a": ["x"], "b": [0.123456]}))
    assert table == "| a | b |\n|---|---|\n| x | 0.1235 |\n"


def test_criteria_measures_every_term_and_judges_the_demonstrations(short_scenario_file):
    crit = load_script("criteria")
    kwargs = {"scenario": short_scenario_file, "settle": 0.1}
    m = crit.measure("MTOF-Scenario-v0", np.zeros(120), kwargs)
    assert set(m["terms"]) == set(mtof_gym.cost.COST_TERMS) and m["complete"]
    assert 0 < m["terms"]["energy"] < 1 and m["min_support_margin"] > 0
    assert m["closest_joint_approach"] >= -1e-3  # MuJoCo's stops hold the joints

    def case(at_end, energy, margin, reached=(True, True)):
        goals = dict(zip(("left_hand", "right_hand"), reached, strict=True))
        after = {
            "complete": True,
            "errors_at_end_time": dict(zip(("left_hand", "right_hand"), at_end, strict=True)),
            "attained_at_end_time": {k: v < 0.02 for k, v in zip(goals, at_end, strict=True)},
            "terms": {"energy": energy},
            "min_support_margin": margin,
            "goals_reached": goals,
            "final_errors": {},
        }
        return {"after": after}

    verdicts = crit.demonstrations(
        {
            "tc1_eq10": case((0.1, 0.1), 0.20, 0.010),
            "tc1_punctuality": case((0.015, 0.03), 0.20, 0.010),
            "tc1_energy": case((0.1, 0.1), 0.15, 0.010),
            "tc1_balance": case((0.1, 0.1), 0.20, 0.020),
            "tc1_punctuality_balance": case((0.015, 0.03), 0.20, 0.005),  # narrower: fails
            "tc2_punctuality": case((0.05, 0.01), 0.2, 0.05),
        }
    )
    holds = {k: v["holds"] for k, v in verdicts.items()}
    assert holds == {
        "tc1_punctuality_both_within_2cm_at_4s": False,  # the right palm is 3 cm off at 4 s
        "tc2_punctuality_right_attained_at_3s": True,
        "tc1_energy_lower_at_equal_success": True,
        "tc1_balance_larger_cop_margin": True,
        "tc1_punctuality_balance_larger_cop_margin": False,
    }
    assert verdicts["tc1_punctuality_balance_larger_cop_margin"]["compared_with"] == (
        "tc1_punctuality"
    )
    # Judged on the best sample told instead: a punctual best sample holds where the mean does not.
    punctual = {
        "after": case((0.03, 0.03), 0.2, 0.01)["after"],
        "best": case((0.015, 0.01), 0.2, 0.0)["after"],
    }
    for solution, holds in (("after", False), ("best", True)):
        v = crit.demonstrations({"tc1_punctuality": punctual}, solution)
        assert v["tc1_punctuality_both_within_2cm_at_4s"]["holds"] is holds
    assert crit.demonstrations({"tc1_punctuality": {"after": punctual["after"]}}, "best") == {}
    with pytest.raises(ValueError, match="solution='last'"):
        crit.demonstrations({}, "last")


def test_suite_flattens_runs_and_summarises_like_coco():
    suite = load_script("suite")
    # One run: update 0 mean fails, update 1 has a successful sample (evaluation 3), mean after.
    df = pd.DataFrame(
        {
            "update": [0, 1, 1, 1, 1],
            "evaluation": [1, 2, 3, 4, 5],
            "is_mean": [True, False, False, False, True],
            "cost": [0.5, 0.4, 0.1, 0.3, 0.2],
            "success": [False, False, True, False, True],
        }
    )
    rows = suite.flatten("S", "random", 0, df)
    assert [(r["update"], r["rollouts"], r["mean_success"]) for r in rows] == [
        (0, 1, False),
        (1, 5, True),
    ]
    assert rows[0]["first_success_rollouts"] == 3 and rows[0]["first_population_success"]
    failing = suite.flatten("S", "random", 1, df.assign(success=False))
    summary = suite.summarise(pd.DataFrame(rows + failing))
    (row,) = summary.to_dict("records")
    assert row["seeds"] == 2 and row["success_rate_final_mean"] == 0.5
    assert row["success_rate_any"] == 0.5 and row["median_rollouts_to_first_success"] == 3
    assert row["median_final_cost"] == pytest.approx(0.2)
    assert "| S | random | 50% | 50% | 3 | 0.2 |" in suite.markdown(summary)


def test_suite_run_on_some_scenarios_keeps_the_other_runs_rows(tmp_path):
    suite = load_script("suite")
    ids = mtof_gym.SCENARIO_IDS

    def rows(env_id, opt, seed, cost):
        return [
            {"scenario": env_id, "optimizer": opt, "seed": seed, "update": u, "cost_of_mean": cost}
            for u in (0, 1)
        ]

    old = pd.DataFrame(
        rows(ids[1], "pibb", 0, 1.0) + rows(ids[0], "random", 0, 1.0) + rows(ids[0], "pibb", 1, 1.0)
    )
    old.to_csv(tmp_path / "suite.csv", index=False)
    new = pd.DataFrame(rows(ids[0], "random", 0, 2.0))  # one run re-run
    merged = suite.merge(new, tmp_path / "suite.csv")
    runs = list(merged[["scenario", "optimizer", "seed"]].drop_duplicates().itertuples(index=False))
    assert [tuple(r) for r in runs] == [
        (ids[0], "pibb", 1),
        (ids[0], "random", 0),
        (ids[1], "pibb", 0),
    ]
    assert merged.loc[merged["optimizer"] == "random", "cost_of_mean"].tolist() == [2.0, 2.0]
    assert len(merged) == 6
    assert suite.merge(new, tmp_path / "absent.csv").equals(new)


def test_bench_dmp_rolls_out_the_three_reaches(capsys):
    bench_dmp = load_script("bench_dmp")
    dmps = bench_dmp.make_dmps(np.random.default_rng(0))
    assert len(dmps) == len(bench_dmp.REACHES)
    bench_dmp.main(["--repeats", "1"])
    assert "3 3-D DMPs x 5000 ticks" in capsys.readouterr().out


# --- end-to-end smoke runs: full shipped episodes --------------------------------------------


@pytest.mark.slow
def test_speed_measure_splits_a_tick():
    from mtof_gym.scenarios.scenario import load_scenario
    from mtof_gym.sim.simulator import SimulationConfig

    speed = load_script("speed")
    res = speed.measure(episodes=1)
    parts = res["qp_share"] + res["physics_share"] + res["glue_share"]
    assert parts == pytest.approx(1.0, abs=1e-9)
    assert res["faster_than_real_time"] > 0 and 0 < res["dmp_share_of_episode"] < 1
    cfg = SimulationConfig()  # the settle, then the scenario's motion, in control ticks
    duration = load_scenario("MTOF-Configuration-v1").duration
    assert res["ticks_per_episode"] == round((cfg.settle + duration) / cfg.control_period)
    assert res["episode_simulated_s"] == pytest.approx(cfg.settle + duration)


@pytest.mark.slow
def test_fuzz_env_few_episodes(tmp_path):
    out = tmp_path / "rows.json"
    proc = run_script("fuzz_env", "--episodes", "3", "--workers", "1", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(out.read_text())
    assert [r["env"] for r in rows] == list(mtof_gym.ENV_IDS)  # one episode per id
    assert all(r["error"] is None and r["finite"] for r in rows)
    assert "3 episodes: 0 exceptions, 0 non-finite rewards" in proc.stdout


@pytest.mark.slow
def test_action_scale_counts_completed_episodes():
    argv = ["--scenarios", "MTOF-Configuration-v1", "--sigmas", "0.05", "--samples", "2"]
    proc = run_script("action_scale", *argv, "--workers", "1", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    cell = out["scenarios"]["MTOF-Configuration-v1"]["0.05"]
    assert cell["samples"] == 2 and sum(cell["reasons"].values()) == 2
    assert cell["completed_fraction"] == cell["reasons"].get("complete", 0) / 2
    assert 0.0 <= cell["success_fraction"] <= cell["completed_fraction"]
    assert out["recommended_sigma"]["MTOF-Configuration-v1"] == (
        0.05 if cell["completed_fraction"] >= 0.9 or cell["success_fraction"] > 0 else None
    )


@pytest.mark.slow
def test_compare_optimizers_smoke(tmp_path):
    argv = ["--budget", "11", "--seeds", "0", "--optimizers", "random"]
    argv += ["--scenarios", "MTOF-Configuration-v1", "--workers", "1"]
    argv += ["--out", str(tmp_path / "cmp"), "--figures", str(tmp_path / "fig")]
    proc = run_script("compare_optimizers", *argv)
    assert proc.returncode == 0, proc.stderr
    rows = pd.read_csv(tmp_path / "cmp" / "compare_optimizers.csv")
    assert list(rows["update"]) == [0, 1] and list(rows["rollouts"]) == [1, 12]  # mean, 10, mean
    assert (rows.cost_of_mean > 0).all()
    (summary,) = pd.read_csv(tmp_path / "cmp" / "summary.csv").to_dict("records")
    assert summary["seeds"] == 1
    assert summary["median_final_cost"] == pytest.approx(rows.cost_of_mean.iloc[-1])
    assert summary["threshold"] > 0 and 0 <= summary["success_rate"] <= 1
    assert (tmp_path / "cmp" / "summary.md").read_text().startswith("| scenario")
    restored = pd.read_csv(tmp_path / "cmp" / "restore.csv")
    assert len(restored) == 1 and restored.cost[0] <= restored.cost_before[0] * 1.01
    assert (tmp_path / "fig" / "compare_optimizers.png").stat().st_size > 0


@pytest.mark.slow
def test_reproduce_paper_smoke(tmp_path):
    argv = ["--updates", "1", "--popsize", "2", "--workers", "1", "--quiet"]
    argv += ["--scenarios", "MTOF-Configuration-v1"]
    argv += ["--out", str(tmp_path / "paper"), "--figures", str(tmp_path / "fig")]
    proc = run_script("reproduce_paper", *argv)
    assert proc.returncode == 0, proc.stderr
    summaries = json.loads((tmp_path / "paper" / "summaries.json").read_text())
    cases = summaries["MTOF-Configuration-v1"]
    assert set(cases) == {"fitted", "optimised", "restored", "left_alone", "right_alone"}
    # Test case 1 without optimisation: each hand alone reaches its goal, together they do not.
    assert cases["left_alone"]["goals_reached"] == {"left_hand": True}
    assert cases["right_alone"]["goals_reached"] == {"right_hand": True}
    assert max(cases["fitted"]["final_errors"].values()) > 0.05
    assert (tmp_path / "paper" / "trajectories" / "configuration__optimised.csv").exists()


@pytest.mark.slow
def test_workspace_timing_smoke(tmp_path):
    out = tmp_path / "timing.json"
    proc = run_script("workspace_timing", "--runs", "--delays", "0", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    result = json.loads(out.read_text())
    (row,) = result["sequences"]
    assert row["in_box"] and row["max_abs_action"] < 1e-6  # delay 0 is the fitted reach
    assert result["flatness"] == []
    assert row["right_error_at_3s_cm"] > 2.0  # together, the right hand does not attain its goal
    assert row["cost"] == pytest.approx(row["trajectory_cost"] + row["goal_cost"])


@pytest.mark.slow
def test_time_to_threshold_smoke(tmp_path):
    argv = ["--optimizers", "random", "--updates", "1", "--popsize", "2", "--workers", "1"]
    proc = run_script("time_to_threshold", *argv, "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    (row,) = json.loads((tmp_path / "summary.json").read_text())
    assert row["optimizer"] == "random" and row["rollouts"] == 4  # mean, 2 samples, mean
    assert set(row["first_under"]) == {"1x", "2x", "4x", "8x", "16x"}
    assert row["threshold"] == pytest.approx(1.1 * sum(row["alone_costs"].values()))
    final = row["final"]
    assert final["cost_of_mean"] == pytest.approx(
        final["trajectory_cost_of_mean"] + final["goal_cost_of_mean"]
    )


def test_reproduce_paper_reads_the_recording_columns():
    """Fig. 7's palm distance reads the columns ``Recording.to_dataframe`` writes."""
    position = np.zeros((2, 4, 3))
    position[1, :, 1] = -0.5  # the right palm 0.5 m to the right of the left one
    active = [[True] * 4, [True, True, True, False]]
    rec = recording(position, position.copy(), [-0.1, 0.0, 0.1, 0.2], active=active)
    dist = load_script("reproduce_paper")._palm_distance(rec.to_dataframe())
    assert list(dist.index) == [0.0, 0.1] and np.allclose(dist.to_numpy(), 0.5)
