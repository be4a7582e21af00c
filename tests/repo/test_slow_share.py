"""The README's test command runs one share of the slow tests (tests/conftest.py)."""

from __future__ import annotations

import os
import re
import subprocess
import sys

from helpers import REPO_ROOT, SLOW_SHARES


def _collected(marks: str, share: str) -> tuple[subprocess.CompletedProcess, list[str]]:
    env = {**os.environ, "MTOF_SLOW_SHARE": share}
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-n", "0", "-m", marks],
        cwd=REPO_ROOT, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    return done, [line for line in done.stdout.splitlines() if "::" in line]


def test_the_fast_run_takes_one_share_of_the_slow_tests():
    _, slow = _collected("slow", "none")
    _, fast = _collected("not slow", "none")
    _, fast_3 = _collected("not slow", "3")
    share = sorted(slow)[3::SLOW_SHARES]
    assert share and not set(share) & set(fast)
    assert sorted(fast_3) == sorted(fast + share)


def test_a_bad_share_is_named():
    done, _ = _collected("not slow", str(SLOW_SHARES))
    assert done.returncode != 0
    assert re.search(
        rf"MTOF_SLOW_SHARE='{SLOW_SHARES}': expected 'none' or a share 0 to", done.stderr
    )
