"""The Ray backend on a multi-node cluster (``ray.cluster_utils.Cluster``, two nodes on this
machine): the same costs as the process pool. Slow: starting a cluster takes tens of seconds."""

from __future__ import annotations

import numpy as np
import pytest

from mtof_gym.run.backends import make_evaluator
from mtof_gym.run.evaluators import EnvSpec


@pytest.mark.slow
def test_a_two_node_ray_cluster_gives_the_process_pool_costs(tiny_scenario_file):
    ray = pytest.importorskip("ray", reason="the ray extra: pip install mtof-gym[ray]")
    from ray.cluster_utils import Cluster

    spec = EnvSpec(
        "MTOF-Scenario-v1", {"scenario": tiny_scenario_file, "settle": 0.1, "compatibility": False}
    )
    actions = list(np.random.default_rng(0).normal(0.0, 0.05, (4, 120)).clip(-1, 1))
    with make_evaluator("process", spec, workers=2) as pool:
        expected = [r["cost"] for r in pool.map(actions)]
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    try:
        cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        with make_evaluator("ray", spec, workers=2, ray_address=cluster.address) as remote:
            assert len([n for n in ray.nodes() if n["Alive"]]) == 2
            got = [r["cost"] for r in remote.map(actions)]
    finally:
        if ray.is_initialized():
            ray.shutdown()
        cluster.shutdown()
    assert got == expected  # every evaluation is a pure function of its action
