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
cheapest 5 % against all, the episodes). The held-out measurement (instance 1, v2 ids) comes
after the rule's choice, with other seeds.

    python benchmarks/alignment.py --design [--workers 2] [--scenarios ID ...]
    python benchmarks/alignment.py --choose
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--design", action="store_true", help="run (or resume) the design set")
    parser.add_argument("--choose", action="store_true", help="apply THE WEIGHT RULE")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--scenarios", nargs="*", default=None)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    if args.workers < 1:
        parser.error(f"--workers {args.workers}: expected an integer >= 1")
    if not (args.design or args.choose):
        parser.error("nothing to do: give --design, --choose or both")
    import mtof_gym
    from mtof_gym.scenarios.witness import status

    graded = [i for i in mtof_gym.SCENARIO_IDS if i.endswith("-v1") and status(i) == "graded"]
    scenarios = args.scenarios or graded
    unknown = sorted(set(scenarios) - set(graded))
    if unknown:
        parser.error(f"--scenarios {unknown}: expected graded v1 ids among {graded}")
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
