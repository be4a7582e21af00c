"""Test helpers shared by several test modules (picklable, for worker processes)."""

from __future__ import annotations

import os
import signal
from typing import Any

import numpy as np
import pytest

from mtof_gym.evaluators import evaluate_action
from mtof_gym.scenario import ScenarioError, parse_scenario
from mtof_gym.simulation import Recording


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


def recording(position, reference, t, active=None, tasks=("left_hand", "right_hand"), reason=None):
    """A Recording with only what the cost reads filled in (the rest zeros)."""
    position = np.asarray(position, float)
    n = len(t)
    return Recording(
        t=np.asarray(t, float),
        tasks=tuple(tasks),
        position=position,
        reference=np.asarray(reference, float),
        active=np.ones((len(tasks), n), bool) if active is None else np.asarray(active, bool),
        deactivated_at=dict.fromkeys(tasks),
        torso=np.zeros((n, 3)),
        com=np.zeros((n, 3)),
        waist=np.zeros((n, 3)),
        feet=np.zeros((2, n, 3)),
        contact_force=np.zeros((n, 2)),
        qpos=np.zeros((n, 39)),
        fell=reason == "fall",
        qp_failures=int(reason == "qp_failure"),
        termination_reason=reason,
    )


def scenario_raises(data: dict, *fragments: str) -> str:
    """parse_scenario(data) raises a ScenarioError whose message holds every fragment."""
    with pytest.raises(ScenarioError) as err:
        parse_scenario(data)
    message = str(err.value)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    return message
