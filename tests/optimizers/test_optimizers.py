"""Tests of the optimiser package common to every registered optimiser.

PI^BB's update rules are in test_optimizers_pibb.py, the CMA-ES adapter's RNG handling in
test_optimizers_cmaes.py.
"""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from concurrent.futures import ThreadPoolExecutor
from multiprocessing import get_context

import numpy as np
import pandas as pd
import pytest
from helpers import REPO_ROOT as REPO

import optimizers
from optimizers import (
    HISTORY_COLUMNS,
    InvalidTellError,
    NonFiniteCostError,
    Optimizer,
    OptimizerError,
    RepairedSamplesWarning,
    RepairSummary,
    UnknownOptimizerError,
    UnknownOptionError,
)

NAMES = optimizers.names()


def sphere(x: np.ndarray) -> float:
    return float(x @ x)


def sphere_with_parts(x: np.ndarray) -> tuple[float, dict[str, float]]:
    head, tail = float(x[:2] @ x[:2]), float(x[2:] @ x[2:])
    return head + tail, {"head": head, "tail": tail}


def build(name: str, dim: int = 10, seed: int | None = 0, **kwargs) -> Optimizer:
    return optimizers.make(name, mean=np.full(dim, 3.0), sigma=1.0, seed=seed, **kwargs)


def run(opt: Optimizer, updates: int, f=sphere) -> list[np.ndarray]:
    """Plain ask/tell loop; returns the asked populations."""
    asked = []
    for _ in range(updates):
        samples = opt.ask()
        asked.append(samples)
        opt.tell(samples, [f(x) for x in samples])
    return asked


# --- package ----------------------------------------------------------------------------------


def test_import_leaves_out_the_simulation_stack() -> None:
    code = (
        "import sys, optimizers\n"
        "heavy = ['mujoco', 'placo', 'gymnasium', 'mtof_gym', 'cma']\n"
        "print([m for m in sys.modules if m.split('.')[0] in heavy])\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        cwd=REPO,
        env={"PYTHONPATH": str(REPO), "PATH": ""},
    )
    # cma is imported lazily, when a CMAES is built.
    assert out.stdout.strip() == "[]"


def test_registry_and_all() -> None:
    assert NAMES == ("cmaes", "cmaes-ipop", "pibb", "random")
    assert set(optimizers.__all__) <= set(dir(optimizers))
    assert isinstance(build("pibb"), optimizers.PIBB)
    assert isinstance(build("cmaes"), optimizers.CMAES)
    assert isinstance(build("random"), optimizers.RandomSearch)
    assert list(optimizers.options("pibb"))[:2] == ["mean", "sigma"]


def test_unknown_name_lists_valid_names() -> None:
    with pytest.raises(
        UnknownOptimizerError, match=r"'pibbb'.*valid names: cmaes, cmaes-ipop, pibb, random"
    ):
        optimizers.make("pibbb", mean=[0.0], sigma=1.0)
    assert issubclass(UnknownOptimizerError, OptimizerError)
    assert issubclass(OptimizerError, ValueError)


def test_unknown_option_lists_valid_options() -> None:
    with pytest.raises(UnknownOptionError, match=r"'elitness'.*'pibb'.*valid options: mean, sigma"):
        optimizers.make("pibb", mean=[0.0], sigma=1.0, elitness=5)
    with pytest.raises(UnknownOptionError, match=r"'decay'.*'cmaes'.*popsize, seed, bounds"):
        optimizers.make("cmaes", mean=[0.0, 0.0], sigma=1.0, decay=0.9)
    with pytest.raises(OptimizerError, match=r"missing required option.*'sigma'"):
        optimizers.make("random", mean=[0.0])


# --- argument validation ----------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_sigma_validation_names_value_and_shape(name: str) -> None:
    with pytest.raises(OptimizerError, match=r"sigma must be finite and positive.*\(3,\).*-1\.0"):
        optimizers.make(name, mean=np.zeros(3), sigma=[1.0, -1.0, 1.0])
    with pytest.raises(OptimizerError, match=r"sigma\[0\] = nan"):
        optimizers.make(name, mean=np.zeros(3), sigma=float("nan"))
    with pytest.raises(OptimizerError, match=r"shape \(3,\), got shape \(2,\)"):
        optimizers.make(name, mean=np.zeros(3), sigma=[1.0, 2.0])
    with pytest.raises(OptimizerError, match="1-D"):
        optimizers.make(name, mean=np.zeros((2, 2)), sigma=1.0)
    with pytest.raises(OptimizerError, match="popsize"):
        optimizers.make(name, mean=np.zeros(3), sigma=1.0, popsize=0)
    opt = optimizers.make(name, mean=np.zeros(3), sigma=[1.0, 2.0, 3.0], seed=0)
    np.testing.assert_allclose(opt.sigma, [1.0, 2.0, 3.0], rtol=1e-3)  # pycma: nearly exact


def test_bounds_validation() -> None:
    with pytest.raises(OptimizerError, match=r"mean\[1\] = 5.0 lies outside bounds \[0.0, 4.0\]"):
        optimizers.PIBB([1.0, 5.0], 1.0, bounds=(0.0, 4.0))
    with pytest.raises(OptimizerError, match="lower <= upper everywhere; at index 0"):
        optimizers.PIBB([1.0, 1.0], 1.0, bounds=([2.0, 0.0], [1.0, 4.0]))
    with pytest.raises(OptimizerError, match=r"bounds\[1\] \(upper\).*shape \(2,\)"):
        optimizers.PIBB([1.0, 1.0], 1.0, bounds=(0.0, [1.0, 2.0, 3.0]))
    with pytest.raises(OptimizerError, match="lower < upper"):
        optimizers.CMAES([1.0, 1.0], 1.0, bounds=([0.0, 1.0], [2.0, 1.0]))


# --- ask/tell protocol ------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_protocol_and_counters(name: str) -> None:
    opt = build(name, dim=4, popsize=6)
    assert (opt.dim, opt.popsize, opt.n_updates, opt.n_evaluations) == (4, 6, 0, 0)
    assert opt.best is None
    np.testing.assert_array_equal(opt.mean, np.full(4, 3.0))
    samples = opt.ask()
    assert samples.shape == (6, 4)
    # Asking again before telling returns the same population.
    np.testing.assert_array_equal(opt.ask(), samples)
    costs = np.array([sphere(x) for x in samples])
    opt.tell(samples, costs)
    assert (opt.n_updates, opt.n_evaluations) == (1, 6)
    assert opt.best.cost == costs.min()
    np.testing.assert_array_equal(opt.best.x, samples[np.argmin(costs)])
    assert opt.mean.shape == (4,) and opt.sigma.shape == (4,)
    assert not np.array_equal(opt.ask(), samples)
    assert opt.stop() is False
    assert repr(opt).startswith(f"{type(opt).__name__}(dim=4, popsize=6")


@pytest.mark.parametrize("name", NAMES)
def test_tell_errors(name: str) -> None:
    opt = build(name, dim=3, popsize=4)
    with pytest.raises(InvalidTellError, match="without a pending ask"):
        opt.tell(np.zeros((4, 3)), np.zeros(4))
    samples = opt.ask()
    costs = np.arange(4.0)
    with pytest.raises(InvalidTellError, match=r"shape \(3, 3\), expected \(4, 3\)"):
        opt.tell(samples[:3], costs)
    with pytest.raises(InvalidTellError, match=r"shape \(4, 2\), expected \(4, 3\)"):
        opt.tell(samples[:, :2], costs)
    with pytest.raises(InvalidTellError, match="not a numeric array"):
        opt.tell([["a"] * 3] * 4, costs)
    for bad in (float("nan"), float("inf")):
        with_bad = samples.copy()
        with_bad[1, 2] = bad
        with pytest.raises(InvalidTellError, match=rf"samples\[1, 2\] = {bad!r} is not finite"):
            opt.tell(with_bad, costs)
    with pytest.raises(InvalidTellError, match=r"costs has shape \(3,\), expected \(4,\)"):
        opt.tell(samples, costs[:3])
    with pytest.raises(InvalidTellError, match=r"costs has shape \(4, 1\)"):
        opt.tell(samples, costs[:, None])
    for bad in (float("nan"), float("inf"), -float("inf")):
        with_bad = costs.copy()
        with_bad[1] = bad
        with pytest.raises(
            NonFiniteCostError, match=rf"costs\[1\] = {bad!r}.*finite large penalty"
        ):
            opt.tell(samples, with_bad)
    # Nothing was updated by the rejected calls; the right tell still works.
    assert opt.n_updates == 0 and opt.last_repair is None
    opt.tell(samples, costs)
    assert opt.n_updates == 1


# --- repaired samples -------------------------------------------------------------------------


def clip_rows(samples: np.ndarray, lower: float, upper: float) -> np.ndarray:
    """What a caller repairing into its own box does."""
    return np.clip(samples, lower, upper)


@pytest.mark.parametrize("name", NAMES)
def test_repaired_option_is_validated_and_recorded(name: str) -> None:
    for bad in ("clip", "Strict", None, True):
        with pytest.raises(
            OptimizerError, match=rf"repaired must be one of 'accept', 'strict'; got {bad!r}"
        ):
            build(name, repaired=bad)
    assert optimizers.options(name)["repaired"] == "accept"
    assert build(name).repaired == "accept"
    strict = build(name, repaired="strict")
    assert strict.repaired == "strict"
    assert strict.state_dict()["config"]["repaired"] == "strict"
    assert _roundtrip(strict).repaired == "strict"


@pytest.mark.parametrize("name", NAMES)
def test_strict_mode_refuses_repaired_samples(name: str) -> None:
    opt = build(name, dim=3, popsize=4, repaired="strict")
    samples = opt.ask()
    costs = np.arange(4.0)
    before = opt.state_dict()
    changed = samples.copy()
    changed[2, 1] += 1e-12
    with pytest.raises(
        InvalidTellError,
        match=r"differ from the population.*first at row 2, 1 row\(s\) in all.*repaired='strict'",
    ):
        opt.tell(changed, costs)
    with pytest.raises(InvalidTellError, match=r"first at row 0, 4 row\(s\)"):
        opt.tell(samples[::-1], costs)
    with pytest.raises(InvalidTellError, match="differ"):
        opt.tell(clip_rows(samples, 2.5, 3.5), costs)
    assert opt.state_dict() == before and opt.n_updates == 0
    # The asked samples, even as a list (equal values, another object), are fine.
    assert opt.tell(samples.tolist(), costs) == RepairSummary((), 0.0)
    assert (opt.n_updates, opt.n_repaired) == (1, 0)


@pytest.mark.parametrize("name", NAMES)
def test_unchanged_samples_report_no_repair(name: str) -> None:
    opt = build(name, dim=3, popsize=4)
    assert opt.last_repair is None and opt.n_repaired == 0
    samples = opt.ask()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        summary = opt.tell(samples, [sphere(x) for x in samples])
    assert summary == opt.last_repair == RepairSummary((), 0.0)
    assert summary.n_repaired == 0 and opt.n_repaired == 0


@pytest.mark.parametrize("name", NAMES)
def test_clipped_samples_are_accepted_and_reported(name: str) -> None:
    opt = build(name, dim=2, popsize=8, seed=3)
    samples = opt.ask()
    clipped = clip_rows(samples, 2.0, 4.0)
    rows = np.flatnonzero((clipped != samples).any(axis=1))
    assert 0 < len(rows) < 8  # the case under test: some rows repaired, not all
    costs = np.array([sphere(x) for x in clipped])
    expected_message = rf"{len(rows)} of 8 samples.*rows \[{rows[0]}[,\]].*repaired='strict'"
    with pytest.warns(RepairedSamplesWarning, match=expected_message):
        summary = opt.tell(clipped, costs)
    assert summary.rows == tuple(rows.tolist())
    assert summary.n_repaired == len(rows)
    assert summary.max_distance == pytest.approx(
        np.linalg.norm(clipped - samples, axis=1).max(), rel=1e-15
    )
    assert summary.max_distance > 0
    assert opt.last_repair == summary and opt.n_repaired == len(rows)
    # The best is the evaluated (clipped) sample, with its cost.
    np.testing.assert_array_equal(opt.best.x, clipped[np.argmin(costs)])
    assert opt.best.cost == costs.min()
    # Warned once per run: the next repaired tell is silent, and counts add up.
    samples = opt.ask()
    clipped = clip_rows(samples, 2.0, 4.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        second = opt.tell(clipped, [sphere(x) for x in clipped])
    assert opt.n_repaired == len(rows) + second.n_repaired
    assert opt.last_repair == second


@pytest.mark.parametrize("name", NAMES)
def test_repaired_samples_must_stay_inside_the_bounds(name: str) -> None:
    opt = build(name, dim=3, popsize=6, bounds=(0.0, 4.0))
    samples = opt.ask()
    costs = np.arange(6.0)
    outside = samples.copy()
    outside[4, 1] = 4.5
    with pytest.raises(
        InvalidTellError,
        match=r"repaired samples\[4, 1\] = 4.5 lies outside the bounds \[0.0, 4.0\]",
    ):
        opt.tell(outside, costs)
    assert opt.n_updates == 0 and opt.last_repair is None
    # Clipped into a tighter box inside the bounds (the bound values themselves included): fine.
    tighter = clip_rows(samples, 2.5, 4.0)
    assert not np.array_equal(tighter, samples)
    with pytest.warns(RepairedSamplesWarning):
        summary = opt.tell(tighter, costs)
    assert summary.n_repaired > 0 and opt.n_updates == 1
    assert np.all(opt.mean >= 0.0) and np.all(opt.mean <= 4.0)


def test_random_search_keeps_the_best_clipped_sample() -> None:
    opt, twin = build("random", dim=3, seed=6), build("random", dim=3, seed=6)
    samples = opt.ask()
    np.testing.assert_array_equal(twin.ask(), samples)
    clipped = clip_rows(samples, 2.5, 3.5)
    costs = np.array([sphere(x) for x in clipped])
    with pytest.warns(RepairedSamplesWarning):
        opt.tell(clipped, costs)
    twin.tell(samples, [sphere(x) for x in samples])
    i = int(np.argmin(costs))
    np.testing.assert_array_equal(opt.best.x, clipped[i])
    np.testing.assert_array_equal(opt.mean, clipped[i])
    assert not np.array_equal(opt.mean, twin.mean)
    # Nothing is adapted: the next population is the same as after an unrepaired tell.
    np.testing.assert_array_equal(opt.ask(), twin.ask())
    np.testing.assert_array_equal(opt.sigma, twin.sigma)


def run_clipped(opt: Optimizer, updates: int, box: tuple[float, float] = (2.5, 3.5)) -> list:
    """Ask/tell loop that clips into ``box`` before evaluating; returns the asked populations."""
    asked = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RepairedSamplesWarning)
        for _ in range(updates):
            samples = opt.ask()
            asked.append(samples)
            clipped = clip_rows(samples, *box)
            opt.tell(clipped, [sphere(x) for x in clipped])
    return asked


@pytest.mark.parametrize("name", NAMES)
def test_clipped_runs_are_deterministic_and_differ_from_unclipped(name: str) -> None:
    first, second = build(name, dim=5, seed=9), build(name, dim=5, seed=9)
    a, b = run_clipped(first, 8), run_clipped(second, 8)
    np.testing.assert_array_equal(np.array(a), np.array(b))
    np.testing.assert_array_equal(first.mean, second.mean)
    assert first.state_dict() == second.state_dict()
    assert first.n_repaired == second.n_repaired > 0
    plain = build(name, dim=5, seed=9)
    run(plain, 8)
    assert not np.array_equal(plain.mean, first.mean)
    assert np.all(first.mean >= 2.5) and np.all(first.mean <= 3.5)  # the best or a mean of them


@pytest.mark.parametrize("name", NAMES)
def test_improves_10d_sphere(name: str) -> None:
    opt = build(name, dim=10, seed=1)
    start = sphere(opt.mean)  # 90
    history = optimizers.minimize(sphere, opt, updates=100)
    assert sphere(opt.mean) < start
    assert history["cost_of_mean"].iloc[-1] == sphere(opt.mean)
    if name != "random":  # random search only keeps its best sample
        assert sphere(opt.mean) < 1e-2 * start


@pytest.mark.parametrize("name", NAMES)
def test_bounds_keep_samples_and_mean_inside(name: str) -> None:
    lower, upper = np.array([0.0, 2.5, -np.inf, 1.0]), np.array([np.inf, 3.5, 0.5, 4.0])
    opt = optimizers.make(
        name, mean=[3.0, 3.0, 0.0, 3.0], sigma=2.0, seed=0, bounds=(lower, upper), popsize=8
    )
    for _ in range(20):
        samples = opt.ask()
        assert np.all(samples >= lower) and np.all(samples <= upper)
        opt.tell(samples, [sphere(x) for x in samples])
        assert np.all(opt.mean >= lower) and np.all(opt.mean <= upper)
    # The bounded optimum is (0, 2.5, 0, 1): the lower bounds of the first two coordinates bind.
    if name != "random":
        assert opt.mean[1] == pytest.approx(2.5, abs=0.05)


# --- seeding and checkpoints ------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_same_history(name: str) -> None:
    first = optimizers.minimize(sphere, build(name, seed=7), updates=20)
    second = optimizers.minimize(sphere, build(name, seed=7), updates=20)
    pd.testing.assert_frame_equal(first, second, check_exact=True)
    other = optimizers.minimize(sphere, build(name, seed=8), updates=20)
    assert not first["cost_best_sample"].equals(other["cost_best_sample"])


@pytest.mark.parametrize("name", NAMES)
def test_explicit_generator_as_seed(name: str) -> None:
    a = run(build(name, seed=np.random.default_rng(5)), 3)
    b = run(build(name, seed=np.random.default_rng(5)), 3)
    np.testing.assert_array_equal(np.array(a), np.array(b))


def _roundtrip(opt: Optimizer) -> Optimizer:
    text = json.dumps(opt.state_dict(), allow_nan=False)  # strict JSON, no pickle
    return optimizers.from_state_dict(json.loads(text))


RESUME_CASES = [
    {},
    {"sigma": [0.5, 1.0, 2.0, 0.5, 1.0, 2.0], "bounds": (-1.0, [np.inf, 5, 5, 5, 5, 5])},
]


@pytest.mark.parametrize("extra", RESUME_CASES, ids=["plain", "bounds+sigma_vector"])
@pytest.mark.parametrize("name", NAMES)
def test_resume_is_bit_identical(name: str, extra: dict) -> None:
    options = {"mean": np.full(6, 3.0), "sigma": 1.0, "seed": 11, "popsize": 5, **extra}
    if name == "pibb":
        options["covariance"] = "adapt"  # the full-matrix path
    uninterrupted = optimizers.make(name, **options)
    asked_full = run(uninterrupted, 25)

    first = optimizers.make(name, **options)
    asked = run(first, 10)
    resumed = _roundtrip(first)
    assert type(resumed) is type(first)
    assert (resumed.n_updates, resumed.n_evaluations) == (10, 50)
    np.testing.assert_array_equal(resumed.mean, first.mean)
    np.testing.assert_array_equal(resumed.best.x, first.best.x)
    assert resumed.best.cost == first.best.cost
    asked += run(resumed, 15)

    np.testing.assert_array_equal(np.array(asked), np.array(asked_full))
    np.testing.assert_array_equal(resumed.mean, uninterrupted.mean)
    np.testing.assert_array_equal(resumed.sigma, uninterrupted.sigma)
    assert resumed.best.cost == uninterrupted.best.cost
    assert resumed.state_dict() == uninterrupted.state_dict()


@pytest.mark.parametrize("name", NAMES)
def test_resume_with_repaired_samples_is_bit_identical(name: str) -> None:
    options = {"mean": np.full(4, 3.0), "sigma": [1.0, 0.5, 1.0, 2.0], "seed": 5, "popsize": 6}
    if name == "pibb":
        options["covariance"] = "adapt"
    uninterrupted = optimizers.make(name, **options)
    asked_full = run_clipped(uninterrupted, 12)

    first = optimizers.make(name, **options)
    asked = run_clipped(first, 6)
    assert first.n_repaired > 0 and first.last_repair.n_repaired > 0
    state = first.state_dict()
    assert json.loads(json.dumps(state, allow_nan=False)) == state  # plain lists, not tuples
    assert state["repairs"] == {
        "total": first.n_repaired,
        "last": {
            "rows": list(first.last_repair.rows),
            "max_distance": first.last_repair.max_distance,
        },
    }
    resumed = _roundtrip(first)
    assert (resumed.n_repaired, resumed.last_repair) == (first.n_repaired, first.last_repair)
    np.testing.assert_array_equal(resumed.mean, first.mean)
    np.testing.assert_array_equal(resumed.best.x, first.best.x)
    # A run that already had repairs does not warn again after a restore.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        samples = resumed.ask()
        asked.append(samples)
        clipped = clip_rows(samples, 2.5, 3.5)
        resumed.tell(clipped, [sphere(x) for x in clipped])
    asked += run_clipped(resumed, 5)

    np.testing.assert_array_equal(np.array(asked), np.array(asked_full))
    np.testing.assert_array_equal(resumed.mean, uninterrupted.mean)
    np.testing.assert_array_equal(resumed.sigma, uninterrupted.sigma)
    assert resumed.n_repaired == uninterrupted.n_repaired
    assert resumed.state_dict() == uninterrupted.state_dict()


@pytest.mark.parametrize("name", NAMES)
def test_state_saved_before_repairs_existed_still_loads(name: str) -> None:
    opt = build(name, dim=3, popsize=4, seed=2)
    run(opt, 3)
    state = json.loads(json.dumps(opt.state_dict()))
    del state["config"]["repaired"], state["repairs"]
    state["algorithm"].pop("repaired", None)  # CMAES's replay record
    restored = optimizers.from_state_dict(state)
    assert restored.repaired == "accept"
    assert (restored.n_repaired, restored.last_repair) == (0, None)
    np.testing.assert_array_equal(np.array(run(restored, 2)), np.array(run(opt, 2)))


@pytest.mark.parametrize("name", NAMES)
def test_resume_between_ask_and_tell(name: str) -> None:
    opt = build(name, dim=3, popsize=4, seed=2)
    run(opt, 3)
    pending = opt.ask()
    resumed = _roundtrip(opt)
    np.testing.assert_array_equal(resumed.ask(), pending)
    costs = [sphere(x) for x in pending]
    opt.tell(pending, costs)
    resumed.tell(pending, costs)
    np.testing.assert_array_equal(np.array(run(resumed, 3)), np.array(run(opt, 3)))


@pytest.mark.parametrize("name", NAMES)
def test_minimize_continues_after_resume(name: str) -> None:
    full = optimizers.minimize(sphere, build(name, seed=4), updates=12)
    opt = build(name, seed=4)
    head = optimizers.minimize(sphere, opt, updates=5)
    tail = optimizers.minimize(sphere, _roundtrip(opt), updates=7)
    joined = pd.concat([head, tail], ignore_index=True)
    pd.testing.assert_frame_equal(joined, full, check_exact=True)


def test_state_dict_errors() -> None:
    state = build("pibb").state_dict()
    with pytest.raises(OptimizerError, match="not 'cmaes'"):
        optimizers.CMAES.from_state_dict(state)
    assert isinstance(Optimizer.from_state_dict(state), optimizers.PIBB)
    with pytest.raises(
        UnknownOptimizerError, match=r"'nope'.*registered: cmaes, cmaes-ipop, pibb, random"
    ):
        optimizers.from_state_dict({**state, "name": "nope"})
    with pytest.raises(OptimizerError, match="version"):
        optimizers.from_state_dict({**state, "version": 99})
    cma_state = build("cmaes").state_dict()
    opt = build("cmaes")
    run(opt, 2)
    tampered = opt.state_dict()
    # CMA-ES is rank-based: reorder the costs (editing a value may change nothing).
    tampered["algorithm"]["costs"][1].reverse()
    with pytest.raises(OptimizerError, match="inconsistent"):
        optimizers.from_state_dict(tampered)
    assert cma_state["algorithm"]["costs"] == []


# --- minimize ---------------------------------------------------------------------------------


def test_minimize_history_columns_and_parts() -> None:
    opt = build("pibb", dim=4, popsize=6)
    history = optimizers.minimize(sphere_with_parts, opt, updates=5)
    assert list(history.columns[: len(HISTORY_COLUMNS)]) == list(HISTORY_COLUMNS)
    extra = set(history.columns) - set(HISTORY_COLUMNS)
    assert extra == {
        "head_best_sample",
        "tail_best_sample",
        "head_of_mean",
        "tail_of_mean",
    }
    assert history["update"].tolist() == [1, 2, 3, 4, 5]
    assert history["evaluations"].tolist() == [7, 14, 21, 28, 35]  # samples and means
    np.testing.assert_allclose(
        history["head_of_mean"] + history["tail_of_mean"], history["cost_of_mean"]
    )
    np.testing.assert_allclose(
        history["head_best_sample"] + history["tail_best_sample"],
        history["cost_best_sample"],
    )
    assert (history["cost_best_sample"] <= history["cost_mean_sample"]).all()
    assert history["cost_best"].is_monotonic_decreasing
    assert history["cost_best"].iloc[-1] == opt.best.cost
    np.testing.assert_allclose(history["sigma_mean"], 0.95 ** np.arange(1, 6))


def test_minimize_eval_mean_flag_and_callback() -> None:
    calls = []

    def counted(x: np.ndarray) -> float:
        calls.append(1)
        return sphere(x)

    history = optimizers.minimize(counted, build("random", popsize=4), updates=3, eval_mean=False)
    assert len(calls) == 12 and history["cost_of_mean"].isna().all()
    calls.clear()
    optimizers.minimize(counted, build("random", popsize=4), updates=3)
    assert len(calls) == 15

    seen = []

    def stop_at_two(opt: Optimizer, row: dict) -> bool:
        seen.append(row["update"])
        return opt.n_updates == 2

    history = optimizers.minimize(sphere, build("pibb"), updates=10, callback=stop_at_two)
    assert seen == [1, 2] and len(history) == 2


def test_minimize_stops_on_optimizer_stop() -> None:
    opt = optimizers.CMAES(np.ones(2), 0.5, seed=0)
    history = optimizers.minimize(sphere, opt, updates=2000, eval_mean=False)
    assert opt.stop() and opt.termination
    assert len(history) < 2000


def test_minimize_zero_updates_and_bad_returns() -> None:
    empty = optimizers.minimize(sphere, build("pibb"), updates=0)
    assert list(empty.columns) == list(HISTORY_COLUMNS) and len(empty) == 0
    with pytest.raises(OptimizerError, match="float or a"):
        optimizers.minimize(lambda x: "cost", build("pibb"), updates=1)
    with pytest.raises(OptimizerError, match="tuple"):
        optimizers.minimize(lambda x: (1.0, 2.0, 3.0), build("pibb"), updates=1)
    with pytest.raises(NonFiniteCostError, match="finite large penalty"):
        optimizers.minimize(lambda x: float("nan"), build("pibb"), updates=1)
    with pytest.raises(OptimizerError, match="1 results for 10 samples"):
        optimizers.minimize(sphere, build("pibb"), updates=1, evaluate=lambda f, xs: [0.0])


def test_minimize_with_parallel_mappers() -> None:
    serial = optimizers.minimize(sphere_with_parts, build("pibb", seed=3), updates=4)
    with ThreadPoolExecutor(2) as executor:
        threaded = optimizers.minimize(
            sphere_with_parts, build("pibb", seed=3), updates=4, evaluate=executor.map
        )
    with get_context("spawn").Pool(2) as pool:
        pooled = optimizers.minimize(
            sphere_with_parts, build("pibb", seed=3), updates=4, evaluate=pool.map
        )
    pd.testing.assert_frame_equal(serial, threaded, check_exact=True)
    pd.testing.assert_frame_equal(serial, pooled, check_exact=True)
