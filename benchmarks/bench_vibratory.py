"""Throughput of the exact 1-D vibratory simulator: N simulations of 100 impacts each
(random striker motions across sticking, period one, period doubling and chaos), one
jitted vmapped call, timed after compilation.  Target (issue 13): 10,000 in <= 10 s.

    python benchmarks/bench_vibratory.py [--n 10000] [--impacts 100]
"""

from __future__ import annotations

import argparse
import math
import time

import jax

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import tapjax as tj  # noqa: E402


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--n", type=int, default=10_000)
    p.add_argument("--impacts", type=int, default=100)
    a = p.parse_args()
    rng = np.random.default_rng(0)
    mu, e = rng.uniform(0.1, 0.5, a.n), rng.uniform(0.3, 0.9, a.n)
    w = rng.uniform(20, 80, a.n)
    A = rng.uniform(0.4, 2.0, a.n) * mu * 9.81 / w ** 2
    V = rng.uniform(1.0, 3.0, a.n) * math.pi * mu * 9.81 / w

    @jax.jit
    @jax.vmap
    def run(A, w, V, mu, e):
        r = tj.simulate_tapping(tj.StrikerMotion(A, w, V, 0.3), mu, e, n_impacts=a.impacts, velocity0=2 * V)
        return r.status, r.steps, r.count

    args = [jnp.asarray(x) for x in (A, w, V, mu, e)]
    t0 = time.perf_counter()
    jax.block_until_ready(run(*args))
    t_compile = time.perf_counter() - t0
    t0 = time.perf_counter()
    status, steps, count = jax.block_until_ready(run(*args))
    dt = time.perf_counter() - t0
    steps = np.asarray(steps)
    print(f"{a.n} simulations x {a.impacts} impacts: {dt:.2f} s ({a.n / dt:.0f} simulations/s, "
          f"{a.n * a.impacts / dt:.3g} impacts/s); first call incl. compilation {t_compile:.1f} s")
    print(f"loop iterations per simulation: mean {steps.mean():.0f}, max {steps.max()} (vmap runs to the max); "
          f"converged {int(np.sum(np.asarray(status) == 0))}/{a.n}, impacts done mean {np.asarray(count).mean():.1f}")


if __name__ == "__main__":
    main()
