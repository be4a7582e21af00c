"""PI^BB: the pure update rules (eq. 8, 9) and the optimiser built on them."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from optimizers import (
    PIBB,
    OptimizerError,
    RepairedSamplesWarning,
    floor_covariance,
    pibb_update,
    pibb_weights,
)


def sphere(x: np.ndarray) -> float:
    return float(x @ x)


COSTS = np.array([3.2, 0.7, 5.0, 0.7, 12.5, 1.1, 4.4])


# --- weights (eq. 8) --------------------------------------------------------------------------


@pytest.mark.parametrize("eliteness", [1.0, 10.0, 30.0])
def test_weights_follow_eq8_and_sum_to_one(eliteness: float) -> None:
    weights = pibb_weights(COSTS, eliteness)
    lo, hi = min(COSTS), max(COSTS)
    unnormalised = [math.exp(-eliteness * (c - lo) / (hi - lo)) for c in COSTS]
    expected = [p / sum(unnormalised) for p in unnormalised]
    np.testing.assert_allclose(weights, expected, rtol=1e-14, atol=0)
    assert weights.sum() == pytest.approx(1.0, abs=1e-15)
    # The best samples share the largest weight; the worst has exp(-h) times it.
    assert weights[1] == weights[3] == weights.max()
    assert weights[4] / weights[1] == pytest.approx(math.exp(-eliteness), rel=1e-12)


def test_weights_uniform_when_costs_equal() -> None:
    np.testing.assert_array_equal(pibb_weights(np.full(5, 2.5)), np.full(5, 0.2))
    np.testing.assert_array_equal(pibb_weights([7.0]), [1.0])


@pytest.mark.parametrize("shift, scale", [(100.0, 1.0), (-3.0, 1.0), (0.0, 1e-6), (5.0, 250.0)])
def test_weights_invariant_to_shift_and_positive_scale(shift: float, scale: float) -> None:
    np.testing.assert_allclose(
        pibb_weights(scale * COSTS + shift), pibb_weights(COSTS), rtol=1e-9, atol=1e-15
    )


def test_weights_sharpen_with_eliteness_and_reject_bad_input() -> None:
    assert pibb_weights(COSTS, 30.0).max() > pibb_weights(COSTS, 10.0).max()
    with pytest.raises(OptimizerError, match="eliteness"):
        pibb_weights(COSTS, 0.0)
    with pytest.raises(OptimizerError, match="finite"):
        pibb_weights([1.0, float("nan")])
    with pytest.raises(OptimizerError, match=r"1-D array \(n,\)"):
        pibb_weights(np.ones((2, 2)))


# --- distribution update (eq. 9) --------------------------------------------------------------


def _population(n: int = 6, dim: int = 4, seed: int = 0):
    rng = np.random.default_rng(seed)
    mean = rng.normal(size=dim)
    cov = np.diag(rng.uniform(0.5, 2.0, size=dim))
    samples = mean + rng.normal(size=(n, dim))
    weights = pibb_weights(rng.uniform(size=n))
    return samples, weights, mean, cov


def test_update_mean_is_weighted_average_and_decay_scales_cov() -> None:
    samples, weights, mean, cov = _population()
    new_mean, new_cov = pibb_update(samples, weights, mean, cov, covariance="decay", decay=0.8)
    np.testing.assert_allclose(new_mean, sum(w * s for w, s in zip(weights, samples, strict=True)))
    np.testing.assert_array_equal(new_cov, 0.8**2 * cov)


def test_adapt_is_reward_weighted_covariance_around_old_mean() -> None:
    samples, weights, mean, cov = _population(n=8, dim=3)
    _, new_cov = pibb_update(samples, weights, mean, cov, covariance="adapt")
    expected = sum(w * np.outer(s - mean, s - mean) for w, s in zip(weights, samples, strict=True))
    np.testing.assert_allclose(new_cov, expected, rtol=1e-12)
    with pytest.raises(OptimizerError, match=r"decay, adapt.*'cma'"):
        pibb_update(samples, weights, mean, cov, covariance="cma")
    with pytest.raises(OptimizerError, match="shape mismatch"):
        pibb_update(samples, weights[:-1], mean, cov)


def test_floor_covariance() -> None:
    floor = np.array([0.1, 0.2, 0.3])
    # Diagonal: entry by entry.
    np.testing.assert_allclose(
        floor_covariance(np.diag([1.0, 0.01, 0.0]), floor), np.diag([1.0, 0.04, 0.09]), rtol=1e-15
    )
    # Rank one (one sample carrying all the weight): lifted to cov >= diag(floor)^2.
    d = np.array([1.0, -2.0, 0.5])
    floored = floor_covariance(np.outer(d, d), floor)
    np.testing.assert_allclose(floored, floored.T)
    assert np.linalg.eigvalsh(floored - np.diag(floor**2)).min() > -1e-12
    assert np.all(np.diag(floored) >= floor**2 - 1e-15)
    np.linalg.cholesky(floored)  # sampleable
    # Along d the variance is kept (the floor only adds in directions that lack it).
    assert d @ floored @ d == pytest.approx(d @ np.outer(d, d) @ d, rel=0.05)
    # Already above the floor: unchanged.
    full = np.array([[2.0, 0.5, 0.0], [0.5, 1.0, 0.1], [0.0, 0.1, 1.5]])
    np.testing.assert_array_equal(floor_covariance(full, floor), full)


# --- the optimiser ----------------------------------------------------------------------------


def test_decay_schedule_and_floor() -> None:
    opt = PIBB(np.zeros(3), [1.0, 2.0, 4.0], decay=0.9, seed=0)
    for k in range(1, 81):
        x = opt.ask()
        opt.tell(x, [sphere(s) for s in x])
        if k == 10:
            np.testing.assert_allclose(opt.sigma, 0.9**10 * np.array([1.0, 2.0, 4.0]))
    # 0.9**80 = 2e-4 < 1e-3: the default floor, 1e-3 * initial sigma, binds.
    np.testing.assert_allclose(opt.sigma, 1e-3 * np.array([1.0, 2.0, 4.0]))
    no_floor = PIBB(np.zeros(2), 1.0, decay=0.5, min_sigma=0.0, seed=0)
    for _ in range(20):
        x = no_floor.ask()
        no_floor.tell(x, [sphere(s) for s in x])
    np.testing.assert_allclose(no_floor.sigma, 0.5**20)


@pytest.mark.parametrize("learning_rate", [1.0, 0.2])
def test_adapt_improves_and_stays_positive_definite(learning_rate: float) -> None:
    opt = PIBB(
        np.full(10, 3.0),
        1.0,
        covariance="adapt",
        learning_rate=learning_rate,
        min_sigma=1e-2,
        seed=0,
    )
    for _ in range(100):
        x = opt.ask()
        opt.tell(x, [sphere(s) for s in x])
        assert np.linalg.eigvalsh(opt.covariance).min() > 0
    assert np.all(opt.sigma >= 1e-2 - 1e-15)
    # The plain rule (lr = 1) collapses onto the floor early; the low-pass filtered one does not.
    assert sphere(opt.mean) < (90.0 if learning_rate == 1 else 0.05)


def test_adapt_learning_rate_filters_the_covariance() -> None:
    samples, weights, mean, cov = _population()
    _, plain = pibb_update(samples, weights, mean, cov, covariance="adapt")
    _, filtered = pibb_update(samples, weights, mean, cov, covariance="adapt", learning_rate=0.3)
    np.testing.assert_allclose(filtered, 0.7 * cov + 0.3 * plain, rtol=1e-12)


def test_option_validation() -> None:
    with pytest.raises(OptimizerError, match="covariance must be one of decay, adapt; got 'full'"):
        PIBB([0.0], 1.0, covariance="full")
    with pytest.raises(OptimizerError, match=r"decay must be a number in \(0, 1\]"):
        PIBB([0.0], 1.0, decay=1.5)
    with pytest.raises(OptimizerError, match="eliteness"):
        PIBB([0.0], 1.0, eliteness=-1)
    with pytest.raises(OptimizerError, match=r"learning_rate=0.5 has no effect"):
        PIBB([0.0], 1.0, learning_rate=0.5)
    with pytest.raises(OptimizerError, match=r"learning_rate must be a number in \(0, 1\]"):
        PIBB([0.0], 1.0, covariance="adapt", learning_rate=0.0)
    with pytest.raises(OptimizerError, match="min_sigma must be 0 everywhere"):
        PIBB([0.0, 0.0], 1.0, min_sigma=[0.0, 0.1])
    with pytest.raises(OptimizerError, match=r"min_sigma\[1\] = -0.1"):
        PIBB([0.0, 0.0], 1.0, min_sigma=[0.1, -0.1])


def test_30d_sphere_benchmark() -> None:
    """Settings of DmpBbo's demo: decay 0.95, popsize 10, sigma 1, h = 10, 100 updates.

    DmpBbo's updater gives a median cost of the mean of 0.003 to 0.005 over seeds; this one gives
    0.0047 over seeds 0..9 (per-seed spread 0.003 to 1.5: a few runs stall while sigma decays).
    """
    final = []
    for seed in range(10):
        opt = PIBB(np.full(30, 3.0), 1.0, popsize=10, covariance="decay", decay=0.95, seed=seed)
        for _ in range(100):
            x = opt.ask()
            opt.tell(x, [sphere(s) for s in x])
        final.append(sphere(opt.mean))
    median = float(np.median(final))
    print(f"30-D sphere, PI^BB decay: median cost of the mean over 10 seeds = {median:.5f}")
    assert median <= 0.006


# --- repaired (clipped) samples ---------------------------------------------------------------

UPDATE_CASES = [
    {"covariance": "decay"},
    {"covariance": "adapt"},
    {"covariance": "adapt", "learning_rate": 0.3, "min_sigma": 0.05},
]


@pytest.mark.parametrize("options", UPDATE_CASES, ids=["decay", "adapt", "adapt+lr+floor"])
def test_told_clipped_samples_update_on_the_clipped_ones(options: dict) -> None:
    """PI^BB told clipped samples updates without error, on exactly the clipped samples."""
    opt = PIBB(np.full(3, 3.0), [1.0, 0.5, 2.0], popsize=8, seed=4, **options)
    mean, cov = opt.mean, opt.covariance
    samples = opt.ask()
    clipped = np.clip(samples, 2.5, 3.5)  # the caller's own box; the optimiser has no bounds
    assert not np.array_equal(clipped, samples)
    costs = np.array([sphere(s) for s in clipped])
    with pytest.warns(RepairedSamplesWarning):
        opt.tell(clipped, costs)

    floor = options.get("min_sigma", 1e-3 * np.array([1.0, 0.5, 2.0]))
    expected_mean, expected_cov = pibb_update(
        clipped,
        pibb_weights(costs),
        mean,
        cov,
        covariance=options["covariance"],
        learning_rate=options.get("learning_rate", 1.0),
        min_sigma=floor,
    )
    np.testing.assert_allclose(opt.mean, expected_mean, rtol=1e-15, atol=0)
    np.testing.assert_allclose(opt.covariance, expected_cov, rtol=1e-15, atol=1e-300)
    # ... which is not the update on the asked samples with the same costs.
    unclipped_mean, _ = pibb_update(samples, pibb_weights(costs), mean, cov)
    assert np.abs(opt.mean - unclipped_mean).max() > 1e-3
    # The mean, a convex combination of the clipped samples, is inside the caller's box.
    assert np.all(opt.mean >= 2.5) and np.all(opt.mean <= 3.5)


@pytest.mark.parametrize("covariance, learning_rate", [("decay", 1.0), ("adapt", 0.3)])
def test_clipped_run_stays_in_the_box_and_positive_definite(
    covariance: str, learning_rate: float
) -> None:
    opt = PIBB(
        np.zeros(4),
        1.0,
        covariance=covariance,
        learning_rate=learning_rate,
        min_sigma=1e-2,
        seed=0,
    )
    target = np.array([2.0, -2.0, 0.1, 0.0])  # outside the box in the first two coordinates
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RepairedSamplesWarning)
        for _ in range(60):
            x = np.clip(opt.ask(), -1.0, 1.0)
            opt.tell(x, [float((s - target) @ (s - target)) for s in x])
            assert np.linalg.eigvalsh(opt.covariance).min() > 0
    assert np.all(np.abs(opt.mean) <= 1.0)
    # The box optimum is (1, -1, 0.1, 0): the clipped coordinates sit on the box, the free ones
    # approach the target more slowly (their share of the cost is small).
    np.testing.assert_allclose(opt.mean[:2], [1.0, -1.0], atol=0.01)
    np.testing.assert_allclose(opt.mean[2:], [0.1, 0.0], atol=0.15)
    assert opt.n_repaired > 0
