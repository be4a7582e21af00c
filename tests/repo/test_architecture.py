"""The house: imports run down the layers, every module of the product is used by the product,
no function is longer than a screen, and importing the package changes nothing in the process."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import REPO_ROOT as ROOT

PACKAGES = ("mtof_gym", "optimizers")
MAX_FUNCTION_LINES = 80


def _modules() -> dict[str, Path]:
    """Dotted name -> file of every module of the two packages (a package is its __init__)."""
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imports(path: Path, name: str) -> set[str]:
    """The package modules ``path`` imports, anywhere in it (lazy imports count)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1])
                base = f"{base}.{node.module}" if node.module else base
            targets = [f"{base}.{a.name}" for a in node.names] + [base]
        for target in targets:
            # The longest package module the import names.
            parts = target.split(".")
            for k in range(len(parts), 0, -1):
                candidate = ".".join(parts[:k])
                if candidate in MODULES:
                    if candidate != name:
                        found.add(candidate)
                    break
    return found


GRAPH = {name: _imports(path, name) for name, path in MODULES.items()}


def _is_parent(a: str, b: str) -> bool:
    return b.startswith(a + ".")


def test_no_import_circle():
    """No module reaches itself through the imports of the package (a package's ``__init__``
    importing its own modules is how it names its public parts, not a circle)."""
    edges = {a: {b for b in bs if not _is_parent(a, b)} for a, bs in GRAPH.items()}
    state: dict[str, int] = {}
    circles = []

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(edges[node]):
            if state.get(nxt) == 1:
                circles.append([*path[path.index(nxt) :], nxt])
            elif nxt not in state:
                visit(nxt, [*path, nxt])
        state[node] = 2

    for node in sorted(edges):
        if node not in state:
            visit(node, [node])
    assert not circles, "import circles: " + "; ".join(" -> ".join(c) for c in circles)


def _entry_points() -> set[str]:
    """Modules named in strings the product uses to load them: the console script and the
    Gymnasium entry points (``"mtof_gym.env:MultiTaskEnv"``)."""
    text = (ROOT / "pyproject.toml").read_text()
    names = set()
    for path in MODULES.values():
        text += path.read_text()
    for name in MODULES:
        if f'"{name}:' in text or f"'{name}:" in text or f'= "{name}:' in text:
            names.add(name)
    return names


def test_every_module_is_used_by_the_product():
    """No module of the packages is imported only by benchmarks or tests."""
    # A package's __init__ runs whenever one of its modules is imported.
    used = set(_entry_points()) | {n for n, p in MODULES.items() if p.name == "__init__.py"}
    for targets in GRAPH.values():
        used |= targets
    unused = sorted(set(MODULES) - used)
    assert not unused, f"modules nothing in the product imports: {unused}"


def test_optimizers_never_import_the_env_side():
    for name, targets in GRAPH.items():
        if name.startswith("optimizers"):
            assert not [t for t in targets if t.startswith("mtof_gym")], name


def _code_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """Lines of a function from its ``def`` to its end, its docstring left out."""
    lines = node.end_lineno - node.lineno + 1
    first = node.body[0]
    if isinstance(first, ast.Expr) and isinstance(getattr(first, "value", None), ast.Constant):
        if isinstance(first.value.value, str):
            lines -= first.end_lineno - first.lineno + 1
    return lines


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_function_longer_than_a_screen(name):
    """At most 80 lines of code per function (its docstring not counted)."""
    tree = ast.parse(MODULES[name].read_text())
    long = [
        f"{node.name} ({_code_lines(node)} lines)"
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
        and _code_lines(node) > MAX_FUNCTION_LINES
    ]
    assert not long, f"{name}: {long}"


def test_importing_the_package_leaves_the_process_alone():
    """No environment variable set, no GL backend chosen: a render chooses it when asked."""
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    code = "import os, mtof_gym, mtof_gym.env; print(os.environ.get('MUJOCO_GL'))"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    assert out.stdout.strip() == "None"


def test_every_error_of_the_package_is_one_family():
    """Every exception class mtof_gym defines is an MtofError (the CLI catches that base)."""
    import inspect

    import mtof_gym.cli.args
    import mtof_gym.errors
    from mtof_gym.errors import MtofError

    for module in (mtof_gym.errors, mtof_gym.cli.args):
        for name, obj in vars(module).items():
            ours = inspect.isclass(obj) and obj.__module__ == module.__name__
            if ours and issubclass(obj, Exception) and not issubclass(obj, Warning):
                assert issubclass(obj, MtofError), name
    raised = []
    for path in (ROOT / "mtof_gym").rglob("*.py"):
        if path.parent.name == "tasks":  # the DMP code stands alone (numpy, scipy, the stdlib)
            continue
        text = path.read_text()
        raised += [f"{path.name}: {w}" for w in ("raise ValueError(", "raise RuntimeError(")
                   if w in text]  # fmt: skip
    assert raised == []
