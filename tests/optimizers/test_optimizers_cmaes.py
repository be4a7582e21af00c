"""The CMA-ES adapter neither depends on nor perturbs numpy's global RNG."""

from __future__ import annotations

import copy
import warnings

import numpy as np
import pytest

import optimizers


def sphere(x: np.ndarray) -> float:
    return float(x @ x)


def global_state_equal(a: tuple, b: tuple) -> bool:
    return a[0] == b[0] and np.array_equal(a[1], b[1]) and a[2:] == b[2:]


@pytest.mark.parametrize("popsize", [None, 4])
def test_global_rng_untouched_and_unused(popsize: int | None) -> None:
    np.random.seed(1234)  # noqa: NPY002 (the global state is what is under test)
    before = np.random.get_state()  # noqa: NPY002
    opt = optimizers.CMAES(np.full(5, 3.0), [1.0, 1.0, 0.5, 0.5, 2.0], popsize=popsize, seed=3)
    first = optimizers.minimize(sphere, opt, updates=30)
    opt.stop(), opt.termination, opt.mean, opt.sigma
    assert global_state_equal(np.random.get_state(), before)  # noqa: NPY002

    np.random.seed(999)  # noqa: NPY002 (a different global state must not matter)
    np.random.standard_normal(17)  # noqa: NPY002
    second = optimizers.minimize(
        sphere,
        optimizers.CMAES(np.full(5, 3.0), [1.0, 1.0, 0.5, 0.5, 2.0], popsize=popsize, seed=3),
        updates=30,
    )
    assert first.equals(second)


def test_sigma_vector_and_popsize_reach_pycma() -> None:
    opt = optimizers.CMAES(np.zeros(4), [2.0, 1.0, 1.0, 0.5], seed=0)
    assert opt.popsize == 4 + int(3 * np.log(4)) == opt.strategy.popsize
    np.testing.assert_allclose(opt.sigma, [2.0, 1.0, 1.0, 0.5], rtol=1e-3)
    samples = np.concatenate([opt.ask() for _ in range(1)])
    assert samples.shape == (opt.popsize, 4)
    # Initial spread per coordinate follows sigma (many samples, loose check).
    spread = np.std([opt.strategy.ask() for _ in range(200)], axis=(0, 1))
    np.testing.assert_allclose(spread, [2.0, 1.0, 1.0, 0.5], rtol=0.15)


def test_cmaes_bounds_through_pycma() -> None:
    opt = optimizers.CMAES(np.full(3, 0.5), 1.0, seed=0, bounds=(0.0, 1.0))
    assert "bounds" in opt.strategy.opts and opt.strategy.opts["bounds"] == [[0.0] * 3, [1.0] * 3]
    optimizers.minimize(lambda x: float(np.sum((x + 1.0) ** 2)), opt, updates=40)
    np.testing.assert_allclose(opt.mean, 0.0, atol=1e-2)


# --- repaired (clipped) samples ---------------------------------------------------------------


def _tell_copy(opt: optimizers.CMAES, solutions: np.ndarray, costs: np.ndarray):
    """A copy of the wrapped pycma strategy, told ``solutions`` by pycma's own ``tell``."""
    reference = copy.deepcopy(opt.strategy)
    reference.tell([np.array(x) for x in solutions], costs.tolist())
    return reference


def _assert_same_distribution(strategy, reference) -> None:
    np.testing.assert_array_equal(strategy.mean, reference.mean)
    assert strategy.sigma == reference.sigma
    np.testing.assert_array_equal(strategy.sm.C, reference.sm.C)
    np.testing.assert_array_equal(strategy.adapt_sigma.ps, reference.adapt_sigma.ps)


@pytest.mark.parametrize(
    "options, box",
    [
        ({}, (2.5, 3.5)),
        ({"sigma": [1.0, 0.5, 2.0, 1.0]}, (2.5, 3.5)),  # CMA_stds: genotype != phenotype scale
        ({"bounds": (0.0, 4.0)}, (2.5, 3.5)),  # pycma's BoundTransform is undone for them
    ],
    ids=["plain", "sigma_vector", "bounds"],
)
def test_told_clipped_samples_follow_pycma(options: dict, box: tuple[float, float]) -> None:
    opt = optimizers.CMAES(**{"mean": np.full(4, 3.0), "sigma": 1.0, "seed": 2, **options})
    for _ in range(3):
        samples = opt.ask()
        clipped = np.clip(samples, *box)
        assert not np.array_equal(clipped, samples)
        costs = np.array([sphere(x) for x in clipped])
        reference = _tell_copy(opt, clipped, costs)
        unrepaired = _tell_copy(opt, samples, costs)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optimizers.RepairedSamplesWarning)
            summary = opt.tell(clipped, costs)
        assert summary.n_repaired > 0
        # Exactly what pycma does when told the clipped samples ...
        _assert_same_distribution(opt.strategy, reference)
        # ... which is not what it does with the asked ones (the repair is not disregarded).
        assert not np.array_equal(opt.strategy.mean, unrepaired.mean)
    np.testing.assert_array_equal(opt.best.x, np.asarray(opt.strategy.best.x))
    assert opt.best.cost == opt.strategy.best.f


def test_long_repaired_step_is_shortened_by_pycma() -> None:
    dim = 5
    opt = optimizers.CMAES(np.zeros(dim), 1.0, seed=0, popsize=8)
    samples = opt.ask()
    told = samples.copy()
    told[3] = 50.0  # far from anything pycma would sample: the Mahalanobis norm is ~110
    costs = np.arange(8.0)
    costs[3] = -1.0  # and the best: it gets the largest weight in the mean update
    before = copy.deepcopy(opt.strategy)
    with pytest.warns(optimizers.RepairedSamplesWarning, match=r"rows \[3\], up to 1\d\d away"):
        opt.tell(told, costs)
    # pycma's repair_genotype clipped that step at its Mahalanobis length limit; the asked
    # samples were used unchanged (pop_sorted: pycma's genotypes sorted by cost).
    limit = dim**0.5 + 2 * dim / (dim + 2)
    genotypes = np.asarray(opt.strategy.pop_sorted)
    assert before.mahalanobis_norm(genotypes[0] - before.mean) == pytest.approx(limit, rel=1e-12)
    order = np.argsort(costs)
    np.testing.assert_array_equal(genotypes[1:], samples[order[1:]])
    # So the mean moves by a bounded amount, not halfway to 50.
    assert np.abs(opt.strategy.mean).max() < 3.0
    # The told sample itself is what was evaluated, so it is the best sample.
    np.testing.assert_array_equal(opt.best.x, told[3])
