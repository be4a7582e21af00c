"""The Gymnasium ids: one per shipped scenario file, and "MTOF-Scenario-v0" for a file of yours.

Importing this module registers them (once; reading the ids parses a few small TOML files and
builds no model). ``import mtof_gym`` imports it.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from mtof_gym.scenarios.scenario import scenario_files

__all__ = ["ENV_IDS", "ENV_ID_CHOICES", "SCENARIO_IDS"]

#: The paper's scenarios (the iCub's), one file each in the repository's ``envs/``
#: (installed as ``mtof_gym/envs/``).
ENV_IDS = ("MTOF-Configuration-v0", "MTOF-Workspace-v0", "MTOF-WorkspaceDeactivation-v0")

#: Every shipped scenario file's id (the paper's first, then the others by id): each is
#: registered. Reading them parses a few small TOML files; no model is built.
SCENARIO_IDS = (*ENV_IDS, *sorted(set(scenario_files()) - set(ENV_IDS)))

#: Every registered id: the shipped scenarios and "MTOF-Scenario-v0", which takes ``scenario=``
#: a file.
ENV_ID_CHOICES = (*SCENARIO_IDS, "MTOF-Scenario-v0")


def _register() -> None:
    for env_id in ENV_ID_CHOICES:
        if env_id in registry:
            continue
        # One step is one whole episode: no TimeLimit; the env terminates itself.
        if env_id == "MTOF-Scenario-v0":
            register(id=env_id, entry_point="mtof_gym.env:scenario_env")
        else:
            register(id=env_id, entry_point="mtof_gym.env:shipped_env", kwargs={"env_id": env_id})


_register()
