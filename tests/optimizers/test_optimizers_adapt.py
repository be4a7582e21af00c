"""Tests of optimizers.adapt and the prefixed names: pycma, nevergrad and ask/tell objects behind
the package's protocol, their checkpoints, seeds and errors.

pycma and nevergrad are imported per test (``pytest.importorskip``), so without nevergrad its tests
skip and say why, and the others run.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable

import numpy as np
import pytest
from helpers import REPO_ROOT as REPO

import optimizers
from optimizers import (
    Adapter,
    AdaptError,
    AskTell,
    CheckpointError,
    InvalidTellError,
    MissingDependencyError,
    OptimizerError,
    UnknownOptimizerError,
    UnknownOptionError,
)

DIM = 10
X0 = np.full(DIM, 3.0)
NO_NEVERGRAD = "nevergrad is optional (pip install 'mtof-gym[ng]'); its adapter is not tested"

# nevergrad 1.0's meta-model converts a (1,) array to a float, which numpy >= 1.25 deprecates.
pytestmark = pytest.mark.filterwarnings(
    "ignore:Conversion of an array with ndim > 0 to a scalar:DeprecationWarning"
)


def sphere(x: np.ndarray) -> float:
    return float(x @ x)


def cma_module():
    return pytest.importorskip("cma", reason="pycma is not installed; its adapter is not tested")


def ng_module():
    return pytest.importorskip("nevergrad", reason=NO_NEVERGRAD)


def run(opt: AskTell, updates: int) -> list[np.ndarray]:
    """Plain ask/tell loop on the sphere; returns the asked populations."""
    asked = []
    for _ in range(updates):
        samples = opt.ask()
        asked.append(samples)
        opt.tell(samples, [sphere(x) for x in samples])
    return asked


class TinyES:
    """A minimal ask/tell optimiser with its own Generator and no mean: a list of vectors around
    the best point so far."""

    def __init__(self, x0: np.ndarray, sigma: float, popsize: int, seed: int) -> None:
        self.x, self.fx, self.sigma = np.array(x0, dtype=float), np.inf, sigma
        self.n, self.rng = popsize, np.random.default_rng(seed)

    def ask(self) -> list[np.ndarray]:
        return [self.x + self.sigma * self.rng.standard_normal(self.x.size) for _ in range(self.n)]

    def tell(self, samples: list[np.ndarray], costs: np.ndarray) -> None:
        i = int(np.argmin(costs))
        if costs[i] < self.fx:
            self.x, self.fx = np.array(samples[i]), float(costs[i])
        self.sigma *= 0.97


class GlobalRandomES:
    """An ask/tell optimiser drawing from numpy's global RNG, with a mean, a sigma and a stop."""

    def __init__(self, x0: np.ndarray, popsize: int = 6) -> None:
        self.mean, self.sigma, self.popsize = np.array(x0, dtype=float), 1.0, popsize

    def ask(self) -> np.ndarray:
        z = np.random.randn(self.popsize, self.mean.size)  # noqa: NPY002 (what is tested)
        return self.mean + self.sigma * z

    def tell(self, samples: np.ndarray, costs: np.ndarray) -> None:
        self.mean = samples[np.argsort(costs)[: self.popsize // 2]].mean(axis=0)
        self.sigma *= 0.9

    def stop(self) -> bool:
        return self.sigma < 1e-3


# --- the optimisers under test, each built afresh and the same way -----------------------------


def _pycma_adapted() -> AskTell:
    cma = cma_module()
    return optimizers.adapt(cma.CMAEvolutionStrategy(X0, 0.5, {"seed": 1, "verbose": -9}))


def _pycma_made() -> AskTell:
    cma_module()
    return optimizers.make("cma:CMAEvolutionStrategy", mean=X0, sigma=0.5, seed=0, popsize=8)


def _ngopt_made() -> AskTell:
    ng_module()
    return optimizers.make(
        "ng:NGOpt", mean=X0, sigma=0.5, seed=0, popsize=8, bounds=(-5.0, 5.0), budget=120
    )


def _ng_oneplusone_adapted() -> AskTell:
    ng = ng_module()
    param = ng.p.Array(init=X0).set_mutation(sigma=0.5)
    param.random_state = np.random.RandomState(3)
    opt = ng.optimizers.registry["OnePlusOne"](parametrization=param, budget=400, num_workers=4)
    return optimizers.adapt(opt)


def _global_random_es() -> AskTell:
    return optimizers.adapt(GlobalRandomES(X0), seed=5)


def _tiny_es() -> AskTell:
    return optimizers.adapt(TinyES(X0, 0.5, 6, seed=2), mean=X0)


FACTORIES: dict[str, Callable[[], AskTell]] = {
    "pycma-adapted": _pycma_adapted,
    "pycma-made": _pycma_made,
    "ng-NGOpt-made": _ngopt_made,
    "ng-OnePlusOne-adapted": _ng_oneplusone_adapted,
    "ask-tell-global-rng": _global_random_es,
    "ask-tell-own-rng": _tiny_es,
}


# --- the protocol --------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", FACTORIES)
def test_adapted_and_own_optimisers_satisfy_the_protocol(kind: str) -> None:
    opt = FACTORIES[kind]()
    assert isinstance(opt, AskTell) and isinstance(opt, Adapter)
    assert opt.dim == DIM and opt.n_updates == 0 and opt.best is None
    assert opt.mean.shape == opt.sigma.shape == (DIM,)
    for name in optimizers.names():
        assert isinstance(optimizers.make(name, mean=X0, sigma=1.0, seed=0), AskTell)
    assert not isinstance(TinyES(X0, 0.5, 6, seed=2), AskTell)  # no counters, best, ...
    assert optimizers.adapt(opt) is opt  # already the protocol


@pytest.mark.parametrize("kind", FACTORIES)
def test_ask_again_before_tell_and_counters(kind: str) -> None:
    opt = FACTORIES[kind]()
    first = opt.ask()
    np.testing.assert_array_equal(opt.ask(), first)
    assert first.shape == (opt.popsize, DIM)
    costs = [sphere(x) for x in first]
    opt.tell(first, costs)
    assert (opt.n_updates, opt.n_evaluations) == (1, len(first))
    assert opt.best is not None and opt.best.cost == pytest.approx(min(costs))
    assert np.all(np.isfinite(opt.sigma)) and np.all(opt.sigma >= 0)
    with pytest.raises(InvalidTellError, match="without a pending ask"):
        opt.tell(first, costs)


def test_tell_checks_shapes_and_costs() -> None:
    opt = _tiny_es()
    samples = opt.ask()
    with pytest.raises(InvalidTellError, match=r"samples has shape \(5, 10\), expected \(6, 10\)"):
        opt.tell(samples[:5], np.zeros(5))
    with pytest.raises(InvalidTellError, match=r"costs has shape \(5,\), expected \(6,\)"):
        opt.tell(samples, np.zeros(5))
    with pytest.raises(optimizers.NonFiniteCostError, match=r"costs\[2\] = nan"):
        opt.tell(samples, [0, 0, np.nan, 0, 0, 0])
    repaired = samples.copy()
    repaired[1] = 0.0
    assert opt.tell(repaired, np.arange(6.0)).rows == (1,)


@pytest.mark.parametrize("kind", ["pycma-made", "ng-NGOpt-made", "ask-tell-global-rng"])
def test_repaired_samples_reach_the_library(kind: str) -> None:
    opt = FACTORIES[kind]()
    repaired = 0
    for _ in range(3):
        clipped = np.clip(opt.ask(), 2.8, 3.2)  # a box of the caller's own
        summary = opt.tell(clipped, [sphere(x) for x in clipped])
        repaired += len(summary.rows)
    assert repaired > 0 and opt.n_updates == 3
    assert np.all((opt.best.x >= 2.8) & (opt.best.x <= 3.2))  # a told (repaired) sample


# --- improvement on a 10-D sphere -----------------------------------------------------------------


def test_pycma_adapted_improves_10d_sphere() -> None:
    cma = cma_module()
    es = cma.CMAEvolutionStrategy(X0, 0.5, {"seed": 1, "verbose": -9})
    history = optimizers.minimize(sphere, optimizers.adapt(es), updates=60)
    start, end = history["cost_of_mean"].iloc[0], history["cost_of_mean"].iloc[-1]
    assert end < 1e-3 * start
    assert history["update"].iloc[-1] == 60 and history["evaluations"].iloc[-1] == 60 * 11


@pytest.mark.parametrize(
    ("name", "budget", "popsize", "factor"),
    [("NGOpt", 160, 16, 1e-2), ("OnePlusOne", 480, 8, 1e-2), ("TBPSA", 480, 8, 0.1)],
)
def test_nevergrad_improves_10d_sphere(name: str, budget: int, popsize: int, factor: float) -> None:
    ng = ng_module()
    param = ng.p.Array(init=X0).set_mutation(sigma=0.5)
    param.random_state = np.random.RandomState(0)
    ng_opt = ng.optimizers.registry[name](parametrization=param, budget=budget, num_workers=popsize)
    opt = optimizers.adapt(ng_opt)
    history = optimizers.minimize(sphere, opt, updates=1000)
    start, end = sphere(X0), history["cost_of_mean"].iloc[-1]
    assert end < factor * start
    # The budget (in evaluations) stops the run once it no longer holds a whole population.
    assert opt.stop() and opt.n_evaluations == budget // popsize * popsize


def test_ask_tell_object_improves_and_supplies_what_it_lacks() -> None:
    opt = _tiny_es()
    np.testing.assert_array_equal(opt.mean, X0)  # the starting point until the first tell
    history = optimizers.minimize(sphere, opt, updates=40)
    assert history["cost_of_mean"].iloc[-1] < 0.1 * sphere(X0)
    np.testing.assert_array_equal(opt.mean, opt.best.x)  # no mean of its own: the best so far
    own = optimizers.adapt(GlobalRandomES(X0), seed=0)
    result = optimizers.drive(own, lambda xs: [{"cost": sphere(x)} for x in xs], 500)
    assert result.reason == "optimizer" and own.stop()  # its own stop()
    np.testing.assert_array_equal(own.mean, own.wrapped.mean)  # its own mean
    assert own.sigma == pytest.approx(np.full(DIM, own.wrapped.sigma))


# --- errors ---------------------------------------------------------------------------------------


class NoTell:
    def ask(self) -> np.ndarray:
        return np.zeros((2, 3))


def test_objects_without_ask_or_tell_are_refused() -> None:
    with pytest.raises(AdaptError, match=r"test_optimizers_adapt\.NoTell: it has no tell\(\)"):
        optimizers.adapt(NoTell())
    with pytest.raises(AdaptError, match=r"builtins\.int: it has no ask\(\) and no tell\(\)"):
        optimizers.adapt(42)
    assert issubclass(AdaptError, OptimizerError)


def test_adapt_errors_name_what_is_missing_or_does_not_apply() -> None:
    with pytest.raises(AdaptError, match=r"TinyES has no mean: pass optimizers.adapt\(obj, mean"):
        optimizers.adapt(TinyES(X0, 0.5, 6, seed=2))
    with pytest.raises(AdaptError, match=r"mean do not apply to .*AskTellAdapter \(it already"):
        optimizers.adapt(optimizers.adapt(GlobalRandomES(X0)), mean=X0)
    with pytest.raises(OptimizerError, match="seed must be None or an int"):
        optimizers.adapt(GlobalRandomES(X0), seed=-1)
    cma = cma_module()
    es = cma.CMAEvolutionStrategy(X0, 0.5, {"seed": 1, "verbose": -9})
    with pytest.raises(AdaptError, match=r"popsize do not apply.*pycma has its own"):
        optimizers.adapt(es, popsize=4)
    ng = ng_module()
    ng_opt = ng.optimizers.registry["OnePlusOne"](ng.p.Array(init=X0), budget=10, num_workers=2)
    with pytest.raises(AdaptError, match=r"popsize must be an integer in \[1, num_workers=2\]"):
        optimizers.adapt(ng_opt, popsize=4)
    scalar = ng.optimizers.registry["OnePlusOne"](ng.p.Scalar(), budget=10)
    with pytest.raises(AdaptError, match=r"parametrization.*Scalar.*needs an ng.p.Array"):
        optimizers.adapt(scalar)


def test_unknown_names_and_options() -> None:
    ng_module()
    with pytest.raises(UnknownOptimizerError, match=r"'NotAName'; no close match"):
        optimizers.make("ng:NotAName", mean=X0, sigma=0.5)
    with pytest.raises(UnknownOptimizerError, match=r"'NGOp'; close matches: ng:NGOpt, "):
        optimizers.make("ng:NGOp", mean=X0, sigma=0.5)
    with pytest.raises(UnknownOptimizerError, match=r"'oneplusone'; close matches: ng:OnePlusOne"):
        optimizers.check_name("ng:oneplusone")
    with pytest.raises(UnknownOptimizerError, match=r"valid: cma:CMAEvolutionStrategy"):
        optimizers.make("cma:CMA", mean=X0, sigma=0.5)
    with pytest.raises(UnknownOptimizerError, match=r"prefix 'pycma'.*valid prefixes: cma:, ng:"):
        optimizers.make("pycma:CMAEvolutionStrategy", mean=X0, sigma=0.5)
    with pytest.raises(UnknownOptionError, match=r"'decay'.*'ng:NGOpt'.*bounds, budget"):
        optimizers.make("ng:NGOpt", mean=X0, sigma=0.5, decay=0.9)
    with pytest.raises(UnknownOptionError, match=r"'tolfn'; close matches: tolfun"):
        optimizers.make("cma:CMAEvolutionStrategy", mean=X0, sigma=0.5, options={"tolfn": 1})
    with pytest.raises(UnknownOptionError, match=r"'popsize' is set by make"):
        optimizers.make("cma:CMAEvolutionStrategy", mean=X0, sigma=0.5, options={"popsize": 4})
    with pytest.raises(OptimizerError, match=r"budget must be None or an integer >= popsize=8"):
        optimizers.make("ng:DE", mean=X0, sigma=0.5, popsize=8, budget=5)
    with pytest.raises(OptimizerError, match=r"initial mean\[0\] = 3.0 lies outside bounds"):
        optimizers.make("ng:DE", mean=X0, sigma=0.5, bounds=(-1, 1))
    optimizers.check_name("pibb")
    optimizers.check_name("ng:NGOpt")
    assert optimizers.names() == ("cmaes", "cmaes-ipop", "pibb", "random")  # unchanged
    external = optimizers.names(external=True)
    assert {"cma:CMAEvolutionStrategy", "ng:NGOpt", "ng:TBPSA"} <= set(external)


def test_package_imports_without_nevergrad_and_says_what_to_install() -> None:
    code = (
        "import sys\n"
        "sys.modules['nevergrad'] = None  # import nevergrad now raises ImportError\n"
        "import numpy as np, optimizers\n"
        "heavy = ['mujoco', 'placo', 'gymnasium', 'mtof_gym', 'cma', 'nevergrad']\n"
        "print([m for m in sys.modules if m.split('.')[0] in heavy and sys.modules[m]])\n"
        "try:\n"
        "    optimizers.make('ng:NGOpt', mean=np.zeros(2), sigma=1.0)\n"
        "except optimizers.MissingDependencyError as exc:\n"
        "    print(exc)\n"
        "print(optimizers.names(external=True))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        cwd=REPO,
        env={"PYTHONPATH": str(REPO), "PATH": ""},
    )
    lines = out.stdout.splitlines()
    assert lines[0] == "[]"
    assert "nevergrad is not installed (it is optional): pip install 'mtof-gym[ng]'" in lines[1]
    assert lines[2] == "('cmaes', 'cmaes-ipop', 'pibb', 'random', 'cma:CMAEvolutionStrategy')"
    assert issubclass(MissingDependencyError, OptimizerError)


# --- checkpoints ----------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", FACTORIES)
def test_checkpoint_resume_continues_identically(kind: str) -> None:
    straight_opt = FACTORIES[kind]()
    straight = run(straight_opt, 6)
    opt = FACTORIES[kind]()
    first = run(opt, 3)
    state = json.loads(json.dumps(opt.state_dict(), allow_nan=False))  # strict JSON
    assert state["name"] == "adapted" and state["n_updates"] == 3 and "rng" in state
    np.random.seed(123)  # noqa: NPY002 (an unrelated use of the global RNG in between)
    np.random.rand(7)  # noqa: NPY002
    restored = optimizers.from_state_dict(state)
    assert isinstance(restored, AskTell) and restored.dim == DIM
    assert (restored.n_updates, restored.n_evaluations) == (opt.n_updates, opt.n_evaluations)
    np.testing.assert_array_equal(restored.mean, opt.mean)
    np.testing.assert_array_equal(restored.sigma, opt.sigma)
    assert restored.best.cost == opt.best.cost
    rest = run(restored, 3)
    for k, (a, b) in enumerate(zip(straight, first + rest, strict=True)):
        np.testing.assert_array_equal(a, b, err_msg=f"update {k + 1}")
    np.testing.assert_array_equal(restored.mean, straight_opt.mean)
    assert restored.best.cost == straight_opt.best.cost


@pytest.mark.parametrize("kind", ["pycma-made", "ng-NGOpt-made", "ask-tell-own-rng"])
def test_minimize_continues_a_restored_run(kind: str) -> None:
    full = optimizers.minimize(sphere, FACTORIES[kind](), updates=6)
    opt = FACTORIES[kind]()
    head = optimizers.minimize(sphere, opt, updates=3)
    tail = optimizers.minimize(sphere, optimizers.from_state_dict(opt.state_dict()), updates=3)
    assert head["update"].tolist() + tail["update"].tolist() == full["update"].tolist()
    assert tail["evaluations"].tolist() == full["evaluations"].tolist()[3:]
    np.testing.assert_array_equal(tail["cost_of_mean"], full["cost_of_mean"].iloc[3:])


def test_checkpoint_errors() -> None:
    opt = _tiny_es()
    samples = opt.ask()
    with pytest.raises(CheckpointError, match=r"between ask\(\) and tell\(\): .*tell it first"):
        opt.state_dict()
    opt.tell(samples, [sphere(x) for x in samples])
    state = opt.state_dict()
    with pytest.raises(CheckpointError, match="version 99 is not supported"):
        optimizers.from_state_dict({**state, "version": 99})
    with pytest.raises(CheckpointError, match="unknown kind 'other'"):
        optimizers.from_state_dict({**state, "kind": "other"})
    with pytest.raises(CheckpointError, match="its pickle does not load"):
        optimizers.from_state_dict({**state, "pickle": "bm90IGEgcGlja2xl"})


def test_unpicklable_object_runs_but_cannot_be_checkpointed() -> None:
    class Local(TinyES):  # a class defined in a function does not pickle
        pass

    opt = optimizers.adapt(Local(X0, 0.5, 6, seed=2), mean=X0)
    history = optimizers.minimize(sphere, opt, updates=5)  # no checkpoints: fine
    assert len(history) == 5
    with pytest.raises(CheckpointError, match=r"adapted Local: .*by pickling it, and pickle fail"):
        opt.state_dict()


def test_checkpoint_sizes_stay_moderate() -> None:
    ng_module()
    for kind, limit in (("pycma-made", 40_000), ("ng-NGOpt-made", 200_000)):
        opt = FACTORIES[kind]()
        run(opt, 3)
        assert len(json.dumps(opt.state_dict())) < limit, kind


# --- seeds and the global RNG ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "options"),
    [
        ("cma:CMAEvolutionStrategy", {"popsize": 6}),
        ("ng:NGOpt", {"popsize": 6, "budget": 60, "bounds": (-5.0, 5.0)}),
        ("ng:DE", {"popsize": 6, "budget": 60}),
        ("ng:TBPSA", {"popsize": 6, "budget": 60}),
    ],
)
def test_same_seed_same_numbers(name: str, options: dict) -> None:
    if name.startswith("ng:"):
        ng_module()

    def numbers(seed: int) -> list[np.ndarray]:
        opt = optimizers.make(name, mean=X0, sigma=0.5, seed=seed, **options)
        return [*run(opt, 4), opt.mean]

    np.random.seed(0)  # noqa: NPY002 (the global RNG must not matter:)
    a = numbers(7)
    np.random.seed(1)  # noqa: NPY002
    b = numbers(7)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], numbers(8)[0])


def test_runs_leave_the_global_rng_as_found() -> None:
    ng_module()
    built = [factory() for factory in FACTORIES.values()]  # pycma's {"seed": 1} seeds it here
    np.random.seed(42)  # noqa: NPY002
    before = np.random.get_state(legacy=False)  # noqa: NPY002
    for opt in built:
        run(opt, 2)
        optimizers.from_state_dict(opt.state_dict()).ask()
    optimizers.make("ng:TBPSA", mean=X0, sigma=0.5, seed=0).ask()
    optimizers.make("cma:CMAEvolutionStrategy", mean=X0, sigma=0.5, seed=0).ask()
    after = np.random.get_state(legacy=False)  # noqa: NPY002
    np.testing.assert_array_equal(after["state"]["key"], before["state"]["key"])
    assert after["state"]["pos"] == before["state"]["pos"]


def test_made_pycma_draws_what_pycma_draws_with_that_seed() -> None:
    cma = cma_module()
    made = optimizers.make("cma:CMAEvolutionStrategy", mean=X0, sigma=0.5, seed=3)
    own = optimizers.adapt(cma.CMAEvolutionStrategy(X0, 0.5, {"seed": 3, "verbose": -9}))
    for a, b in zip(run(made, 3), run(own, 3), strict=True):
        np.testing.assert_array_equal(a, b)
    # Seed 0 is a seed like any other here (pycma alone would read it as "use the clock").
    zero = [optimizers.make("cma:CMAEvolutionStrategy", mean=X0, sigma=0.5, seed=0).ask()]
    zero.append(optimizers.make("cma:CMAEvolutionStrategy", mean=X0, sigma=0.5, seed=0).ask())
    np.testing.assert_array_equal(*zero)


# --- what the env runs pass -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "options"),
    [("cma:CMAEvolutionStrategy", {}), ("ng:NGOpt", {"budget": 80}), ("ng:OnePlusOne", {})],
)
def test_env_run_arguments_keep_samples_and_mean_in_the_box(name: str, options: dict) -> None:
    if name.startswith("ng:"):
        ng_module()
    sigma = np.linspace(0.05, 0.2, DIM)  # one per parameter, as the env runs pass it
    opt = optimizers.make(
        name, mean=np.zeros(DIM), sigma=sigma, popsize=8, seed=0, bounds=(-1.0, 1.0), **options
    )
    shifted = lambda x: float(np.sum((x - 0.9) ** 2))  # noqa: E731 (optimum near the bound)
    for _ in range(5):
        samples = opt.ask()
        assert np.all(np.abs(samples) <= 1.0)
        opt.tell(samples, [shifted(x) for x in samples])
        assert np.all(np.abs(opt.mean) <= 1.0)
    # The first population is drawn around the mean at the given scale, not across the box.
    first = optimizers.make(
        name, mean=np.zeros(DIM), sigma=sigma, popsize=8, seed=0, bounds=(-1.0, 1.0), **options
    ).ask()
    assert np.abs(first).max() < 1.0


THREADED_NGOPT = """
import threading, time, warnings
import numpy as np, nevergrad as ng, optimizers
warnings.simplefilter("ignore")
# NGOpt on a bounded 10-D array with budget 400 runs scipy's COBYLA in a nevergrad thread that
# waits on a queue for the next cost.
opt = ng.optimizers.NGOpt(parametrization=ng.p.Array(shape=(10,)).set_bounds(-1, 1), budget=400)
adapted = optimizers.adapt(opt)
history = optimizers.minimize(lambda x: float(x @ x), adapted, updates=40)
print(type(opt.optim).__name__, len(history), [t.name for t in threading.enumerate()])
again = optimizers.minimize(lambda x: float(x @ x), adapted, updates=5)
print(len(again), [t.name for t in threading.enumerate()])
"""


def test_a_threaded_nevergrad_run_stopped_before_its_budget_leaves_nothing_running() -> None:
    """The run ends (40 updates of a 400 budget), the optimiser's thread with it, and the
    interpreter exits at once (it waited forever before); a second run goes on."""
    ng_module()
    proc = subprocess.run(
        [sys.executable, "-c", THREADED_NGOPT],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=REPO,
        env={"PYTHONPATH": str(REPO), "PATH": ""},
    )
    assert proc.returncode == 0, proc.stderr
    first, second = proc.stdout.splitlines()
    assert first == "_NonObjectMinimizeBase 40 ['MainThread']"  # the class of scipy's Cobyla
    assert second == "5 ['MainThread']"


def test_nevergrad_starts_at_the_given_scale_and_stays_in_the_box():
    # A bounded parametrisation would make NGOpt's CMA start at 0.15 sigma; the adapter keeps it
    # unbounded and clips the asked points into the box, across a checkpoint too.
    pytest.importorskip("nevergrad")
    opt = optimizers.make_nevergrad(
        "NGOpt", np.zeros(120), 0.05, popsize=8, seed=0, bounds=(-0.06, 1.0), budget=400
    )
    assert opt.algorithm.startswith("NGOpt > ")  # what NGOpt picks, named (1.0: _MetaModel > _CMA)
    xs = np.asarray(opt.ask())
    assert 0.9 < np.sqrt(np.mean(xs**2)) / 0.05 < 1.1
    assert xs.min() >= -0.06 and (xs == -0.06).any()  # clipped on the low side
    opt.tell(xs, np.sum(xs**2, axis=1))
    again = optimizers.from_state_dict(json.loads(json.dumps(opt.state_dict())))
    assert np.asarray(again.ask()).min() >= -0.06
