"""The ``mtof`` command: errors exit 2 with one line naming the choices; a tiny end-to-end run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mtof_gym import ENV_ID_CHOICES, SCENARIO_IDS
from mtof_gym.cli import main
from mtof_gym.run.readers import read_results


@pytest.fixture(scope="module")
def scenario(tiny_scenario_file) -> str:
    return tiny_scenario_file


def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0, err  # one line, no traceback
    return err


@pytest.mark.parametrize("command", ["optimize", "evaluate", "diagnose"])
def test_bad_id_exits_2_naming_the_ids(capsys, command):
    assert main([command, "MTOF-Nope-v0"]) == 2
    err = _error_line(capsys)
    assert "unknown env id 'MTOF-Nope-v0'" in err
    assert all(env_id in err for env_id in ENV_ID_CHOICES)


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["optimize", "MTOF-Configuration-v1", "--backend", "mpi"], "'serial', 'process', 'ray'"),
        (["optimize", "MTOF-Configuration-v1", "--optimizer", "sgd"], "cmaes, cmaes-ipop, pibb"),
        (["optimize", "MTOF-Configuration-v1", "--threshold", "soon"], "'auto' or a cost"),
        (["optimize", "MTOF-Configuration-v1", "--popsize", "0"], "integer >= 1"),
        (["optimize", "MTOF-Configuration-v1", "--env", "gravity=1"], "valid options: scenario"),
        (["optimize", "MTOF-Scenario-v1"], "needs --scenario FILE"),
        (["optimize", "MTOF-Configuration-v1", "--sigma", "d=1"], "valid groups: a, b, c, sigma2"),
        (["frobnicate"], "invalid choice: 'frobnicate'"),
        (["render", "/nonexistent/run"], "no such file or directory"),
        (["evaluate", "MTOF-Configuration-v1", "--params", "/nonexistent.json"], "no such file"),
        (["evaluate", "MTOF-Configuration-v1", "--best"], "--best needs --params"),
    ],
)
def test_bad_options_exit_2_with_one_line(capsys, argv, expected):
    assert main(argv) == 2
    assert expected in _error_line(capsys)


def test_help_exits_0(capsys):
    assert main(["optimize", "-h"]) == 0
    assert "--threshold" in capsys.readouterr().out


def test_plot_writes_a_png_from_results_only(tmp_path, capsys):
    rows = []
    evaluation = 0
    for update in range(4):
        costs = [] if update == 0 else [1.0 / (update + k + 1) for k in range(3)]
        for k, cost in enumerate(costs):
            evaluation += 1
            rows.append(
                {
                    "update": update,
                    "evaluation": evaluation,
                    "sample": k,
                    "is_mean": False,
                    "cost": cost,
                }
            )
        evaluation += 1
        rows.append(
            {
                "update": update,
                "evaluation": evaluation,
                "sample": -1,
                "is_mean": True,
                "cost": 1.0 / (update + 1),
            }
        )
    pd.DataFrame(rows).to_csv(tmp_path / "results.csv", index=False)
    assert main(["plot", str(tmp_path)]) == 0
    png = tmp_path / "cost.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert str(png) in capsys.readouterr().out
    (tmp_path / "other.csv").write_text("a,b\n1,2\n")
    assert main(["plot", str(tmp_path / "other.csv")]) == 1  # a runtime failure, not usage
    assert "missing columns" in _error_line(capsys)


def test_optimize_evaluate_render_diagnose_end_to_end(tmp_path, scenario, capsys):
    out = tmp_path / "run"
    common = ["MTOF-Scenario-v1", "--scenario", scenario, "--env", "settle=0.1"]
    argv = [
        "optimize",
        *common,
        "--popsize",
        "2",
        "--updates",
        "1",
        "--backend",
        "serial",
        "--out",
        str(out),
        "--quiet",
    ]
    # The short scenario's action 0 meets its rule: the run stops at once and says so.
    assert main([*argv[:-2], str(tmp_path / "found"), "--quiet", "--no-render"]) == 0
    text = capsys.readouterr().out
    assert "found: an action that meets the scenario's success rule, at rollout 1 of 1" in text
    assert "left_hand: reached at" in text and "params.json: the result" in text
    assert not (tmp_path / "found" / "restored.json").exists()  # the restore step: when asked
    argv += ["--keep-going", "--restore"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    for name in ("results.csv", "checkpoint.json", "params.json", "mean.json", "cost.png"):
        assert (out / name).is_file(), name
    assert (out / "restored.json").is_file()
    assert "found: an action that meets the scenario's success rule" in text
    # The budget run, kept going: action 0 and 2 samples. CMA-ES with 2 samples recombines
    # the better one alone, so its new mean is that sample: answered from the cache, no rollout.
    assert "of 3 (" in text
    results = read_results(out)
    assert results["repeated"].tolist() == [False, False, False, True]
    assert "restored: " in text and "round 0" not in text  # the restore step, in one line
    assert (out / "render.png").is_file() or "render skipped: " in text
    # A second run into the same directory must be asked to resume (a runtime failure: 1).
    assert main(argv) == 1
    assert "--resume" in _error_line(capsys)
    (out / "restored.json").unlink()
    assert main([*argv[:-1], "--resume", "--no-render"]) == 0
    assert "restored: " not in capsys.readouterr().out
    assert not (out / "restored.json").exists()

    assert main(["evaluate", "MTOF-Scenario-v1", "--params", str(out)]) == 0  # its scenario
    table = capsys.readouterr().out
    assert "before" in table and "after" in table and "left_hand final error [cm]" in table
    mean = json.loads((out / "checkpoint.json").read_text())["mean"]
    assert np.asarray(mean).shape == (120,)
    assert main(["evaluate", "MTOF-Scenario-v1", "--params", str(out), "--best"]) == 0
    table = capsys.readouterr().out
    assert "(its best sample)" in table and "best" in table.splitlines()[1]
    assert main(["evaluate", "MTOF-Configuration-v1", "--params", str(out)]) == 2
    assert "holds parameters of MTOF-Scenario-v1" in _error_line(capsys)

    assert main(["diagnose", *common, "--backend", "serial"]) == 0
    text = capsys.readouterr().out
    assert "left_hand + right_hand" in text and "x the sum alone" in text

    assert main(["restore", str(out)]) == 0
    text = capsys.readouterr().out
    # It starts from the run's result: here action 0 (it succeeds, and costs least), so there is
    # nothing to restore.
    assert json.loads((out / "params.json").read_text())["evaluation"] == 1
    assert "restored: none" in text and "restored params: " in text
    restored = json.loads((out / "restored.json").read_text())
    assert restored["env_id"] == "MTOF-Scenario-v1" and len(restored["action"]) == 120
    assert restored["cost"] <= restored["initial_cost"] * (1 + restored["tolerance"])
    assert main(["evaluate", "MTOF-Scenario-v1", "--params", str(out / "restored.json")]) == 0
    capsys.readouterr()
    from mtof_gym.run.restore import load_or_restore

    stamp = (out / "restored.json").stat().st_mtime_ns
    assert load_or_restore(out) == restored  # up to date: read, not recomputed
    assert (out / "restored.json").stat().st_mtime_ns == stamp
    assert load_or_restore(out, tolerance=0.5)["tolerance"] == 0.5  # another tolerance: redone
    assert main(["restore", str(out), "--tolerance", "-1"]) == 2
    assert "expected a number >= 0" in _error_line(capsys)


def test_optimize_checks_its_options_before_the_run_directory(capsys):
    # A run directory left by an earlier `mtof optimize` (the README's first command) in the
    # working directory must not hide a bad option behind "already holds a run".
    from mtof_gym.run.settings import default_out

    out = default_out("MTOF-Configuration-v1", "pibb", 0)
    out.mkdir(parents=True)
    (out / "checkpoint.json").write_text("{}")
    assert main(["optimize", "MTOF-Configuration-v1", "--sigma", "d=1"]) == 2
    assert "valid groups: a, b, c, sigma2" in _error_line(capsys)
    assert sorted(p.name for p in out.iterdir()) == ["checkpoint.json"]


def test_diagnose_reports_a_task_that_fails_alone(tmp_path, tiny_scenario_file, capsys):
    # The right goal is 60 cm to the right of the palm's start: within the loose reach bound
    # (no warning), beyond what the palm can do.
    text = Path(tiny_scenario_file).read_text().replace("[0.25, -0.2, 0.68]", "[0.25, -0.75, 0.7]")
    scenario = tmp_path / "far_right.toml"
    scenario.write_text(text)
    argv = ["diagnose", "MTOF-Scenario-v1", "--scenario", str(scenario), "--env", "settle=0.1"]
    assert main([*argv, "--backend", "serial", "--hold"]) == 0
    out = capsys.readouterr().out
    verdict, hold = out.strip().splitlines()[-2:]
    assert verdict.startswith("left_hand + right_hand: not judged: right_hand fails alone (")
    assert "x the sum alone" not in out and "compatible" not in out
    # and the far goal cannot be held either (the instance rule's check 3)
    assert hold.startswith("the rule's goals held at once: left_hand ") and hold.endswith(
        "-> not holdable"
    )


def test_list_shows_every_id_with_robot_tasks_dim_and_status(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for env_id in ENV_ID_CHOICES:
        assert env_id in out
    assert "iCubGazeboV2_5" in out and "120" in out and "legacy" in out and "current" in out
    assert main(["list", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    by_id = {r["id"]: r for r in rows}
    assert set(by_id) == set(SCENARIO_IDS)
    assert by_id["MTOF-Configuration-v2"]["success"].startswith("left_hand, right_hand reached")
    assert by_id["MTOF-Configuration-v3"]["version"] == "current"
    assert by_id["MTOF-Configuration-v2"]["version"] == "legacy"
    assert by_id["MTOF-Configuration-v1"]["version"] == "legacy"
    assert by_id["MTOF-Configuration-v0"]["version"] == "legacy"
    assert {r["status"] for r in rows} <= {"graded", "tutorial", "misaligned", "open"}


def _ended(procs: list, timeout: float) -> list:
    """The processes of ``procs`` still running after ``timeout`` s (zombies count as ended:
    an orphan's exit status waits for a reaper that a container may not have)."""
    import psutil

    _, alive = psutil.wait_procs(procs, timeout=timeout)
    running = []
    for proc in alive:
        try:
            if proc.status() != psutil.STATUS_ZOMBIE:
                running.append(proc)
        except psutil.NoSuchProcess:
            pass
    return running


@pytest.mark.parametrize(("sig", "status"), [("SIGTERM", 143), ("SIGINT", 130)])
def test_a_stopped_run_ends_its_workers_and_keeps_its_checkpoint(
    tmp_path, scenario, sig, status, sigint_raises
):
    import signal
    import subprocess
    import sys
    import time

    import psutil

    from mtof_gym.run.readers import load_checkpoint

    out = tmp_path / "run"
    argv = ["optimize", "MTOF-Scenario-v1", "--scenario", scenario, "--env", "settle=0.1"]
    argv += ["--backend", "process", "--workers", "2", "--popsize", "4", "--updates", "100"]
    argv += ["--out", str(out), "--quiet", "--no-render", "--no-restore"]
    code = "import sys; from mtof_gym.cli import main; sys.exit(main())"
    # Output to files, not pipes: a surviving worker holding a pipe open cannot hang the test.
    with open(tmp_path / "stdout", "w") as stdout, open(tmp_path / "stderr", "w") as stderr:
        proc = subprocess.Popen([sys.executable, "-c", code, *argv], stdout=stdout, stderr=stderr)
    try:
        deadline = time.monotonic() + 180
        while not (out / "checkpoint.json").is_file():  # update 0 is in: the workers are busy
            assert proc.poll() is None, (tmp_path / "stderr").read_text()
            assert time.monotonic() < deadline, "no checkpoint within 180 s"
            time.sleep(0.1)
        children = psutil.Process(proc.pid).children(recursive=True)
        workers = [c for c in children if "spawn_main" in " ".join(c.cmdline())]
        assert len(workers) == 2, [c.cmdline() for c in children]
        proc.send_signal(getattr(signal, sig))
        assert proc.wait(timeout=60) == status
    finally:
        if proc.poll() is None:  # pragma: no cover (the test failed: leave nothing behind)
            proc.kill()
            proc.wait()
    # The workers and multiprocessing's resource tracker end with it, and leak nothing.
    assert not _ended(children, timeout=10)
    err = (tmp_path / "stderr").read_text()
    word = "terminated" if sig == "SIGTERM" else "interrupted"
    assert err.strip() == f"mtof optimize: {word} (continue a run with --resume)", err
    checkpoint = load_checkpoint(out)  # valid JSON, of the current format
    assert checkpoint["update"] >= 0 and checkpoint["scenario_content"]["id"] == "MTOF-Short-v0"
