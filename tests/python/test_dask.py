"""The sweep split over a Dask LocalCluster of worker processes, on loopback only, gives
the local sweep's numbers bit for bit."""

import numpy as np
import pytest

from hopper_py_support import require_package

require_package()

import hopper_actuator as ha
import hopper_actuator.dask as had

from dask import distributed


def test_local_cluster_sweep_equals_the_local_one():
    volumes = [1e-5, 2e-5, 4e-5]
    precharges = list(np.linspace(2e6, 1.9e7, 40))
    local = ha.sweep(None, volumes, precharges)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = had.sweep(client, None, volumes, precharges, blocks=5)
        compressible = ha.Params({"fidelity.compressibility.enabled": True})
        remote_c = had.sweep(client, compressible, volumes[:1], precharges[:6])
    assert set(remote) == set(local)
    for k in local:
        assert remote[k].shape == local[k].shape and np.array_equal(remote[k], local[k]), k
    local_c = ha.sweep(compressible, volumes[:1], precharges[:6])
    assert all(np.array_equal(remote_c[k], local_c[k]) for k in local_c)
