"""Slide-trial fitting (issue 10): accuracy against the simulated truth, the thesis's
procedure as the baseline on the same logs, and wall time including compilation.

Synthetic logs as the issue specifies: 500 Hz, 0.1 mm Gaussian noise on two markers
70 mm apart, trials mixing pure translations and spins, the impact at a random instant
between samples; fits started far off (mu x 2, torque scale 1).  Each timing is of a
cold configuration in this process (its first fit compiles).  Run:

    python benchmarks/bench_fitting.py            # everything (~4 min on 2 cores)
    python benchmarks/bench_fitting.py --only disk,square
"""

from __future__ import annotations

import argparse
import math
import time

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

import tapjax as tj  # noqa: E402

MARKERS = [[-0.035, 0.0], [0.035, 0.0]]


def _twists(rng, n, n_translations, speed=(0.2, 0.4), spin=(3.0, 12.0)):
    v = rng.uniform(*speed, n)
    a = rng.uniform(-math.pi, math.pi, n)
    w = rng.uniform(*spin, n) * rng.choice([-1.0, 1.0], n)
    w[:n_translations] = 0.0
    return np.stack([v * np.cos(a), v * np.sin(a), w], -1)


def _rel(a, b):
    return abs(a / b - 1.0)


def _speed_err(twist, truth):
    s, s0 = np.hypot(*np.asarray(twist)[:, :2].T), np.hypot(*np.asarray(truth)[:, :2].T)
    return float(np.max(np.abs(s / s0 - 1.0)))


def _report(name, fit, thesis, truth_vals, truth_twists, seconds):
    lines = [f"{name}: {len(fit.ids)} trials, fitted in {seconds:.1f} s (incl. compilation), "
             f"{fit.iterations} iterations, status {tj.RESULTS.name(fit.status)} ({fit.message})"]
    lines.append(f"  {'':14s} {'truth':>9s} {'trajectory fit':>22s} {'rel. err':>9s} {'thesis proc.':>12s} "
                 f"{'rel. err':>9s} {'ratio':>7s}")
    for k, v in truth_vals.items():
        e1 = _rel(fit.values[k], v)
        e2 = _rel(thesis.values[k], v) if k in thesis.values and math.isfinite(thesis.values[k]) else math.nan
        lines.append(f"  {k:14s} {v:9.4f} {fit.values[k]:12.5f} +- {fit.stderr[k]:7.1e} {e1:9.2%} "
                     f"{thesis.values.get(k, math.nan):12.4f} {e2:9.2%} {e2 / e1:7.1f}x")
    e1, e2 = _speed_err(fit.twist0, truth_twists), _speed_err(thesis.twist0, truth_twists)
    lines.append(f"  {'initial speed':14s} {'(max)':>9s} {'':>22s} {e1:9.2%} {'':>12s} {e2:9.2%} {e2 / e1:7.1f}x")
    return lines


def bench_slide(name, body, surface, n, n_tr, seed, poses=False):
    rng = np.random.default_rng(seed)
    tw = _twists(rng, n, n_tr)
    poses0 = None
    if poses:
        poses0 = np.stack([rng.uniform(-0.1, 0.1, n), rng.uniform(-0.1, 0.1, n), rng.uniform(-math.pi, math.pi, n)],
                          -1)
    ts = tj.simulate_trials(body, surface, tw, poses0=poses0, markers=MARKERS, noise=1e-4, seed=seed)
    t0 = time.perf_counter()
    fit = tj.fit_slides(ts, ("mu", "torque_scale"), initial={"mu": 2 * float(surface.mu), "torque_scale": 1.0})
    sec = time.perf_counter() - t0
    thesis = tj.fit_slides(ts, ("mu", "torque_scale"), method="thesis")
    truth = {"mu": float(surface.mu), "torque_scale": float(surface.torque_scale)}
    return _report(name, fit, thesis, truth, tw, sec)


def bench_striker(seed=7):
    R = 0.048
    body, surface = tj.disk(R, 0.1), tj.Surface(0.17, torque_scale=3.64)
    rng = np.random.default_rng(seed)
    n = 12
    s = rng.uniform(-0.8, 0.8, n)
    s[:4] = 0.0
    inc = rng.uniform(-0.4, 0.4, n)
    inc[:4] = 0.0  # central hits: pure translations (what the thesis's e estimate uses)
    contacts = np.stack([-R * np.cos(s), -R * np.sin(s)], -1)
    ts = tj.simulate_trials(body, surface, striker=tj.Striker.rod(0.1138), contact_model=tj.ContactModel(0.2, 0.86),
                            contacts=contacts, normals=-contacts / R, speeds=rng.uniform(0.3, 0.6, n),
                            incidences=inc, markers=MARKERS, noise=1e-4, seed=seed)
    t0 = time.perf_counter()
    fit = tj.fit_slides(ts, ("mu", "torque_scale", "e"), known={"mu_r": 0.2},
                        initial={"mu": 0.34, "torque_scale": 1.0, "e": 0.5})
    sec = time.perf_counter() - t0
    thesis = tj.fit_slides(ts, ("mu", "torque_scale", "e"), method="thesis", known={"mu_r": 0.2})
    return _report("disk, striker mode (rod striker, e)", fit, thesis, {"mu": 0.17, "torque_scale": 3.64, "e": 0.86},
                   ts.metadata["truth"]["twist0"], sec)


def bench_100(seed=3):
    body, surface = tj.disk(0.048, 0.1), tj.Surface(0.17, torque_scale=3.64)
    tw = _twists(np.random.default_rng(seed), 100, 20)
    ts = tj.simulate_trials(body, surface, tw, markers=MARKERS, noise=1e-4, seed=seed)
    t0 = time.perf_counter()
    fit = tj.fit_slides(ts, ("mu", "torque_scale"))
    sec = time.perf_counter() - t0
    return [f"100 disk trials: {sec:.1f} s including compilation (goal <= 30 s), {fit.iterations} iterations, "
            f"{tj.RESULTS.name(fit.status)}; mu {fit.values['mu']:.5f} +- {fit.stderr['mu']:.1e}, torque scale "
            f"{fit.values['torque_scale']:.4f} +- {fit.stderr['torque_scale']:.1e}"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="100,disk,square,striker")
    which = ap.parse_args().only.split(",")
    lines = []
    if "100" in which:  # first: its compilation is cold
        lines += bench_100()
    if "disk" in which:
        lines += bench_slide("disk (aluminium disk of section 6.4)", tj.disk(0.048, 0.1),
                             tj.Surface(0.17, torque_scale=3.64), 12, 4, seed=1)
    if "square" in which:
        lines += bench_slide("square (aluminium square of section 6.3, random poses)",
                             tj.rectangle(0.0762, 0.0762, 0.2), tj.Surface(0.21, torque_scale=2.17), 12, 4, seed=2,
                             poses=True)
    if "striker" in which:
        lines += bench_striker()
    print("\n".join(lines))
    print("goals (issue 10): mu <= 0.3 %, torque scale <= 2 %, e <= 1 %, initial speed <= 0.5 %, >= 5x closer than "
          "the thesis procedure; 100 disk trials <= 30 s, 12 squares <= 60 s, both including compilation")


if __name__ == "__main__":
    main()
