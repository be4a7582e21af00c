"""The MTOF loop: tiny runs, results/checkpoint files, resume, backends, worker death, errors.

Every run here uses a two-task scenario of 1 s reaches with a 0.1 s settle and a 0.2 s hold
(about 0.25 s of CPU per episode), so the whole file takes well under a minute of episodes.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from helpers import KillWorkerOnce

import optimizers
from mtof_gym.errors import BackendUnavailable, OptimizationError, WorkerError
from mtof_gym.run.backends import make_evaluator
from mtof_gym.run.compatibility import compatibility_threshold, interference_table
from mtof_gym.run.evaluators import EnvSpec, SerialEvaluator
from mtof_gym.run.optimize import run_optimization as _run_optimization
from mtof_gym.run.process_backend import ProcessEvaluator
from mtof_gym.run.readers import load_checkpoint, load_params, read_results
from mtof_gym.run.rundir import CHECKPOINT, PARAMS, RESULTS
from mtof_gym.run.settings import DEFAULT_SIGMA, default_out, sigma_vector


def run_optimization(*args, **kwargs):
    """The loop without its default stop at success: these tests are about the loop's
    mechanics (with PI^BB, the paper's optimiser), and the tiny scenario's action 0 already
    succeeds."""
    kwargs.setdefault("optimizer", "pibb")
    kwargs.setdefault("stop_on_success", False)
    return _run_optimization(*args, **kwargs)


ID = "MTOF-Scenario-v1"


@pytest.fixture(scope="session")
def tiny_kwargs(tiny_scenario_file) -> dict:
    return {"scenario": tiny_scenario_file, "settle": 0.1}


@pytest.fixture(scope="session")
def serial_run(tiny_kwargs, tmp_path_factory):
    """popsize 3, 2 updates, serial: the reference run several tests compare with."""
    out = tmp_path_factory.mktemp("runs") / "serial"
    result = run_optimization(
        ID,
        env_kwargs=tiny_kwargs,
        popsize=3,
        updates=2,
        backend="serial",
        out=out,
        progress=False,
    )
    return result


def _deterministic(df: pd.DataFrame) -> pd.DataFrame:
    return df.drop(columns=["wall_time"])


def test_tiny_run_records_costs_and_files(serial_run):
    result = serial_run
    assert result.updates == 2 and result.stop_reason == "budget"
    assert result.evaluations == 1 + 2 * (3 + 1)  # initial mean, then popsize + mean per update
    assert np.isfinite(result.cost_of_mean) and np.isfinite(result.initial_cost)
    assert result.best is not None and result.best.cost <= result.history["cost_best_sample"].min()
    assert list(result.history["update"]) == [0, 1, 2]

    df = read_results(result.out)  # the one reader of results.csv
    assert df.equals(read_results(result.results_path))
    assert len(df) == result.evaluations
    assert df["is_mean"].dtype == bool and df["success"].dtype == bool
    assert list(df["evaluation"]) == list(range(1, len(df) + 1))
    assert list(df["update"]) == [0] + [1] * 4 + [2] * 4
    assert list(df["sample"]) == [-1, 0, 1, 2, -1, 0, 1, 2, -1]
    assert df["is_mean"].tolist() == [True] + ([False] * 3 + [True]) * 2
    for task in ("left_hand", "right_hand"):
        assert df[f"goals_reached.{task}"].dtype == bool
        assert (df[f"final_errors.{task}"] >= 0).all()
    assert set(df["scenario"]) == {"MTOF-Short-v0"} and set(df["optimizer"]) == {"pibb"}
    settings = json.loads(df["settings"].iloc[0])
    assert settings["popsize"] == 3 and settings["env_kwargs"]["settle"] == 0.1
    # The mean rows are the cost of the mean the history reports.
    means = df[df["is_mean"]]
    np.testing.assert_array_equal(means["cost"], result.history["cost_of_mean"])
    assert result.initial_cost == means["cost"].iloc[0]

    ckpt = load_checkpoint(result.out)
    assert ckpt["update"] == 2 and ckpt["evaluations"] == result.evaluations
    assert ckpt["results_bytes"] == result.results_path.stat().st_size
    assert ckpt["optimizer"]["name"] == "pibb" and ckpt["rng"] == ckpt["optimizer"]["rng"]
    assert np.array_equal(ckpt["mean"], result.mean)
    # params.json: the result, the best evaluated action (a success first, then the lower
    # cost); mean.json: the final mean. The run directory loads the result.
    action, meta = load_params(result.out / PARAMS)
    assert np.array_equal(action, result.action) and meta["env_id"] == ID
    rows = df.assign(key=~df["success"].astype(bool))
    first = rows.sort_values(["key", "cost"], kind="stable").iloc[0]
    assert result.result["evaluation"] == first["evaluation"] and result.success
    assert result.result["cost"] == first["cost"]
    assert np.array_equal(load_params(result.out)[0], result.action)
    assert np.array_equal(load_params(result.out, "mean")[0], result.mean)
    assert np.array_equal(load_params(result.out / "mean.json", "mean")[0], result.mean)
    with pytest.raises(OptimizationError, match="holds the run's result, not its mean"):
        load_params(result.out / PARAMS, "mean")
    # The best sample told, from the checkpoint: the row of results.csv with the least cost.
    best, meta = load_params(result.out, "best")
    assert np.array_equal(best, result.best.x) and meta["best_cost"] == result.best.cost
    assert meta["best_cost"] == df.loc[~df["is_mean"], "cost"].min()
    with pytest.raises(OptimizationError, match=r"only a run's checkpoint\.json holds its best"):
        load_params(result.out / PARAMS, "best")
    with pytest.raises(OptimizationError, match="solution='last': expected one of 'result'"):
        load_params(result.out, "last")
    assert not list(result.out.glob(".*.tmp"))  # atomic writes leave no temp file


def test_initial_sigma_per_group(tiny_kwargs):
    labels = np.array(["a", "b", "c", "sigma2", "a"])
    np.testing.assert_array_equal(sigma_vector(labels), [0.1, 0.1, 0.05, 0.05, 0.1])
    assert DEFAULT_SIGMA == {"a": 0.1, "b": 0.1, "c": 0.05, "sigma2": 0.05}
    np.testing.assert_array_equal(sigma_vector(labels, {"c": 0.2}), [0.1, 0.1, 0.2, 0.05, 0.1])
    np.testing.assert_array_equal(sigma_vector(labels, 0.3), np.full(5, 0.3))
    with pytest.raises(OptimizationError, match="valid groups: a, b, c, sigma2"):
        sigma_vector(labels, {"d": 0.1})
    with pytest.raises(OptimizationError, match="> 0"):
        sigma_vector(labels, 0.0)


def test_resume_is_bit_identical_and_drops_half_finished_update(serial_run, tiny_kwargs, tmp_path):
    out = tmp_path / "run"
    kw = dict(env_kwargs=tiny_kwargs, popsize=3, backend="serial", out=out, progress=False)
    first = run_optimization(ID, updates=1, **kw)
    assert first.updates == 1
    # An interrupted second update: some of its rows were written, its checkpoint was not.
    with open(out / RESULTS, "a") as fh:
        fh.write("MTOF-Short-v0,pibb,0,{},,2,6,0,False,0.5,0.1\n")
    with pytest.raises(OptimizationError, match="resume"):
        run_optimization(ID, updates=2, **kw)
    resumed = run_optimization(ID, updates=2, resume=True, **kw)

    assert np.array_equal(resumed.mean, serial_run.mean)  # bit for bit
    assert resumed.cost_of_mean == serial_run.cost_of_mean
    assert resumed.evaluations == serial_run.evaluations
    a = _deterministic(pd.read_csv(out / RESULTS))
    b = _deterministic(pd.read_csv(serial_run.results_path))
    pd.testing.assert_frame_equal(a, b)
    # Resuming a finished run does nothing more.
    again = run_optimization(ID, updates=2, resume=True, **kw)
    assert again.updates == 2 and len(pd.read_csv(out / RESULTS)) == len(b)


def test_cmaes_resume_is_bit_identical(tiny_kwargs, tmp_path):
    kw = dict(
        env_kwargs=tiny_kwargs, optimizer="cmaes", popsize=2, backend="serial", progress=False
    )
    whole = run_optimization(ID, updates=2, out=tmp_path / "whole", **kw)
    run_optimization(ID, updates=1, out=tmp_path / "split", **kw)
    split = run_optimization(ID, updates=2, out=tmp_path / "split", resume=True, **kw)
    assert np.array_equal(split.mean, whole.mean) and split.evaluations == whole.evaluations


def test_default_out_is_under_runs():
    assert default_out("MTOF-Configuration-v1", "pibb", 3).relative_to(Path.cwd()) == Path(
        "runs/MTOF-Configuration-v1-pibb-s3"
    )


def test_resume_refuses_other_settings(serial_run, tiny_kwargs):
    with pytest.raises(OptimizationError, match="popsize=4 differs"):
        run_optimization(
            ID,
            env_kwargs=tiny_kwargs,
            popsize=4,
            updates=3,
            backend="serial",
            out=serial_run.out,
            resume=True,
            progress=False,
        )


def test_run_records_keep_the_scenario_content_and_versions(serial_run, tiny_scenario_file):
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    content = tomllib.loads(Path(tiny_scenario_file).read_text())
    for name in (CHECKPOINT, PARAMS):
        data = json.loads((serial_run.out / name).read_text())
        assert data["scenario_content"] == content, name  # the file's content, not its path
        versions = data["versions"]
        for key in ("mtof-gym", "mujoco", "placo", "numpy", "cma", "python", "cpu", "machine"):
            assert isinstance(versions[key], str) and versions[key], (name, key)
        assert versions["mujoco"].startswith("4.0.")
        assert versions.get("nevergrad") == _installed("nevergrad")
    assert load_checkpoint(serial_run.out)["version"] == 3
    assert json.loads((serial_run.out / CHECKPOINT).read_text())["earlier_versions"] == []


def _installed(name: str) -> str | None:
    import importlib.metadata

    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def test_a_run_whose_scenario_file_changed_is_refused(tiny_scenario_file, tmp_path, capsys):
    scenario = tmp_path / "tiny.toml"
    original = Path(tiny_scenario_file).read_text()
    scenario.write_text(original)
    out = tmp_path / "run"
    kw = dict(
        env_kwargs={"scenario": str(scenario), "settle": 0.1}, popsize=2, backend="serial",
        out=out, progress=False,
    )  # fmt: skip
    run_optimization(ID, updates=1, **kw)
    scenario.write_text(original.replace("[0.26, 0.2, 0.7]", "[0.28, 0.2, 0.7]"))
    change = r"tasks\[0\]\.goal: \[0\.26, 0\.2, 0\.7\] -> \[0\.28, 0\.2, 0\.7\]"
    with pytest.raises(OptimizationError, match=rf"^cannot resume {out}: its scenario .*{change}"):
        run_optimization(ID, updates=2, resume=True, **kw)
    with pytest.raises(OptimizationError, match=change):
        load_params(out)
    for params in (out, out / PARAMS, out / CHECKPOINT):
        from mtof_gym.cli import main

        assert main(["evaluate", ID, "--params", str(params)]) == 1
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "0.26, 0.2, 0.7] -> [0.28, 0.2, 0.7]" in err
    action, _ = load_params(out, check_scenario=False)  # read anyway, knowingly
    assert action.shape == (120,)
    # Put back, the run resumes; another key changed is named as well.
    scenario.write_text(original.replace("hold = 0.2", "hold = 0.2\nrecommended_sigma = 0.1"))
    with pytest.raises(OptimizationError, match=r"recommended_sigma added \(0\.1\)"):
        run_optimization(ID, updates=2, resume=True, **kw)
    scenario.write_text(original)
    assert run_optimization(ID, updates=2, resume=True, **kw).updates == 2


def test_version_2_checkpoints_are_read_and_resumed_with_a_warning(tiny_kwargs, tmp_path):
    from mtof_gym.errors import UncheckedScenarioWarning

    out = tmp_path / "run"
    kw = dict(env_kwargs=tiny_kwargs, popsize=2, backend="serial", out=out, progress=False)
    run_optimization(ID, updates=1, **kw)
    data = json.loads((out / CHECKPOINT).read_text())
    for key in ("scenario_content", "versions", "earlier_versions"):
        del data[key]
    (out / CHECKPOINT).write_text(json.dumps({**data, "version": 2}))
    assert load_checkpoint(out)["update"] == 1  # readers of old runs still read them
    assert load_params(out / CHECKPOINT)[0].shape == (120,)
    # The benchmarks resume their committed runs of format 2: they go on, unchecked, warned.
    with pytest.warns(UncheckedScenarioWarning, match=r"checkpoint is version 2, .*without check"):
        assert run_optimization(ID, updates=2, resume=True, **kw).updates == 2
    upgraded = load_checkpoint(out)
    assert upgraded["version"] == 3 and upgraded["scenario_content"]["id"] == "MTOF-Short-v0"
    assert upgraded["earlier_versions"] == [{"format": 2}]  # what ran update 1 is unknown
    (out / CHECKPOINT).write_text(json.dumps({**data, "version": 1}))
    with pytest.raises(OptimizationError, match="checkpoint version 1, expected 2 or 3"):
        load_checkpoint(out)


def test_process_backend_gives_the_serial_costs(tiny_kwargs):
    spec = EnvSpec(ID, tiny_kwargs)
    actions = np.random.default_rng(1).uniform(-0.1, 0.1, (4, 120))
    actions[0] = 0.0
    with SerialEvaluator(spec) as serial:
        expected = serial.map(actions)
    with ProcessEvaluator(spec, 2) as pool:
        assert len(set(pool.pids)) == 2 and os.getpid() not in pool.pids
        got = pool.map(actions)
        # A worker killed while idle is replaced at the next batch.
        os.kill(pool.pids[0], signal.SIGKILL)
        _wait_until_dead(pool.pids[0])
        again = pool.map(actions[:2])
        assert pool.restarts == 1
    for e, g in zip(expected + expected[:2], got + again, strict=True):
        assert {**e, "wall_time": 0} == {**g, "wall_time": 0}


def _wait_until_dead(pid: int, timeout: float = 30.0) -> None:
    """Until ``pid`` has exited (a zombie not yet reaped counts: it runs no more)."""
    import psutil

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if psutil.Process(pid).status() == psutil.STATUS_ZOMBIE:
                return
        except psutil.NoSuchProcess:
            return
        time.sleep(0.01)
    raise AssertionError(f"process {pid} still runs {timeout} s after SIGKILL")


def _assert_nothing_of_the_pool_is_left(workers: list[int]) -> None:
    """No executor manager thread in this process, and none of ``workers`` alive."""
    import threading
    from concurrent.futures.process import _ExecutorManagerThread

    assert [t for t in threading.enumerate() if isinstance(t, _ExecutorManagerThread)] == []
    for pid in workers:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def test_an_interrupt_mid_batch_ends_the_workers_and_the_pools_thread(
    tiny_kwargs, sigint_raises, monkeypatch
):
    # Ctrl-C while the workers are busy: nothing of the pool may outlive the block. A manager
    # thread still closing its wake-up pipe at exit races the interpreter's own clean-up of it
    # (concurrent.futures' _python_exit: "OSError: [Errno 9] Bad file descriptor" on stderr).
    import threading

    from mtof_gym.run import process_backend

    # A real SIGINT to the main thread (it interrupts a blocked wait), sent on an event: the
    # first episode of a batch of 40 has completed, so the rest are in flight.
    first_done = threading.Event()
    real_as_completed = process_backend.as_completed

    def watched(futures, *args, **kwargs):
        for future in futures:
            future.add_done_callback(lambda _: first_done.set())
        return real_as_completed(futures, *args, **kwargs)

    monkeypatch.setattr(process_backend, "as_completed", watched)
    main = threading.main_thread().ident

    def interrupt():
        assert first_done.wait(timeout=120), "no episode of the batch completed"
        signal.pthread_kill(main, signal.SIGINT)

    thread = threading.Thread(target=interrupt, daemon=True)
    with pytest.raises(KeyboardInterrupt):
        with ProcessEvaluator(EnvSpec(ID, tiny_kwargs), 2) as pool:
            workers = pool.pids
            thread.start()
            pool.map(np.zeros((40, 120)))
    thread.join()
    _assert_nothing_of_the_pool_is_left(workers)


def test_an_interrupt_that_leaves_the_futures_locks_held_ends_the_pool(tiny_kwargs, monkeypatch):
    # Ctrl-C landing inside as_completed's loop that takes every future's lock: this thread
    # keeps them, and the manager thread, which must take one to complete or cancel its future,
    # would wait forever (and the interpreter's exit with it: "mtof optimize" hung after Ctrl-C).
    import concurrent.futures._base as futures_base

    def interrupted_enter(self):
        for future in self.futures:
            future._condition.acquire()
        raise KeyboardInterrupt

    monkeypatch.setattr(futures_base._AcquireFutures, "__enter__", interrupted_enter)
    with pytest.raises(KeyboardInterrupt):
        with ProcessEvaluator(EnvSpec(ID, tiny_kwargs), 2) as pool:
            workers = pool.pids
            pool.map(np.zeros((4, 120)))
    _assert_nothing_of_the_pool_is_left(workers)


def test_a_batch_that_loses_more_workers_than_allowed_gives_up(tiny_kwargs, tmp_path):
    episode = KillWorkerOnce(tmp_path / "killed")
    with ProcessEvaluator(EnvSpec(ID, tiny_kwargs), 1, episode=episode, max_restarts=0) as pool:
        with pytest.raises(WorkerError, match=r"worker processes died 1 times .* batch of 2 "
                           r"\(2 evaluations left\); giving up"):  # fmt: skip
            pool.map(np.full((2, 120), 0.01))
        assert pool.restarts == 0


def test_worker_killed_mid_update_is_replaced(serial_run, tiny_kwargs, tmp_path):
    # The first sample evaluated kills its worker (SIGKILL) in the middle of update 1.
    result = run_optimization(
        ID,
        env_kwargs=tiny_kwargs,
        popsize=3,
        updates=2,
        backend="process",
        workers=2,
        out=tmp_path / "run",
        progress=False,
        episode=KillWorkerOnce(tmp_path / "killed"),
    )
    assert (tmp_path / "killed").exists() and result.worker_restarts == 1
    assert np.array_equal(result.mean, serial_run.mean)
    a = _deterministic(pd.read_csv(result.results_path))
    b = _deterministic(pd.read_csv(serial_run.results_path))
    pd.testing.assert_frame_equal(a, b)  # nothing lost, nothing counted twice


def test_thresholds(tiny_kwargs, tmp_path):
    spec = EnvSpec(ID, tiny_kwargs)
    env = spec.make()
    scenario = env.unwrapped.base_scenario
    with SerialEvaluator(spec, env=env) as ev:
        threshold, alone = compatibility_threshold(ev, scenario, margin=0.1)
        table = interference_table(ev, scenario)
    assert set(alone) == {"left_hand", "right_hand"}
    assert threshold == pytest.approx(1.1 * sum(alone.values()))
    assert list(table["tasks"]) == ["left_hand", "right_hand", "left_hand + right_hand"]
    np.testing.assert_allclose(table["cost"][:2], [alone["left_hand"], alone["right_hand"]])
    assert table["sum_alone"].iloc[2] == pytest.approx(sum(alone.values()))
    assert np.isnan(table["final_errors.right_hand"].iloc[0])

    # A threshold above the initial cost stops before the first update.
    result = run_optimization(
        ID,
        env_kwargs=tiny_kwargs,
        popsize=2,
        updates=3,
        backend="serial",
        out=tmp_path / "a",
        threshold=1.0,
        progress=False,
    )
    assert result.stop_reason == "threshold" and result.updates == 0
    assert result.evaluations == 1
    assert load_checkpoint(result.out)["threshold"]["value"] == 1.0
    assert (pd.read_csv(result.results_path)["threshold"] == 1.0).all()


def test_a_run_stops_at_its_first_success_and_returns_it(tiny_kwargs, tmp_path):
    """The default: the tiny scenario's action 0 meets its rule, so the run stops at update 0
    and its result is that verified action."""
    result = _run_optimization(
        ID, env_kwargs=tiny_kwargs, popsize=2, updates=3, backend="serial",
        out=tmp_path / "a", progress=False,
    )  # fmt: skip
    assert result.stop_reason == "success" and result.updates == 0 and result.evaluations == 1
    assert result.success and result.result["evaluation"] == 1 and result.result["is_mean"]
    assert np.array_equal(result.action, np.zeros_like(result.mean))
    params = json.loads((result.out / PARAMS).read_text())
    assert params["solution"] == "result" and params["success"] is True
    assert params["record"]["success"] and params["evaluation"] == 1


def test_target_and_rollout_budget(tiny_kwargs, tmp_path):
    kw = dict(env_kwargs=tiny_kwargs, popsize=2, backend="serial", progress=False)
    # A target above action 0's cost: met by the first evaluation.
    hit = run_optimization(ID, updates=3, target=1.0, out=tmp_path / "t", **kw)
    assert hit.stop_reason == "target" and hit.evaluations == 1 and hit.target == 1.0
    # A rollout budget: 1 + 3 per update, never exceeded; 8 rollouts allow 2 updates (7).
    run = run_optimization(ID, updates=100, budget=8, out=tmp_path / "b", **kw)
    assert run.stop_reason == "budget" and run.updates == 2 and run.evaluations == 7
    # Resumed with a larger budget, it goes on where it stopped, as one uninterrupted run.
    more = run_optimization(ID, updates=100, budget=14, out=tmp_path / "b", resume=True, **kw)
    assert more.stop_reason == "budget" and more.updates == 4 and more.evaluations == 13
    whole = run_optimization(ID, updates=100, budget=14, out=tmp_path / "w", **kw)
    assert np.array_equal(whole.mean, more.mean) and whole.result == more.result
    a, b = (pd.read_csv(r.results_path) for r in (whole, more))
    np.testing.assert_array_equal(a["cost"], b["cost"])
    with pytest.raises(OptimizationError, match="budget must be None or an integer >= 1"):
        run_optimization(ID, budget=0, out=tmp_path / "x", **kw)
    with pytest.raises(OptimizationError, match="target must be None, 'auto' or a number"):
        run_optimization(ID, target="soon", out=tmp_path / "y", **kw)


def test_a_repeated_action_costs_no_rollout_and_is_marked_in_the_results(tiny_kwargs, tmp_path):
    # Random search's mean is its best sample so far: a point the run evaluated already. It is
    # answered from the run's cache: no episode, no rollout counted, the first number and record.
    run = run_optimization(
        ID, optimizer="random", updates=3, popsize=2, env_kwargs=tiny_kwargs, backend="serial",
        progress=False, out=tmp_path / "r", stop_on_success=False,
    )  # fmt: skip
    df = read_results(run.out)
    assert run.evaluations == 1 + 3 * 2 == df["evaluation"].max()
    again = df[df["repeated"]]
    assert len(again) == 3 and again["is_mean"].all()  # each update's mean
    fresh = df[~df["repeated"]].set_index("evaluation")
    assert sorted(fresh.index) == list(range(1, run.evaluations + 1))
    for _, row in again.iterrows():
        assert row["cost"] == fresh.loc[row["evaluation"], "cost"]


def test_callback_stops_and_run_resumes(tiny_kwargs, tmp_path):
    seen = []
    result = run_optimization(
        ID,
        env_kwargs=tiny_kwargs,
        popsize=2,
        updates=5,
        backend="serial",
        out=tmp_path / "r",
        progress=False,
        callback=lambda row: seen.append(row["update"]) or True,
    )
    assert result.stop_reason == "callback" and result.updates == 0 and seen == [0]


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        (
            {"optimizer": "nelder"},
            OptimizationError,
            "valid names: cmaes, cmaes-ipop, pibb, random",
        ),
        ({"backend": "mpi"}, OptimizationError, "valid backends: serial, process, ray"),
        ({"threshold": "sometimes"}, OptimizationError, "'auto' or a number"),
        ({"popsize": 0}, OptimizationError, "popsize must be an integer >= 1"),
        ({"env_kwargs": {"gravity": 1}}, OptimizationError, "valid options: scenario, render"),
        ({"optimizer_options": {"sigma": 1}}, OptimizationError, "set by the loop"),
        ({"optimizer_options": {"temperature": 1}}, optimizers.UnknownOptionError, "valid opt"),
        ({"backend": "serial", "workers": 2}, OptimizationError, "workers=1"),
    ],
)
def test_bad_settings_raise_naming_the_choices(tiny_kwargs, tmp_path, kwargs, error, match):
    args = {
        "env_kwargs": tiny_kwargs,
        "updates": 0,
        "backend": "serial",
        "out": tmp_path,
        "progress": False,
        **kwargs,
    }
    with pytest.raises(error, match=match):
        run_optimization(ID, **args)


def test_bad_env_id(tmp_path):
    with pytest.raises(OptimizationError, match="valid ids: MTOF-Configuration-v3"):
        run_optimization("MTOF-Nope-v0", out=tmp_path, progress=False)


def test_ray_missing_is_one_clear_error(monkeypatch, tiny_kwargs):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(BackendUnavailable, match=r"pip install mtof-gym\[ray\]"):
        make_evaluator("ray", EnvSpec(ID, tiny_kwargs))


def test_load_params_errors(tmp_path):
    with pytest.raises(OptimizationError, match="no such file"):
        load_params(tmp_path / "nothing.json")
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(OptimizationError, match="not valid JSON"):
        load_params(tmp_path / "bad.json")
    (tmp_path / "other.json").write_text('{"x": 1}')
    with pytest.raises(OptimizationError, match="'action' list"):
        load_params(tmp_path / "other.json")
    (tmp_path / CHECKPOINT).write_text('{"format": "else"}')
    with pytest.raises(OptimizationError, match="not an mtof-gym run checkpoint"):
        load_checkpoint(tmp_path)


@pytest.mark.slow
def test_ray_backend_matches_serial_and_survives_actor_death(serial_run, tiny_kwargs, tmp_path):
    pytest.importorskip("ray", reason="optional extra mtof-gym[ray] not installed")
    result = run_optimization(
        ID,
        env_kwargs=tiny_kwargs,
        popsize=3,
        updates=2,
        backend="ray",
        workers=2,
        out=tmp_path / "run",
        progress=False,
        episode=KillWorkerOnce(tmp_path / "killed"),
    )
    assert result.worker_restarts == 1
    assert np.array_equal(result.mean, serial_run.mean)
    a = _deterministic(pd.read_csv(result.results_path))
    b = _deterministic(pd.read_csv(serial_run.results_path))
    pd.testing.assert_frame_equal(a, b)


def test_default_sigma_is_the_env_recommended_sigma(serial_run, tiny_kwargs):
    """Without ``sigma`` the loop starts at the scenario's ``recommended_sigma`` everywhere."""
    import gymnasium as gym

    env = gym.make(ID, **tiny_kwargs)
    recommended = env.unwrapped.recommended_sigma
    assert isinstance(recommended, float) and recommended > 0
    first = serial_run.history.iloc[0]
    assert first["sigma_min"] == pytest.approx(recommended)
    assert first["sigma_max"] == pytest.approx(recommended)


# --- one process per run directory -----------------------------------------------------------


def _snapshot(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir()) if p.name != ".lock"}


def test_second_run_on_a_held_directory_is_refused_and_changes_nothing(serial_run, tiny_kwargs):
    import shutil

    from mtof_gym.errors import RunDirectoryBusy
    from mtof_gym.run.rundir import RunDirectory

    out = serial_run.out.parent / "held"
    shutil.copytree(serial_run.out, out)
    before = _snapshot(out)
    holder = RunDirectory(out, {}, "x")
    holder.acquire()  # another run in progress
    try:
        with pytest.raises(RunDirectoryBusy, match=rf"{out} is in use by pid {os.getpid()}"):
            run_optimization(
                ID, env_kwargs=tiny_kwargs, popsize=3, updates=3, backend="serial", out=out,
                resume=True, progress=False,
            )  # fmt: skip
    finally:
        holder.release()
    assert _snapshot(out) == before
    # Free again: the resume runs (one more update).
    result = run_optimization(
        ID, env_kwargs=tiny_kwargs, popsize=3, updates=3, backend="serial", out=out,
        resume=True, progress=False,
    )  # fmt: skip
    assert result.updates == 3


def test_lock_of_a_killed_process_does_not_block(tmp_path):
    import subprocess

    from mtof_gym.run.rundir import RunDirectory

    code = (
        "import os, signal, sys; from pathlib import Path; from mtof_gym.run.rundir import "
        "RunDirectory; r = RunDirectory(Path(sys.argv[1]), {}, 'x'); r.acquire(); "
        "print('held', flush=True); os.kill(os.getpid(), signal.SIGKILL)"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "run")], capture_output=True, text=True
    )
    assert proc.returncode == -signal.SIGKILL and proc.stdout.strip() == "held"
    run = RunDirectory(tmp_path / "run", {}, "x")
    run.acquire()  # the kernel dropped the dead process's lock
    run.release()


def test_cli_second_optimize_on_a_held_directory_exits_1(serial_run, tiny_kwargs, capsys):
    import shutil

    from mtof_gym.cli import main
    from mtof_gym.run.rundir import RunDirectory

    out = serial_run.out.parent / "held-cli"
    shutil.copytree(serial_run.out, out)
    before = _snapshot(out)
    holder = RunDirectory(out, {}, "x")
    holder.acquire()
    try:
        argv = ["optimize", ID, "--scenario", str(tiny_kwargs["scenario"]), "--env", "settle=0.1"]
        code = main([*argv, "--out", str(out), "--resume", "--popsize", "3", "--quiet"])
    finally:
        holder.release()
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1 and "is in use by pid" in err[0]  # a runtime failure
    assert _snapshot(out) == before


# --- pair verdicts ---------------------------------------------------------------------------


def test_pair_verdicts_never_judge_a_task_that_fails_alone():
    from mtof_gym.run.compatibility import pair_verdicts

    def row(tasks, cost, sum_alone, reached, errors, end=None):
        r = {"tasks": tasks, "cost": cost, "sum_alone": sum_alone, "termination_reason": end}
        r.update({f"goals_reached.{k}": v for k, v in reached.items()})
        r.update({f"final_errors.{k}": v for k, v in errors.items()})
        return r

    nan = float("nan")
    table = pd.DataFrame(
        [
            row("a", 0.05, 0.05, {"a": True, "b": nan}, {"a": 0.01, "b": nan}),
            row("b", 0.77, 0.77, {"a": nan, "b": False}, {"a": nan, "b": 0.152}),
            row("a + b", 0.15, 0.82, {"a": False, "b": False}, {"a": 0.065, "b": 0.095}),
        ]
    )
    (verdict,) = pair_verdicts(table)
    assert verdict["verdict"] == "not judged" and verdict["ratio"] is None
    assert verdict["failing_alone"] == [{"task": "b", "error": 0.152, "reason": "goal not reached"}]
    table.loc[1, ["cost", "sum_alone", "goals_reached.b", "final_errors.b"]] = [
        0.04,
        0.04,
        True,
        0.01,
    ]
    table.loc[2, "sum_alone"] = 0.12
    (verdict,) = pair_verdicts(table)
    assert verdict["verdict"] == "compatible" and verdict["ratio"] == pytest.approx(0.15 / 0.12)
    table.loc[2, "cost"] = 0.5
    assert pair_verdicts(table)[0]["verdict"] == "interfere"
    table.loc[0, "termination_reason"] = "fall"
    (verdict,) = pair_verdicts(table)
    assert verdict["verdict"] == "not judged" and verdict["failing_alone"][0]["reason"] == "fall"


def test_auto_threshold_with_a_mixed_cost(tiny_kwargs):
    kwargs = {**tiny_kwargs, "cost": {"eq10": 1.0, "energy": 0.1}}
    spec = EnvSpec(ID, kwargs)
    with make_evaluator("serial", spec) as ev:
        scenario = spec.make().unwrapped.base_scenario
        threshold, alone = compatibility_threshold(ev, scenario, 0.1)
        single = ev.run(
            [(EnvSpec(ID, {**kwargs, "scenario": scenario.with_tasks(["left_hand"])}), None)]
        )
    assert single[0]["cost_terms"].keys() == {"eq10", "energy"}
    assert alone["left_hand"] == pytest.approx(single[0]["cost"])
    assert threshold == pytest.approx(1.1 * sum(alone.values()))


def test_checkpoint_json_writes_a_non_finite_record_value_as_null(tmp_path):
    """An episode whose feet gave no support polygon has ``support_margin`` -inf; the run's JSON
    files must still be written (strict JSON has no inf), with null in its place."""
    from mtof_gym.run.rundir import write_json_atomic

    data = {
        "mean_record": {"support_margin": float("-inf"), "cost": 0.5},
        "rows": [np.float64("nan"), 1.0, (np.inf, 2)],
        "array": np.array([1.0, -np.inf]),
    }
    write_json_atomic(tmp_path / "c.json", data)
    back = json.loads((tmp_path / "c.json").read_text())
    assert back == {
        "mean_record": {"support_margin": None, "cost": 0.5},
        "rows": [None, 1.0, [None, 2]],
        "array": [1.0, None],
    }


def test_a_shipped_ids_tasks_alone_run_through_the_generic_id_at_its_instance():
    """``mtof diagnose`` and the "auto" threshold run a shipped id's tasks alone: the shipped id
    refuses ``scenario=``, so they go through MTOF-Scenario-v1, with the instance applied once."""
    from mtof_gym.run.compatibility import _restricted
    from mtof_gym.run.evaluators import EnvSpec

    spec = EnvSpec("MTOF-Workspace-v1", {"instance": 2, "compatibility": False})
    env = spec.make()
    scenario = env.unwrapped.base_scenario
    env.close()
    alone = _restricted(spec, scenario, ["right_hand"])
    assert alone.env_id == "MTOF-Scenario-v1" and "instance" not in alone.kwargs
    restricted = alone.make()
    (task,) = restricted.unwrapped.base_scenario.optimised_tasks
    assert task.name == "right_hand"
    assert task.goal == scenario.task("right_hand").goal  # instance 2's goal, moved once
    restricted.close()


def test_read_results_names_what_is_wrong(tmp_path):
    with pytest.raises(OptimizationError, match=r"no results\.csv"):
        read_results(tmp_path)
    (tmp_path / "results.csv").write_text("a,b\n1,2\n")
    with pytest.raises(OptimizationError, match=r"missing columns \['cost', 'evaluation'"):
        read_results(tmp_path)


def test_default_popsize_is_the_packages_then_the_optimisers_own():
    from mtof_gym.defaults import DEFAULT_POPSIZES
    from mtof_gym.run.settings import default_popsize

    assert default_popsize("cmaes", 5, 120) == 5  # given: kept
    for name, size in DEFAULT_POPSIZES.items():
        assert default_popsize(name, None, 120) == size
    own = {"pibb": 10, "random": 10, "cmaes": 18}  # pycma's 4 + 3 ln(120) = 18.4
    for name, size in own.items():
        if name not in DEFAULT_POPSIZES:
            assert default_popsize(name, None, 120) == size
    assert default_popsize("ng:NGOpt", None, 120) == 8
