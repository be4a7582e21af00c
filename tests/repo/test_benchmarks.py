"""The benchmark scripts: they are scripts over the package's public API, each runs, and their
pieces compute what they claim.

The default run checks every script's ``--help`` and the scripts' own logic on small inputs
(short scenarios, synthetic result files). The end-to-end smoke runs (full shipped episodes, a
few rollouts each) are marked ``slow``. The full experiments are benchmarks, not tests (see the
README for their commands). The shared analysis (criteria, static IK) is tested in
``test_analysis.py``.
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from helpers import BENCH, load_script, recording
from helpers import REPO_ROOT as ROOT

import mtof_gym
import mtof_gym.cost

SCRIPTS = sorted(p.stem for p in BENCH.glob("*.py"))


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


def test_criteria_measures_every_term_and_judges_the_demonstrations(short_scenario_file):
    crit = load_script("criteria")
    kwargs = {"scenario": short_scenario_file, "settle": 0.1}
    m = crit.measure("MTOF-Scenario-v1", np.zeros(120), kwargs)
    assert set(m["terms"]) == set(mtof_gym.cost.COST_TERMS) and m["complete"]
    assert 0 < m["terms"]["energy"] < 1 and m["min_support_margin"] > 0
    assert m["closest_joint_approach"] >= -1e-3  # MuJoCo's stops hold the joints

    def case(at_end, energy, margin, reached=(True, True)):
        goals = dict(zip(("left_hand", "right_hand"), reached, strict=True))
        after = {
            "complete": True,
            "success": all(e < 0.02 for e in at_end),
            "time_to_reach": {
                k: 4.2 if e < 0.02 else None for k, e in zip(goals, at_end, strict=True)
            },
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
        "tc1_punctuality_both_settled": False,  # the right palm is 3 cm off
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
        assert v["tc1_punctuality_both_settled"]["holds"] is holds
    assert crit.demonstrations({"tc1_punctuality": {"after": punctual["after"]}}, "best") == {}
    with pytest.raises(ValueError, match="solution='last'"):
        crit.demonstrations({}, "last")


def _evaluations(runtimes: dict, budget: int = 10) -> pd.DataFrame:
    """Synthetic evaluations: (optimizer, seed) -> rollouts of the first success (None: none)."""
    rows = []
    for (opt, seed), first in runtimes.items():
        last = first if first is not None else budget
        for k in range(1, last + 1):
            rows.append(
                {"scenario": "S-v1", "instance": 1, "optimizer": opt, "seed": seed,
                 "rollouts": k, "update": k // 3, "is_mean": k % 3 == 0,
                 "cost": 1.0 / k, "success": k == first, "wall_time": 1.0}
            )  # fmt: skip
    return pd.DataFrame(rows)


def test_suite_runtimes_ecdf_ert_and_tests_on_known_runs():
    suite = load_script("suite_v1")
    runtimes = {("a", 0): 2, ("a", 1): 4, ("a", 2): 3, ("b", 0): 8, ("b", 1): None, ("b", 2): 9}
    runs = suite.runs_table(_evaluations(runtimes), budget=10)
    got = runs.set_index(["optimizer", "seed"])["runtime"]
    assert got.isna().tolist() == [False] * 4 + [True, False]  # b, seed 1 never succeeds
    assert got.dropna().tolist() == [2, 4, 3, 8, 9]
    # ERT: rollouts of every run (the unsolved one at its budget) over the successes.
    ert = suite.ert(runs).set_index("optimizer")
    assert ert.loc["a", "ert_rollouts"] == pytest.approx((2 + 4 + 3) / 3)
    assert ert.loc["b", "ert_rollouts"] == pytest.approx((8 + 10 + 9) / 2)
    assert ert.loc["b", "successes"] == 2
    grid = np.array([1, 3, 9, 10])
    np.testing.assert_allclose(suite.ecdf(runs[runs.optimizer == "b"]["runtime"], grid),
                               [0, 0, 2 / 3, 2 / 3])  # fmt: skip
    assert suite.auc(runs[runs.optimizer == "a"]["runtime"], 10) > suite.auc(
        runs[runs.optimizer == "b"]["runtime"], 10
    )
    (test,) = suite.pairwise_tests(runs, [5, 10])
    assert (test["a"], test["b"], test["triples"]) == ("a", "b", 3)
    assert test["at_5"] == {"only_a": 3, "only_b": 0, "mcnemar_p": pytest.approx(0.25),
                            "mcnemar_p_holm": pytest.approx(0.25)}  # fmt: skip  # one pair
    assert 0 < test["wilcoxon_p"] <= 0.25
    assert suite.updates_for(300) == 34 and 1 + 34 * 9 >= 300


def test_suite_orders_runs_by_triple_and_tests_only_finished_pairs():
    suite = load_script("suite_v1")
    args = argparse.Namespace(scenarios=["S-v1", "T-v1"], instances=[1, 2],
                              optimizers=["a", "b"], seeds=[0, 1])  # fmt: skip
    jobs = suite._jobs(args)
    assert len(jobs) == 16 and jobs[:3] == [("S-v1", 1, "a", 0), ("S-v1", 1, "b", 0),
                                            ("T-v1", 1, "a", 0)]  # fmt: skip
    assert {j[3] for j in jobs[:8]} == {0}  # seed 0's triples first
    # b's seed-2 run has not finished: that triple is left out of the paired tests and the ECDFs.
    runs = suite.runs_table(_evaluations({("a", 0): 2, ("a", 1): 4, ("a", 2): 3, ("b", 0): 8,
                                          ("b", 1): None}), budget=10)  # fmt: skip
    (test,) = suite.pairwise_tests(runs, [10])
    assert test["triples"] == 2 and test["at_10"]["only_a"] == 1
    complete = suite.complete_triples(runs, ["a", "b"])
    assert sorted(complete["seed"].unique()) == [0, 1] and len(complete) == 4


def test_suite_goes_on_from_the_committed_evaluations_without_checkpoints(tmp_path):
    suite = load_script("suite_v1")
    # a: solved at rollout 2 (finished); b: 10 rollouts of a 300-rollout budget, no success.
    frame = _evaluations({("a", 0): 2, ("b", 0): None})
    suite.write_csv(frame, tmp_path / "suite.csv", {"versions": {"platform": "old-machine"}})
    recorded = suite.recorded_runs(tmp_path / "suite.csv", budget=300)
    assert list(recorded) == [("S-v1", 1, "a", 0)]
    assert recorded[("S-v1", 1, "a", 0)]["success"].tolist() == [False, True]
    # A file written before the runs kept their platform: not recorded, the header's named.
    unknown = "not recorded (file header: old-machine)"
    assert set(recorded[("S-v1", 1, "a", 0)]["platform"]) == {unknown}
    runs = suite.runs_table(recorded[("S-v1", 1, "a", 0)], 300)
    assert runs["platform"].tolist() == [unknown]
    # A finished run held by the record is returned as it is, not run (S-v1 is no scenario).
    job = ("S-v1", 1, "a", 0)
    back = suite.run_one((job, tmp_path, 300, True, recorded[job]))
    pd.testing.assert_frame_equal(back, recorded[job])
    assert suite.recorded_runs(tmp_path / "missing.csv", budget=300) == {}


def test_suite_quick_keeps_the_options_given_and_checks_every_value(capsys):
    suite = load_script("suite_v1")
    quick = suite.options(["--quick", "--scenarios", "MTOF-G1-Workspace-v1"])
    assert (quick.instances, quick.seeds, quick.budget) == ([1], [0, 1], 60)
    assert quick.optimizers == ["pibb", "cmaes", "random"]
    # --quick fills in defaults only: what the command line gives is kept
    mine = suite.options(
        ["--quick", "--optimizers", "random", "--instances", "3", "--budget", "20"]
    )
    assert (mine.optimizers, mine.instances, mine.budget) == (["random"], [3], 20)
    assert mine.scenarios == suite.graded() and mine.seeds == [0, 1]
    full = suite.options([])
    assert (full.instances, full.seeds, full.budget) == ([1, 2, 3], [0, 1, 2], 300)
    for bad, named in [(["--budget", "0"], "--budget 0"), (["--instances", "0"], "--instances 0"),
                       (["--seeds", "-1"], "--seeds -1"), (["--workers", "0"], "--workers 0"),
                       (["--optimizers", "foo"], "'foo'"),
                       (["--scenarios", "MTOF-Nope-v1"], "'MTOF-Nope-v1'")]:  # fmt: skip
        with pytest.raises(SystemExit) as stop:
            suite.options(bad)
        assert stop.value.code == 2 and named in capsys.readouterr().err, bad


def test_suite_progress_line_names_the_run_and_its_runtime():
    suite = load_script("suite_v1")
    solved = _evaluations({("a", 0): 4})
    assert (
        suite._progress_line(solved, recorded=False)
        == "S-v1 instance 1 a seed 0: solved at rollout 4"
    )
    unsolved = _evaluations({("b", 2): None}, budget=7)
    line = suite._progress_line(unsolved, recorded=True)
    assert line == "S-v1 instance 1 b seed 2: not solved in 7 rollouts (recorded before)"


def test_suite_csvs_carry_versions_and_read_back(tmp_path):
    suite = load_script("suite_v1")
    from mtof_gym.run.provenance import versions

    meta = {"versions": versions()}
    expected = {"mtof-gym", "mujoco", "placo", "numpy", "cma", "nevergrad", "cpu"}
    assert expected <= set(meta["versions"])
    frame = _evaluations({("a", 0): 2})
    suite.write_csv(frame, tmp_path / "e.csv", meta)
    assert json.loads((tmp_path / "e.csv").read_text().splitlines()[0][2:]) == meta
    back = pd.read_csv(tmp_path / "e.csv", comment="#")
    assert back.shape == frame.shape and list(back["rollouts"]) == [1, 2]


def test_suite_ioh_log_is_read_back(tmp_path):
    pytest.importorskip("ioh", reason="the bench extra: pip install mtof-gym[bench]")
    suite = load_script("suite_v1")
    evaluations = _evaluations({("a", 0): 3, ("a", 1): None}, budget=4)
    assert suite.ioh_log(evaluations, tmp_path / "ioh", {"S-v1": 6})
    (info,) = (tmp_path / "ioh").rglob("IOHprofiler_f*.json")
    meta = json.loads(info.read_text())
    assert meta["algorithm"]["name"] == "a" and meta["function_name"] == "S-v1"
    assert [run["evals"] for run in meta["scenarios"][0]["runs"]] == [3, 4]
    (dat,) = (tmp_path / "ioh").rglob("*.dat")
    logged = pd.read_csv(dat, sep=" ", comment="e")  # the header line of each run starts "evals"
    assert len(logged) >= 2 and (logged.iloc[:, 1] > 0).all()


def test_bench_dmp_rolls_out_the_three_reaches(capsys):
    bench_dmp = load_script("bench_dmp")
    dmps = bench_dmp.make_dmps(np.random.default_rng(0))
    assert len(dmps) == len(bench_dmp.REACHES)
    bench_dmp.main(["--repeats", "1"])
    assert "3 3-D DMPs x 5000 ticks" in capsys.readouterr().out


def test_rates_rule_judges_candidates_named_by_any_column():
    """THE RULE over a ``settings`` column (``--qp-settings``): a flipped ending among a
    scenario's random probes counts against rule 4 once more than two of twenty flip, and a
    deterministic probe's cost moved over 1 % breaks rule 3."""
    import pandas as pd

    rates = load_script("rates")

    def rows(name, flips=0, cost=1.0):
        det = [dict(probe="action0", kind="deterministic", cost=cost, ending="complete")]
        rnd = [
            dict(probe=f"random:{i}", kind="random", cost=1.0, ending="fall" if i < flips else
                 "qp_failure")
            for i in range(20)
        ]  # fmt: skip
        common = dict(scenario="S", success=False, goals_reached="{}", wall_s=1.0, settings=name)
        return [{**r, **common} for r in det + rnd]

    sweep = pd.DataFrame(
        rows("previous") + rows("two", flips=2) + rows("four", flips=4) + rows("far", cost=1.02)
    )
    verdicts = rates.judge(sweep, by=("settings",), reference=("previous",))
    assert verdicts[("previous",)]["admissible"] and verdicts[("two",)]["admissible"]
    assert verdicts[("four",)]["violations"] == [
        "rule 4: S: 16 of 20 random probes end and succeed as at the reference"
    ]
    assert verdicts[("far",)]["violations"][0].startswith("rule 3: S action0 cost 1.02")
    assert set(rates.qp_candidates()) == {
        "previous", "equalities_in_qp", "no_contact_regularisation", "both"
    }  # fmt: skip


def test_alignment_measures_and_weight_rule_on_known_rows():
    import pandas as pd

    al = load_script("alignment")
    # AUC: every success cheaper than every failure -> 1; a tie counts half; the reverse -> 0.
    assert al.auc([0.1, 0.2, 0.3], [True, False, False]) == 1.0
    assert al.auc([0.2, 0.2], [True, False]) == 0.5
    assert al.auc([0.3, 0.1], [True, False]) == 0.0
    assert np.isnan(al.auc([0.1, 0.2], [False, False]))
    assert al.cheapest_share(np.arange(40.0), np.arange(40) < 2) == 1.0  # the 2 cheapest of 40
    # Successes cost 0.02 on the v1 cost, failures 0.01 with a rule term of 0.5: a weight must
    # lift the failures over the successes; the smallest that does everywhere is chosen.
    rows = pd.DataFrame(
        {
            "scenario": ["A"] * 4 + ["B"] * 4,
            "success": [True, True, False, False] * 2,
            "cost_v1": [0.02, 0.02, 0.01, 0.01, 0.02, 0.02, 0.01, 0.001],
            "rule": [0.0, 0.0, 0.5, 0.5, 0.0, 0.0, 0.5, 0.5],
        }
    )
    result = al.choose(rows)
    assert result["reached_target"] and result["chosen_w"] == 0.1  # 0.03 leaves B's 0.016
    assert result["table"][0.01]["A"]["auc"] == 0.0


def test_speed_reports_the_qp_size_of_the_shipped_controller(robot_assets):
    from mtof_gym.control.controller import ControllerConfig, WholeBodyController

    speed = load_script("speed")
    ctrl = WholeBodyController(robot_assets, ControllerConfig(), ("left_hand", "right_hand"), 2e-3)
    q = robot_assets.q0.copy()
    ctrl.reset(q, np.zeros(ctrl.robot.model.nv))
    assert ctrl.solve(q, np.zeros(ctrl.robot.model.nv)) is not None
    size = speed._qp_size(ctrl, len(robot_assets.joint_names))
    # qdd (38) and two 6-D wrenches; floating base 6 and feet 12; limits 64 + 64, contacts 18.
    assert (size["variables"], size["hard_equalities"], size["inequalities"]) == (50, 18, 146)
    assert size["soft_rows"]["torque rate"] == 32 and size["soft_rows"]["scenario tasks"] == 6
    assert "contact regularisation" not in size["soft_rows"]


# --- end-to-end smoke runs: full shipped episodes --------------------------------------------


@pytest.mark.slow
def test_speed_measure_splits_a_tick():
    from mtof_gym.scenarios.files import load_scenario
    from mtof_gym.sim.simulator import SimulationConfig

    speed = load_script("speed")
    res = speed.measure(episodes=1)
    parts = res["qp_share"] + res["physics_share"] + res["glue_share"]
    assert parts == pytest.approx(1.0, abs=1e-9)
    assert res["faster_than_real_time"] > 0 and 0 < res["dmp_share_of_episode"] < 1
    cfg = SimulationConfig()  # the settle is restored: only the motion's ticks are simulated
    duration = load_scenario("MTOF-Configuration-v1").duration
    assert res["settle_ticks_simulated_per_episode"] == 0
    assert res["ticks_simulated_per_episode"] == round(duration / cfg.control_period)
    assert res["episode_robot_time_s"] == pytest.approx(cfg.settle + duration)
    # The previous QP settings are timed in the same run, and placo's calls are part of a tick.
    assert res["previous_qp"]["tick_ms"] > 0 and res["tick_speedup_vs_previous_qp"] > 0
    assert 0 < res["placo_share_of_tick"] < 1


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
def test_reproduce_paper_smoke(tmp_path):
    argv = ["--updates", "1", "--popsize", "2", "--workers", "1", "--quiet"]
    argv += ["--runs", "configuration"]
    argv += ["--out", str(tmp_path / "paper"), "--figures", str(tmp_path / "fig")]
    proc = run_script("reproduce_paper", *argv)
    assert proc.returncode == 0, proc.stderr
    summaries = json.loads((tmp_path / "paper" / "summaries.json").read_text())
    cases = summaries["configuration"]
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


def test_reproduce_paper_reads_the_recording_columns():
    """Fig. 7's palm distance reads the columns ``Recording.to_dataframe`` writes."""
    position = np.zeros((2, 4, 3))
    position[1, :, 1] = -0.5  # the right palm 0.5 m to the right of the left one
    active = [[True] * 4, [True, True, True, False]]
    rec = recording(position, position.copy(), [-0.1, 0.0, 0.1, 0.2], active=active)
    dist = load_script("reproduce_paper")._palm_distance(rec.to_dataframe())
    assert list(dist.index) == [0.0, 0.1] and np.allclose(dist.to_numpy(), 0.5)


def test_difficulty_summary_keeps_the_other_scenarios_samples():
    """A difficulty run for one scenario with a small --n reports that scenario on its first n
    episodes and every other one on all it has (it once cut the others' 500 to the run's n)."""
    diff = load_script("difficulty")
    rows = []
    for sid, n in (("A-v1", 500), ("B-v1", 60)):
        rows.append({"scenario": sid, "i": -1, "sigma": 0.0, "complete": True,
                     "ending": "complete", "success": False, "cost": 1.0})  # fmt: skip
        for sigma in diff.SIGMAS:  # the start-scale rule's 50 per sigma, all complete
            for i in range(diff.RULE_SAMPLES):
                rows.append({"scenario": sid, "i": i, "sigma": sigma, "complete": True,
                             "ending": "complete", "success": False, "cost": 1.0})  # fmt: skip
        top = diff.SIGMAS[-1]
        for i in range(diff.RULE_SAMPLES, n):
            rows.append({"scenario": sid, "i": i, "sigma": top, "complete": True,
                         "ending": "complete", "success": i % 10 == 0, "cost": 1.0})  # fmt: skip
    out = diff.summarise(pd.DataFrame(rows), ("A-v1", "B-v1", "C-v1"), {"B-v1": 55})
    assert set(out) == {"rules", "A-v1", "B-v1"}
    assert out["A-v1"]["sigma"] == diff.SIGMAS[-1] and out["A-v1"]["n"] == 500
    assert out["A-v1"]["successes"] == 45  # i = 50, 60, ..., 490
    assert out["B-v1"]["n"] == 55 and out["B-v1"]["successes"] == 1  # i = 50
    assert (
        out["A-v1"]["tier"] == "medium" and out["A-v1"]["ci95"][0] < 0.09 < out["A-v1"]["ci95"][1]
    )


def test_suite_holm_adjustment_matches_its_definition():
    suite = load_script("suite_v1")
    # Sorted 0.01 < 0.02 < 0.04 < 0.5: 4 x 0.01, max(3 x 0.02, .04), max(2 x 0.04, .06), 0.5.
    np.testing.assert_allclose(suite.holm([0.04, 0.5, 0.01, 0.02]), [0.08, 0.5, 0.04, 0.06])
    assert suite.holm([0.6, 0.7]) == [1.0, 1.0] and suite.holm([]) == []


def test_suite_start_spreads_are_equal():
    """Every optimiser's first population spreads as the sigma it is given (within 10 %), NGOpt
    too (its CMA started at 0.15 of it on a bounded parametrisation), measured without a
    rollout."""
    suite = load_script("suite_v1")
    names = ["pibb", "random", "cmaes", "ng:NGOpt"]
    spread = suite.start_spreads(["MTOF-Workspace-v2"], names, 400)
    for name in names:
        assert 0.9 < spread[name]["MTOF-Workspace-v2"] < 1.1, (name, spread)


def test_witness_search_keeps_the_searches_behind_a_kept_action(tmp_path):
    witnesses = load_script("witnesses")
    first = {"command": "a", "rollouts": 411, "sigma": 0.025}
    kept = tmp_path / "kept.json"
    kept.write_text(json.dumps({"env_id": "S-v1", "found_by": first}))
    assert witnesses._earlier_searches(kept, "S-v1") == [first]  # a record without a history
    second = {"command": "b", "rollouts": 800, "sigma": 0.05, "improved": False}
    kept.write_text(json.dumps({"env_id": "S-v1", "found_by": second,
                                "searches": [first, second]}))  # fmt: skip
    assert witnesses._earlier_searches(kept, "S-v1") == [first, second]
    assert witnesses._earlier_searches(kept, "T-v1") == []  # another id's record
    assert witnesses._earlier_searches(None, "S-v1") == []


def test_witness_measure_sum_and_excess():
    witnesses = load_script("witnesses")
    near = {"rule_errors": {"a": 0.004, "b": 0.005, "c": 0.0203}, "termination_reason": None,
            "support_margin": 0.02}  # fmt: skip  # one goal just missed, the others exact
    within = {**near, "rule_errors": {"a": 0.0126, "b": 0.0187, "c": 0.0115}}  # all under 2 cm
    needed = ["a", "b", "c"]
    assert witnesses.witness_measure(near, needed) < witnesses.witness_measure(within, needed)
    excess = [witnesses.witness_measure(r, needed, "excess") for r in (near, within)]
    assert excess == pytest.approx([0.0203 - 0.015, 0.0187 - 0.015]) and excess[1] < excess[0]
    fell = {**within, "termination_reason": "fall", "support_margin": 0.004}
    assert witnesses.witness_measure(fell, needed, "excess") == pytest.approx(
        excess[1] + 0.5 + 0.006
    )
    with pytest.raises(ValueError, match="'max': expected one of sum, excess"):
        witnesses.witness_measure(near, needed, "max")
