"""Test helpers shared by several test modules (picklable, for worker processes)."""

from __future__ import annotations

import os
import signal
from typing import Any

import numpy as np

from mtof_gym.evaluators import evaluate_action


class KillWorkerOnce:
    """An episode function that kills its own process once, mid-batch.

    The first call with a non-zero action anywhere (marked by creating ``marker`` atomically; the
    zero action of update 0 is spared so that the kill hits a population, with other
    evaluations in flight) sends SIGKILL to the calling process, as if the worker had crashed;
    every other call is :func:`~mtof_gym.evaluators.evaluate_action`. Only for worker backends
    (it would kill a serial caller).
    """

    def __init__(self, marker: str | os.PathLike) -> None:
        self.marker = str(marker)

    def __call__(self, env, action: np.ndarray) -> dict[str, Any]:
        if not np.any(action):
            return evaluate_action(env, action)
        try:
            fd = os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            return evaluate_action(env, action)
        os.close(fd)
        os.kill(os.getpid(), signal.SIGKILL)
        raise AssertionError("unreachable")  # pragma: no cover
