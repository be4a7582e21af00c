"""The ``mtof`` command: optimise, evaluate, plot, render, diagnose and restore MTOF scenarios.

::

    mtof optimize MTOF-Configuration-v3           # until the success rule is met, or the budget
    mtof evaluate MTOF-Configuration-v3 --params runs/MTOF-Configuration-v3-cmaes-s0
    mtof plot runs/MTOF-Configuration-v3-cmaes-s0   # cost.png from results.csv
    mtof render runs/MTOF-Configuration-v3-cmaes-s0 # render.png (time-lapse), render.mp4
    mtof diagnose MTOF-Configuration-v3           # which tasks interfere
    mtof list [--json]                            # the scenarios
    mtof robot iCubGazeboV2_5                     # a robot's model facts and palm reach
    mtof restore runs/MTOF-Workspace-v3-pibb-s0   # undo the changes the cost does not need

A usage error (unknown id, option or value) prints one line naming the valid choices and exits
with status 2; a failure while running (a bad scenario file, a run directory in use, workers that
keep dying) prints one line and exits with status 1. Set ``MTOF_DEBUG=1`` for the traceback.
``--json`` (list, evaluate, diagnose, robot) prints JSON for scripts.

Stopping: SIGINT (Ctrl-C) exits with status 130, SIGTERM with 143 (128 + the signal's number,
as a shell reports a process the signal killed). Both take the same way out: the workers a
command started (processes or Ray actors) are ended, a run's last checkpoint is kept as it was
written (``--resume`` continues it) and nothing is left running.
"""

from mtof_gym.cli.app import main

__all__ = ["main"]
