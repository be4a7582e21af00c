"""IPOP-CMA-ES (``optimizers.ipop``): CMA-ES until pycma stops it, then a doubled population.

- until its first restart it asks what CMA-ES of the same seed asks;
- on the sphere in 3 dimensions pycma's ``tolfun`` fires; each restart doubles the population,
  starts again from the initial mean, and keeps the best sample;
- a state dict saved after a restart restores the same next population (the replay restarts at
  the same updates), also through JSON;
- bad options are refused by name.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import optimizers
from optimizers import CMAES, IPOPCMAES, OptimizerError


def sphere(x: np.ndarray) -> float:
    return float(np.sum((x - 0.3) ** 2))


def _run(opt, updates: int) -> None:
    for _ in range(updates):
        x = opt.ask()
        opt.tell(x, [sphere(r) for r in x])


def test_asks_what_cmaes_asks_until_its_first_restart():
    a = IPOPCMAES(np.zeros(120), 0.05, popsize=8, seed=3)
    b = CMAES(np.zeros(120), 0.05, popsize=8, seed=3)
    for _ in range(6):
        xa, xb = a.ask(), b.ask()
        np.testing.assert_array_equal(xa, xb)
        costs = [sphere(r) for r in xa]
        a.tell(xa, costs), b.tell(xb, costs)
    assert a.restarts == 0 and not a.stop()


def test_restarts_double_the_population_and_keep_the_best():
    opt = optimizers.make("cmaes-ipop", mean=np.zeros(3), sigma=0.5, popsize=4, seed=0,
                          max_restarts=2)  # fmt: skip
    sizes = []
    while not opt.stop() and opt.n_updates < 3000:
        sizes.append(opt.popsize)
        _run(opt, 1)
    assert opt.restarts == 2 and opt.stop()
    assert sorted(set(sizes)) == [4, 8, 16]
    assert len(opt.restarts_at) == 2 and opt.restarts_at[0] < opt.restarts_at[1]
    assert opt.best.cost < 1e-9
    # a restart starts from the initial mean, not from where the last strategy ended
    fresh = IPOPCMAES(np.zeros(3), 0.5, popsize=4, seed=0, max_restarts=2)
    _run(fresh, opt.restarts_at[0])
    assert fresh.restarts == 1 and np.allclose(fresh.mean, 0.0)


def test_state_dict_after_a_restart_restores_the_next_population():
    opt = IPOPCMAES(np.zeros(3), 0.5, popsize=4, seed=1)
    while opt.restarts == 0:
        _run(opt, 1)
    _run(opt, 2)
    state = json.loads(json.dumps(opt.state_dict()))
    back = optimizers.from_state_dict(state)
    assert isinstance(back, IPOPCMAES) and back.popsize == 8 and back.restarts == 1
    np.testing.assert_array_equal(back.ask(), opt.ask())


@pytest.mark.parametrize(
    ("option", "match"),
    [({"incpopsize": 1}, "incpopsize must be a number > 1"),
     ({"max_restarts": -1}, "max_restarts must be an integer >= 0")],
)  # fmt: skip
def test_bad_options_are_refused(option, match):
    with pytest.raises(OptimizerError, match=match):
        IPOPCMAES(np.zeros(3), 0.5, **option)
