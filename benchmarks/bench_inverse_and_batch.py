"""Throughput of forward and inverse slides in batches (the inverse-sliding issue's P1-P4).

Every figure is measured in this run, beside its baseline measured in the same run:

* P1  forward disk slides (``slide(..., method="table")`` on a batch: the axisymmetric
      table, built inside the call) vs diffrax Tsit5 + Event with 512-point polar quadrature; error against
      tight direct integration (rtol 1e-13).
* P2  axisymmetric inverse on random targets (d in [0, 0.5] m, alpha in [-10, 10] rad):
      solves/s, convergence, round trip through an independent direct slide; baselines
      the thesis's rectangle bisection (Fig. 2.7) and the ratio method with direct
      integration.
* P3  nonaxisymmetric forward slides (square, random convex heptagon) at rtol 1e-8 by
      ``slide_batch`` (lane refilling), error against rtol 1e-12; baselines in the same
      run: ``jit(vmap(slide))`` and the previous polygon loads (256-point far-field rule).
* P4  ``jacfwd`` of the displacement with respect to the twist vs the forward slide.
* INV nonaxisymmetric inverse (solve_slide_batch: lane-refilling Newton; baseline
      solve_slide "auto", practical then Newton) on targets made by forward slides of
      random twists of a square, a random polygon and a barbell.
* SHARD the P3 square batch with JAX_NUM_CPU_DEVICES = 1 and 2 (two fresh processes).

    python benchmarks/bench_inverse_and_batch.py [--only P1,P2,P3,P4,INV,SHARD] [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import tapjax as tj  # noqa: E402
from tapjax._core.pytree import pytree_dataclass  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_disk_slides import M, MU, R, diffrax_batch, random_twists  # noqa: E402

SURF = tj.Surface(MU)
P3_RTOL = 1e-8  # rtol 1e-7 errs by about 5e-6 on these slides; 1e-8 meets the 1e-6 target
DISK = tj.disk(R, M)


def best_time(fn, *args, repeat=2, compiled=False):
    if not compiled:
        jax.block_until_ready(fn(*args))  # compile
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        best = min(best, time.perf_counter() - t0)
    return best


def rel_err(d, ref):
    pos = np.hypot(*(d[:, :2] - ref[:, :2]).T) / np.maximum(np.hypot(*ref[:, :2].T), 1e-12)
    rot = np.abs(d[:, 2] - ref[:, 2]) / np.maximum(np.abs(ref[:, 2]), 1e-12)
    return float(max(pos.max(), rot.max()))


def random_polygon(seed=3):
    rng = np.random.default_rng(seed)
    ang = np.sort(rng.uniform(0, 2 * np.pi, 7))
    return tj.polygon(np.stack([0.06 * np.cos(ang), 0.035 * np.sin(ang)], 1), 0.2)


def diffrax_rate(n):
    f = diffrax_batch()
    tw = random_twists(n, seed=5)
    return n / best_time(f, tw, repeat=1)


def p1(quick):
    n = 2000 if quick else 10000
    tw = random_twists(n)
    f = lambda t: tj.slide(DISK, SURF, t, method="table")  # noqa: E731  (the table, built inside the call)
    t = best_time(f, tw)
    sub = tw[:500]
    ref = np.asarray(tj.slide(DISK, SURF, sub, method="direct", rtol=1e-13).displacement)
    err = rel_err(np.asarray(f(sub).displacement), ref)
    base = diffrax_rate(100 if quick else 200)
    rate = n / t
    print(f"P1 forward disk slides: {n} in {t:.3f} s -> {rate:,.0f} slides/s (table built inside the call); "
          f"max rel. error {err:.1e}")
    print(f"P1 baseline diffrax Tsit5+Event+512pt: {base:,.1f} slides/s -> ratio {rate / base:,.0f}x (target >= 300x)")
    return base


def axisymmetric_targets(n, seed=0):
    rng = np.random.default_rng(seed)
    d = rng.uniform(0.0, 0.5, n)
    a = rng.uniform(-np.pi, np.pi, n)
    th = rng.uniform(-10.0, 10.0, n)
    return jnp.asarray(np.stack([d * np.cos(a), d * np.sin(a), th], 1))


def p2(quick):
    n = 2000 if quick else 10000
    tg = axisymmetric_targets(n)
    f = lambda t: tj.solve_slide(DISK, SURF, t, method="table")  # noqa: E731  (the table, built inside the call)
    t = best_time(f, tg)
    res = f(tg)
    conv = float(np.mean(np.asarray(res.converged)))
    d = np.asarray(tj.slide(DISK, SURF, res.twist0, method="direct").displacement)  # independent round trip
    pos = float(np.max(np.hypot(*(d[:, :2] - np.asarray(tg[:, :2])).T)))
    rot = float(np.max(np.abs(d[:, 2] - np.asarray(tg[:, 2]))))
    rate = n / t
    print(f"P2 axisymmetric inverse (table): {n} targets in {t:.3f} s -> {rate:,.0f} solves/s; converged "
          f"{100 * conv:.2f}%; round trip by direct slides: max |dxy| {pos:.1e} m, max |dtheta| {rot:.1e} rad "
          f"(targets 1e-7 m, 1e-6 rad); iterations mean {float(np.mean(np.asarray(res.iterations))):.1f}")
    nr = 100 if quick else 400
    g = lambda t: tj.solve_slide(DISK, SURF, t, method="ratio")  # noqa: E731
    tr = best_time(g, tg[:nr], repeat=1)
    rr = g(tg[:nr])
    print(f"P2 baseline ratio method, direct integration (jit(vmap)): {nr / tr:,.1f} solves/s, converged "
          f"{100 * float(np.mean(np.asarray(rr.converged))):.1f}%, iterations mean "
          f"{float(np.mean(np.asarray(rr.iterations))):.1f}")
    nb = 5 if quick else 20
    tj.thesis_bisection(DISK, SURF, np.asarray(tg[0]))  # compile the slide
    t0 = time.perf_counter()
    bs = [tj.thesis_bisection(DISK, SURF, np.asarray(x)) for x in tg[:nb]]
    tb = time.perf_counter() - t0
    print(f"P2 baseline thesis bisection (Fig. 2.7, 0.05 mm / 0.057 deg): {nb / tb:,.2f} solves/s, converged "
          f"{100 * np.mean([b.converged for b in bs]):.0f}%, iterations mean {np.mean([b.iterations for b in bs]):.1f}, "
          f"integrations mean {np.mean([b.evaluations for b in bs]):.1f} (thesis: 8.6, 26)")
    print(f"P2 ratio: table inverse / thesis bisection = {rate / (nb / tb):,.0f}x; / ratio-direct = "
          f"{rate / (nr / tr):,.0f}x (target >= 10,000 solves/s)")


def nonaxisymmetric_twists(n, seed=0):
    rng = np.random.default_rng(seed)
    v = rng.uniform(0.2, 2.0, n)
    a = rng.uniform(-np.pi, np.pi, n)
    w = rng.uniform(-30.0, 30.0, n)
    return jnp.asarray(np.stack([v * np.cos(a), v * np.sin(a), w], 1)), jnp.asarray(rng.uniform(-np.pi, np.pi, n))


@pytree_dataclass
class QuadraturePolygon(tj.Polygon):
    """Baseline for P3: the polygon loads as they were before the far-field expansion
    (the exact per-edge closed form within 4 circumradii, a 256-point fan Gauss rule --
    8 x 8 per triangle -- beyond), for the speed ratio measured in the same run."""

    def prepared(self):
        return self

    def unit_loads(self, v, omega):
        from tapjax._geometry.body import quadrature_far_loads, uniform_region_loads
        from tapjax._geometry.polygon import _closed_form, fan_quadrature

        verts = self.vertices
        return uniform_region_loads(v, omega, self.extent, self.mass / self.area, lambda c: _closed_form(verts, c),
                                    quadrature_far_loads(lambda: fan_quadrature(verts, 8)), 4.0)


def weighted_err(d, ref, k):
    """max over slides of |(dx, dy, k dtheta) error| / |(dx, dy, k dtheta)| (k: radius of
    gyration), and the same for the translation alone."""
    w = np.array([1.0, 1.0, k])
    full = np.linalg.norm((d - ref) * w, axis=1) / np.linalg.norm(ref * w, axis=1)
    pos = np.hypot(*(d[:, :2] - ref[:, :2]).T) / np.maximum(np.hypot(*ref[:, :2].T), 1e-12)
    return float(full.max()), float(pos.max())


P3_LANES = 128  # slide_batch's default (the fastest measured)


def p3(quick, base=None):
    n = 2000 if quick else 10000
    n_ref = 100 if quick else 300
    out = {}
    inf = float("inf")
    for name, body in [("square", tj.rectangle(0.0762, 0.0762, 0.2051)), ("polygon", random_polygon())]:
        tw, th = nonaxisymmetric_twists(n)
        k = float(body.radius_of_gyration)
        ref_res = tj.slide(body, SURF, tw[:n_ref], th[:n_ref], rtol=1e-12)
        ref, ref_dur = np.asarray(ref_res.displacement), np.asarray(ref_res.duration)
        rates = {}
        for mode, dr in (("final-pose", inf), ("with durations", None)):
            f = lambda t, h, dr=dr: tj.slide_batch(body, SURF, t, h, rtol=P3_RTOL, lanes=P3_LANES,  # noqa: E731
                                                   duration_rtol=dr)
            t = best_time(f, tw, th)
            res = f(tw, th)
            err, err_pos = weighted_err(np.asarray(res.displacement[:n_ref]), ref, k)
            err_dur = float(np.max(np.abs(np.asarray(res.duration[:n_ref]) / ref_dur - 1.0)))
            conv = float(np.mean(np.asarray(res.converged)))
            steps = float(np.mean(np.asarray(res.steps)))
            rates[mode] = n / t
            print(f"P3 {name} forward slides, {mode} (rtol {P3_RTOL:g}, duration_rtol {dr}, slide_batch lanes "
                  f"{P3_LANES}, {jax.local_device_count()} device(s)): {n} in {t:.2f} s -> {n / t:,.0f} slides/s, "
                  f"converged {100 * conv:.1f}%, {steps:.1f} accepted steps per slide; max rel. error {err:.1e} "
                  f"(|(dx, dy, k dtheta)|; translation alone {err_pos:.1e}), duration {err_dur:.1e}, against "
                  f"rtol 1e-12 (target >= 10,000/s at <= 1e-6)")
        vm = jax.jit(jax.vmap(lambda a, b: tj.slide(body, SURF, a, b, rtol=P3_RTOL).displacement))
        tv = best_time(vm, tw, th, repeat=1)
        nb = 500 if quick else 1000
        old = QuadraturePolygon(body.vertices, body.mass)
        vo = jax.jit(jax.vmap(lambda a, b: tj.slide(old, SURF, a, b, rtol=P3_RTOL).displacement))
        to = best_time(vo, tw[:nb], th[:nb], repeat=1)
        out[name + " final-pose"] = rates["final-pose"]
        out[name + " with durations"] = rates["with durations"]
        print(f"P3 {name} baselines, same run: jit(vmap(slide)) {n / tv:,.0f}/s -> lane refilling (with durations) "
              f"{rates['with durations'] * tv / n:.2f}x; previous loads (256-point far-field rule) under jit(vmap) "
              f"{nb / to:,.0f}/s -> {rates['with durations'] / (nb / to):.1f}x"
              + (f"; diffrax disk baseline {base:,.1f}/s" if base else ""))
    return out


def p4(quick):
    n = 300 if quick else 1000
    tw, th = nonaxisymmetric_twists(n, seed=1)
    for name, body in [("disk", DISK), ("square", tj.rectangle(0.0762, 0.0762, 0.2051)),
                       ("heptagon", random_polygon())]:
        fwd = jax.jit(jax.vmap(lambda t, h: tj.slide(body, SURF, t, h).displacement))
        jac = jax.jit(jax.vmap(jax.jacfwd(lambda t, h: tj.slide(body, SURF, t, h).displacement)))
        # interleaved, best of five each (the machine's speed varies from run to run)
        jax.block_until_ready((fwd(tw, th), jac(tw, th)))
        tf = tjac = np.inf
        for _ in range(5):
            tf = min(tf, best_time(fwd, tw, th, repeat=1, compiled=True))
            tjac = min(tjac, best_time(jac, tw, th, repeat=1, compiled=True))
        print(f"P4 {name}: forward {n / tf:,.0f} slides/s, jacfwd wrt twist {n / tjac:,.0f}/s -> Jacobian costs "
              f"{tjac / tf:.2f}x a forward slide (target <= 3x)")


INV_LANES = 64


def inverse_general(quick):
    """1,000 reachable targets (334 per body: forward slides of random twists) by
    ``solve_slide_batch`` (lane-refilling Newton), timed after compilation and with it;
    every converged twist checked by an independent tight slide; baseline: ``solve_slide``
    (``method="auto"``, ``jit(vmap)``) on the first targets of each body in the same run."""
    n_each = 20 if quick else 334
    n_base = 10 if quick else 30
    bodies = [("square", tj.rectangle(0.0762, 0.0762, 0.2051)), ("polygon", random_polygon()),
              ("barbell", tj.barbell(0.1, 0.1))]
    total, conv_all, worst, worst_rel, t_all, t_first_all = 0, 0, 0.0, 0.0, 0.0, 0.0
    for i, (name, body) in enumerate(bodies):
        tw, th = nonaxisymmetric_twists(n_each, seed=10 + i)
        fwd = tj.slide(body, SURF, tw, th)
        ok = np.asarray(fwd.converged)
        targets, th = fwd.displacement[ok], th[ok]  # reachable targets: forward slides that converged
        f = lambda t, h: tj.solve_slide_batch(body, SURF, t, h, lanes=INV_LANES)  # noqa: E731
        t0 = time.perf_counter()
        jax.block_until_ready(f(targets, th))  # compilation and the first run
        t_first = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = jax.block_until_ready(f(targets, th))
        t = time.perf_counter() - t0
        c = np.asarray(res.converged)
        # independent check of the converged ones by a tight direct slide
        d = np.asarray(jax.jit(jax.vmap(lambda w, h: tj.slide(body, SURF, w, h, rtol=1e-12).displacement))(
            res.twist0, th))
        err = np.max(np.abs(d - np.asarray(targets)), axis=1)
        tg = np.asarray(targets)
        # relative as the tolerance is: translation / (1 + |d|), rotation / (1 + |dtheta|)
        rel = np.maximum(np.hypot(*(d - tg)[:, :2].T) / (1 + np.hypot(*tg[:, :2].T)),
                         np.abs(d - tg)[:, 2] / (1 + np.abs(tg[:, 2])))
        worst = max(worst, float(np.max(err[c])) if c.any() else np.inf)
        worst_rel = max(worst_rel, float(np.max(rel[c])) if c.any() else np.inf)
        total += len(c)
        conv_all += int(c.sum())
        t_all += t
        t_first_all += t_first
        g = lambda t, h: tj.solve_slide(body, SURF, t, h)  # noqa: E731
        tb = best_time(g, targets[:n_base], th[:n_base], repeat=1)
        rb = g(targets[:n_base], th[:n_base])
        ev = np.asarray(res.evaluations)
        print(f"INV {name}: {len(c)} targets ({int((~ok).sum())} forward slides not converged, left out) in "
              f"{t:.2f} s -> {len(c) / t:,.1f} solves/s (with compilation {t_first:.1f} s); converged "
              f"{100 * c.mean():.1f}%; max residual of converged (tight direct slide) "
              f"{float(np.max(err[c])) if c.any() else np.nan:.1e} "
              f"({float(np.max(rel[c])) if c.any() else np.nan:.1e} relative); "
              f"iterations mean {float(np.mean(np.asarray(res.iterations))):.2f}, slides per target mean "
              f"{ev.mean():.2f} max {ev.max()}")
        print(f"INV {name} baseline solve_slide (auto: practical then Newton, jit(vmap)) on {n_base}: "
              f"{n_base / tb:,.1f} solves/s, converged {100 * float(np.mean(np.asarray(rb.converged))):.0f}% -> "
              f"solve_slide_batch {len(c) / t / (n_base / tb):.1f}x")
    print(f"INV all: {total} targets in {t_all:.1f} s after compilation ({t_first_all:.1f} s with it; target "
          f"<= 60 s); converged {conv_all}/{total} = {100 * conv_all / total:.2f}% (target >= 99%), max residual "
          f"{worst:.1e} m or rad, {worst_rel:.1e} relative to (1 + |target|) (the slides' own accuracy at rtol 1e-10; "
          f"an independent slide contradicting a converged result would show as more than 1e-7 relative)")


def shard(quick):
    rates = {}
    for k in (1, 2):
        env = dict(os.environ, JAX_NUM_CPU_DEVICES=str(k))
        cmd = [sys.executable, __file__, "--only", "P3", "--json"] + (["--quick"] if quick else [])
        out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
        rates[k] = json.loads(out.stdout.strip().splitlines()[-1])
    for name in rates[1]:
        print(f"SHARD {name}: 1 device {rates[1][name]:,.0f} slides/s, 2 devices {rates[2][name]:,.0f} slides/s -> "
              f"speed-up {rates[2][name] / rates[1][name]:.2f}x on {os.cpu_count()} cores")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--only", default="P1,P2,P3,P4,INV,SHARD")
    p.add_argument("--quick", action="store_true")
    p.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    a = p.parse_args()
    parts = a.only.split(",")
    print(f"device: {jax.devices()[0].platform} x {jax.local_device_count()}, float64, {os.cpu_count()} cores")
    base = None
    if "P1" in parts:
        base = p1(a.quick)
    if "P2" in parts:
        p2(a.quick)
    if "P3" in parts:
        rates = p3(a.quick, base)
        if a.json:
            print(json.dumps(rates))
    if "P4" in parts:
        p4(a.quick)
    if "INV" in parts:
        inverse_general(a.quick)
    if "SHARD" in parts:
        shard(a.quick)


if __name__ == "__main__":
    main()
