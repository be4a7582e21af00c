"""Find a witness for every scenario: an action that meets its success rule with margin.

For each scenario id (default: every current id, then every legacy id), in order:

1. action 0 is evaluated (a scenario whose action 0 already succeeds is a tutorial);
2. every committed optimised solution of that id (``benchmarks/results/**/params.json``) is
   replayed on the id's own env;
3. if none is a witness: PI^BB (popsize 8, the scenario's recommended sigma, seed 0; the
   paper's optimiser, which found such solutions on v0) searches from action 0 with a cost that
   asks for the margins, ``eq10 + punctuality + 0.02 balance``, its samples and its mean after
   each update evaluated, for at most ``--budget`` rollouts (not for legacy ids, which get only
   steps 1 and 2). (A first version searched with CMA-ES at popsize 8, whose best sample did not
   improve in 104 rollouts on MTOF-Configuration-v1.)

The first action that meets :func:`mtof_gym.scenarios.witness.meets_margin` on the id's own env
(needed goals within 1.5 cm where the rule looks, no failed QP, centre of pressure 1 cm inside
the feet) is written to ``envs/witnesses/<id>.json`` with its record and how it was found; an id
without one stays open. Existing witnesses are replayed, not searched again (``--force`` to
redo).

    python benchmarks/witnesses.py [--ids ID ...] [--budget 400] [--workers 2] [--force]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

import optimizers
from mtof_gym.run.evaluators import EnvSpec, make_evaluator
from mtof_gym.run.rundir import load_params, plain_json

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "envs" / "witnesses"
SEARCH_COST = {"eq10": 1.0, "punctuality": 1.0, "balance": 0.02}
POPSIZE = 8
KEEP = (
    "cost", "success", "termination_reason", "qp_failures", "support_margin", "final_errors",
    "errors_at_end_time", "time_to_reach", "rule_errors", "goals_reached", "deactivated",
    "compatible",
)  # fmt: skip


def _needed(env_id: str) -> list[str]:
    import mtof_gym

    return list(mtof_gym.load_scenario(env_id).success_goals)


def _witness(env_id, action, record, found_by, action0_success) -> dict:
    return plain_json(
        {
            "id": env_id,
            "action": [float(x) for x in action],
            "record": {k: record[k] for k in KEEP if k in record},
            "action0_success": bool(action0_success),
            "found_by": found_by,
        }
    )


def _committed(env_id: str) -> list[tuple[str, np.ndarray]]:
    out = []
    for params in sorted((ROOT / "benchmarks" / "results").rglob("params.json")):
        action, meta = load_params(params)
        if meta.get("env_id") == env_id:
            out.append((str(params.relative_to(ROOT)), action))
    return out


def _search(env_id: str, evaluator, own, sigma: float, budget: int, needed: list[str]):
    """PI^BB with the search cost; returns (action, record, rollouts) of the first witness."""
    from mtof_gym.scenarios.witness import meets_margin

    dim = own.spec_dim
    opt = optimizers.make(
        "pibb", mean=np.zeros(dim), sigma=sigma, popsize=POPSIZE, seed=0, bounds=(-1.0, 1.0)
    )
    used = 0
    while used < budget and not opt.stop():
        samples = opt.ask()
        records = evaluator.map(list(samples))
        opt.tell(samples, [r["cost"] for r in records])
        mean = opt.mean.copy()
        candidates = [*zip(samples, records, strict=True), (mean, evaluator.map([mean])[0])]
        used += len(candidates)
        for x, r in candidates:
            if r["success"] and r["support_margin"] >= 0.01:
                mine = own.map([x])[0]  # the id's own env (its own cost)
                if not meets_margin(mine, needed):
                    return x, mine, used
        print(f"{env_id}: {used} rollouts, best {opt.best.cost:.4g}", file=sys.stderr)
    return None, None, used


class _Own:
    """The id's own env (serial), for replays."""

    def __init__(self, env_id: str) -> None:
        spec = EnvSpec(env_id, {})
        env = spec.make()
        self.evaluator = make_evaluator("serial", spec, env=env)
        self.spec_dim = int(env.action_space.shape[0])
        self.sigma = float(env.unwrapped.recommended_sigma)

    def map(self, actions):
        return self.evaluator.map(actions)


def find(env_id: str, budget: int, workers: int, search: bool) -> dict | None:
    from mtof_gym.scenarios.witness import meets_margin

    needed = _needed(env_id)
    own = _Own(env_id)
    zero = own.map([np.zeros(own.spec_dim)])[0]
    found_by: dict = {"command": "python benchmarks/witnesses.py --ids " + env_id}
    if not meets_margin(zero, needed):
        return _witness(env_id, np.zeros(own.spec_dim), zero, {**found_by, "how": "action 0"}, True)
    for source, action in _committed(env_id):
        record = own.map([action])[0]
        if not meets_margin(record, needed):
            how = {**found_by, "how": f"committed solution {source}"}
            return _witness(env_id, action, record, how, zero["success"])
    if not search:
        return None
    spec = EnvSpec(env_id, {"cost": SEARCH_COST, "compatibility": False})
    with make_evaluator("process", spec, workers=workers) as evaluator:
        action, record, used = _search(env_id, evaluator, own, own.sigma, budget, needed)
    if action is None:
        print(f"{env_id}: no witness in {used} rollouts: open", file=sys.stderr)
        return None
    how = {
        **found_by,
        "how": "search",
        "optimizer": "pibb",
        "seed": 0,
        "popsize": POPSIZE,
        "sigma": own.sigma,
        "search_cost": SEARCH_COST,
        "budget": budget,
        "rollouts": used,
    }
    return _witness(env_id, action, record, how, zero["success"])


def main(argv: list[str] | None = None) -> int:
    import mtof_gym

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ids", nargs="*", default=list(mtof_gym.SCENARIO_IDS))
    parser.add_argument("--budget", type=int, default=400, help="search rollouts per id")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--force", action="store_true", help="search again where one exists")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    for env_id in args.ids:
        path = args.out / f"{env_id}.json"
        if path.is_file() and not args.force:
            print(f"{env_id}: has a witness ({path.name})")
            continue
        witness = find(env_id, args.budget, args.workers, env_id in mtof_gym.CURRENT_IDS)
        if witness is None:
            print(f"{env_id}: open")
            continue
        path.write_text(json.dumps(witness, indent=1) + "\n")
        print(f"{env_id}: witness ({witness['found_by']['how']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
