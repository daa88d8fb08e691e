"""Throughput of the exact 1-D vibratory simulator: N simulations of 100 impacts each
(random striker motions across sticking, period one, period doubling and chaos), timed
after compilation: ``tapjax.simulate_tapping_batch`` (lanes refilled as simulations
finish) against the baseline ``jit(vmap(simulate_tapping))`` (every lane waits for the
slowest simulation) in the same run, with the largest difference between the two.
Target (issue 13): 10,000 in <= 10 s.

    python benchmarks/bench_vibratory.py [--n 10000] [--impacts 100] [--lanes 64] [--cpu-devices 2] [--no-baseline]

``--cpu-devices 2`` splits the batch over both cores (one refilling loop per core); the
baseline runs on one device either way.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

if "--cpu-devices" in sys.argv:  # (before jax starts)
    os.environ["JAX_NUM_CPU_DEVICES"] = sys.argv[sys.argv.index("--cpu-devices") + 1]

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import tapjax as tj  # noqa: E402


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--n", type=int, default=10_000)
    p.add_argument("--impacts", type=int, default=100)
    p.add_argument("--lanes", type=int, default=64)
    p.add_argument("--cpu-devices", type=int, default=1)
    p.add_argument("--no-baseline", action="store_true")
    a = p.parse_args()
    rng = np.random.default_rng(0)
    mu, e = rng.uniform(0.1, 0.5, a.n), rng.uniform(0.3, 0.9, a.n)
    w = rng.uniform(20, 80, a.n)
    A = rng.uniform(0.4, 2.0, a.n) * mu * 9.81 / w ** 2
    V = rng.uniform(1.0, 3.0, a.n) * math.pi * mu * 9.81 / w

    args = [jnp.asarray(x) for x in (A, w, V, mu, e)]

    def batch(A, w, V, mu, e):
        strikers = jax.vmap(tj.StrikerMotion)(A, w, V, jnp.full_like(A, 0.3))
        return tj.simulate_tapping_batch(strikers, mu, e, n_impacts=a.impacts, velocity0=2 * V, lanes=a.lanes)

    @jax.jit
    @jax.vmap
    def vmapped(A, w, V, mu, e):  # (on the default device)
        return tj.simulate_tapping(tj.StrikerMotion(A, w, V, 0.3), mu, e, n_impacts=a.impacts, velocity0=2 * V)

    def timed(fn):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        t_first = time.perf_counter() - t0
        t0 = time.perf_counter()
        r = jax.block_until_ready(fn(*args))
        return r, time.perf_counter() - t0, t_first

    r, dt, t_first = timed(batch)
    steps = np.asarray(r.steps)
    print(f"simulate_tapping_batch (lanes {a.lanes}, {len(jax.local_devices())} device(s)): {a.n} simulations x {a.impacts} impacts in {dt:.2f} s "
          f"({a.n / dt:.0f} simulations/s, {a.n * a.impacts / dt:.3g} impacts/s); first call incl. compilation "
          f"{t_first:.1f} s")
    print(f"  loop iterations per simulation: mean {steps.mean():.0f}, max {steps.max()}; converged "
          f"{int(np.sum(np.asarray(r.status) == 0))}/{a.n}, impacts done mean {np.asarray(r.count).mean():.1f}")
    if a.no_baseline:
        return
    rv, dtv, tv_first = timed(vmapped)
    print(f"baseline jit(vmap(simulate_tapping)): {dtv:.2f} s ({a.n / dtv:.0f} simulations/s; first call "
          f"{tv_first:.1f} s; vmap runs every lane to the max, {steps.max()} iterations)")
    print(f"  speed-up {dtv / dt:.1f}x; same statuses: {bool(np.array_equal(np.asarray(r.status), np.asarray(rv.status)))}; "
          f"largest impact-time difference {np.nanmax(np.abs(np.asarray(r.impact_time) - np.asarray(rv.impact_time))):.3g} s")


if __name__ == "__main__":
    main()
