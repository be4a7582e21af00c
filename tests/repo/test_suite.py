"""benchmarks/suite.py (THE SUITE on the v3 ids): its plan, its memo, and its committed files."""

from __future__ import annotations

import json
import math

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
from helpers import BENCH, load_script

import mtof_gym  # noqa: F401
from mtof_gym.run.evaluators import evaluate_action

RESULTS = BENCH / "results" / "suite"


@pytest.fixture(scope="module")
def suite():
    return load_script("suite")


def test_the_ladder_runs_from_f0_below_the_compatibility_target(suite):
    rungs = suite.ladder(2.0, 0.1, n=5)
    costs = [r["cost"] for r in rungs]
    assert costs == sorted(costs, reverse=True) and len(rungs) == 6
    assert costs[0] == pytest.approx(2.0) and costs[-1] == pytest.approx(0.05)
    assert [r["cost"] for r in rungs if r["mark"] == "compatibility"] == [0.1]
    with pytest.raises(ValueError, match="must exceed half the compatibility target"):
        suite.ladder(0.04, 0.1)


def test_the_plan_pairs_optimisers_and_gives_each_ten_runs(suite):
    plan = suite.jobs()
    assert len(plan) == len(set(plan)) == 150
    per_pair = pd.DataFrame(plan, columns=["scenario", "instance", "optimizer", "index"])
    assert per_pair.groupby(["scenario", "optimizer"]).size().min() >= 10
    assert plan[0][3] == 0 and plan[-1][3] == 1  # seed index outermost
    seeds = {(s, i, k): suite.run_seed(s, i, k) for s, i, _, k in plan}
    assert len(set(seeds.values())) == len(seeds)  # no two instances or indices share one


def test_ipop_waits_for_the_cmaes_run_of_its_block(suite):
    ipop, cmaes = ("S-v3", 3, "cmaes-ipop", 0), ("S-v3", 3, "cmaes", 0)
    assert not suite.ready(ipop, {cmaes})
    assert suite.ready(ipop, {("S-v3", 4, "cmaes", 0), ("S-v3", 3, "cmaes", 1)})
    assert suite.ready(cmaes, {ipop, cmaes})


def test_the_memo_answers_what_simulating_again_gives(suite, tmp_path, short_scenario_file):
    """A memo hit is the stored record: a second simulation's, but for its wall time."""
    env = gym.make("MTOF-Scenario-v1", scenario=str(short_scenario_file), settle=0.1)
    env.reset(seed=0)
    action = 0.05 * np.random.default_rng(3).uniform(-1, 1, env.action_space.shape)
    memo = suite.BlockMemo(tmp_path / "block")
    first = memo(env, action)
    again = evaluate_action(env, action)
    replay = suite.BlockMemo(tmp_path / "block")(env, action.copy())
    env.close()
    assert memo.hits == 0 and replay["wall_time"] == 0.0 and first["wall_time"] > 0
    strip = lambda r: json.dumps({k: v for k, v in r.items() if k != "wall_time"}, default=str)  # noqa: E731
    assert strip(replay) == strip(first) == strip(again)
    results = pd.DataFrame([{"repeated": False, "wall_time": w} for w in (0.0, 1.0, 0.0)])
    assert suite.memo_hits(results) == 2


def test_append_keeps_old_rows_when_columns_grow(suite, tmp_path):
    path = tmp_path / "runs.csv"
    suite._append(pd.DataFrame([{"a": 1}]), path)
    suite._append(pd.DataFrame([{"a": 2, "b": 3}]), path)
    suite._append(pd.DataFrame([{"a": 4, "b": 5}]), path)
    back = pd.read_csv(path)
    assert back["a"].tolist() == [1, 2, 4] and math.isnan(back["b"][0]) and back["b"][2] == 5


# ------------------------------------------------------------------------- the committed files
@pytest.fixture(scope="module")
def runs() -> pd.DataFrame:
    return pd.read_csv(RESULTS / "runs.csv")


def test_no_two_runs_of_one_optimiser_share_their_first_population(runs):
    assert not runs.duplicated(["optimizer", "first_population"]).any()


def test_every_run_started_at_the_recommended_spread_on_one_platform(runs):
    assert runs["start_spread"].between(0.9, 1.1).all(), runs[["optimizer", "start_spread"]]
    assert runs["platform"].nunique() == 1


def test_runs_on_a_later_boot_follow_a_bit_for_bit_replay(runs):
    """Every operating system but the first run's was checked by replaying recorded runs."""
    replays = pd.read_csv(RESULTS / "replays.csv")
    assert replays["equal"].all() and (replays["max_difference"] == 0).all()
    assert replays["platform"].eq(runs["platform"].iloc[0]).all()
    later = set(runs["os"]) - {runs["os"].iloc[0]}
    assert later <= set(replays["os"]), later - set(replays["os"])


@pytest.mark.slow
def test_the_replay_stops_the_suite_on_a_cost_that_differs(suite, runs, tmp_path):
    """A recorded cost the replay does not give stops the invocation before any run."""
    keys = ["scenario", "instance", "optimizer", "index"]
    first = runs[runs["scenario"] == "MTOF-G1-Workspace-v3"].iloc[[0]]
    own = pd.read_csv(RESULTS / "evaluations.csv").merge(first[keys])
    own.loc[own.index[3], "cost"] += 1.0
    first.to_csv(tmp_path / "runs.csv", index=False)
    own.to_csv(tmp_path / "evaluations.csv", index=False)
    with pytest.raises(SystemExit, match="does not reproduce the recorded runs"):
        suite.replay_check(tmp_path, workers=1)
    replay = pd.read_csv(tmp_path / "replays.csv")
    assert replay["evaluations"].tolist() == [suite.POPSIZE + 2]
    assert replay["max_difference"].iloc[0] == pytest.approx(1.0, abs=0.01)


def test_the_runs_are_of_the_plan_and_within_its_budget(suite, runs):
    plan = set(suite.jobs())
    keys = list(zip(runs.scenario, runs.instance, runs.optimizer, runs["index"], strict=True))
    assert set(keys) <= plan and len(keys) == len(set(keys))
    assert (runs["rollouts"] <= suite.BUDGET).all()
    seeds = [suite.run_seed(s, i, k) for s, i, _, k in keys]
    assert runs["seed"].tolist() == seeds
    if set(keys) == plan:
        assert runs.groupby(["scenario", "optimizer"]).size().min() >= 10


def test_the_committed_summary_is_that_of_the_committed_runs(suite, tmp_path):
    for name in ("runs.csv", "targets.csv", "replays.csv"):
        if (RESULTS / name).is_file():
            (tmp_path / name).write_bytes((RESULTS / name).read_bytes())
    fresh = json.loads(json.dumps(suite.summarize(tmp_path)))
    assert fresh == json.loads((RESULTS / "summary.json").read_text())


def _signalling_run(job, out, rungs):
    """A stand-in for ``run_one`` that asks its parent, the suite, to drain."""
    import os
    import signal

    os.kill(os.getppid(), signal.SIGUSR1)
    keys = dict(zip(["scenario", "instance", "optimizer", "index"], job, strict=True))
    row = {**keys, "rollouts": 1, "memo_hits": 0, "best_cost": 1.0, "success_runtime": math.nan}
    return row, pd.DataFrame({"evaluation": [1], "cost": [1.0]}).assign(**keys)


def test_sigusr1_drains_the_suite(suite, tmp_path, monkeypatch, capsys):
    """After SIGUSR1 no run starts; the one under way is recorded; the handler is restored."""
    import argparse
    import signal

    plan = [("MTOF-Workspace-v3", 2, opt, 0) for opt in ("pibb", "cmaes", "random")]
    ladders = pd.DataFrame({"scenario": ["MTOF-Workspace-v3"], "instance": [2], "ladder": ["[]"]})
    monkeypatch.setattr(suite, "jobs", lambda: plan)
    monkeypatch.setattr(suite, "targets_table", lambda *a: ladders)
    monkeypatch.setattr(suite, "run_one", _signalling_run)
    before = signal.getsignal(signal.SIGUSR1)
    suite.run_plan(argparse.Namespace(out=tmp_path, workers=1, max_runs=None))
    assert pd.read_csv(tmp_path / "runs.csv")["optimizer"].tolist() == ["pibb"]
    assert "drained (SIGUSR1): 2 runs not started" in capsys.readouterr().out
    assert signal.getsignal(signal.SIGUSR1) is before


def test_an_optimisers_measures_count_the_rungs_its_runs_reached(suite):
    """Two runs on a 3-rung ladder: one reaches every rung and succeeds, one the top rung only."""
    nan = math.nan
    rows = []
    for index, runtimes, success in ((0, [1.0, 5.0, 9.0], 3.0), (1, [2.0, nan, nan], nan)):
        keys = {"scenario": "S", "instance": 1, "optimizer": "o", "index": index, "rollouts": 10}
        marks = [None, None, "compatibility"]
        rows += [{**keys, "mark": m, "runtime": r} for m, r in zip(marks, runtimes, strict=True)]
        rows.append({**keys, "mark": "success", "runtime": success})
    m = suite.optimiser_measures(pd.DataFrame(rows))
    assert m["runs"] == 2 and m["pairs"] == 8
    assert m["rungs_reached"] == [2.0, 3]
    assert m["success_fraction"] == 0.5 and m["compatibility_fraction"] == 0.5
    assert m["ecdf"][1] == 1 / 8 and m["ecdf"][10] == 5 / 8
