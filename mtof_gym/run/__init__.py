"""The optimisation run: evaluators (serial, process pool, Ray), the run directory and
checkpoints, the MTOF loop, the compatibility threshold, the restore step, plots and renders,
and COCO's anytime measures of runs (:mod:`mtof_gym.run.measures`)."""

from mtof_gym.run import measures
from mtof_gym.run.backends import make_evaluator
from mtof_gym.run.evaluators import EnvSpec, Evaluator, evaluate_action
from mtof_gym.run.optimize import RunResult, run_optimization
from mtof_gym.run.readers import load_checkpoint, load_params

__all__ = [
    "EnvSpec",
    "Evaluator",
    "RunResult",
    "evaluate_action",
    "load_checkpoint",
    "load_params",
    "make_evaluator",
    "measures",
    "run_optimization",
]
