"""Throughput of the impact layer, each figure beside a baseline measured in the same run.

* IMP  batched ``impact_impulse`` (jit over arrays, random B, C0, S0, mu_r, e covering every
       mode) vs (a) the same jitted function called once per impact from Python and
       (b) the exact piece-by-piece path tracer of the tests (pure Python).
* STR  batched ``strike`` (jit(vmap) over contact point, speed and angle on a polygon with a
       spherical striker) vs one ``strike`` call per impact.
* INV  batched ``strike_for_impulse`` on impulses from IMP, with the round-trip error.
* FIT  fitting mu_r, e (and the power law, tangential restitution) to the MIT impacts
       (skipped when the data is absent).

    python benchmarks/bench_impact.py [--only IMP,STR,INV,FIT] [--quick]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import tapjax as tj  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))


def _cases(n, seed=0):
    rng = np.random.default_rng(seed)
    B1 = rng.uniform(0.1, 5, n)
    B2 = rng.uniform(0.1, 5, n)
    B3 = rng.uniform(-1, 1, n) * np.sqrt(B1 * B2) * rng.uniform(0, 0.995, n)
    v, beta = rng.uniform(0.05, 3, n), rng.uniform(-1.5, 1.5, n)
    return [jnp.asarray(a) for a in (B1, B2, B3, -v * np.cos(beta), v * np.sin(beta), rng.uniform(0, 1.5, n),
                                     rng.uniform(0, 1, n))]


def _best_of(f, repeat=5):
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        jax.block_until_ready(f())
        best = min(best, time.perf_counter() - t)
    return best


def bench_imp(quick):
    n = 100_000 if quick else 1_000_000
    args = _cases(n)
    f = jax.jit(tj.impact_impulse)
    jax.block_until_ready(f(*args))
    t = _best_of(lambda: f(*args))
    counts = np.bincount(np.asarray(f(*args).mode), minlength=5)
    m = 200 if quick else 1000
    host = [np.asarray(a[:m]).tolist() for a in args]
    f1 = jax.jit(tj.impact_impulse)
    jax.block_until_ready(f1(*[h[0] for h in host]))
    t0 = time.perf_counter()
    for i in range(m):
        jax.block_until_ready(f1(*[h[i] for h in host]))
    t_loop = (time.perf_counter() - t0) / m
    from reference_impact import trace_impulse

    t0 = time.perf_counter()
    traced = [trace_impulse(*[h[i] for h in host]) for i in range(m)]
    t_trace = (time.perf_counter() - t0) / m
    out = f(*args)
    Px, Py, mode = (np.asarray(a[:m]) for a in out)
    ref = np.asarray(traced)
    scale = np.max(np.abs(ref[:, :2]), axis=1)
    err = np.max(np.abs(np.stack([Px, Py], 1) - ref[:, :2]), axis=1) / scale
    B1, B2, B3, C0, S0 = (np.asarray(a) for a in args[:5])
    dE = np.asarray(tj.impact_energy_change(*args[:5], out.Px, out.Py))
    ke = C0**2 / B2 + S0**2 / B1
    gains = int(np.sum(dE > 1e-12 * ke))
    rate = n / t
    print(f"IMP impact_impulse, batch of {n:,} (modes {counts.tolist()}): {rate:,.0f} impacts/s "
          f"({1e9 * t / n:.1f} ns each)")
    print(f"    baseline one jitted call per impact: {1 / t_loop:,.0f} impacts/s -> batch is {rate * t_loop:,.0f}x")
    print(f"    baseline exact path tracer (pure Python, Fraction): {1 / t_trace:,.0f} impacts/s -> "
          f"{rate * t_trace:,.0f}x")
    print(f"    accuracy vs the exact tracer on {m} cases: max rel. error {np.max(err):.1e}, modes agree "
          f"{int(np.sum(mode == ref[:, 2]))}/{m}; kinetic energy increased (Poisson) in {gains} of {n:,} impacts")


def bench_str(quick):
    n = 20_000 if quick else 200_000
    body = tj.polygon([[0.0, 0.0], [0.08, -0.01], [0.11, 0.05], [0.05, 0.09], [-0.01, 0.06]], 0.2)
    ball = tj.Striker.sphere(0.0293, 0.0127)
    rng = np.random.default_rng(1)
    s = jnp.asarray(rng.uniform(0, 5, n))
    speed = jnp.asarray(rng.uniform(0.2, 1.5, n))
    beta = jnp.asarray(rng.uniform(-1.2, 1.2, n))

    def one(s, v, b):
        c, nrm = tj.boundary_contact(body, s)
        return tj.strike(body, ball, contact=c, normal=nrm, speed=v, incidence=b, mu_r=0.3, e=0.7).twist

    fb = jax.jit(jax.vmap(one))
    jax.block_until_ready(fb(s, speed, beta))
    t = _best_of(lambda: fb(s, speed, beta))
    f1 = jax.jit(one)
    hs, hv, hb = (np.asarray(a[:300]).tolist() for a in (s, speed, beta))
    jax.block_until_ready(f1(hs[0], hv[0], hb[0]))
    m = 300
    t0 = time.perf_counter()
    for i in range(m):
        jax.block_until_ready(f1(hs[i], hv[i], hb[i]))
    t1 = (time.perf_counter() - t0) / m
    print(f"STR strike on a pentagon, batch of {n:,}: {n / t:,.0f} strikes/s; one jitted call per strike: "
          f"{1 / t1:,.0f}/s -> {n / t * t1:,.0f}x")


def bench_inv(quick):
    n = 100_000 if quick else 1_000_000
    args = _cases(n, seed=2)
    fwd = jax.jit(tj.impact_impulse)(*args)
    inv = jax.jit(tj.strike_for_impulse)
    B1, B2, B3, _, _, mu, e = args
    jax.block_until_ready(inv(B1, B2, B3, fwd.Px, fwd.Py, mu, e))
    t = _best_of(lambda: inv(B1, B2, B3, fwd.Px, fwd.Py, mu, e))
    st = inv(B1, B2, B3, fwd.Px, fwd.Py, mu, e)
    back = tj.impact_impulse(B1, B2, B3, -st.speed * jnp.cos(st.incidence), st.speed * jnp.sin(st.incidence), mu, e)
    rel = np.asarray(jnp.hypot(back.Px - fwd.Px, back.Py - fwd.Py) / jnp.hypot(fwd.Px, fwd.Py))
    fj = jax.jit(tj.impact_impulse)
    jax.block_until_ready(fj(*args))
    t_f = _best_of(lambda: fj(*args))
    print(f"INV strike_for_impulse, batch of {n:,}: {n / t:,.0f} solves/s ({t / t_f:.1f}x the forward cost); "
          f"feasible {100 * float(jnp.mean(st.feasible)):.2f}%, round trip max rel. error {np.max(rel):.1e}")


def bench_fit(quick):
    try:
        data = tj.load_impact_dataset()
    except (FileNotFoundError, ImportError) as exc:
        print(f"FIT skipped: {exc}")
        return
    for variant, restitution in (("poisson", "constant"), ("poisson", "power"), ("tangential", "power")):
        t0 = time.perf_counter()
        fit = tj.fit_impact_model(data, variant, restitution, steps=1500)
        t_first = time.perf_counter() - t0
        t0 = time.perf_counter()
        tj.fit_impact_model(data, variant, restitution, steps=1500)
        t_again = time.perf_counter() - t0
        print(f"FIT {variant}/{restitution} on {len(data.C0)} impacts, 1500 Adam steps: {t_first:.2f} s with "
              f"compilation, {t_again:.2f} s compiled; median rel. impulse error {fit.train_median:.4f} "
              f"(in-sample), converged {fit.converged}")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--only", default="IMP,STR,INV,FIT")
    p.add_argument("--quick", action="store_true")
    a = p.parse_args()
    print(f"jax {jax.__version__}, devices {jax.devices()}, float64")
    for key in a.only.split(","):
        {"IMP": bench_imp, "STR": bench_str, "INV": bench_inv, "FIT": bench_fit}[key.strip()](a.quick)


if __name__ == "__main__":
    main()
