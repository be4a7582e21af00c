"""The Python examples of the README and docs/ run as written.

The blocks of one page run in order in one namespace (a later block may use an earlier one's
names). A block right after ``<!-- example: skip (why) -->`` is not run (a sketch); one after
``<!-- example: slow (why) -->`` runs with the slow tests only.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from helpers import REPO_ROOT as ROOT

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(
    r"(?:<!-- example: (?P<tag>skip|slow)[^>]*-->\n)?```python\n(?P<code>.*?)```", re.S
)


def _blocks(page: Path) -> list[tuple[str | None, str]]:
    return [(m["tag"], m["code"]) for m in BLOCK.finditer(page.read_text(encoding="utf-8"))]


def _run(page: Path, slow: bool, monkeypatch, tmp_path) -> int:
    monkeypatch.chdir(tmp_path)  # whatever an example writes lands here
    namespace: dict = {"__name__": "__docs_example__"}
    ran = 0
    for number, (tag, code) in enumerate(_blocks(page), 1):
        if tag == "skip" or (tag == "slow" and not slow):
            continue
        exec(compile(code, f"{page.name}, block {number}", "exec"), namespace)
        ran += 1
    return ran


@pytest.mark.parametrize("page", [p for p in PAGES if _blocks(p)], ids=lambda p: p.name)
def test_the_examples_of_a_page_run(page, monkeypatch, tmp_path):
    assert _run(page, False, monkeypatch, tmp_path) > 0


@pytest.mark.slow
@pytest.mark.parametrize(
    "page", [p for p in PAGES if any(t == "slow" for t, _ in _blocks(p))], ids=lambda p: p.name
)
def test_the_slow_examples_run_too(page, monkeypatch, tmp_path):
    assert _run(page, True, monkeypatch, tmp_path) > 0
