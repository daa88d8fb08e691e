"""Axisymmetric inverse slides on held-out random targets: disk, ring and annulus.

For each body (disk R = 30 mm, ring R = 30 mm, annulus 20-60 mm; 0.1 kg) and each target
set -- N random targets with the displacement up to 0.5 m in any direction, the rotation
uniform in [-10, 10] rad, mu uniform in [0.15, 0.4] and the torque scale uniform in
[1, 3] ("mixed"), and N more at each fixed torque scale 1, 1.5, 2 and 3 (mu still
random) -- prints

* converged %: ``solve_slide(...).converged`` (the solver's own, honest flag);
* the round trip: max |dxy| [m] and max |dtheta| [rad] between the target and an
  independent tight direct slide ``tapjax.slide(body, surface, twist0, rtol=1e-12)`` of
  the returned twist (targets: 1e-7 m, 1e-6 rad), over all targets, converged or not;
* solves/s of the compiled batch (``jit(vmap)`` over targets and surfaces, after
  compilation, best of two runs).

``--method ratio`` (default) is what ``method="auto"`` runs (one surface per target);
``--method table`` solves on the axisymmetric table (disk and annulus), with ``mu`` and
the torque scale drawn per group of ``--group`` targets that share one table (built
inside the timed call, as ``method="table"`` does).  Only the public API is used, so the
same script measures any version of the library.

    python benchmarks/bench_axisymmetric_inverse.py [--n 400] [--method ratio|table]
        [--group 50] [--bodies disk,ring,annulus] [--seed 7]
"""

from __future__ import annotations

import argparse
import time

import jax

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import tapjax as tj  # noqa: E402

BODIES = {
    "disk": lambda: tj.disk(0.03, 0.1),
    "ring": lambda: tj.ring(0.03, 0.1),
    "annulus": lambda: tj.annulus(0.02, 0.06, 0.1),
}
TORQUE_SCALES = (1.0, 1.5, 2.0, 3.0)


def random_targets(n, seed, torque_scale=None, group=1):
    """``(targets (n, 3), mu (n,), torque_scale (n,))`` drawn as the module docstring says
    (``mu`` and the torque scale shared by consecutive groups of ``group`` targets)."""
    rng = np.random.default_rng(seed)
    d = rng.uniform(0.0, 0.5, n)
    a = rng.uniform(-np.pi, np.pi, n)
    th = rng.uniform(-10.0, 10.0, n)
    m = -(-n // group)
    mu = np.repeat(rng.uniform(0.15, 0.4, m), group)[:n]
    ts = np.repeat(rng.uniform(1.0, 3.0, m), group)[:n] if torque_scale is None else np.full(n, torque_scale)
    return np.stack([d * np.cos(a), d * np.sin(a), th], 1), mu, ts


def solver(body, method, group):
    """``(targets (n, 3), mu (n,), ts (n,)) -> (twists, converged)``, compiled."""
    if method == "ratio":
        def one(t, mu, ts):
            r = tj.solve_slide(body, tj.Surface(mu, torque_scale=ts), t, method=method)
            return r.twist0, r.converged

        return jax.jit(jax.vmap(one))

    def per_group(t, mu, ts):  # (group, 3) targets on one surface: one table
        r = tj.solve_slide(body, tj.Surface(mu[0], torque_scale=ts[0]), t, method=method)
        return r.twist0, r.converged

    @jax.jit
    def solve(t, mu, ts):
        tw, conv = jax.vmap(per_group)(t.reshape(-1, group, 3), mu.reshape(-1, group), ts.reshape(-1, group))
        return tw.reshape(-1, 3), conv.reshape(-1)

    return solve


def checker(body):
    def one(w, mu, ts):
        return tj.slide(body, tj.Surface(mu, torque_scale=ts), w, method="direct", rtol=1e-12).displacement

    return jax.jit(jax.vmap(one))


def run_set(solve, check, targets, mu, ts):
    args = (jnp.asarray(targets), jnp.asarray(mu), jnp.asarray(ts))
    jax.block_until_ready(solve(*args))  # compile (once per body and shape)
    best = np.inf
    for _ in range(2):
        t0 = time.perf_counter()
        tw, conv = jax.block_until_ready(solve(*args))
        best = min(best, time.perf_counter() - t0)
    d = np.asarray(check(tw, args[1], args[2]))
    pos = float(np.max(np.hypot(*(d[:, :2] - targets[:, :2]).T)))
    rot = float(np.max(np.abs(d[:, 2] - targets[:, 2])))
    conv = np.asarray(conv)
    return 100.0 * float(np.mean(conv)), pos, rot, len(targets) / best, int(np.sum(~conv))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=400, help="targets per body and set (default 400)")
    ap.add_argument("--method", default="ratio", choices=("ratio", "table"))
    ap.add_argument("--group", type=int, default=50, help="targets per surface (table method; default 50)")
    ap.add_argument("--bodies", default="disk,ring,annulus")
    ap.add_argument("--seed", type=int, default=7)
    a = ap.parse_args(argv)
    names = [b for b in a.bodies.split(",") if b]
    group = 1
    if a.method == "table":
        names = [b for b in names if b != "ring"]  # rings are not tabulable
        group = a.group
        if a.n % group:
            ap.error(f"--n must be a multiple of --group ({group}) for the table method")
    print(f"axisymmetric inverse, method={a.method!r}, N={a.n} per set; round trip by tapjax.slide(rtol=1e-12) "
          f"(targets 1e-7 m, 1e-6 rad); {jax.devices()[0].platform}")
    print(f"{'body':8s} {'set':>9s} {'converged':>10s} {'failed':>6s} {'max |dxy| m':>12s} {'max |dth| rad':>13s} "
          f"{'solves/s':>10s}")
    for name in names:
        body = BODIES[name]()
        solve, check = solver(body, a.method, group), checker(body)
        sets = [("mixed", None)] + [(f"ts={ts:g}", ts) for ts in TORQUE_SCALES]
        for i, (label, ts) in enumerate(sets):
            tg, mu, tsv = random_targets(a.n, a.seed + 101 * i, ts, group)
            conv, pos, rot, rate, failed = run_set(solve, check, tg, mu, tsv)
            print(f"{name:8s} {label:>9s} {conv:9.2f}% {failed:6d} {pos:12.1e} {rot:13.1e} {rate:10,.0f}", flush=True)


if __name__ == "__main__":
    main()
