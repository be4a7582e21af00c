"""The results page: ``benchmarks/report.py`` writes it from the result files alone, and the
committed page is what it writes (so no number on it drifts from the file behind it)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_docs_results_md_is_what_the_report_script_writes():
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "report.py"), "--check"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, (
        "docs/results.md differs from what benchmarks/report.py writes: run it and commit"
        f" ({proc.stderr})"
    )
