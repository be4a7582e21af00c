"""Every shipped id's action-0 record, pinned: the cost, the final errors and the verdicts.

Tolerances that CPU differences do not break but a real change does. The same MuJoCo and placo
on three x86 machines gave costs 2.4e-5 relative apart (test case 1's v0), and 3.9e-4 for the
iCub head-and-palms, whose action-0 episode keeps its centre of pressure 0.3 mm inside a foot
(0.0406539 where it was pinned and on CI, 0.0406696 on an AMD EPYC with AVX-512; final errors
within 0.01 mm).
So: cost within 1e-3 relative (1e-7 absolute for the tutorials' near-zero costs), final errors
within 0.2 mm, the verdicts exactly (the closest to its threshold, the G1 head-and-palms' head,
ends 0.75 mm over 2 cm). A change that moves them changes what an id gives: it makes a new
version of the id (CHANGELOG.md, "Environments")."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

import mtof_gym

#: id -> (cost, final errors [m], success, goals reached), the fitted reaches (action 0).
PINNED = {
    "MTOF-Configuration-v1": (
        0.120796,
        {"left_hand": 0.05805, "right_hand": 0.0501},
        False,
        {"left_hand": False, "right_hand": False},
    ),
    "MTOF-Workspace-v1": (
        0.0824743,
        {"left_hand": 0.06309, "right_hand": 0.06234},
        False,
        {"left_hand": False, "right_hand": False},
    ),
    "MTOF-WorkspaceDeactivation-v1": (
        0.0824743,
        {"left_hand": 0.06309, "right_hand": 0.06234},
        False,
        {"left_hand": False, "right_hand": False},
    ),
    "MTOF-G1-CoMShift-v1": (
        3.43067e-07,
        {"com": 7e-05, "right_hand": 6e-05},
        True,
        {"com": True, "right_hand": True},
    ),
    "MTOF-G1-Configuration-v1": (
        0.0337414,
        {"left_hand": 0.01459, "right_hand": 0.05509},
        False,
        {"left_hand": True, "right_hand": False},
    ),
    "MTOF-G1-HeadAndPalms-v1": (
        0.00531319,
        {"left_hand": 0.00528, "right_hand": 0.00673, "head": 0.02075},
        False,
        {"left_hand": True, "right_hand": True, "head": False},
    ),
    "MTOF-G1-Reach-v1": (
        6.95127e-08,
        {"left_hand": 4e-05, "right_hand": 3e-05},
        True,
        {"left_hand": True, "right_hand": True},
    ),
    "MTOF-G1-Workspace-v1": (
        0.100826,
        {"left_hand": 0.07138, "right_hand": 0.06693},
        False,
        {"left_hand": False, "right_hand": False},
    ),
    "MTOF-G1-WorkspaceDeactivation-v1": (
        0.100826,
        {"left_hand": 0.07138, "right_hand": 0.06693},
        False,
        {"left_hand": False, "right_hand": False},
    ),
    "MTOF-HeadAndPalms-v1": (
        0.0406539,
        {"left_hand": 0.03539, "right_hand": 0.04438, "head": 0.02481},
        False,
        {"left_hand": False, "right_hand": False, "head": False},
    ),
    "MTOF-Configuration-v0": (
        0.0524287,
        {"left_hand": 0.05566, "right_hand": 0.04325},
        False,
        {"left_hand": False, "right_hand": False},
    ),
}
#: The v2 ids: v1's episodes (the same final errors and verdicts), v1's cost plus 0.1 rule.
PINNED.update({
    "MTOF-Configuration-v2": (0.320796, PINNED["MTOF-Configuration-v1"][1], False,
                              PINNED["MTOF-Configuration-v1"][3]),
    "MTOF-Workspace-v2": (0.169172, *PINNED["MTOF-Workspace-v1"][1:]),
    "MTOF-WorkspaceDeactivation-v2": (0.282474, *PINNED["MTOF-WorkspaceDeactivation-v1"][1:]),
    "MTOF-G1-CoMShift-v2": PINNED["MTOF-G1-CoMShift-v1"],
    "MTOF-G1-Configuration-v2": (0.133742, *PINNED["MTOF-G1-Configuration-v1"][1:]),
    "MTOF-G1-HeadAndPalms-v2": (0.00801437, *PINNED["MTOF-G1-HeadAndPalms-v1"][1:]),
    "MTOF-G1-Reach-v2": PINNED["MTOF-G1-Reach-v1"],
    "MTOF-G1-Workspace-v2": (0.121927, *PINNED["MTOF-G1-Workspace-v1"][1:]),
    "MTOF-G1-WorkspaceDeactivation-v2": (0.300826, *PINNED["MTOF-G1-WorkspaceDeactivation-v1"][1:]),
    "MTOF-HeadAndPalms-v2": (0.159633, *PINNED["MTOF-HeadAndPalms-v1"][1:]),
})  # fmt: skip
#: The v3 ids: v2 with other instances; instance 1, the one pinned, is v2's.
PINNED.update(
    {
        i.replace("-v2", "-v3"): PINNED[i]
        for i in ("MTOF-Configuration-v2", "MTOF-Workspace-v2", "MTOF-G1-Workspace-v2")
    }
)
#: The v0 ids whose action-0 record is their v1's, pinned once (test case 1's v1 moved its goals
#: and declared its cost); each is still run on its own below.
V0_AS_V1 = [i for i in mtof_gym.SCENARIO_IDS if i.endswith("-v0") and i != "MTOF-Configuration-v0"]
PINNED.update({i: PINNED[i[:-1] + "1"] for i in V0_AS_V1})


def test_every_shipped_id_is_pinned():
    assert set(PINNED) == set(mtof_gym.SCENARIO_IDS)
    v1 = {i for i in mtof_gym.LEGACY_IDS if i.endswith(("-v1", "-v2"))}
    assert set(PINNED) - set(V0_AS_V1) == set(mtof_gym.CURRENT_IDS) | v1 | {"MTOF-Configuration-v0"}


@pytest.mark.parametrize("env_id", sorted(PINNED))
def test_action_0_record_is_pinned(env_id):
    from helpers import robot_or_skip

    robot_or_skip(mtof_gym.load_scenario(env_id).robot)
    cost, final, success, reached = PINNED[env_id]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mtof_gym.OutdatedScenarioWarning)
        env = gym.make(env_id, compatibility=False)
    env.reset(seed=0)
    _, reward, *_, info = env.step(np.zeros(env.action_space.shape))
    env.close()
    assert info["termination_reason"] is None
    assert info["cost"] == pytest.approx(cost, rel=1e-3, abs=1e-7) and reward == -info["cost"]
    assert info["final_errors"] == pytest.approx(final, abs=2e-4)
    assert info["success"] is success and info["goals_reached"] == reached
