"""The results page: ``benchmarks/report.py`` writes it from the result files alone, and the
committed page is what it writes (so no number on it drifts from the file behind it)."""

from __future__ import annotations

import subprocess
import sys

from helpers import REPO_ROOT as ROOT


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


def test_benchmarks_readme_lists_every_script_and_every_results_folder_has_its_writer():
    bench = ROOT / "benchmarks"
    table = (bench / "README.md").read_text()
    scripts = sorted(p for p in bench.iterdir() if p.suffix in {".py", ".sh"})
    assert scripts
    unlisted = [p.name for p in scripts if f"| `{p.name}` |" not in table]
    assert not unlisted, f"benchmarks/README.md does not list {unlisted}"
    sources = {p.name: p.read_text() for p in scripts}
    for folder in sorted(p for p in (bench / "results").iterdir() if p.is_dir()):
        assert f"`results/{folder.name}/`" in table, f"benchmarks/README.md: results/{folder.name}/"
        writers = [n for n, text in sources.items() if f'"{folder.name}"' in text]
        assert writers, f"no script of benchmarks/ names benchmarks/results/{folder.name}/"
