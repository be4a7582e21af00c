"""The one ask/evaluate/tell loop (optimizers.drive) and its callbacks."""

from __future__ import annotations

import numpy as np
import pytest

import optimizers
from optimizers import Callback, History, Step, StopAtCost, drive
from optimizers.errors import OptimizerError


def batch(xs):
    return [{"cost": float(np.sum(x**2)), "tag": i} for i, x in enumerate(xs)]


def build(seed: int = 0):
    return optimizers.make("pibb", mean=np.full(3, 2.0), sigma=0.5, popsize=5, seed=seed)


class Log(Callback):
    def __init__(self):
        self.steps: list[Step] = []

    def on_step(self, optimizer, step):
        self.steps.append(step)


def test_counts_and_initial_mean():
    log = Log()
    out = drive(build(), batch, 4, callbacks=[log], initial_mean=True)
    assert out.reason == "budget"
    assert [s.update for s in log.steps] == [0, 1, 2, 3, 4]
    # Update 0 is the mean alone; each update is 5 samples and the new mean.
    assert [s.evaluations for s in log.steps] == [1, 7, 13, 19, 25] and out.evaluations == 25
    assert log.steps[0].results is None and log.steps[0].mean_result["cost"] == 12.0
    assert [r["tag"] for r in log.steps[1].results] == [0, 1, 2, 3, 4]  # results kept whole


def test_history_rows_are_pure_and_continue_from_a_start():
    full = History()
    drive(build(), batch, 6, callbacks=[full])
    opt = build()
    head = History()
    first = drive(opt, batch, 2, callbacks=[head])
    tail = History()
    drive(
        optimizers.from_state_dict(opt.state_dict()), batch, 6, callbacks=[tail], start=first.last
    )
    assert head.rows + tail.rows == full.rows
    assert all(set(r) == set(optimizers.HISTORY_COLUMNS) for r in full.rows)
    costs = [r["cost_of_mean"] for r in full.rows]
    assert costs[-1] < costs[0]


def test_stop_rules():
    # The threshold stops after the update that meets it, and stops a resumed run at once.
    out = drive(build(), batch, 100, callbacks=[StopAtCost(1.0)])
    assert out.reason == "threshold" and out.last.mean_result["cost"] <= 1.0
    assert out.last.update < 100
    again = drive(build(), batch, 100, callbacks=[StopAtCost(1.0)], start=out.last)
    assert again.reason == "threshold" and again.evaluations == out.evaluations

    class AtTwo(Callback):
        def stop(self, optimizer, step):
            return "mine" if step.update == 2 else None

    assert drive(build(), batch, 10, callbacks=[AtTwo()]).last.update == 2
    opt = optimizers.make("cmaes", mean=np.ones(2), sigma=0.5, seed=0)
    assert drive(opt, batch, 5000, eval_mean=False).reason == "optimizer"


def test_bad_evaluators_and_budget():
    with pytest.raises(OptimizerError, match="2 results for 5 samples"):
        drive(build(), lambda xs: batch(xs)[:2], 1)
    with pytest.raises(OptimizerError, match="mapping with a 'cost'"):
        drive(build(), lambda xs: [1.0] * len(xs), 1)
    with pytest.raises(OptimizerError, match="non-negative integer, got -1"):
        drive(build(), batch, -1)


def test_minimize_is_the_driver():
    opt_a, opt_b = build(3), build(3)
    history = optimizers.minimize(lambda x: float(np.sum(x**2)), opt_a, updates=5)
    rows = History()
    drive(opt_b, batch, 5, callbacks=[rows])
    assert history["cost_of_mean"].tolist() == [r["cost_of_mean"] for r in rows.rows]
    np.testing.assert_array_equal(opt_a.mean, opt_b.mean)


class Counting:
    """A batch evaluator that counts the actions it is asked for."""

    def __init__(self):
        self.asked = 0

    def __call__(self, xs):
        self.asked += len(xs)
        return batch(xs)


def test_a_repeated_action_is_answered_from_the_cache_and_not_counted():
    # Random search's mean is the best sample so far: after the first update it repeats an
    # action the run evaluated, every update.
    log, evaluate = Log(), Counting()
    opt = optimizers.make("random", mean=np.full(3, 2.0), sigma=0.5, popsize=4, seed=0)
    out = drive(opt, evaluate, 3, callbacks=[log], initial_mean=True)
    assert out.evaluations == evaluate.asked  # only fresh actions were evaluated and counted
    first_cost: dict[int, float] = {}
    for step in log.steps:
        results = [*(step.results or ()), step.mean_result]
        for number, again, result in zip(
            step.evaluation_numbers(), step.repeated_flags(), results, strict=True
        ):
            if again:  # the number and the result of its first evaluation
                assert result["cost"] == first_cost[number]
            else:
                assert number not in first_cost
                first_cost[number] = result["cost"]
        if step.update:
            assert step.repeated_flags() == (False,) * 4 + (True,)  # the mean was told before
    assert sorted(first_cost) == list(range(1, out.evaluations + 1))
    assert out.evaluations == 1 + 3 * 4  # action 0, then 4 samples per update
    # Without the cache every action is evaluated and counted.
    opt = optimizers.make("random", mean=np.full(3, 2.0), sigma=0.5, popsize=4, seed=0)
    plain = Counting()
    again = drive(opt, plain, 3, initial_mean=True, cache=False)
    assert again.evaluations == plain.asked == 1 + 3 * 5


def test_repeats_inside_one_batch_are_evaluated_once():
    evaluate = Counting()

    opt = optimizers.make("pibb", mean=np.zeros(2), sigma=0.5, popsize=3, seed=0)
    original_ask = opt.ask
    opt.ask = lambda: np.repeat(original_ask()[:1], 3, axis=0)  # three copies of one sample
    log = Log()
    out = drive(opt, evaluate, 1, callbacks=[log])
    step = log.steps[0]
    # The copies are told as one evaluation; PI^BB's new mean, their weighted mean, is it too.
    assert step.repeated_flags() == (False, True, True, True)
    assert step.evaluation_numbers() == (1, 1, 1, 1)
    assert out.evaluations == evaluate.asked == 1
