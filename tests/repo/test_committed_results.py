"""The committed benchmark results read back: what the suite wrote is what its summary says.

These tests read ``benchmarks/results/suite_v1/`` as a user of the results would (pandas, the ioh
log's own JSON files); they run no simulation.
"""

from __future__ import annotations

import json

import pandas as pd
import pytest
from helpers import REPO_ROOT

SUITE = REPO_ROOT / "benchmarks" / "results" / "suite_v1"


@pytest.fixture(scope="module")
def suite():
    summary = json.loads((SUITE / "summary.json").read_text())
    evaluations = pd.read_csv(SUITE / "suite.csv", comment="#")
    runs = pd.read_csv(SUITE / "runs.csv", comment="#")
    return summary, evaluations, runs


def test_every_evaluation_is_a_row_with_the_issues_columns(suite):
    summary, evaluations, runs = suite
    columns = {"scenario", "instance", "optimizer", "seed", "rollouts", "cost", "success"}
    assert columns <= set(evaluations.columns)
    assert evaluations["cost"].notna().all() and (evaluations["cost"] >= 0).all()
    keys = ["scenario", "instance", "optimizer", "seed"]
    # one row per rollout, numbered 1..n within each run
    for _, g in evaluations.groupby(keys):
        assert sorted(g["rollouts"]) == list(range(1, len(g) + 1))
    assert len(runs) == summary["runs_finished"] <= summary["runs_planned"]
    per_run = evaluations.groupby(keys).size()
    assert len(per_run) == len(runs)


def test_unsolved_runs_spent_the_budget_and_solved_ones_stop_at_their_first_success(suite):
    summary, evaluations, runs = suite
    budget = summary["budget_rollouts"]
    assert budget >= 300
    unsolved = runs[runs["runtime"].isna()]
    assert (unsolved["rollouts_used"] >= budget).all()
    solved = runs[runs["runtime"].notna()]
    # a run stops after the update of its first success: at most one update (+ its mean) later
    assert (solved["rollouts_used"] - solved["runtime"] <= 2 * 9).all()
    for _, r in solved.iterrows():
        g = evaluations[
            (evaluations["scenario"] == r["scenario"])
            & (evaluations["instance"] == r["instance"])
            & (evaluations["optimizer"] == r["optimizer"])
            & (evaluations["seed"] == r["seed"])
        ]
        assert int(g[g["success"]]["rollouts"].min()) == r["runtime"]


def test_five_optimisers_two_from_nevergrad(suite):
    summary, _evaluations, runs = suite
    optimizers = summary["settings"]["optimizers"]
    assert len(optimizers) >= 5
    assert sum(o.startswith("ng:") for o in optimizers) >= 2
    assert set(runs["optimizer"]) <= set(optimizers)
    assert (SUITE / "ecdf.png").is_file() and (SUITE / "ert.csv").is_file()


def test_the_ioh_log_reads_back_to_the_evaluations(suite):
    summary, evaluations, runs = suite
    assert summary["ioh_log"], "the suite ran without the ioh package (pip install -e .[bench])"
    infos = sorted((SUITE / "ioh").rglob("IOHprofiler_f*.json"))
    assert infos
    logged = 0
    for path in infos:
        meta = json.loads(path.read_text())
        assert meta["algorithm"]["name"] in set(runs["optimizer"])
        assert meta["function_name"] in set(runs["scenario"])
        logged += sum(run["evals"] for s in meta["scenarios"] for run in s["runs"])
    assert logged == len(evaluations)
