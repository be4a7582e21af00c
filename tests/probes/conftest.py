"""The probes' tests import the probes' shared modules as their scripts do: from their folder."""

import sys
from pathlib import Path

PROBES = Path(__file__).resolve().parents[2] / "benchmarks" / "probes"
if str(PROBES) not in sys.path:
    sys.path.insert(0, str(PROBES))
