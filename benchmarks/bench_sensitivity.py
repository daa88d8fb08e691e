"""Benchmark: a grid of tap Jacobians of the aluminium disk (thesis section 7.3.2) --
``tapjax.tap_sensitivity`` (jacfwd through striker geometry, impact and slide) on the
axisymmetric table, beside float64 central differences of ``tapjax.offset_tap`` (eight
taps per Jacobian, the same nominal solve) measured in the same run, and their agreement.

    python benchmarks/bench_sensitivity.py [--n 10000] [--quick] [--outliers]

``--outliers`` re-computes the eight taps where jacfwd and central differences on the
table differ most with direct integration (jacfwd and central differences), to tell a
wrong derivative from a central difference that straddles a seam of the table.

Prints throughput (Jacobians/s, warm: the compiled call timed a second time, plus the
first call with compilation) and the ratio.  Timings on a shared 2-core machine are
inflated by whatever else runs there.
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
    p.add_argument("--n", type=int, default=10000)
    p.add_argument("--quick", action="store_true")
    p.add_argument("--outliers", action="store_true", help="check the worst taps by direct integration")
    a = p.parse_args()
    n = 500 if a.quick else a.n
    body, surf = tj.disk(0.048, 0.2455), tj.Surface(0.17, torque_scale=3.64)
    rod, model = tj.Striker.rod(0.1138), tj.ContactModel(0.5, 0.86)
    tip, k = 0.0055, 0.6
    t0 = time.perf_counter()
    table = tj.axisymmetric_table(body, surf)
    jax.block_until_ready(table.values)
    t_table = time.perf_counter() - t0
    side = int(math.ceil(math.sqrt(n)))
    D, A = np.meshgrid(np.linspace(0.002, 0.035, side), np.radians(np.linspace(-8.0, 8.0, side)), indexing="ij")
    d, al = jnp.asarray(D.ravel()[:n]), jnp.asarray(A.ravel()[:n])

    jac = jax.jit(jax.vmap(lambda d, a: tj.tap_sensitivity(body, surf, rod, model, distance=d, rotation=a,
                                                           tip_radius=tip, deceleration=k, table=table,
                                                           physical=False)))
    steps = jnp.array([1e-5, 1e-5, 1e-5, 1e-4])

    def fd_one(d, a):
        nom = tj.nominal_tap(body, surf, rod, model, distance=d, rotation=a, tip_radius=tip, deceleration=k,
                             table=table)
        pts = jnp.concatenate([jnp.diag(steps), -jnp.diag(steps)])
        poses = jax.vmap(lambda dev: tj.offset_tap(body, surf, rod, model, nom, dev, table=table).final_pose)(pts)
        return ((poses[:4] - poses[4:]) / (2 * steps[:, None])).T

    fd = jax.jit(jax.vmap(fd_one))

    def direct_fd_one(d, a):
        nom = tj.nominal_tap(body, surf, rod, model, distance=d, rotation=a, tip_radius=tip, deceleration=k)
        pts = jnp.concatenate([jnp.diag(steps), -jnp.diag(steps)])
        poses = jax.vmap(lambda dev: tj.offset_tap(body, surf, rod, model, nom, dev).final_pose)(pts)
        return ((poses[:4] - poses[4:]) / (2 * steps[:, None])).T

    def timed(f):
        t = time.perf_counter()
        out = jax.block_until_ready(f(d, al))
        first = time.perf_counter() - t
        t = time.perf_counter()
        out = jax.block_until_ready(f(d, al))
        return out, first, time.perf_counter() - t

    r, first_j, warm_j = timed(jac)
    J_fd, first_f, warm_f = timed(fd)
    ok = np.asarray(r.status) == 0
    J = np.asarray(r.striker)
    scale = np.max(np.abs(J), axis=2, keepdims=True)
    per_tap = np.max(np.abs(J - np.asarray(J_fd))[ok] / scale[ok], axis=(1, 2))
    rel = np.max(per_tap)
    print(f"table build {t_table:.2f} s (once per body and surface)")
    print(f"tap_sensitivity (jacfwd, table): {n} Jacobians in {warm_j:.2f} s warm = {n / warm_j:,.0f}/s "
          f"(first call with compilation {first_j:.1f} s); {ok.sum()}/{n} reachable")
    print(f"central differences (8 taps each, table): {warm_f:.2f} s warm = {n / warm_f:,.0f}/s "
          f"(first call {first_f:.1f} s); jacfwd is {warm_f / warm_j:.2f}x faster")
    print(f"max |jacfwd - central differences| / row scale over the reachable taps: {rel:.1e} (median "
          f"{np.median(per_tap):.1e}; {int((per_tap > 1e-6).sum())} taps above 1e-6 -- a central difference whose "
          f"stencil straddles the table's seam near 0.06 deg/mm, a ~2e-10 relative jump of the interpolant, errs by "
          f"jump / (2 h); see the README)")
    if a.outliers:
        err = np.zeros(n)
        err[ok] = per_tap
        worst = np.argsort(err)[::-1][:8]
        dw, aw = d[worst], al[worst]
        Jd = np.asarray(jax.jit(jax.vmap(lambda d, a: tj.tap_sensitivity(
            body, surf, rod, model, distance=d, rotation=a, tip_radius=tip, deceleration=k,
            physical=False)))(dw, aw).striker)
        Jdf = np.asarray(jax.jit(jax.vmap(direct_fd_one))(dw, aw))
        sc = scale[worst]
        rows = lambda x, y: np.max(np.abs(x - y) / sc, axis=(1, 2))  # noqa: E731
        print("worst taps (mm, deg):", ", ".join(f"{1e3 * float(x):.2f}/{math.degrees(float(y)):.2f}"
                                                  for x, y in zip(dw, aw)))
        print(f"  table jacfwd vs table central differences: {np.array2string(err[worst], precision=1)}")
        print(f"  table jacfwd vs direct jacfwd:             {np.array2string(rows(J[worst], Jd), precision=1)}")
        print(f"  direct jacfwd vs direct central diff.:     {np.array2string(rows(Jd, Jdf), precision=1)}")
        print(f"  table vs direct central differences:       "
              f"{np.array2string(rows(np.asarray(J_fd)[worst], Jdf), precision=1)}")
    print(f"norms (thesis units) {np.nanmin(np.asarray(r.norm)[ok]):.3f}..{np.nanmax(np.asarray(r.norm)[ok]):.3f}")


if __name__ == "__main__":
    main()
