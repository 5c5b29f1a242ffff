"""RayExecutor across two Ray nodes: ray.cluster_utils.Cluster, Ray's own multi-node harness
(a head and a second raylet on this machine, each a node with its own CPU)."""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import pytest
import ray
from ray.cluster_utils import Cluster

import rlpf
from rlpf.problems import PAPER_2D_BOUNDS, paper_2d
from rlpf.ray import RayExecutor


def node_of(theta: Any) -> str:
    """The id of the node this call ran on (after a pause, so calls overlap)."""
    time.sleep(0.5)
    return str(ray.get_runtime_context().get_node_id())


@pytest.fixture(scope="module")
def two_nodes() -> Iterator[Any]:
    if ray.is_initialized():
        ray.shutdown()
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    cluster.add_node(num_cpus=1)
    ray.init(address=cluster.address, include_dashboard=False, log_to_driver=False)
    cluster.wait_for_nodes()
    yield cluster
    ray.shutdown()
    cluster.shutdown()


@pytest.mark.parametrize("actors", [False, True])
def test_ray_executor_uses_both_nodes(two_nodes: Any, actors: bool) -> None:
    alive = [n for n in ray.nodes() if n["Alive"]]
    assert len(alive) == 2
    with RayExecutor(actors=actors) as ex:
        assert ex.max_workers == 2  # one CPU on each node
        nodes = {f.result(timeout=120) for f in [ex.submit(node_of, None) for _ in range(4)]}
        assert nodes == {n["NodeID"] for n in alive}
        res = rlpf.optimize(
            paper_2d, PAPER_2D_BOUNDS, 60, executor=ex, ordered=True, seed=0, n_explore=20
        )
    with ThreadPoolExecutor(2) as pool:
        ref = rlpf.optimize(
            paper_2d,
            PAPER_2D_BOUNDS,
            60,
            executor=pool,
            n_workers=2,
            ordered=True,
            seed=0,
            n_explore=20,
        )
    # the run over two nodes is the run on a local pool, bit for bit
    assert res.optimizer.to_bytes() == ref.optimizer.to_bytes()
    np.testing.assert_array_equal(
        res.optimizer.rewards, [paper_2d(t) for t in res.optimizer.thetas]
    )
