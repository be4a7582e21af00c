"""Does a scenario's cost point at its success? The design set of issue 31's v2 costs.

THE WEIGHT RULE (written and committed before any episode of the design set ran):

- The v2 cost of every graded scenario is its v1 cost plus ``w`` times the term ``rule``
  (``mtof_gym.cost.rule_shortfall``), one ``w`` for every scenario.
- ``w`` is the smallest of 0.01, 0.03, 0.1, 0.3, 1, 3, 10, 30, 100 at which, on the design set of
  every graded scenario, the AUC (the probability that a success costs less than a failure, ties
  counting half) is at least 0.95; the largest of them if none reaches it in every scenario.
- The design set: instances 2 and 3 of every graded v1 scenario (never instance 1, which the
  held-out measurement uses), per instance 100 seeded Gaussian actions at the scenario's
  recommended sigma and every rollout of one CMA-ES run on the v1 cost (the package's
  ``cmaes``, seed ``crc32(id) + instance``, started at action 0 with the recommended sigma,
  whole populations until at least 100 rollouts). Every episode's
  v1 terms, ``rule`` and outcome are kept, so the v2 cost of any ``w`` is computed from the file.

``--design`` runs the design set (resuming from ``design.csv``); ``--choose`` applies THE WEIGHT
RULE to it and writes ``design.json`` (per ``w`` and scenario: the AUC, the successes among the
cheapest 5 % against all, the episodes). The rule chose w = 0.1; the v2 scenario files weight
``rule`` by it.

THE HELD-OUT MEASUREMENT (written and committed, with the v2 files, before any episode of it ran):

- The held-out set of every graded v2 scenario, on its instance 1 (which the design set never
  touched): the difficulty sample's 500 seeded actions (``benchmarks/difficulty.py``'s
  ``action(v1 id, i, recommended sigma)``, i = 0..499, the actions of
  ``benchmarks/results/difficulty/``) and every rollout of 3 runs of CMA-ES (the package's
  ``cmaes``, default popsize, whole populations until at least 100 rollouts) and 3 of PI^BB
  (``pibb``, popsize 10, 10 updates: 100 rollouts), each started at action 0 with the
  recommended sigma on the v2 cost, seeds ``HELDOUT_SEEDS`` (1000, 1001, 1002; the design
  set's seeds were ``crc32(id) + 2`` and ``+ 3``).
- Per scenario: the AUC on the v2 cost with a 95 % interval (2000 bootstrap resamples of the
  successes and of the failures, seed 0), the share of successes among the cheapest 5 %
  against the share overall, and over the runs that found a success, how many have a success
  as their lowest-cost rollout.
- A scenario passes if its AUC is at least 0.9 and at least 90 % of its runs that found a
  success have a success as their lowest-cost rollout (a scenario none of whose runs found a
  success is judged on its AUC alone, and says so). A scenario that fails leaves the graded
  set, with its numbers published.

``--heldout`` runs it (resuming from ``heldout.csv``); ``--judge`` writes ``alignment.json``.

    python benchmarks/alignment.py --design [--workers 2] [--scenarios ID ...]
    python benchmarks/alignment.py --choose
    python benchmarks/alignment.py --heldout [--workers 2]
    python benchmarks/alignment.py --judge
"""

from __future__ import annotations

import argparse
import json
import sys
import zlib
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "alignment"
WEIGHTS = (0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0)
TARGET_AUC = 0.95
DESIGN_INSTANCES = (2, 3)
N_RANDOM, CMA_ROLLOUTS = 100, 100
HELDOUT_SEEDS = (1000, 1001, 1002)
HELDOUT_RANDOM, HELDOUT_ROLLOUTS, PIBB_POPSIZE = 500, 100, 10
PASS_AUC, PASS_LOWEST = 0.9, 0.9


def auc(costs: np.ndarray, success: np.ndarray) -> float:
    """P(a success costs less than a failure), ties counting half; NaN without both kinds."""
    costs, success = np.asarray(costs, float), np.asarray(success, bool)
    win, lose = costs[success], costs[~success]
    if win.size == 0 or lose.size == 0:
        return float("nan")
    less = (win[:, None] < lose[None, :]).sum() + 0.5 * (win[:, None] == lose[None, :]).sum()
    return float(less / (win.size * lose.size))


def cheapest_share(costs: np.ndarray, success: np.ndarray, q: float = 0.05) -> float:
    """The share of successes among the cheapest ``q`` of the episodes (at least one)."""
    order = np.argsort(np.asarray(costs, float), kind="stable")
    k = max(1, round(q * len(order)))
    return float(np.asarray(success, bool)[order[:k]].mean())


def v2_cost(rows: pd.DataFrame, w: float) -> np.ndarray:
    """Each episode's v1 cost plus ``w`` times its ``rule`` term."""
    return rows["cost_v1"].to_numpy() + w * rows["rule"].to_numpy()


def choose(rows: pd.DataFrame) -> dict:
    """THE WEIGHT RULE on the design set ``rows``."""
    table = {}
    for w in (0.0, *WEIGHTS):  # 0: the v1 cost itself, for comparison
        per = {}
        for scenario, group in rows.groupby("scenario"):
            costs, ok = v2_cost(group, w), group["success"].to_numpy(bool)
            per[scenario] = {
                "auc": auc(costs, ok),
                "cheapest_5pct_success_share": cheapest_share(costs, ok),
                "success_share": float(ok.mean()),
                "episodes": len(group),
                "successes": int(ok.sum()),
            }
        table[w] = per
    passing = [w for w in WEIGHTS if all(v["auc"] >= TARGET_AUC for v in table[w].values())]
    chosen = passing[0] if passing else WEIGHTS[-1]
    v1 = table.pop(0.0)
    return {"chosen_w": chosen, "reached_target": bool(passing), "v1": v1, "table": table}


def _job(job: tuple[str, int, str]) -> list[dict]:
    """One instance's random actions or its CMA-ES run (in a worker)."""
    import gymnasium as gym

    import mtof_gym  # noqa: F401
    import optimizers

    env_id, instance, kind = job
    probe = gym.make(env_id, instance=instance, compatibility=False)
    v1 = dict(probe.unwrapped.scenario.cost_weights)
    probe.close()
    env = gym.make(env_id, instance=instance, compatibility=False, cost={**v1, "rule": 0.0})
    env.reset(seed=0)
    sigma, dim = env.unwrapped.recommended_sigma, env.action_space.shape[0]
    rows: list[dict] = []

    def episode(action: np.ndarray, source: str, k: int) -> float:
        _, _, _, _, info = env.step(np.asarray(action, dtype=float))
        rows.append({
            "scenario": env_id, "instance": instance, "source": source, "k": k,
            "success": bool(info["success"]), "ending": info["termination_reason"] or "complete",
            "cost_v1": float(info["cost"]), "rule": float(info["cost_terms"]["rule"]),
            **{f"term_{n}": float(v) for n, v in info["cost_terms"].items() if n != "rule"},
            "rule_errors": json.dumps(info["rule_errors"], sort_keys=True),
        })  # fmt: skip
        return float(info["cost"])

    if kind == "random":
        for i in range(N_RANDOM):
            seed = [zlib.crc32(env_id.encode()), instance, i]
            z = np.random.default_rng(seed).normal(size=dim)
            episode(np.clip(sigma * z, -1.0, 1.0), "random", i)
    else:
        seed = zlib.crc32(env_id.encode()) + instance
        opt = optimizers.make("cmaes", mean=np.zeros(dim), sigma=sigma, seed=seed)
        while len(rows) < CMA_ROLLOUTS and not opt.stop():
            samples = opt.ask()  # the env clips to the action box (and says so)
            opt.tell(samples, [episode(x, "cmaes", len(rows)) for x in samples])
    env.close()
    return rows


def design(scenarios: list[str], workers: int, out: Path) -> pd.DataFrame:
    """Run (or resume) the design set; returns every row so far."""
    path = out / "design.csv"
    done = pd.read_csv(path) if path.is_file() else pd.DataFrame()
    have = set() if done.empty else set(zip(done.scenario, done.instance, done.source, strict=True))
    jobs = [
        (s, i, kind)
        for s in scenarios
        for i in DESIGN_INSTANCES
        for kind in ("random", "cmaes")
        if (s, i, kind) not in have
    ]
    out.mkdir(parents=True, exist_ok=True)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for k, rows in enumerate(pool.map(_job, jobs), 1):
            frame = pd.DataFrame(rows)
            frame.to_csv(path, mode="a", header=not path.is_file(), index=False)
            print(f"[{k}/{len(jobs)}] {rows[0]['scenario']} {rows[0]['instance']} "
                  f"{rows[0]['source']}: {len(rows)} episodes", file=sys.stderr)  # fmt: skip
    return pd.read_csv(path)


def _heldout_job(job: tuple[str, str, int]) -> list[dict]:
    """One held-out job (in a worker): a chunk of 100 of the difficulty sample's actions
    (``seed`` is the chunk's first index), or one optimiser run with seed ``seed``."""
    import gymnasium as gym

    import mtof_gym
    import optimizers

    env_id, kind, seed = job
    v1_id = env_id[: -len("-v2")] + "-v1"
    env = gym.make(env_id, compatibility=False)
    env.reset(seed=0)
    sigma, dim = env.unwrapped.recommended_sigma, env.action_space.shape[0]
    assert mtof_gym.load_scenario(v1_id).recommended_sigma == sigma
    run = "random" if kind == "random" else f"{kind}-s{seed}"
    rows: list[dict] = []

    def episode(action: np.ndarray, k: int) -> float:
        _, _, _, _, info = env.step(np.asarray(action, dtype=float))
        rows.append({
            "scenario": env_id, "run": run, "k": k,
            "success": bool(info["success"]), "ending": info["termination_reason"] or "complete",
            "cost": float(info["cost"]), "rule": float(info["cost_terms"]["rule"]),
            **{f"term_{n}": float(v) for n, v in info["cost_terms"].items()},
        })  # fmt: skip
        return float(info["cost"])

    if kind == "random":
        for i in range(seed, seed + 100):
            z = np.random.default_rng([zlib.crc32(v1_id.encode()), i]).normal(size=dim)
            episode(np.clip(sigma * z, -1.0, 1.0), i)  # difficulty.py's action(v1_id, i, sigma)
    else:
        popsize = PIBB_POPSIZE if kind == "pibb" else None
        opt = optimizers.make(kind, mean=np.zeros(dim), sigma=sigma, seed=seed, popsize=popsize)
        while len(rows) < HELDOUT_ROLLOUTS and not opt.stop():
            samples = opt.ask()  # the env clips to the action box (and says so)
            opt.tell(samples, [episode(x, len(rows)) for x in samples])
    env.close()
    return rows


def heldout(scenarios: list[str], workers: int, out: Path) -> pd.DataFrame:
    """Run (or resume) THE HELD-OUT MEASUREMENT; returns every row so far."""
    path = out / "heldout.csv"
    done = pd.read_csv(path) if path.is_file() else pd.DataFrame()
    have = set()
    if not done.empty:
        random = done[done.run == "random"]
        chunks = zip(random.scenario, random.k // 100 * 100, strict=True)
        have = {(s, "random", int(c)) for s, c in chunks}
        runs = set(zip(done.scenario, done.run, strict=True)) - {
            (s, "random") for s in done.scenario
        }
        have |= {(s, r.split("-s")[0], int(r.split("-s")[1])) for s, r in runs}
    jobs = [
        (s, kind, seed)
        for kind, seeds in (
            ("random", range(0, HELDOUT_RANDOM, 100)),
            ("cmaes", HELDOUT_SEEDS),
            ("pibb", HELDOUT_SEEDS),
        )
        for seed in seeds
        for s in scenarios
        if (s, kind, seed) not in have
    ]
    out.mkdir(parents=True, exist_ok=True)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for k, rows in enumerate(pool.map(_heldout_job, jobs), 1):
            pd.DataFrame(rows).to_csv(path, mode="a", header=not path.is_file(), index=False)
            print(f"[{k}/{len(jobs)}] {rows[0]['scenario']} {rows[0]['run']} from "
                  f"{rows[0]['k']}: {len(rows)} episodes", file=sys.stderr)  # fmt: skip
    return pd.read_csv(path)


def auc_interval(costs, success, n: int = 2000, seed: int = 0) -> tuple[float, float]:
    """A 95 % bootstrap interval of :func:`auc` (successes and failures resampled apart)."""
    costs, success = np.asarray(costs, float), np.asarray(success, bool)
    win, lose = costs[success], costs[~success]
    if win.size == 0 or lose.size == 0:
        return (float("nan"), float("nan"))
    rng = np.random.default_rng(seed)
    values = []
    for _ in range(n):
        w, ls = rng.choice(win, win.size), rng.choice(lose, lose.size)
        values.append(auc(np.r_[w, ls], np.r_[np.ones(w.size, bool), np.zeros(ls.size, bool)]))
    return (float(np.quantile(values, 0.025)), float(np.quantile(values, 0.975)))


def judge(rows: pd.DataFrame) -> dict:
    """THE HELD-OUT MEASUREMENT's figures and verdict per scenario."""
    out = {}
    for scenario, group in rows.groupby("scenario"):
        costs, ok = group["cost"].to_numpy(), group["success"].to_numpy(bool)
        runs = {}
        for run, r in group[group.run != "random"].groupby("run"):
            lowest = r.sort_values("cost", kind="stable").iloc[0]
            runs[run] = {
                "rollouts": len(r),
                "found_success": bool(r.success.any()),
                "first_success": int(r[r.success].k.min()) if r.success.any() else None,
                "lowest_cost": float(lowest.cost),
                "lowest_is_success": bool(lowest.success),
            }
        found = [v for v in runs.values() if v["found_success"]]
        lowest_share = (
            sum(v["lowest_is_success"] for v in found) / len(found) if found else float("nan")
        )
        a = auc(costs, ok)
        passed = bool(a >= PASS_AUC and (not found or lowest_share >= PASS_LOWEST))
        out[scenario] = {
            "episodes": len(group),
            "successes": int(ok.sum()),
            "success_share": float(ok.mean()),
            "auc": a,
            "auc_95": auc_interval(costs, ok),
            "cheapest_5pct_success_share": cheapest_share(costs, ok),
            "random_successes": int(group[group.run == "random"].success.sum()),
            "runs": runs,
            "runs_with_a_success": len(found),
            "lowest_is_success_share": lowest_share,
            "judged_on_auc_alone": not found,
            "passes": passed,
        }
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--design", action="store_true", help="run (or resume) the design set")
    parser.add_argument("--choose", action="store_true", help="apply THE WEIGHT RULE")
    parser.add_argument("--heldout", action="store_true", help="run THE HELD-OUT MEASUREMENT")
    parser.add_argument("--judge", action="store_true", help="write alignment.json")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--scenarios", nargs="*", default=None)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    if args.workers < 1:
        parser.error(f"--workers {args.workers}: expected an integer >= 1")
    if not (args.design or args.choose or args.heldout or args.judge):
        parser.error("nothing to do: give --design, --choose, --heldout or --judge")
    import mtof_gym
    from mtof_gym.scenarios.witness import status

    graded = [i for i in mtof_gym.SCENARIO_IDS if i.endswith("-v1") and status(i) == "graded"]
    # The held-out set is the graded set as it stood before its verdict: a scenario the
    # measurement failed ("misaligned") is still judged, so the file is the same on a re-run.
    graded_v2 = [
        i for i in mtof_gym.CURRENT_IDS
        if i.endswith("-v2") and status(i) in ("graded", "misaligned")
    ]  # fmt: skip
    if args.heldout or args.judge:
        graded = graded_v2
    scenarios = args.scenarios or graded
    unknown = sorted(set(scenarios) - set(graded))
    if unknown:
        parser.error(f"--scenarios {unknown}: expected graded ids among {graded}")
    if (args.heldout or args.judge) and (args.design or args.choose):
        parser.error("--heldout/--judge (v2 ids) and --design/--choose (v1 ids) run apart")
    if args.design:
        design(scenarios, args.workers, args.out)
    if args.choose:
        rows = pd.read_csv(args.out / "design.csv")
        result = {"rule": __doc__.split("THE WEIGHT RULE")[1].split("``--design``")[0].strip()}
        result.update(choose(rows))
        (args.out / "design.json").write_text(json.dumps(result, indent=1) + "\n")
        print(f"chosen w = {result['chosen_w']} (AUC >= {TARGET_AUC} everywhere: "
              f"{result['reached_target']})")  # fmt: skip
        for scenario, v in result["table"][result["chosen_w"]].items():
            print(
                f"  {scenario}: AUC {v['auc']:.3f}, cheapest 5 % "
                f"{v['cheapest_5pct_success_share']:.0%} successes against "
                f"{v['success_share']:.1%} overall ({v['successes']} of {v['episodes']})"
            )
    if args.heldout:
        heldout(scenarios, args.workers, args.out)
    if args.judge:
        rows = pd.read_csv(args.out / "heldout.csv")
        doc = __doc__.split("THE HELD-OUT MEASUREMENT")[1].split("``--heldout``")[0].strip()
        result = {"rule": doc, "scenarios": judge(rows)}
        (args.out / "alignment.json").write_text(json.dumps(result, indent=1) + "\n")
        for scenario, v in result["scenarios"].items():
            print(
                f"{scenario}: AUC {v['auc']:.3f} [{v['auc_95'][0]:.3f}, {v['auc_95'][1]:.3f}], "
                f"cheapest 5 % {v['cheapest_5pct_success_share']:.0%} successes against "
                f"{v['success_share']:.1%}; lowest-cost rollout a success in "
                f"{v['lowest_is_success_share']:.0%} of {v['runs_with_a_success']} runs: "
                f"{'passes' if v['passes'] else 'FAILS'}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
