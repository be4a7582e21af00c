"""The v1 suite, kept as it ran: anytime runtime to success of optimisers on the v1 graded ids.

``benchmarks/suite.py`` is the current suite (v3 ids, issue 33's design).

In the manner of COCO / BBOB and IOHprofiler. A *graded* scenario is a current scenario with a
witness (an action known to meet its success rule) whose action 0 fails it
(``mtof list``'s status); tutorials and open scenarios are listed, not graded. Each graded
scenario is run on its seeded instances 1, 2, 3 (``gym.make(id, instance=k)``: instance 1 is the
shipped one, the others move every goal within 3 cm, chosen by k alone). Every (scenario,
instance, optimiser, seed) is one resumable run of ``mtof_gym.run.run_optimization`` (popsize 8,
the scenario's recommended sigma, its own cost) with a budget of at least ``--budget`` rollouts
(means included) that stops after the update of its first success: the *runtime to success* of a
run is the number of rollouts up to and including its first successful evaluation (a sample or
a mean); a run without one is unsolved at its budget. Every evaluation is recorded.

Written to ``benchmarks/results/suite_v1/`` (every CSV starts with a ``#`` line of the software
versions and the CPU; read them with ``pandas.read_csv(path, comment="#")``):

- ``suite.csv``: every evaluation, one row per rollout (scenario, instance, optimizer, seed,
  rollouts, cost, success, is_mean, update, wall_time, and the platform of the machine that ran
  it: a resumed suite may mix machines, ``summary.json`` counts the runs of each);
- ``runs.csv``: one row per run (runtime to success or empty, rollouts used, best cost,
  platform);
- ``instances.csv``: per graded scenario and instance, its goals, whether its tasks interfere
  (each alone and together, action 0: ``mtof diagnose``'s verdict) and whether a witness is
  known (instance 1: the shipped witness; others: a success found by any run of the suite) and
  whether its action 0 already succeeds (instances are kept whatever it says);
- ``ert.csv``: the expected running time to success per scenario and optimiser (rollouts of all
  its runs, unsolved ones at their full budget, over its successes) with the number of successes;
- ``summary.json``: per optimiser the area under the ECDF of the runtime to success (log axis,
  1 to the budget), overall and per difficulty tier (``benchmarks/results/difficulty/``); the
  fraction of (scenario, instance, seed) triples solved at budgets 10, 30, 100 and the budget;
  the pairwise tests (below); the CPU hours spent; the versions;
- ``ecdf.png``: the ECDFs, overall and per tier; ``ioh/``: every run in IOHprofiler's format
  (written by the ``ioh`` package's Analyzer logger when it is installed), which IOHanalyzer
  reads.

Statistics: for each pair of optimisers, a Wilcoxon signed-rank test over the triples of their
runtimes (an unsolved run ranks after every solved one) and, at each reported budget, an exact
McNemar test (binomial test of the triples one solves and the other does not); each test's
p-values also Holm-adjusted over the optimiser pairs (``*_holm``). ``summary.json`` also gives
each optimiser's first-population spread as a multiple of the recommended sigma
(``start_spread_over_sigma``: how far each library takes the scale it is given).

    python benchmarks/suite_v1.py [--quick] [--budget 300] [--instances 1 2 3] [--seeds 0 1 2]
        [--optimizers ...] [--scenarios ...] [--workers 2] [--ray-address ADDR]

``--quick`` (a laptop check: one instance, two seeds, PI^BB, CMA-ES and random search, 60
rollouts) writes to a ``suite_quick`` folder beside ``suite_v1``; it changes the defaults only, so
an option given with it is kept (``--quick --optimizers ng:TBPSA``).

Resumable: the runs go seed by seed, instance by instance (every optimiser on a triple before the
next triple), each checkpointed in ``runs/``; run the same command again to go on. ``runs/`` is not
committed: a run that the committed ``suite.csv`` holds finished is taken from it, not run again,
so a fresh clone goes on where the committed results stop. ``--report-only``
runs nothing and reports the finished runs: ``summary.json`` says how many of the planned runs
are finished (``runs_planned``, ``runs_finished``); the ECDFs, their areas, the solved fractions and
the tests use the triples every optimiser finished (``complete_triples``), the ERT table and
``runs.csv`` every finished run.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import shutil
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

from mtof_gym.run.measures import holm
from mtof_gym.run.provenance import versions

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "suite_v1"
DIFFICULTY = ROOT / "benchmarks" / "results" / "difficulty" / "difficulty.json"
OPTIMIZERS = ("pibb", "cmaes", "random", "ng:NGOpt", "ng:TBPSA")
POPSIZE = 8
REPORT_BUDGETS = (10, 30, 100)
TIERS = ("easy", "medium", "hard")


def write_csv(frame: pd.DataFrame, path: Path, meta: dict) -> None:
    with path.open("w") as fh:
        fh.write(f"# {json.dumps(meta, sort_keys=True)}\n")
        frame.to_csv(fh, index=False)


#: The scenarios this suite ran: the v1 ids graded when it ran (``benchmarks/suite.py`` runs the
#: current ones).
V1_GRADED = (
    "MTOF-Configuration-v1",
    "MTOF-Workspace-v1",
    "MTOF-WorkspaceDeactivation-v1",
    "MTOF-G1-HeadAndPalms-v1",
    "MTOF-G1-Workspace-v1",
)


def graded() -> list[str]:
    return list(V1_GRADED)


def updates_for(budget: int) -> int:
    """Updates whose rollouts (the initial mean, then popsize samples and a mean each) reach
    ``budget``."""
    return max(1, math.ceil((budget - 1) / (POPSIZE + 1)))


def run_dir(out: Path, job: tuple) -> Path:
    env_id, instance, optimizer, seed = job
    return out / "runs" / f"{env_id}-i{instance}-{optimizer.replace(':', '-')}-s{seed}"


def finished(path: Path, budget: int) -> bool:
    """The run in ``path`` is over: its budget spent, or a success found."""
    from mtof_gym.run.readers import load_checkpoint, read_results
    from mtof_gym.run.rundir import CHECKPOINT

    if not (path / CHECKPOINT).is_file():
        return False
    done = read_results(path)
    return _over(load_checkpoint(path)["update"], bool(done["success"].any()), budget)


def _over(update: int, solved: bool, budget: int) -> bool:
    """A run is over when its updates spent the budget or it found a success."""
    return update >= updates_for(budget) or bool(solved)


def recorded_runs(path: Path, budget: int) -> dict[tuple, pd.DataFrame]:
    """The finished runs of a committed ``suite.csv`` (its budget spent or a success found), by
    (scenario, instance, optimizer, seed): the record of every evaluation, so that a fresh clone,
    which has no ``runs/`` checkpoints, goes on from the committed results instead of running
    them again (the same seed gives the same numbers). Empty without the file."""
    if not path.is_file():
        return {}
    done = pd.read_csv(path, comment="#")
    if "platform" not in done:  # written before runs kept their machine: the header's is the
        # machine of the file's last report, not necessarily of every run
        with path.open() as fh:
            header = json.loads(fh.readline()[1:])["versions"]["platform"]
        done["platform"] = f"not recorded (file header: {header})"
    keys = ["scenario", "instance", "optimizer", "seed"]
    out = {}
    for key, g in done.groupby(keys, sort=False):
        g = g.assign(is_mean=_truthy(g["is_mean"]), success=_truthy(g["success"]))
        if _over(g["update"].max(), g["success"].any(), budget):
            out[tuple(key)] = g.reset_index(drop=True)
    return out


def run_one(args: tuple) -> pd.DataFrame | None:
    """One resumable run (serial, in a pool process); its evaluations, labelled. A run whose
    checkpoint is missing but which ``recorded`` holds finished is not run again. With ``run``
    False, only a finished run's evaluations (None for one not over)."""
    job, out, budget, run, recorded = args
    env_id, instance, optimizer, seed = job
    path = run_dir(out, job)
    if recorded is not None and not (path / "results.csv").is_file():
        return recorded
    if not finished(path, budget):
        if not run:
            return None
        from mtof_gym.run.optimize import run_optimization

        run_optimization(
            env_id, optimizer=optimizer, updates=updates_for(budget), popsize=POPSIZE,
            seed=seed, backend="serial", out=path, resume=True, progress=False,
            stop_on_success=True, env_kwargs={"instance": instance, "compatibility": False},
        )  # fmt: skip
    from mtof_gym.run.readers import load_checkpoint, read_results

    df = read_results(path)
    return pd.DataFrame(
        {
            "scenario": env_id,
            "instance": instance,
            "optimizer": optimizer,
            "seed": seed,
            "rollouts": df["evaluation"].astype(int),
            "update": df["update"].astype(int),
            "is_mean": df["is_mean"].astype(bool),
            "cost": df["cost"].astype(float),
            "success": df["success"].astype(bool),
            "wall_time": df["wall_time"].astype(float),
            # The machine the run was made on (a suite may be finished on another).
            "platform": load_checkpoint(path)["versions"]["platform"],
        }
    )


def _truthy(column: pd.Series) -> pd.Series:
    return column.astype(str).str.lower().isin(("true", "1"))


def runs_table(evaluations: pd.DataFrame, budget: int) -> pd.DataFrame:
    rows = []
    keys = ["scenario", "instance", "optimizer", "seed"]
    for key, g in evaluations.groupby(keys, sort=False):
        hit = g[g["success"]]
        rows.append(
            {
                **dict(zip(keys, key, strict=True)),
                "runtime": int(hit["rollouts"].min()) if len(hit) else None,
                "rollouts_used": int(g["rollouts"].max()),
                "budget": budget,
                "best_cost": float(g["cost"].min()),
                "platform": g["platform"].iloc[0] if "platform" in g else None,
            }
        )
    return pd.DataFrame(rows)


def ecdf(runtimes: pd.Series, grid: np.ndarray) -> np.ndarray:
    """Fraction of runs solved within each budget of ``grid``."""
    values = runtimes.to_numpy(dtype=float)
    return np.array([np.mean(np.nan_to_num(values, nan=np.inf) <= b) for b in grid])


def auc(runtimes: pd.Series, budget: int) -> float:
    """Area under the ECDF on a log axis from 1 to ``budget``, normalised to [0, 1]."""
    grid = np.unique(np.round(np.logspace(0, math.log10(budget), 200)))
    return float(np.mean(ecdf(runtimes, grid)))


def ert(runs: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for (env_id, opt), g in runs.groupby(["scenario", "optimizer"], sort=False):
        solved = g["runtime"].notna()
        spent = np.where(solved, g["runtime"], g[["rollouts_used", "budget"]].max(axis=1)).sum()
        rows.append(
            {
                "scenario": env_id,
                "optimizer": opt,
                "runs": len(g),
                "successes": int(solved.sum()),
                "ert_rollouts": float(spent / solved.sum()) if solved.any() else None,
            }
        )
    return pd.DataFrame(rows)


def pairwise_tests(runs: pd.DataFrame, budgets: list[int]) -> list[dict]:
    """Wilcoxon signed-rank on runtimes and exact McNemar at each budget, per optimiser pair."""
    from scipy import stats

    triple = ["scenario", "instance", "seed"]
    cap = 2 * int(runs["budget"].max())  # an unsolved run ranks after every solved one
    ranked = runs.assign(runtime=runs["runtime"].astype(float).fillna(cap))
    wide = ranked.pivot_table(index=triple, columns="optimizer", values="runtime", aggfunc="first")
    out = []
    for a, b in itertools.combinations(list(wide.columns), 2):
        both = wide[[a, b]].dropna()  # the triples both have finished
        ra, rb = both[a], both[b]
        differ = ra != rb
        entry = {"a": a, "b": b, "triples": len(both)}
        if differ.sum() >= 1:
            entry["wilcoxon_p"] = float(stats.wilcoxon(ra[differ], rb[differ]).pvalue)
        else:
            entry["wilcoxon_p"] = 1.0
        entry["median_runtime"] = {a: float(ra.median()), b: float(rb.median())}
        for budget in budgets:
            sa, sb = ra <= budget, rb <= budget
            only_a, only_b = int((sa & ~sb).sum()), int((sb & ~sa).sum())
            p = stats.binomtest(only_a, only_a + only_b).pvalue if only_a + only_b else 1.0
            entry[f"at_{budget}"] = {"only_a": only_a, "only_b": only_b, "mcnemar_p": float(p)}
        out.append(entry)
    # Every pair is tested: Holm's step-down adjustment over the pairs, per test.
    families = [("wilcoxon_p", out)] + [("mcnemar_p", [e[f"at_{b}"] for e in out]) for b in budgets]
    for field, entries in families:
        for entry, q in zip(entries, holm([d[field] for d in entries]), strict=True):
            entry[f"{field}_holm"] = q
    return out


def tiers_of(scenarios: list[str]) -> dict[str, str]:
    if not DIFFICULTY.is_file():
        return dict.fromkeys(scenarios, "unmeasured")
    data = json.loads(DIFFICULTY.read_text())
    return {s: data.get(s, {}).get("tier", "unmeasured") for s in scenarios}


def plot_ecdf(runs: pd.DataFrame, tiers: dict, budget: int, png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = [("all graded scenarios", runs)]
    groups += [(t, runs[runs["scenario"].map(tiers) == t]) for t in TIERS]
    groups = [(name, g) for name, g in groups if len(g)]
    if not groups:
        return
    grid = np.unique(np.round(np.logspace(0, math.log10(budget), 200)))
    fig, axes = plt.subplots(1, len(groups), figsize=(4.2 * len(groups), 3.4), squeeze=False)
    for ax, (name, g) in zip(axes[0], groups, strict=True):
        for opt, r in g.groupby("optimizer", sort=False):
            ax.step(grid, ecdf(r["runtime"], grid), where="post", label=opt)
        ax.set(title=f"{name} ({g[['scenario', 'instance', 'seed']].drop_duplicates().shape[0]})")
        ax.set(xlabel="rollouts", ylabel="fraction solved", xscale="log", ylim=(0, 1.02))
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def ioh_log(evaluations: pd.DataFrame, folder: Path, dims: dict[str, int]) -> bool:
    """Every run in IOHprofiler's format through the ioh package's own logger (False when ioh
    is not installed): function = scenario, instance = instance, algorithm = optimiser, one run
    per seed; the logged objective is each rollout's cost, in the order it was evaluated."""
    try:
        import ioh
    except ImportError:
        return False
    # Written anew from every finished run: ioh would add "-1", "-2" folders beside old ones.
    shutil.rmtree(folder, ignore_errors=True)
    for (opt, env_id, instance), g in evaluations.groupby(["optimizer", "scenario", "instance"]):
        logger = ioh.logger.Analyzer(
            root=str(folder), folder_name=f"{opt.replace(':', '-')}_{env_id}_i{instance}",
            algorithm_name=opt,
            store_positions=False,
        )  # fmt: skip
        for _, run in g.groupby("seed"):
            costs = iter(run.sort_values("rollouts")["cost"].tolist())
            problem = ioh.wrap_problem(
                lambda x, c=costs: next(c), name=env_id, dimension=dims[env_id],
                instance=int(instance), lb=-1.0, ub=1.0,
            )  # fmt: skip
            problem.attach_logger(logger)
            for _ in range(len(run)):
                problem(np.zeros(dims[env_id]))
            problem.reset()
        logger.close()
    return True


def instance_table(scenarios: list[str], instances: list[int], runs: pd.DataFrame) -> pd.DataFrame:
    """Per scenario and instance: goals, interference of its tasks (action 0), witness known,
    whether action 0 already meets the success rule (an instance is never filtered by it)."""
    from mtof_gym.run.backends import make_evaluator
    from mtof_gym.run.compatibility import interference_table, pair_verdicts
    from mtof_gym.run.evaluators import EnvSpec
    from mtof_gym.scenarios.witness import load_witness

    rows = []
    for env_id, k in itertools.product(scenarios, instances):
        spec = EnvSpec(env_id, {"instance": k, "compatibility": False})
        env = spec.make()
        scenario = env.unwrapped.base_scenario
        with make_evaluator("serial", spec, env=env) as ev:
            verdicts = pair_verdicts(interference_table(ev, scenario))
            action0 = ev.map([np.zeros(env.action_space.shape)])[0]
        solved = runs[(runs["scenario"] == env_id) & (runs["instance"] == k)]["runtime"].notna()
        known = (k == 1 and load_witness(env_id) is not None) or bool(solved.any())
        rows.append(
            {
                "scenario": env_id,
                "instance": k,
                "goals": json.dumps({t.name: list(t.goal) for t in scenario.optimised_tasks}),
                "interference": "; ".join(f"{v['tasks']}: {v['verdict']}" for v in verdicts),
                "witness_known": known,
                "action0_success": bool(action0["success"]),
            }
        )
    return pd.DataFrame(rows)


def _jobs(args) -> list[tuple]:
    """Every (scenario, instance, optimizer, seed), seed by seed and instance by instance: a suite
    stopped early has every optimiser's runs on the same triples."""
    grid = itertools.product(args.seeds, args.instances, args.scenarios, args.optimizers)
    return [(env_id, k, opt, seed) for seed, k, env_id, opt in grid]


def start_spreads(scenarios: list[str], names: list[str], budget: int) -> dict:
    """Per optimiser and scenario, the spread of the first population the suite's runs draw
    (seed 0), as a multiple of the scenario's recommended sigma: the root mean square of the
    samples' coordinates (the start mean is 0). Every optimiser is given that sigma in its
    library's own terms (a nevergrad optimiser as its parametrisation's mutation scale), and this
    shows how far each takes it. No rollout is run."""
    import gymnasium as gym

    from mtof_gym.run.settings import new_optimizer, sigma_vector

    out: dict = {}
    for env_id in scenarios:
        env = gym.make(env_id, compatibility=False)
        base = env.unwrapped
        sigma = float(base.recommended_sigma)
        sigma_vec = sigma_vector(base.parameters.labels, sigma)  # as run_optimization's
        env.close()
        for name in names:
            opt = new_optimizer(
                name, sigma_vec, popsize=POPSIZE, seed=0, updates=updates_for(budget)
            )
            samples = np.asarray(opt.ask(), float)
            out.setdefault(name, {})[env_id] = float(np.sqrt(np.mean(samples**2)) / sigma)
    return out


def complete_triples(runs: pd.DataFrame, optimizers: list[str]) -> pd.DataFrame:
    """The runs of the (scenario, instance, seed) triples every optimiser has finished."""
    triple = ["scenario", "instance", "seed"]
    count = runs.groupby(triple)["optimizer"].transform("nunique")
    return runs[count == len(optimizers)].reset_index(drop=True)


def _progress_line(frame: pd.DataFrame, recorded: bool) -> str:
    """One run's line of the progress log: which run, and its runtime to success or its budget."""
    row = frame.iloc[0]
    run = f"{row['scenario']} instance {int(row['instance'])} {row['optimizer']}"
    run += f" seed {int(row['seed'])}"
    solved = frame["rollouts"][frame["success"]]
    outcome = (
        f"solved at rollout {int(solved.min())}"
        if len(solved)
        else f"not solved in {int(frame['rollouts'].max())} rollouts"
    )
    return f"{run}: {outcome}" + (" (recorded before)" if recorded else "")


def _run_all(args, jobs: list[tuple]) -> list[pd.DataFrame]:
    recorded = recorded_runs(args.out / "suite.csv", args.budget)
    work = [(job, args.out, args.budget, not args.report_only, recorded.get(job)) for job in jobs]
    if args.report_only:
        return [f for f in map(run_one, work) if f is not None]
    if args.ray_address:
        import ray

        ray.init(address=args.ray_address, log_to_driver=False)
        remote = ray.remote(num_cpus=1)(run_one)
        return ray.get([remote.remote(w) for w in work])
    frames = []
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        done = zip(pool.map(run_one, work), (w[-1] is not None for w in work), strict=True)
        for k, (frame, was_recorded) in enumerate(done, 1):
            frames.append(frame)
            print(f"[{k}/{len(work)}] {_progress_line(frame, was_recorded)}", file=sys.stderr)
    return frames


def _check(parser: argparse.ArgumentParser, args) -> None:
    """Stop with a usage error naming the bad value before any run starts."""
    from mtof_gym.errors import OptimizationError
    from mtof_gym.run.settings import check_env_id
    from optimizers import check_name

    if args.budget < 1:
        parser.error(f"--budget {args.budget}: expected a number of rollouts >= 1")
    if args.workers < 1:
        parser.error(f"--workers {args.workers}: expected a number of processes >= 1")
    for k in args.instances:
        if k < 1:
            parser.error(f"--instances {k}: expected integers >= 1 (1: the shipped instance)")
    for seed in args.seeds:
        if seed < 0:
            parser.error(f"--seeds {seed}: expected integers >= 0")
    for name in args.optimizers:
        try:
            check_name(name)
        except ValueError as err:
            parser.error(f"--optimizers: {err}")
    for env_id in args.scenarios:
        try:
            check_env_id(env_id)
        except OptimizationError as err:
            parser.error(f"--scenarios: {err}")


def options(argv: list[str] | None = None) -> argparse.Namespace:
    """The command line's options, with the defaults of the full suite or of ``--quick`` filled
    in and every value checked (a usage error names a bad one)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a laptop check (see the docstring)")
    parser.add_argument("--scenarios", nargs="+", default=None, help="default: the graded ones")
    parser.add_argument("--instances", nargs="+", type=int, help="default 1 2 3 (--quick: 1)")
    parser.add_argument("--optimizers", nargs="+", help="default: all five (--quick: three)")
    parser.add_argument("--seeds", nargs="+", type=int, help="default 0 1 2 (--quick: 0 1)")
    parser.add_argument("--budget", type=int, help="rollouts per run, at least (default 300; 60)")
    parser.add_argument("--workers", type=int, default=2, help="runs in parallel")
    parser.add_argument("--ray-address", default=None, help="run the runs on a Ray cluster")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument(
        "--report-only", action="store_true",
        help="run nothing: report the finished runs (a suite stopped early, to resume later)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    # --quick changes the defaults only: an option given on the command line is kept
    defaults = (
        {"instances": [1], "seeds": [0, 1], "budget": 60, "optimizers": ["pibb", "cmaes", "random"]}
        if args.quick
        else {
            "instances": [1, 2, 3],
            "seeds": [0, 1, 2],
            "budget": 300,
            "optimizers": list(OPTIMIZERS),
        }
    )
    for name, value in defaults.items():
        if getattr(args, name) is None:
            setattr(args, name, value)
    args.out = args.out or (OUT.with_name("suite_quick") if args.quick else OUT)
    args.scenarios = args.scenarios or graded()
    _check(parser, args)
    return args


def main(argv: list[str] | None = None) -> int:
    args = options(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    jobs = _jobs(args)
    frames = _run_all(args, jobs)
    if not frames:
        print("no finished run to report", file=sys.stderr)
        return 1
    report(args, pd.concat(frames, ignore_index=True), planned=len(jobs))
    return 0


def _aucs(runs: pd.DataFrame, tiers: dict, budget: int) -> dict[str, float]:
    out = {"all": auc(runs["runtime"], budget)}
    for t in TIERS:
        sel = runs["scenario"].map(tiers) == t
        if sel.any():
            out[t] = auc(runs[sel]["runtime"], budget)
    return out


def report(args, evaluations: pd.DataFrame, planned: int) -> dict:
    """Every results file of the suite from its finished runs' evaluations. The ECDFs, their
    areas, the solved fractions and the tests use the triples every optimiser finished."""
    import gymnasium as gym

    import mtof_gym  # noqa: F401

    meta = {"versions": versions(), "cpu": versions()["cpu"]}
    budget = 1 + updates_for(args.budget) * (POPSIZE + 1)
    all_runs = runs_table(evaluations, budget)
    runs = complete_triples(all_runs, args.optimizers)
    tiers = tiers_of(sorted(set(all_runs["scenario"])))
    write_csv(evaluations, args.out / "suite.csv", meta)
    write_csv(all_runs, args.out / "runs.csv", meta)
    write_csv(ert(all_runs), args.out / "ert.csv", meta)
    write_csv(
        instance_table(args.scenarios, args.instances, all_runs), args.out / "instances.csv", meta
    )
    plot_ecdf(runs, tiers, budget, args.out / "ecdf.png")
    dims = {}
    for s in tiers:
        env = gym.make(s, compatibility=False)
        dims[s] = int(env.action_space.shape[0])
        env.close()
    budgets = [b for b in REPORT_BUDGETS if b < budget] + [budget]
    summary = {
        **meta,
        "settings": {k: getattr(args, k) for k in ("instances", "optimizers", "seeds", "budget")},
        "budget_rollouts": budget,
        "runs_planned": planned,
        "runs_finished": len(all_runs),
        # Finished runs per machine: a resumed suite may mix them, and the costs of one action
        # differ between CPUs in their last digits (more where a balance term is declared).
        "runs_per_platform": {
            str(k): int(v) for k, v in all_runs["platform"].value_counts().items()
        },
        "complete_triples": int(runs[["scenario", "instance", "seed"]].drop_duplicates().shape[0]),
        # The episodes' own wall time: what the suite costs on one core, resumes included.
        "cpu_hours": float(evaluations["wall_time"].sum() / 3600),
        "scenarios": {s: tiers[s] for s in tiers},
        "auc": {opt: _aucs(g, tiers, budget) for opt, g in runs.groupby("optimizer", sort=False)},
        "solved_fraction": {
            opt: {str(b): float((g["runtime"].fillna(np.inf) <= b).mean()) for b in budgets}
            for opt, g in runs.groupby("optimizer", sort=False)
        },
        "tests": pairwise_tests(runs, budgets),
        "ioh_log": ioh_log(evaluations, args.out / "ioh", dims),
        "start_spread_over_sigma": start_spreads(sorted(tiers), args.optimizers, args.budget),
    }
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    for opt, value in summary["auc"].items():
        print(f"{opt}: ECDF area {value['all']:.3f}, solved {summary['solved_fraction'][opt]}")
    return summary


if __name__ == "__main__":
    sys.exit(main())
