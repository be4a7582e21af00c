"""The CMA-ES adapter neither depends on nor perturbs numpy's global RNG."""

from __future__ import annotations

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
