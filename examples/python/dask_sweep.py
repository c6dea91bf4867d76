"""The Fig. 3 sweep over a Dask cluster: here a LocalCluster of worker processes on
loopback; on a real cluster, pass its scheduler's address (every worker needs
hopper_actuator installed: pip install ./python).

    .venv/bin/python examples/python/dask_sweep.py                      # local processes
    .venv/bin/python examples/python/dask_sweep.py --address tcp://scheduler-host:8786
"""

import argparse
import time

import numpy as np
from dask.distributed import Client, LocalCluster

import hopper_actuator as ha
import hopper_actuator.dask


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--address", help="a running scheduler (default: a LocalCluster on 127.0.0.1)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    volumes = [10e-6, 20e-6, 40e-6, 80e-6]
    precharges = np.arange(10e5, 200e5 + 1, 0.1e5)
    if args.address:
        client, cluster = Client(args.address), None
    else:
        cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None)
        client = Client(cluster)
    try:
        t = time.perf_counter()
        grid = hopper_actuator.dask.sweep(client, None, volumes, precharges)
        print(f"{grid['kinetic_energy_J'].size} jumps on {len(client.nthreads())} workers in "
              f"{time.perf_counter() - t:.2f} s")
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    local = ha.sweep(None, volumes, precharges)
    same = all(np.array_equal(grid[k], local[k]) for k in local)
    print("the same numbers as the local sweep, bit for bit:", same)


if __name__ == "__main__":
    main()
