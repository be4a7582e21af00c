"""Black-box optimisers with one ask/tell protocol: PI^BB, CMA-ES (via pycma), random search.

The protocol is written down in :class:`AskTell`; :func:`adapt` puts outside optimisers behind it
(a pycma strategy, a nevergrad optimiser, any object with ``ask`` and ``tell``), and
:func:`make` builds them by name too (``"cma:CMAEvolutionStrategy"``, ``"ng:NGOpt"``).

The package depends on numpy and pandas (and imports ``cma`` only when a pycma strategy is built,
nevergrad only when a nevergrad optimiser is: nevergrad is optional); it never imports the
simulation stack (mujoco, placo, gymnasium, mtof_gym), so it works for any objective.

Example:
    >>> import numpy as np, optimizers
    >>> opt = optimizers.make("pibb", mean=np.full(5, 3.0), sigma=1.0, seed=0)
    >>> history = optimizers.minimize(lambda x: float(x @ x), opt, updates=50)
    >>> bool(history["cost_of_mean"].iloc[-1] < 1.0)
    True
"""

from optimizers.adapters import Adapter, adapt, make_nevergrad, make_pycma
from optimizers.base import REPAIRED_MODES, Optimizer, RepairedMode, Seed
from optimizers.cmaes import CMAES
from optimizers.core import RepairSummary
from optimizers.driver import (
    HISTORY_COLUMNS,
    Callback,
    DriveResult,
    History,
    Step,
    StopAtCost,
    StopByCallback,
    StopWhenAny,
    drive,
    history_row,
)
from optimizers.errors import (
    AdaptError,
    CheckpointError,
    InvalidTellError,
    MissingDependencyError,
    NonFiniteCostError,
    OptimizerError,
    RepairedSamplesWarning,
    UnknownOptimizerError,
    UnknownOptionError,
)
from optimizers.ipop import IPOPCMAES
from optimizers.minimize import minimize
from optimizers.pibb import COVARIANCE_UPDATES, PIBB, floor_covariance, pibb_update, pibb_weights
from optimizers.protocol import AskTell, Best
from optimizers.random_search import RandomSearch
from optimizers.registration import from_state_dict, register
from optimizers.registry import check_name, make, names, options

__all__ = [
    "CMAES",
    "COVARIANCE_UPDATES",
    "HISTORY_COLUMNS",
    "IPOPCMAES",
    "PIBB",
    "REPAIRED_MODES",
    "AdaptError",
    "Adapter",
    "AskTell",
    "Best",
    "Callback",
    "CheckpointError",
    "DriveResult",
    "History",
    "InvalidTellError",
    "MissingDependencyError",
    "NonFiniteCostError",
    "Optimizer",
    "OptimizerError",
    "RandomSearch",
    "RepairSummary",
    "RepairedMode",
    "RepairedSamplesWarning",
    "Seed",
    "Step",
    "StopAtCost",
    "StopByCallback",
    "StopWhenAny",
    "UnknownOptimizerError",
    "UnknownOptionError",
    "adapt",
    "check_name",
    "drive",
    "floor_covariance",
    "from_state_dict",
    "history_row",
    "make",
    "make_nevergrad",
    "make_pycma",
    "minimize",
    "names",
    "options",
    "pibb_update",
    "pibb_weights",
    "register",
]
