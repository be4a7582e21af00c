"""What made a number: the software versions and the machine, for every results file."""

from __future__ import annotations

import platform
from importlib import metadata
from pathlib import Path

__all__ = ["DISTRIBUTIONS", "provenance"]

#: The distributions whose versions a result depends on.
DISTRIBUTIONS = ("mtof-gym", "mujoco", "placo", "numpy", "cma", "nevergrad", "gymnasium")


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def provenance() -> dict:
    """``{"versions": {distribution: version or None}, "python": ..., "cpu": ..., "machine":
    ...}``."""
    versions = {}
    for dist in DISTRIBUTIONS:
        try:
            versions[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            versions[dist] = None
    return {
        "versions": versions,
        "python": platform.python_version(),
        "cpu": _cpu(),
        "machine": platform.machine(),
    }
