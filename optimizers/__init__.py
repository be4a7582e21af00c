"""Black-box optimisers with one ask/tell protocol: PI^BB, CMA-ES (via pycma), random search.

The package depends on numpy and pandas (and imports ``cma`` only when a :class:`CMAES` is built);
it never imports the simulation stack (mujoco, placo, gymnasium, mtof_gym), so it works for any
objective.

Example:
    >>> import numpy as np, optimizers
    >>> opt = optimizers.make("pibb", mean=np.full(5, 3.0), sigma=1.0, seed=0)
    >>> history = optimizers.minimize(lambda x: float(x @ x), opt, updates=50)
    >>> bool(history["cost_of_mean"].iloc[-1] < 1.0)
    True
"""

from optimizers.base import (
    REPAIRED_MODES,
    Best,
    Optimizer,
    RepairedMode,
    RepairSummary,
    Seed,
    from_state_dict,
    register,
)
from optimizers.cmaes import CMAES
from optimizers.driver import (
    HISTORY_COLUMNS,
    Callback,
    DriveResult,
    History,
    Step,
    StopAtCost,
    drive,
    history_row,
)
from optimizers.errors import (
    InvalidTellError,
    NonFiniteCostError,
    OptimizerError,
    RepairedSamplesWarning,
    UnknownOptimizerError,
    UnknownOptionError,
)
from optimizers.minimize import minimize
from optimizers.pibb import COVARIANCE_UPDATES, PIBB, floor_covariance, pibb_update, pibb_weights
from optimizers.random_search import RandomSearch
from optimizers.registry import make, names, options

__all__ = [
    "CMAES",
    "COVARIANCE_UPDATES",
    "HISTORY_COLUMNS",
    "PIBB",
    "REPAIRED_MODES",
    "Best",
    "Callback",
    "DriveResult",
    "History",
    "InvalidTellError",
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
    "UnknownOptimizerError",
    "UnknownOptionError",
    "drive",
    "floor_covariance",
    "from_state_dict",
    "history_row",
    "make",
    "minimize",
    "names",
    "options",
    "pibb_update",
    "pibb_weights",
    "register",
]
