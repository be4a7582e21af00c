"""The defaults and lists that several modules and the ``mtof`` command share, defined once.

This module imports nothing heavy, so the command's ``--help`` stays fast.
"""

from __future__ import annotations

__all__ = [
    "BACKENDS",
    "DEFAULT_BUDGET",
    "DEFAULT_MARGIN",
    "DEFAULT_OPTIMIZER",
    "DEFAULT_POPSIZES",
    "DEFAULT_TOLERANCE",
    "PREVIOUS_QP_SETTINGS",
]

DEFAULT_OPTIMIZER = "cmaes"
"""The optimiser ``mtof optimize`` and ``run_optimization`` use by default: CMA-ES at pycma's
default population, chosen by THE DEFAULTS RULE of ``benchmarks/defaults.py`` on instances 4
and 5 of the paper's three test cases (``benchmarks/results/defaults/defaults.json``: its
expected running time to success there, 181 rollouts, against PI^BB's 338). ``--optimizer
pibb`` is the paper's."""

DEFAULT_POPSIZES = {"pibb": 8}
"""Samples per update by default, per optimiser; one not listed uses its own default."""

DEFAULT_BUDGET: int | None = 300
"""The rollout budget of ``mtof optimize`` by default (None would be 15 updates): THE DEFAULTS
RULE's 300, since no budget of 100 to 300 reached a 90 % success rate in its study (5 of 6
runs succeeded within 250)."""

BACKENDS = ("serial", "process", "ray")
"""Evaluation backends (:mod:`mtof_gym.run.evaluators`)."""

DEFAULT_MARGIN = 0.1
"""Margin of the "auto" compatibility threshold: sum of the tasks' costs alone times 1 + margin."""

DEFAULT_TOLERANCE = 0.01
"""Restore step: a task's change is "needed" if undoing it raises the cost by more than this."""

PREVIOUS_QP_SETTINGS = {"contact_regularisation": 1e-8}
"""``ControllerConfig`` fields (the env's ``controller_options``) that restore the QP settings
shipped before the speed work of issue 30: a contact regularisation on top of placo's own.
The same problems, solved slower: ``benchmarks/speed.py`` times both in one run, and
``benchmarks/rates.py --qp-settings`` judged the change by the rates sweep's rule."""
