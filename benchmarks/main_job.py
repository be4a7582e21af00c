"""README command 1, measured: ``mtof optimize`` on test case 1 with its defaults, as a newcomer
runs it (PI^BB, 15 updates of 8, the scenario's recommended sigma, 2 workers, the restore step).

The run's directory and ``summary.json`` (its wall time, the cost and outcome of the fitted tasks
and of the final mean, the run's result, and of the restored mean, with the machine and the
software versions) go to ``benchmarks/results/main_job/``: the README's figures for the main
job come from that file.

    python benchmarks/main_job.py [--id MTOF-Configuration-v1]
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

from mtof_gym.run.provenance import versions

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "main_job"
KEEP = (
    "cost", "success", "compatible", "final_errors", "errors_at_end_time", "time_to_reach",
    "goals_reached", "termination_reason",
)  # fmt: skip


def _evaluate(env_id: str, params: Path, extra: list[str]) -> dict:
    out = subprocess.run(
        ["mtof", "evaluate", env_id, "--params", str(params), "--json", *extra],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    return json.loads(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--id", default="MTOF-Configuration-v1")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    run = args.out / "run"
    if run.exists():
        shutil.rmtree(run)
    args.out.mkdir(parents=True, exist_ok=True)
    command = ["mtof", "optimize", args.id, "--out", str(run), "--no-render", "--quiet"]
    t0 = time.perf_counter()
    proc = subprocess.run(command, capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t0
    result = _evaluate(args.id, run, [])
    restored = _evaluate(args.id, run / "restored.json", [])["after"]
    summary = {
        "command": "mtof optimize " + args.id,
        "printed": proc.stdout.splitlines()[0],
        "wall_s": wall,
        "fitted": {k: result["before"][k] for k in KEEP},
        "final_mean": {k: result["after"][k] for k in KEEP},
        "restored_mean": {k: restored[k] for k in KEEP},
        "versions": versions(),
        "cpu": versions()["cpu"],
    }
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps({k: summary[k] for k in ("wall_s", "final_mean")}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
