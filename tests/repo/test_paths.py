"""Every path a comment, a docstring, a doc or a TOML file names exists (or, for a run's output,
is one a benchmark script declares in benchmarks/README.md)."""

from __future__ import annotations

import re

from helpers import REPO_ROOT as ROOT

FOLDERS = ("mtof_gym", "optimizers", "envs", "docs", "benchmarks", "tests", "examples", ".ci")
#: A repository path: a top folder, then path characters, ending on a word character or "/".
PATH = re.compile(r"(?<![\w./-])((?:" + "|".join(map(re.escape, FOLDERS)) + r")/[\w./-]*[\w/])")
#: Generated (and checked by its own test) or history: names what was, by design.
SKIPPED = {"docs/results.md", "CHANGELOG.md"}


def _texts():
    files = [ROOT / "README.md"]
    for folder in FOLDERS:
        files += [p for p in (ROOT / folder).rglob("*") if p.suffix in (".py", ".md", ".toml")]
    for path in files:
        rel = path.relative_to(ROOT).as_posix()
        if rel not in SKIPPED and ".venv" not in path.parts:
            yield rel, path.read_text(encoding="utf-8")


def _declared_outputs() -> set[str]:
    """The output folders benchmarks/README.md declares (``results/<folder>/``)."""
    text = (ROOT / "benchmarks" / "README.md").read_text()
    return {f"benchmarks/results/{m}" for m in re.findall(r"results/([\w-]+)/?", text)}


def _exists(path: str, after: str, outputs: set[str]) -> bool:
    if path.startswith("mtof_gym/envs"):  # envs/ is installed as mtof_gym/envs/
        path = path.replace("mtof_gym/envs", "envs", 1)
    if after.startswith("*"):
        return any(ROOT.glob(path + "*"))
    if (ROOT / path).exists() or (ROOT / (path + ".py")).exists():  # a module named by path
        return True
    return any(path == o or path.startswith(o + "/") for o in outputs)


def test_every_named_path_exists():
    outputs = _declared_outputs()
    dangling = []
    for rel, text in _texts():
        for number, line in enumerate(text.splitlines(), 1):
            if "since removed" in line:  # a comment saying what was there
                continue
            writes = "--out" in line or "default=" in line  # a script's output, written when run
            for match in PATH.finditer(line):
                path = match.group(1).rstrip(".")
                if writes and path.endswith(".json"):
                    continue
                if not _exists(path, line[match.end() :], outputs):
                    dangling.append(f"{rel}:{number}: {path}")
    assert dangling == []
