"""The Gymnasium ids: one per shipped scenario file, and "MTOF-Scenario-v1" for a file of yours.

Ids are versioned as Gymnasium's are (``MTOF-<Name>-v<k>``): a change of what an id gives (goals,
hold, success rule, controller, rates) makes a new version, and the old one stays registered at
its last definition, warning that a newer one exists (CHANGELOG.md, "Environments"). Importing
this module registers them (once; reading the ids parses a few small TOML files and builds no
model). ``import mtof_gym`` imports it.
"""

from __future__ import annotations

import re

from gymnasium.envs.registration import register, registry

from mtof_gym.scenarios.files import scenario_files

__all__ = [
    "CURRENT_IDS",
    "ENV_IDS",
    "ENV_ID_CHOICES",
    "GENERIC_ID",
    "GENERIC_IDS",
    "LEGACY_GENERIC_ID",
    "LEGACY_IDS",
    "SCENARIO_IDS",
    "latest_version",
]

#: The id that runs a scenario file (or object) of the user's: ``scenario=`` is required. A file
#: without a ``[cost]`` table gets :data:`mtof_gym.cost.DEFAULT_COST` (eq. 10 + 0.1 rule).
GENERIC_ID = "MTOF-Scenario-v1"
#: Its previous version, kept registered and warning: a file without a ``[cost]`` table gets
#: :data:`mtof_gym.cost.LEGACY_DEFAULT_COST` (eq. 10 alone), as before v2.
LEGACY_GENERIC_ID = "MTOF-Scenario-v0"
#: Both ids that take a scenario file, current first.
GENERIC_IDS = (GENERIC_ID, LEGACY_GENERIC_ID)
_VERSIONED = re.compile(r"^(?P<name>.+)-v(?P<version>\d+)$")
_FILES = scenario_files()


def _split(env_id: str) -> tuple[str, int]:
    match = _VERSIONED.match(env_id)
    return (match["name"], int(match["version"])) if match else (env_id, 0)


def latest_version(env_id: str) -> str:
    """The newest shipped version of the scenario ``env_id`` names (itself if it is the newest)."""
    name, _ = _split(env_id)
    versions = [i for i in _FILES if _split(i)[0] == name]
    return max(versions, key=lambda i: _split(i)[1]) if versions else env_id


def _ordered(ids) -> tuple[str, ...]:
    paper = ("Configuration", "Workspace", "WorkspaceDeactivation")
    first = [i for p in paper for i in ids if _split(i)[0] == f"MTOF-{p}"]
    return (*first, *sorted(set(ids) - set(first)))


#: The newest version of every shipped scenario (the paper's three first).
CURRENT_IDS = _ordered([i for i in _FILES if latest_version(i) == i])
#: Older versions, kept registered at their last definition.
LEGACY_IDS = _ordered([i for i in _FILES if latest_version(i) != i])
#: The paper's scenarios at their current version.
ENV_IDS = CURRENT_IDS[:3]
#: Every shipped scenario id, current ones first.
SCENARIO_IDS = (*CURRENT_IDS, *LEGACY_IDS)
#: Every registered id: the shipped scenarios and :data:`GENERIC_IDS`.
ENV_ID_CHOICES = (*SCENARIO_IDS, *GENERIC_IDS)


def _register() -> None:
    for env_id in ENV_ID_CHOICES:
        if env_id in registry:
            continue
        # One step is one whole episode: no TimeLimit; the env terminates itself.
        vector = "mtof_gym.env:vector_env"  # one whole episode per vector step (same-step reset)
        if env_id in GENERIC_IDS:
            entry = "scenario_env" if env_id == GENERIC_ID else "legacy_scenario_env"
            register(id=env_id, entry_point=f"mtof_gym.env:{entry}", vector_entry_point=vector)
        else:
            register(
                id=env_id,
                entry_point="mtof_gym.env:shipped_env",
                vector_entry_point=vector,
                kwargs={"env_id": env_id},
            )


_register()
