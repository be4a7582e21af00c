"""The benchmark suite on the v3 ids: equal starts, distinct instances, independent seeds, targets.

THE SUITE (written and committed before any of its runs; issue 33's design):

- **Scenarios**: ``MTOF-Configuration-v3``, ``MTOF-Workspace-v3``, ``MTOF-G1-Workspace-v3`` (the
  graded v2 scenarios with v3's instances).
- **Instances**: each id's accepted draws (``[instances] accepted``: the 5 draws of
  ``benchmarks/instances.py`` that THE INSTANCE RULE kept, goals moved up to 6 cm). Instance 1,
  the shipped goals on which the v2 cost and the recommended sigma were chosen, is not run.
- **Seeds**: seed indices 0 to m - 1 per scenario, m = ceil(10 / its number of instances) (2 for
  5 instances), so every (scenario, optimiser) has at least 10 runs; a run's seed is
  ``crc32("<id>/<instance>/<index>")`` (:func:`run_seed`), the same for every optimiser of a
  (scenario, instance, index), so runs are paired by instance and index and no two instances
  share a seed.
- **Optimisers**: ``pibb``, ``cmaes``, ``cmaes-ipop`` (IPOP-CMA-ES), ``random`` and ``ng:NGOpt``
  (its start made equal: the adapter leaves nevergrad's parametrisation unbounded and clips
  into the box), each from action 0 at the scenario's ``recommended_sigma``, popsize 8, in the
  action box, through ``run_optimization`` (one serial env per run, two runs at a time).
- **Budget**: 400 rollouts (the initial mean, then 8 samples and the mean per update: 44
  updates, 397 rollouts; an action evaluated twice in a run is answered from its cache and not
  counted). A run stops early once it has met every target of its ladder (the lowest rung and
  a success).
- **Targets, per instance** (:func:`ladder`): ``f0``, the instance's action-0 cost;
  ``f_compat``, the paper's "auto" compatibility threshold of the instance (each task alone,
  fitted reaches, the sum times 1.1); ``N_LOG`` = 30 costs log-spaced from ``f0`` down to
  ``f_compat / 2``, with ``f_compat`` inserted and marked "compatibility". No witness is known
  on a new instance, so the success target is the success rule itself (an evaluated action
  meets it), marked "success" and counted as one more (run, target) pair.
- **Recorded per run** (``runs.csv``): its seed, the first population's spread (root mean square
  of its coordinates over the sigma, measured by asking the run's own optimiser) and a digest
  of it, the concrete algorithm (a meta-optimiser's pick; IPOP's restarts), the rollouts spent,
  the best cost, the runtime to success and to every rung, and the platform; every evaluation
  in ``evaluations.csv``.
- **Measures** (``--report-only`` or after the runs; ``summary.json``): per scenario and pooled,
  per optimiser: the runtime ECDF over (run, target) pairs and its area (log axis, 1 to the
  budget), the fractions reaching the success and compatibility targets, the ERT to each with a
  bootstrap interval (``mtof_gym.run.measures``); paired tests between optimisers over
  (instance, seed index): Wilcoxon signed-rank on the runs' ECDF areas, Holm over the pairs,
  per scenario and pooled.
- **Order and platform**: seed index outermost, then instance, scenario and optimiser, so a
  partial suite is made of complete blocks; every run records its platform and the summary
  counts them (one value expected).

Added after the first 43 runs, when the suite resumed on a new boot of the machine: a run's
``platform`` is what its numbers depend on (:func:`platform_name`: CPU, C library, Python and
the numerical packages' versions); the operating system's string, whose kernel build changes
with every boot, is recorded apart (``os``). Each invocation that runs first replays one
finished run per scenario for one update and its new mean (:func:`replay_check`, without the
memo) and goes on only if every cost is bit for bit the recorded one (``replays.csv``), so
runs recorded on one platform are computed as if on one machine.

Added after the first runs, a saving of computation that changes no number (the plan above is
untouched): the optimisers of one (scenario, instance, index) share a memo of the actions they
evaluated (:class:`BlockMemo`, in ``runs/memo/``). An action one of them already simulated is
answered with that simulation's record, byte for byte what simulating it again gives on this
machine (the env is deterministic), with ``wall_time`` 0; it still counts as a rollout of the run
that asks it (``memo_hits`` in ``runs.csv``). IPOP-CMA-ES asks what CMA-ES of the same seed asks
until its first restart, which pycma's criteria do not reach within this budget, so
``cmaes-ipop`` is scheduled after its block's ``cmaes`` (:func:`ready`) and mostly replays it.

Resumable: a run with a row in the committed ``runs.csv`` is done; an unfinished one goes on
from its checkpoint in ``runs/`` (not committed). Run the same command again to go on. SIGUSR1
drains the suite: no run starts after it, the runs under way finish and are recorded, and the
process exits, so a session that must end loses no run in progress.

    python benchmarks/suite.py [--workers 2] [--report-only] [--max-runs N]
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import math
import os
import pickle
import signal
import sys
import zlib
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "suite"
SCENARIOS = ("MTOF-Configuration-v3", "MTOF-Workspace-v3", "MTOF-G1-Workspace-v3")
OPTIMIZERS = ("pibb", "cmaes", "cmaes-ipop", "random", "ng:NGOpt")
POPSIZE = 8
BUDGET = 400
N_LOG = 30
UPDATES = (BUDGET - 1) // (POPSIZE + 1)
GRID = (1, 2, 5, 10, 20, 50, 100, 200, 400)
MARKED = ("success", "compatibility")


def run_seed(env_id: str, instance: int, index: int) -> int:
    """A run's seed: from (scenario, instance, seed index) alone, shared by the optimisers."""
    return zlib.crc32(f"{env_id}/{instance}/{index}".encode())


def ladder(f0: float, f_compat: float, n: int = N_LOG) -> list[dict]:
    """THE SUITE's per-instance ladder, from the highest cost down (see the module docstring)."""
    low = 0.5 * f_compat
    if not f0 > low > 0:
        raise ValueError(f"f0 = {f0!r} must exceed half the compatibility target, {low!r}")
    rungs = [{"cost": float(c), "mark": None} for c in np.geomspace(f0, low, n)]
    rungs.append({"cost": float(f_compat), "mark": "compatibility"})
    return sorted(rungs, key=lambda r: -r["cost"])


def jobs() -> list[tuple]:
    """Every run of the plan, in THE SUITE's order (seed index, instance, scenario, optimiser)."""
    from mtof_gym.scenarios.files import load_scenario

    instances = {i: load_scenario(i).instances[1:] for i in SCENARIOS}
    seeds = {i: range(max(2, math.ceil(10 / len(k)))) for i, k in instances.items()}
    out = []
    for index in range(max(len(s) for s in seeds.values())):
        for slot in range(max(len(k) for k in instances.values())):
            for env_id in SCENARIOS:
                if index in seeds[env_id] and slot < len(instances[env_id]):
                    instance = instances[env_id][slot]
                    out += [(env_id, instance, opt, index) for opt in OPTIMIZERS]
    return out


def platform_name() -> str:
    """What a run's numbers depend on: the machine, its C library, Python and the packages."""
    import platform

    from mtof_gym.run.provenance import versions

    v = versions()
    libc = "".join(platform.libc_ver())
    packages = " ".join(f"{k} {v[k]}" for k in ("mujoco", "placo", "numpy", "cma", "nevergrad"))
    return f"{v['machine']} / {v['cpu']} / {libc} / Python {v['python']} / {packages}"


def run_settings(job: tuple) -> dict:
    """The settings of ``run_optimization`` a run of the plan has, whoever runs it (a run, its
    replay): the optimiser, its popsize and seed, one serial env at the instance."""
    env_id, instance, optimizer, index = job
    return {
        "env_id": env_id, "optimizer": optimizer, "updates": UPDATES, "popsize": POPSIZE,
        "seed": run_seed(env_id, instance, index), "workers": 1, "backend": "serial",
        "env_kwargs": {"instance": instance}, "progress": False, "stop_on_success": False,
    }  # fmt: skip


def replay_one(job: tuple, recorded: list[float], folder: Path) -> dict:
    """Re-simulate a finished run's first evaluations, without the memo, and compare them."""
    from mtof_gym.run.optimize import run_optimization
    from mtof_gym.run.provenance import versions
    from mtof_gym.run.readers import read_results

    env_id, instance, optimizer, index = job
    run_optimization(**run_settings(job), out=folder, resume=False, budget=len(recorded))
    costs = read_results(folder)["cost"].to_numpy()
    if len(costs) != len(recorded):
        raise RuntimeError(f"replaying {job} gave {len(costs)} evaluations, not {len(recorded)}")
    return {
        "scenario": env_id, "instance": instance, "optimizer": optimizer, "index": index,
        "evaluations": len(costs), "equal": bool(np.array_equal(costs, recorded)),
        "max_difference": float(np.max(np.abs(costs - np.asarray(recorded)))),
        "platform": platform_name(), "os": versions()["platform"],
    }  # fmt: skip


def replay_check(out: Path, workers: int, evaluations: int = POPSIZE + 2) -> pd.DataFrame:
    """Replay the first finished run of each scenario (module docstring); stop if one differs."""
    import tempfile

    runs, ev = pd.read_csv(out / "runs.csv"), pd.read_csv(out / "evaluations.csv")
    firsts = runs.drop_duplicates("scenario")
    keys = ["scenario", "instance", "optimizer", "index"]
    jobs_ = [tuple(r) for r in firsts[keys].itertuples(index=False)]
    recorded = [
        ev.merge(pd.DataFrame([dict(zip(keys, j, strict=True))]))["cost"].tolist()[:evaluations]
        for j in jobs_
    ]
    with tempfile.TemporaryDirectory() as tmp, ProcessPoolExecutor(workers) as pool:
        folders = [Path(tmp) / str(k) for k in range(len(jobs_))]
        rows = list(pool.map(replay_one, jobs_, recorded, folders))
    table = pd.DataFrame(rows)
    _append(table, out / "replays.csv")
    bad = table[~table["equal"]]
    if len(bad):
        raise SystemExit(
            f"this machine does not reproduce the recorded runs {bad[keys].values.tolist()} "
            f"(largest cost difference {bad['max_difference'].max():.3g}); the suite's runs "
            "must share one platform, so none was started"
        )
    return table


def measure_instance(key: tuple) -> dict:
    """``f0``, ``f_compat`` and the ladder of one (scenario, instance)."""
    import gymnasium as gym

    import mtof_gym  # noqa: F401

    env_id, instance = key
    env = gym.make(env_id, instance=instance)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(env.action_space.shape))
    f_compat, alone = env.unwrapped.compatibility_threshold()
    env.close()
    f0 = float(info["cost"])
    return {
        "scenario": env_id, "instance": instance, "f0": f0, "f_compat": float(f_compat),
        "action0_success": bool(info["success"]),
        "alone": json.dumps({k: float(v) for k, v in alone.items()}),
        "ladder": json.dumps(ladder(f0, float(f_compat))),
    }  # fmt: skip


def first_population(env_id: str, instance: int, optimizer: str, seed: int) -> dict:
    """The first population a run asks (its own optimiser, built as the run builds it)."""
    import gymnasium as gym

    from mtof_gym.run.settings import new_optimizer, sigma_vector

    env = gym.make(env_id, instance=instance, compatibility=False)
    base = env.unwrapped
    sigma = float(base.recommended_sigma)
    vec = sigma_vector(base.parameters.labels, sigma)
    env.close()
    opt = new_optimizer(optimizer, vec, popsize=POPSIZE, seed=seed, updates=UPDATES)
    samples = np.asarray(opt.ask(), float)
    return {
        "start_spread": float(np.sqrt(np.mean(samples**2)) / sigma),
        "first_population": hashlib.sha1(np.round(samples, 12).tobytes()).hexdigest()[:16],
        "algorithm": str(getattr(opt, "algorithm", optimizer)),
    }


class BlockMemo:
    """The episode of a run that answers from, and adds to, its block's memo (module docstring).

    One pickle per action, named by the SHA-1 of its float64 bytes, written atomically, so the
    runs of a block may share it from several processes.
    """

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.folder.mkdir(parents=True, exist_ok=True)
        self.hits = 0

    def path(self, action: np.ndarray) -> Path:
        digest = hashlib.sha1(np.ascontiguousarray(action, np.float64).tobytes()).hexdigest()
        return self.folder / f"{digest}.pkl"

    def __call__(self, env, action: np.ndarray) -> dict:
        from mtof_gym.run.evaluators import evaluate_action

        action = np.asarray(action, dtype=float)
        path = self.path(action)
        if path.is_file():
            self.hits += 1
            return {**pickle.loads(path.read_bytes()), "wall_time": 0.0}
        record = evaluate_action(env, action)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_bytes(pickle.dumps(record))
        tmp.replace(path)
        return record


def block_dir(out: Path, job: tuple) -> Path:
    env_id, instance, _, index = job
    return out / "runs" / "memo" / f"{env_id}-i{instance}-s{index}"


def ready(job: tuple, unfinished: set[tuple]) -> bool:
    """Whether a job may start: ``cmaes-ipop`` waits until its block's ``cmaes`` has finished."""
    env_id, instance, optimizer, index = job
    return optimizer != "cmaes-ipop" or (env_id, instance, "cmaes", index) not in unfinished


def run_dir(out: Path, job: tuple) -> Path:
    env_id, instance, optimizer, index = job
    return out / "runs" / f"{env_id}-i{instance}-{optimizer.replace(':', '-')}-s{index}"


def success_runtime(results: pd.DataFrame) -> float:
    """Rollouts up to the first evaluation that meets the success rule (NaN: none)."""
    from mtof_gym.run.measures import rollout_rows

    rows = rollout_rows(results)
    hit = rows[rows["success"].astype(bool)]
    return float(hit["evaluation"].min()) if len(hit) else math.nan


def memo_hits(results: pd.DataFrame) -> int:
    """The run's rollouts answered from its block's memo (``wall_time`` 0; a repeat is none)."""
    from mtof_gym.run.measures import rollout_rows

    rows = rollout_rows(results)
    return int((rows["wall_time"] == 0).sum())


def run_one(job: tuple, out: Path, rungs: list[dict]) -> tuple[dict, pd.DataFrame]:
    """One run of the plan (resumed from its checkpoint if any): its row and its evaluations."""
    from mtof_gym.run.measures import target_runtimes
    from mtof_gym.run.optimize import run_optimization
    from mtof_gym.run.provenance import versions
    from mtof_gym.run.readers import load_checkpoint, read_results

    env_id, instance, optimizer, index = job
    seed, path, lowest = run_seed(env_id, instance, index), run_dir(out, job), rungs[-1]["cost"]

    def met_every_target(_row) -> bool:
        done = read_results(path)
        return bool(done["success"].any()) and float(done["cost"].min()) <= lowest

    run_optimization(
        **run_settings(job),
        out=path,
        resume=True,
        budget=BUDGET,
        callback=met_every_target,
        episode=BlockMemo(block_dir(out, job)),
    )
    results = read_results(path)
    reached = target_runtimes(results, [r["cost"] for r in rungs])
    algo = load_checkpoint(path)["optimizer"].get("algorithm", {})
    row = {
        "scenario": env_id, "instance": instance, "optimizer": optimizer, "index": index,
        "seed": seed, **first_population(env_id, instance, optimizer, seed),
        "restarts": len(algo.get("restarts_at", [])) if optimizer == "cmaes-ipop" else None,
        "rollouts": int(reached["rollouts"].iloc[0]), "best_cost": float(results["cost"].min()),
        "success_runtime": success_runtime(results), "memo_hits": memo_hits(results),
        "simulated_seconds": float(results["wall_time"].sum()),
        "target_runtimes": json.dumps([None if math.isnan(v) else v for v in reached["runtime"]]),
        "platform": platform_name(), "os": versions()["platform"],
    }  # fmt: skip
    keys = {"scenario": env_id, "instance": instance, "optimizer": optimizer, "index": index}
    cols = [c for c in ("evaluation", "cost", "success", "repeated", "is_mean") if c in results]
    return row, results[cols].assign(**keys)


def _append(frame: pd.DataFrame, path: Path) -> None:
    """Append rows to a CSV; a file with other columns is rewritten with both (blank where none)."""
    if path.is_file() and list(pd.read_csv(path, nrows=0).columns) != list(frame.columns):
        frame = pd.concat([pd.read_csv(path), frame], ignore_index=True)
        frame.to_csv(path, index=False)
    else:
        frame.to_csv(path, mode="a", header=not path.is_file(), index=False)


def targets_table(out: Path, keys: list[tuple], workers: int) -> pd.DataFrame:
    """Every (scenario, instance)'s ladder, measured once and kept in ``targets.csv``."""
    path = out / "targets.csv"
    done = pd.read_csv(path) if path.is_file() else pd.DataFrame(columns=["scenario", "instance"])
    have = set(zip(done["scenario"], done["instance"], strict=True))
    todo = [k for k in keys if k not in have]
    if todo:
        with ProcessPoolExecutor(workers) as pool:
            _append(pd.DataFrame(list(pool.map(measure_instance, todo))), path)
    return pd.read_csv(path)


def run_plan(args) -> None:
    plan = jobs()
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    table = targets_table(out, sorted({(j[0], j[1]) for j in plan}), args.workers)
    rungs = {(r.scenario, r.instance): json.loads(r.ladder) for r in table.itertuples()}
    runs = out / "runs.csv"
    done = set()
    if runs.is_file():
        d = pd.read_csv(runs)
        done = set(zip(d["scenario"], d["instance"], d["optimizer"], d["index"], strict=True))
    todo = [j for j in plan if j not in done][: args.max_runs]
    print(f"{len(done)} runs done, {len(todo)} to run now", flush=True)
    if done and todo:
        replay = replay_check(out, args.workers)
        print(f"replayed {len(replay)} runs bit for bit on {replay['os'].iloc[0]}", flush=True)
    pending, running = set(todo), {}
    draining: list[bool] = []
    previous = signal.signal(signal.SIGUSR1, lambda *_: draining.append(True))
    try:
        _run_jobs(todo, pending, running, draining, args, rungs)
    finally:
        signal.signal(signal.SIGUSR1, previous)
    if draining:
        print(f"drained (SIGUSR1): {len(pending)} runs not started", flush=True)


def _run_jobs(todo, pending, running, draining, args, rungs) -> None:
    """Run the jobs two at a time (``args.workers``), recording each as it finishes."""
    out, runs = args.out, args.out / "runs.csv"
    with ProcessPoolExecutor(args.workers) as pool:
        while (pending and not draining) or running:
            for job in [
                j for j in todo if j in pending and ready(j, pending | set(running.values()))
            ]:
                if len(running) >= args.workers or draining:
                    break
                pending.discard(job)
                running[pool.submit(run_one, job, out, rungs[(job[0], job[1])])] = job
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in finished:
                job = running.pop(future)
                try:
                    row, evaluations = future.result()
                except Exception as error:  # the others go on; this one runs again next time
                    print(f"{job}: failed, not recorded: {error!r}", flush=True)
                    continue
                _append(pd.DataFrame([row]), runs)
                _append(evaluations, out / "evaluations.csv")
                print(f"{job}: {row['rollouts']} rollouts ({row['memo_hits']} from the memo), "
                      f"best {row['best_cost']:.4g}, success at {row['success_runtime']}",
                      flush=True)  # fmt: skip


# ------------------------------------------------------------------------------- the measures
def pairs_table(runs: pd.DataFrame, targets: pd.DataFrame) -> pd.DataFrame:
    """One row per (run, target): every rung of its instance's ladder, then the success target."""
    ladders = {(t.scenario, t.instance): json.loads(t.ladder) for t in targets.itertuples()}
    rows = []
    for r in runs.itertuples():
        keys = {"scenario": r.scenario, "instance": r.instance, "optimizer": r.optimizer,
                "index": r.index, "rollouts": r.rollouts}  # fmt: skip
        rungs = ladders[(r.scenario, r.instance)]
        for rung, rt in zip(rungs, json.loads(r.target_runtimes), strict=True):
            rows.append({**keys, "mark": rung["mark"], "runtime": math.nan if rt is None else rt})
        rows.append({**keys, "mark": "success", "runtime": float(r.success_runtime)})
    return pd.DataFrame(rows)


def optimiser_measures(pairs: pd.DataFrame) -> dict:
    """One optimiser's measures on a set of (run, target) pairs (module docstring)."""
    from mtof_gym.run.measures import auc, ecdf, ert

    runs = pairs.drop_duplicates(["scenario", "instance", "index"])
    out = {
        "runs": len(runs), "pairs": len(pairs), "auc": auc(pairs["runtime"], BUDGET),
        "ecdf": dict(zip(GRID, map(float, ecdf(pairs["runtime"], GRID)), strict=True)),
    }  # fmt: skip
    rungs = pairs[pairs["mark"] != "success"]
    reached = rungs.groupby(["scenario", "instance", "index"])["runtime"].count()
    out["rungs_reached"] = [float(reached.median()), int(reached.max())]
    for mark in MARKED:
        hit = pairs[pairs["mark"] == mark]
        out[f"{mark}_fraction"] = float(hit["runtime"].notna().mean())
        out[f"ert_{mark}"] = ert(hit["runtime"], hit["rollouts"], seed=0)
    return out


def run_areas(pairs: pd.DataFrame) -> pd.DataFrame:
    """Each run's ECDF area over its own targets: (scenario, instance, index) x optimiser."""
    from mtof_gym.run.measures import auc

    keys = ["scenario", "instance", "index", "optimizer"]
    area = pairs.groupby(keys)["runtime"].apply(lambda r: auc(r, BUDGET))
    return area.unstack("optimizer")


def paired_tests(areas: pd.DataFrame) -> list[dict]:
    """Wilcoxon signed-rank on the runs' areas, paired by instance and seed index; Holm."""
    from scipy import stats

    from mtof_gym.run.measures import holm

    out = []
    for a, b in itertools.combinations(list(areas.columns), 2):
        both = areas[[a, b]].dropna()
        diff = both[a] - both[b]
        p = float(stats.wilcoxon(both[a], both[b]).pvalue) if (diff != 0).any() else 1.0
        out.append({"a": a, "b": b, "pairs": len(both), "a_better": int((diff > 0).sum()),
                    "b_better": int((diff < 0).sum()), "median_difference": float(diff.median()),
                    "p": p})  # fmt: skip
    for entry, q in zip(out, holm([e["p"] for e in out]), strict=True):
        entry["p_holm"] = q
    return out


def replay_counts(out: Path) -> dict:
    """The replays of ``replays.csv`` per operating system, and how many were bit for bit."""
    path = out / "replays.csv"
    if not path.is_file():
        return {}
    t = pd.read_csv(path)
    return {os_: {"replays": len(g), "equal": int(g["equal"].sum())} for os_, g in t.groupby("os")}


def summarize(out: Path) -> dict:
    """THE SUITE's measures from its committed files (``summary.json``, ``ecdf.png``)."""
    runs, targets = pd.read_csv(out / "runs.csv"), pd.read_csv(out / "targets.csv")
    pairs = pairs_table(runs, targets)
    groups = [(s, pairs[pairs["scenario"] == s]) for s in SCENARIOS] + [("pooled", pairs)]
    groups = [(name, g) for name, g in groups if len(g)]
    summary = {
        "runs_finished": len(runs), "runs_planned": len(jobs()), "rungs": N_LOG + 1,
        "platforms": runs["platform"].value_counts().to_dict(),
        "systems": runs["os"].value_counts().to_dict(),
        "replays": replay_counts(out),
        "algorithms": {o: g["algorithm"].value_counts().to_dict()
                       for o, g in runs.groupby("optimizer")},
        "ipop_restarts": int(runs.loc[runs.optimizer == "cmaes-ipop", "restarts"].sum()),
        "memo_hits": int(runs.get("memo_hits", pd.Series(dtype=float)).fillna(0).sum()),
        "simulated_hours": float(runs.get("simulated_seconds", pd.Series(dtype=float)).sum())
        / 3600,
        "start_spread": [float(runs["start_spread"].min()), float(runs["start_spread"].max())],
        "groups": {},
    }  # fmt: skip
    for name, g in groups:
        summary["groups"][name] = {
            "optimizers": {o: optimiser_measures(p) for o, p in g.groupby("optimizer")},
            "tests": paired_tests(run_areas(g)),
        }
    (out / "summary.json").write_text(json.dumps(summary, indent=1, allow_nan=False) + "\n")
    plot_ecdf(groups, out / "ecdf.png")
    return summary


def plot_ecdf(groups: list[tuple[str, pd.DataFrame]], png: Path) -> None:
    """The runtime ECDF over (run, target) pairs, per scenario and pooled."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mtof_gym.run.measures import ecdf

    grid = np.logspace(0, math.log10(BUDGET), 200)
    fig, axes = plt.subplots(1, len(groups), figsize=(4.2 * len(groups), 3.4), squeeze=False)
    for ax, (name, g) in zip(axes[0], groups, strict=True):
        for opt, p in g.groupby("optimizer"):
            ax.step(grid, ecdf(p["runtime"], grid), where="post", label=opt)
        runs = len(g.drop_duplicates(["scenario", "instance", "index", "optimizer"]))
        ax.set(title=f"{name} ({runs} runs)", xlabel="rollouts", xscale="log", ylim=(0, 1.02))
        ax.set(ylabel="fraction of (run, target) pairs")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--max-runs", type=int, default=None, help="stop after this many runs")
    parser.add_argument("--report-only", action="store_true")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    if not args.report_only:
        run_plan(args)
    if (args.out / "runs.csv").is_file():
        summarize(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
