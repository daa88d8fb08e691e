"""Throughput of a disk ``SlideTask`` sweep in process vs on a dask ``LocalCluster``.

Both figures come from this run, on this machine: the same 20,000 random twists, the
same chunks, first in process (``executor=None``) and then on a ``LocalCluster`` of
``--workers`` single-threaded worker processes (``executor=client``).  Each sweep is run
twice; the first ("cold") run includes compilation (and, on the cluster, the workers'
first import of JAX and the transfer of the task), the second ("warm") is the
throughput of a long sweep.  The results of the two engines are checked to be equal.

    pip install -e ".[dask]"
    python benchmarks/bench_sweep_dask.py [--n 20000] [--chunk-size 2500] [--workers 2]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import jax

jax.config.update("jax_enable_x64", True)
import numpy as np  # noqa: E402

import tapjax as tj  # noqa: E402


def random_twists(n, seed=0):
    rng = np.random.default_rng(seed)
    v = rng.uniform(0.2, 2.0, n)
    a = rng.uniform(-np.pi, np.pi, n)
    w = rng.uniform(-30.0, 30.0, n)
    return np.stack([v * np.cos(a), v * np.sin(a), w], 1)


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20_000)
    ap.add_argument("--chunk-size", type=int, default=2500)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)

    from dask.distributed import Client, LocalCluster

    task = tj.SlideTask(tj.disk(0.05, 0.1), tj.Surface(0.25))
    tw = random_twists(args.n)
    n_chunks = -(-args.n // args.chunk_size)
    print(f"disk SlideTask sweep: {args.n} twists in {n_chunks} chunks of {args.chunk_size}, float64, "
          f"{os.cpu_count()} CPU cores, jax {jax.__version__}")

    def run(executor, out_dir=None):
        return tj.sweep(task, tw, chunk_size=args.chunk_size, executor=executor, out_dir=out_dir,
                        progress=False, resume=False).load()

    cold_local, _ = timed(lambda: run(None))
    warm_local, local = timed(lambda: run(None))

    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None)
    client = Client(cluster)
    start = time.perf_counter() - t0
    try:
        cold_dask, _ = timed(lambda: run(client))
        warm_dask, remote = timed(lambda: run(client))
        with tempfile.TemporaryDirectory() as d:  # shards written by the workers
            shards_dask, sharded = timed(lambda: run(client, d))
    finally:
        client.close()
        cluster.close()

    same = all(np.array_equal(local[k], remote[k]) and np.array_equal(local[k], sharded[k]) for k in local)
    conv = float(np.mean(local["converged"]))
    rows = [("in process", cold_local, warm_local),
            (f"LocalCluster({args.workers} workers x 1 thread)", cold_dask, warm_dask)]
    print(f"{'engine':<36}{'cold s':>9}{'warm s':>9}{'warm slides/s':>15}")
    for name, cold, warm in rows:
        print(f"{name:<36}{cold:9.2f}{warm:9.2f}{args.n / warm:15.0f}")
    print(f"cluster start-up {start:.2f} s; warm sweep writing .npz shards on the cluster {shards_dask:.2f} s "
          f"({args.n / shards_dask:.0f} slides/s)")
    print(f"ratio dask / in process (warm throughput): {warm_local / warm_dask:.2f}x")
    print(f"results identical (in memory and shards): {same}; converged {conv:.3f}")


if __name__ == "__main__":  # dask's worker processes are spawned: the guard is needed
    main()
