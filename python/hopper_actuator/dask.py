"""The Fig. 3 sweep split over a Dask cluster.

``sweep(client, params, volumes, precharges)`` cuts the volume x precharge grid into
blocks, runs each block's ``hopper_actuator.sweep`` on a worker, and puts the blocks back
together: the same arrays as the local ``hopper_actuator.sweep``, bit for bit (each
point is its own jump; every block computes the same no-accumulator baseline). The
workers need hopper_actuator installed; ``Params`` pickle.

    from dask.distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, processes=True, host="127.0.0.1") as cluster, Client(cluster) as client:
        grid = hopper_actuator.dask.sweep(client, None, volumes, precharges)

On a real cluster the same call takes ``Client("tcp://scheduler-host:8786")``.
"""

from __future__ import annotations

import numpy as np

from ._native import SWEEP_PRECHARGES, SWEEP_VOLUMES
from ._native import sweep as _sweep


def _block(params, volumes, precharges, threads, options):
    return _sweep(params, list(volumes), list(precharges), threads=threads, **options)


def _split(values, parts):
    parts = max(1, min(parts, len(values)))
    return [list(a) for a in np.array_split(np.asarray(values, dtype=np.float64), parts)]


def sweep(
    client,
    params=None,
    volumes=None,
    precharges=None,
    *,
    blocks: int | None = None,
    threads_per_block: int = 1,
    **options,
):
    """``hopper_actuator.sweep`` of the grid over ``client``'s workers.

    blocks: how many pieces (default: two per worker thread); the grid is cut along the
    volumes first, then along the precharges. threads_per_block: threads each block's
    sweep uses on its worker. options: those of ``hopper_actuator.sweep`` (opening, rtol,
    stiff_rtol). Returns the dict of (len(volumes), len(precharges)) arrays.
    """
    volumes = [float(v) for v in (SWEEP_VOLUMES if volumes is None else volumes)]
    precharges = [float(p) for p in (SWEEP_PRECHARGES if precharges is None else precharges)]
    if blocks is None:
        threads = sum(client.nthreads().values()) or 1
        blocks = 2 * threads
    by_volume = _split(volumes, blocks)
    per_volume = max(1, -(-blocks // len(by_volume)))
    by_precharge = _split(precharges, per_volume)
    futures = [
        [
            client.submit(_block, params, v, p, threads_per_block, options, pure=False)
            for p in by_precharge
        ]
        for v in by_volume
    ]
    parts = client.gather(futures)
    keys = parts[0][0].keys()
    return {k: np.block([[part[k] for part in row] for row in parts]) for k in keys}
