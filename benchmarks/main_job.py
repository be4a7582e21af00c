"""README command 1, measured: ``mtof optimize`` on its defaults, on 5 seeds, as a newcomer runs it.

For each of test case 1 (``MTOF-Configuration-v2``), test case 2 without deactivation
(``MTOF-Workspace-v2``: the right palm attained at its 3 s end time) and with it
(``MTOF-WorkspaceDeactivation-v2``: both palms), and each seed: ``mtof optimize ID --seed S``
with every other option at its default (the optimiser, its settings and its budget as
``benchmarks/defaults.py`` chose them; 2 workers on this 2-core machine), then from the run's
files: whether its result meets the success rule, after how many rollouts and how many seconds
(the wall time of the whole command, the process start included), the result's times to reach
and final errors, and the line the command printed.

The files go to ``benchmarks/results/main_job/``: ``main_job.json`` (every run, and per
scenario the successes and the median wall time to success); the README's figures for the main
job come from it. Runs are resumable: a finished run is read, not run again (``--force`` to redo).

    python benchmarks/main_job.py [--ids ID ...] [--seeds 0 1 2 3 4]
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

from mtof_gym.run.provenance import versions
from mtof_gym.run.readers import load_checkpoint, read_json

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "main_job"
RUNS = ROOT / "runs" / "main_job"
IDS = ("MTOF-Configuration-v2", "MTOF-Workspace-v2", "MTOF-WorkspaceDeactivation-v2")
SEEDS = (0, 1, 2, 3, 4)


def run_one(env_id: str, seed: int, force: bool) -> dict:
    """One ``mtof optimize`` on its defaults; its row."""
    out = RUNS / f"{env_id}-s{seed}"
    if force and out.exists():
        shutil.rmtree(out)
    command = ["mtof", "optimize", env_id, "--seed", str(seed), "--out", str(out)]
    command += ["--no-render", "--quiet"]
    t0 = time.perf_counter()
    proc = subprocess.run(command, capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t0
    params = read_json(out / "params.json")
    checkpoint = load_checkpoint(out)
    record = params["record"]
    return {
        "id": env_id,
        "seed": seed,
        "command": " ".join(command[:4]),
        "success": bool(params["success"]),
        "rollouts": int(checkpoint["evaluations"]),
        "rollouts_to_success": params["evaluation"] if params["success"] else None,
        "wall_s": wall,
        "stop_reason": proc.stdout.splitlines()[0].split(":")[0],
        "initial_cost": checkpoint["initial_cost"],
        "result_cost": params["cost"],
        "time_to_reach": record.get("time_to_reach"),
        "final_errors": record.get("final_errors"),
        "printed": proc.stdout.splitlines(),
    }


def summarise(rows: list[dict]) -> dict:
    """Per scenario: successes of runs, and the median wall time and rollouts to success."""
    out = {}
    for env_id in dict.fromkeys(r["id"] for r in rows):
        mine = [r for r in rows if r["id"] == env_id]
        won = [r for r in mine if r["success"]]
        out[env_id] = {
            "runs": len(mine),
            "successes": len(won),
            "median_wall_s_to_success": statistics.median(r["wall_s"] for r in won)
            if won
            else None,
            "median_rollouts_to_success": statistics.median(r["rollouts_to_success"] for r in won)
            if won
            else None,
        }
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ids", nargs="+", default=list(IDS))
    parser.add_argument("--seeds", nargs="+", type=int, default=list(SEEDS))
    parser.add_argument("--force", action="store_true", help="run finished runs again")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "main_job.json"
    old = json.loads(path.read_text())["runs"] if path.is_file() else []
    keep = {(r["id"], r["seed"]): r for r in old}
    for env_id in args.ids:
        for seed in args.seeds:
            if (env_id, seed) in keep and not args.force:
                continue
            row = run_one(env_id, seed, args.force)
            keep[(env_id, seed)] = row
            rows = sorted(keep.values(), key=lambda r: (IDS.index(r["id"]), r["seed"]))
            data = {"summary": summarise(rows), "runs": rows, "versions": versions()}
            path.write_text(json.dumps(data, indent=1) + "\n")
            print(f"{env_id} seed {seed}: {row['printed'][0]}", file=sys.stderr)
    rows = sorted(keep.values(), key=lambda r: (IDS.index(r["id"]), r["seed"]))
    print(json.dumps(summarise(rows), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
