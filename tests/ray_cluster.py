"""A local Ray cluster for tests/ray_batch.rs: a head and one more worker node, one CPU each
(two in all, this machine's). Writes the cluster's address to argv[1], then holds the cluster
until its standard input closes."""

import sys
from pathlib import Path

from ray.cluster_utils import Cluster

cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
cluster.add_node(num_cpus=1)
cluster.wait_for_nodes()
tmp = Path(sys.argv[1] + ".tmp")
tmp.write_text(cluster.address)
tmp.rename(sys.argv[1])
sys.stdin.read()
cluster.shutdown()
