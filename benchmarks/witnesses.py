"""Find a witness for every scenario: an action that meets its success rule with margin.

For each scenario id (default: every current id, then every legacy id), in order:

1. action 0 is evaluated (a scenario whose action 0 already succeeds is a tutorial);
2. the previous version's witness (a new version that keeps the old one's rule, as v2 keeps
   v1's, carries it over) and every committed optimised solution of that id
   (``benchmarks/results/**/params.json``, and for a legacy id those of ``--legacy-rev``, the
   last revision before its results were re-run at v1) is replayed on the id's own env (with
   the cost it was optimised on, its own env otherwise: the success rule and the margins do
   not depend on the cost);
3. if none is a witness (current ids only; legacy ids get steps 1 and 2):
   a. PI^BB (popsize 8, the scenario's recommended sigma, seed 0; the paper's optimiser) from
      action 0 on the scenario's own cost, its samples and its mean after each update evaluated,
      for half of ``--budget`` rollouts;
   b. then CMA-ES (pycma, popsize 16, the same sigma, seed 0) from the best action of stage a,
      on the witness's own measure: the needed goals' errors where the success rule looks,
      summed, plus 0.5 for an episode that ends early and the shortfall of the centre of
      pressure's margin under 1 cm, for the other half.

An id left open gets its closest action (by the measure of stage b) kept in
``benchmarks/results/witness_search/<id>.json``, from which a longer search can start
(``--start-from``): nothing a search computed is lost.

The first evaluated action that meets :func:`mtof_gym.scenarios.witness.meets_margin` on the
id's own env (needed goals within 1.5 cm where the rule looks, no failed QP, centre of pressure
1 cm inside the feet) is written to ``envs/witnesses/<id>.json`` with its record and how it was
found; an id without one stays open. Existing witnesses are replayed, not searched again
(``--force`` to redo).

Options for a harder scenario: ``--stages cmaes --search-sigma 0.15 --start-from RUN`` runs
stage b alone, at another sigma, from a committed run's final mean (e.g. the paper reproduction's
eq. 10 run of test case 1), with ``--budget`` rollouts.

(A first version searched with CMA-ES at popsize 8 on ``eq10 + punctuality + 0.02 balance``,
whose best sample did not improve in 104 rollouts on MTOF-Configuration-v1; a second with PI^BB
alone on that cost stalled at 261 rollouts.)

    python benchmarks/witnesses.py [--ids ID ...] [--budget 400] [--workers 2] [--force]
    python benchmarks/witnesses.py --no-search --ids MTOF-Configuration-v2 ...  # carry over
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

import optimizers
from mtof_gym.run.backends import make_evaluator
from mtof_gym.run.evaluators import EnvSpec
from mtof_gym.run.readers import load_params
from mtof_gym.run.rundir import plain_json

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "envs" / "witnesses"
CLOSEST = ROOT / "benchmarks" / "results" / "witness_search"
POPSIZES = {"pibb": 8, "cmaes": 16}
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


#: The revision whose committed results are the v0 ids' optimised solutions.
LEGACY_REV = "b38e701"


def _previous_witness(env_id: str) -> list[tuple[str, np.ndarray]]:
    """(where, action) of the witness of ``env_id``'s previous version, if it has one."""
    import re

    from mtof_gym.scenarios.witness import load_witness

    match = re.match(r"^(.+)-v(\d+)$", env_id)
    if match is None or int(match[2]) == 0:
        return []
    previous = f"{match[1]}-v{int(match[2]) - 1}"
    witness = load_witness(previous)
    if witness is None:
        return []
    return [(f"the witness of {previous}", np.asarray(witness["action"], dtype=float))]


def _committed(env_id: str, rev: str | None) -> list[tuple[str, np.ndarray]]:
    """(where, action) of the previous version's witness and every committed solution of
    ``env_id``: the working tree's, and with ``rev`` that revision's (``git show``)."""
    import subprocess
    import tempfile

    out = _previous_witness(env_id)
    for params in sorted((ROOT / "benchmarks" / "results").rglob("params.json")):
        action, meta = load_params(params, check_scenario=False)
        if meta.get("env_id") == env_id:
            out.append((str(params.relative_to(ROOT)), action))
    if rev is None:
        return out
    names = subprocess.run(
        ["git", "-C", str(ROOT), "ls-tree", "-r", "--name-only", rev, "benchmarks/results"],
        capture_output=True, text=True, check=True,
    ).stdout.split()  # fmt: skip
    for name in (n for n in names if n.endswith("params.json")):
        text = subprocess.run(
            ["git", "-C", str(ROOT), "show", f"{rev}:{name}"],
            capture_output=True, text=True, check=True,
        ).stdout  # fmt: skip
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "params.json"
            path.write_text(text)
            action, meta = load_params(path, check_scenario=False)
        if meta.get("env_id") == env_id:
            out.append((f"{name} at {rev}", action))
    return out


MEASURES = ("sum", "excess")


def witness_measure(record: dict, needed: list[str], kind: str = "sum") -> float:
    """What stage b minimises: the needed goals' errors where the rule looks, summed [m]
    (``kind`` "sum"), or only their excess over the witness margin (``MARGIN_ERROR``, 1.5 cm:
    "excess", zero when every goal meets it), plus 0.5 for an episode that ends early and the
    centre of pressure's shortfall under 1 cm [m]. The sum prefers one goal just missed with
    the others exact to all three within 2 cm; the excess does not."""
    from mtof_gym.scenarios.witness import MARGIN_ERROR

    clipped = [min(record["rule_errors"][n], 1.0) for n in needed]
    if kind == "excess":
        clipped = [max(0.0, e - MARGIN_ERROR) for e in clipped]
    elif kind != "sum":
        raise ValueError(f"measure {kind!r}: expected one of {', '.join(MEASURES)}")
    errors = sum(clipped)
    early = 0.5 if record["termination_reason"] is not None else 0.0
    support = record["support_margin"]
    return float(errors + early + max(0.0, 0.01 - max(support, -1.0)))


def _search(
    stage: str, evaluator, own, start, budget: int, needed: list[str], log: str, sigma: float,
    kind: str = "sum",
):  # fmt: skip
    """One stage; returns (action, record, rollouts, best action) of the first witness found
    (action None if none)."""
    from mtof_gym.scenarios.witness import meets_margin

    opt = optimizers.make(
        stage, mean=np.asarray(start, float), sigma=sigma, popsize=POPSIZES[stage], seed=0,
        bounds=(-1.0, 1.0),
    )  # fmt: skip
    best_x = np.asarray(start, float)  # the start is the closest until a sample beats it
    best, used = witness_measure(evaluator.map([best_x])[0], needed, kind), 1
    while used < budget and not opt.stop():
        samples = opt.ask()
        records = evaluator.map(list(samples))
        if stage == "pibb":
            costs = [r["cost"] for r in records]
        else:
            costs = [witness_measure(r, needed, kind) for r in records]
        opt.tell(samples, costs)
        mean = np.asarray(opt.mean, float).copy()
        candidates = [*zip(samples, records, strict=True), (mean, evaluator.map([mean])[0])]
        used += len(candidates)
        for x, r in candidates:
            score = witness_measure(r, needed, kind)
            if score < best:
                best, best_x = score, np.asarray(x, float)
            if r["success"] and r["support_margin"] >= 0.01 and not meets_margin(r, needed):
                mine = own.map([x])[0]  # the id's own env, its record complete (compatible)
                return np.asarray(x, float), mine, used, best_x
        print(f"{log} {stage}: {used} rollouts, closest {best:.4g}", file=sys.stderr)
    return None, None, used, best_x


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


def find(
    env_id: str, budget: int, workers: int, search: bool, rev: str | None, args
) -> dict | None:
    from mtof_gym.scenarios.witness import meets_margin

    needed = _needed(env_id)
    own = _Own(env_id)
    zero = own.map([np.zeros(own.spec_dim)])[0]
    found_by: dict = {"command": "python benchmarks/witnesses.py " + " ".join(sys.argv[1:])}
    if not meets_margin(zero, needed):
        return _witness(env_id, np.zeros(own.spec_dim), zero, {**found_by, "how": "action 0"}, True)
    for source, action in _committed(env_id, rev):
        record = own.map([action])[0]
        if not meets_margin(record, needed):
            carried = source.startswith("the witness of")
            how = {
                **found_by,
                "how": f"carried over: {source}" if carried else f"committed solution {source}",
            }
            return _witness(env_id, action, record, how, zero["success"])
    if not search:
        return None
    spec = EnvSpec(env_id, {"compatibility": False})
    start, used = np.zeros(own.spec_dim), 0
    if args.start_from is not None:
        start, _ = load_params(args.start_from)
    initial = start.copy()
    sigma = own.sigma if args.search_sigma is None else args.search_sigma
    with make_evaluator("process", spec, workers=workers) as evaluator:
        for stage in args.stages:
            share = budget // len(args.stages)
            action, record, n, start = _search(
                stage, evaluator, own, start, share, needed, env_id, sigma, args.measure
            )
            used += n
            if action is not None:
                how = {
                    **found_by, "how": "search", "stage": stage, "stages": list(args.stages),
                    "seed": 0, "popsize": POPSIZES[stage], "sigma": sigma, "budget": budget,
                    "measure_kind": args.measure,
                    "rollouts": used,
                    "start_from": None if args.start_from is None else str(args.start_from),
                }  # fmt: skip
                return _witness(env_id, action, record, how, zero["success"])
    CLOSEST.mkdir(parents=True, exist_ok=True)
    closest = own.map([start])[0]
    this = {**found_by, "rollouts": used, "sigma": sigma, "measure_kind": args.measure}
    searches = [*_earlier_searches(args.start_from, env_id), this]
    # The kept action is this search's unless it never beat the action it started from.
    this["improved"] = args.start_from is None or not np.array_equal(start, initial)
    (CLOSEST / f"{env_id}.json").write_text(
        json.dumps(
            plain_json(
                {
                    "env_id": env_id,
                    "action": [float(x) for x in start],
                    "measure": witness_measure(closest, needed, args.measure),
                    "measure_kind": args.measure,
                    "record": {k: closest[k] for k in KEEP if k in closest},
                    "found_by": this,
                    "searches": searches,
                    "rollouts_in_all": sum(int(x["rollouts"]) for x in searches),
                }
            ),
            indent=1,
        )
        + "\n"
    )
    print(f"{env_id}: no witness in {used} rollouts: open", file=sys.stderr)
    return None


def _earlier_searches(start_from: Path | None, env_id: str) -> list[dict]:
    """The searches behind a kept closest action a search starts from (its ``searches``, or its
    one ``found_by`` for a record written before they were kept); none for another file."""
    if start_from is None or Path(start_from).suffix != ".json":
        return []
    data = json.loads(Path(start_from).read_text())
    if data.get("env_id") != env_id or "found_by" not in data:
        return []
    return list(data.get("searches", [data["found_by"]]))


def main(argv: list[str] | None = None) -> int:
    import mtof_gym

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ids", nargs="*", default=list(mtof_gym.SCENARIO_IDS))
    parser.add_argument("--budget", type=int, default=400, help="search rollouts per id")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--force", action="store_true", help="search again where one exists")
    parser.add_argument(
        "--legacy-rev", default=LEGACY_REV, help="the revision of the legacy ids' solutions"
    )
    parser.add_argument("--stages", nargs="+", choices=list(POPSIZES), default=["pibb", "cmaes"])
    parser.add_argument("--search-sigma", type=float, default=None, help="default: the scenario's")
    parser.add_argument("--start-from", type=Path, default=None, help="a run to start from")
    parser.add_argument(
        "--measure", choices=MEASURES, default="sum",
        help="what stage b minimises (witness_measure): the errors summed, or their excess over "
        "the witness margin",
    )  # fmt: skip
    parser.add_argument(
        "--no-search", action="store_true", help="replay only (steps 1 and 2): no search"
    )
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    for env_id in args.ids:
        path = args.out / f"{env_id}.json"
        if path.is_file() and not args.force:
            print(f"{env_id}: has a witness ({path.name})")
            continue
        current = env_id in mtof_gym.CURRENT_IDS
        rev = None if current else args.legacy_rev
        search = current and not args.no_search
        witness = find(env_id, args.budget, args.workers, search, rev, args)
        if witness is None:
            print(f"{env_id}: open")
            continue
        path.write_text(json.dumps(witness, indent=1) + "\n")
        print(f"{env_id}: witness ({witness['found_by']['how']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
