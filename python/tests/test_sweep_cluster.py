"""A sweep on an existing Ray cluster reached by its address: two Ray nodes
on this machine (ray.cluster_utils.Cluster), the driver connecting as it
would to a real cluster, rows spread over both nodes' workers and equal to
the local executor's."""

from __future__ import annotations

import pytest

from swarmsim import sweep

from test_sweep import identity, write_plan

ray = pytest.importorskip("ray")
cluster_utils = pytest.importorskip("ray.cluster_utils")


def test_a_sweep_on_a_two_node_cluster_by_address(tmp_path):
    if ray.is_initialized():
        ray.shutdown()
    cluster = cluster_utils.Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    try:
        cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        plan = write_plan(tmp_path, name="py_cluster", seeds=2, steps=2000)
        on_cluster = sweep.run(plan, executor="ray", address=cluster.address, out=tmp_path / "cluster", batch_size=1)
        assert not ray.is_initialized(), "the executor disconnects from a cluster it connected to"
    finally:
        cluster.shutdown()
    local = sweep.run(plan, out=tmp_path / "local", threads=2)
    assert [identity(r) for r in on_cluster.rows] == [identity(r) for r in local.rows]
    assert on_cluster.ran == 12 and on_cluster.errors == 0
