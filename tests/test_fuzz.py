"""Property-based fuzz suite of the public API (issue 15).

Hypothesis draws seeds (and a few discrete choices); ``fuzz_cases`` turns each into a
batch of a few hundred cases -- random bodies (convex polygons, annuli, point sets,
disks, rings), twists at every special case (pure spin, pure translation, the ICR on the
rim / inside / at twice the radius, tiny and huge speeds, zero), random impacts -- with
invalid lanes mixed in, and one compiled, vmapped function per entry point and body kind
evaluates the batch (so the cost is one compilation per function, not per case).

Asserted for valid input: finite values and gradients, honest statuses (no false
``converged``: slides obey the trajectory scaling law and rotate with the frame, solved
twists slide back onto their targets), friction never does positive work, impulses are
compressive, inside the friction cone and never gain energy under Poisson's law, the
inverse impact reproduces the impulse.  For invalid input: a ``ValueError``/``TypeError``
naming the parameter (concrete) or the ``invalid_input`` status with NaN results
(traced).  Determinism: a batch run twice gives identical bits; sharded and unsharded
batches agree to the integration tolerance (``slow``: a fresh 2-device process).

Reproducible: ``derandomize=True`` and no example database.  The default run evaluates
the ``DEFAULT`` budget (``CASES`` counts the generated cases; the last test checks the
total), the ``slow`` marker the larger profile (``python -m pytest -m slow``).
"""

from __future__ import annotations

import collections
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

import fuzz_cases as fc
import tapjax as tj
from tapjax import RESULTS

ROOT = Path(__file__).resolve().parents[1]

#: generated cases per entry point in this process (the last test checks the total)
CASES = collections.Counter()
DEFAULT_MIN_CASES = 2_000
SLOW_MIN_CASES = 100_000

SEEDS = st.integers(0, 2**32 - 1)


def fuzz(examples):
    """Hypothesis settings: reproducible (derandomized, no database), no deadline (the
    first example compiles), no shrinking (a failing seed is reported as it is)."""
    return settings(max_examples=examples, deadline=None, derandomize=True, database=None,
                    phases=(Phase.explicit, Phase.generate), suppress_health_check=list(HealthCheck))


def nan_equal(a, b):
    return all(np.array_equal(np.asarray(x), np.asarray(y), equal_nan=True)
               for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)))


# ------------------------------------------------------------------------ bodies

def body_kinds(n_poly=6, n_pts=4):
    return {"disk": 2, "ring": 2, "annulus": 3, f"polygon{n_poly}": 2, f"points{n_pts}": 2}


def build(kind, p):
    """The body of ``kind`` from its parameter tuple (traced inside the vmapped call, so
    the constructors' traced checks -- NaN for out-of-range values -- are exercised)."""
    if kind == "disk":
        return tj.disk(p[0], p[1])
    if kind == "ring":
        return tj.ring(p[0], p[1])
    if kind == "annulus":
        return tj.annulus(p[0], p[1], p[2])
    if kind.startswith("polygon"):
        return tj.polygon(p[0], p[1])
    if kind.startswith("points"):
        return tj.points(p[0], p[1])
    raise ValueError(kind)


def random_bodies(rng, kind, n):
    """``(params, extent)``: a tuple of (n, ...) arrays and the bodies' extents (n,)."""
    if kind in ("disk", "ring"):
        r, m = fc.disks(rng, n)
        return (r, m), r
    if kind == "annulus":
        ri, ro, m = fc.annuli(rng, n)
        return (ri, ro, m), ro
    if kind.startswith("polygon"):
        v, m = fc.polygons(rng, n, int(kind[7:]))
        c = v - v.mean(1, keepdims=True)
        return (v, m), np.sqrt(np.max(np.sum(c**2, -1), -1))
    if kind.startswith("points"):
        p, m = fc.point_sets(rng, n, int(kind[6:]))
        com = np.sum(p * m[..., None], 1) / np.sum(m, 1)[:, None]
        return (p, m), np.sqrt(np.max(np.sum((p - com[:, None]) ** 2, -1), -1))
    raise ValueError(kind)


INVALID = ("twist", "theta", "mu", "g", "torque_scale", "body")


def make_invalid(rng, codes, params, surf, twists, theta):
    """Write an invalid value into every lane whose code is not -1 (``INVALID[code]``);
    returns copies."""
    params = [np.array(p, dtype=float) for p in params]
    mu, g, ts = (np.array(x, dtype=float) for x in surf)
    twists, theta = np.array(twists, dtype=float), np.array(theta, dtype=float)
    for i in np.flatnonzero(codes >= 0):
        what = INVALID[codes[i]]
        if what == "twist":
            twists[i, rng.integers(0, 3)] = fc.NONFINITE[rng.integers(0, 3)]
        elif what == "theta":
            theta[i] = fc.NONFINITE[rng.integers(0, 3)]
        elif what == "mu":
            mu[i] = fc.bad_value(rng, ("nonfinite", "negative")[rng.integers(0, 2)])
        elif what in ("g", "torque_scale"):
            arr = g if what == "g" else ts
            arr[i] = fc.bad_value(rng, ("nonfinite", "negative", "zero")[rng.integers(0, 3)])
        else:  # one body parameter: a mass, a radius, a vertex or a support point
            j = rng.integers(0, len(params))
            p = params[j][i]
            bad = fc.bad_value(rng, ("nonfinite", "negative", "zero")[rng.integers(0, 3)])
            if p.ndim == 0:
                params[j][i] = bad
            elif p.ndim == 1:  # point masses: one of them
                params[j][i, rng.integers(0, p.shape[0])] = bad
            else:  # coordinates: only non-finite ones are invalid
                params[j][i, rng.integers(0, p.shape[0]), rng.integers(0, 2)] = fc.NONFINITE[rng.integers(0, 3)]
    return tuple(params), (mu, g, ts), twists, theta


# ---------------------------------------------------------------- friction loads

_WRENCH = {}


def wrench_fn(kind, body_jacobian):
    """Compiled: per lane the wrench, its Jacobian in the twist (and, with
    ``body_jacobian``, in the body parameters) and the body's mass."""
    if (kind, body_jacobian) not in _WRENCH:
        def one(bp, sp, tw, th):
            surf = tj.Surface(*sp)

            def f(t, p):
                w = tj.friction_wrench(build(kind, p), surf, t, th)
                return w, w

            if body_jacobian:
                (j_tw, j_p), w = jax.jacfwd(f, argnums=(0, 1), has_aux=True)(tw, bp)
            else:
                (j_tw, w), j_p = jax.jacfwd(f, has_aux=True)(tw, bp), ()
            return w, j_tw, j_p, build(kind, bp).mass

        _WRENCH[kind, body_jacobian] = jax.jit(jax.vmap(one))
    return _WRENCH[kind, body_jacobian]


def check_wrench(kind, seed, n, body_jacobian=False):
    rng = np.random.default_rng(seed)
    params, extent = random_bodies(rng, kind, n)
    surf = fc.surfaces(rng, n)
    tw = fc.special_twists(rng, n, extent)
    th = fc.unit_angles(rng, n)
    codes = fc.inject(rng, n, INVALID, 0.15)
    params, surf, tw, th = make_invalid(rng, codes, params, surf, tw, th)
    w, j_tw, j_p, mass = jax.tree_util.tree_map(np.asarray, wrench_fn(kind, body_jacobian)(params, surf, tw, th))
    ok, bad = codes < 0, codes >= 0
    assert np.all(np.isnan(w[bad])), f"{kind}: invalid input gave a finite wrench component (seed {seed})"
    assert np.all(np.isfinite(w[ok])), f"{kind}: non-finite wrench for valid input (seed {seed})"
    assert np.all(np.isfinite(j_tw[ok])), f"{kind}: non-finite twist Jacobian (seed {seed})"
    assert all(np.all(np.isfinite(j[ok])) for j in jax.tree_util.tree_leaves(j_p)), f"{kind}: body Jacobian"
    mu, g, ts = surf
    # |F| <= mu M g, and friction never does positive work: F.v + (tau / ts) omega <= 0
    fmax = mu * g * mass
    assert np.all(np.hypot(w[ok, 0], w[ok, 1]) <= fmax[ok] * (1 + 1e-9))
    power = w[:, 0] * tw[:, 0] + w[:, 1] * tw[:, 1] + w[:, 2] / ts * tw[:, 2]
    scale = fmax * (np.hypot(tw[:, 0], tw[:, 1]) + extent * np.abs(tw[:, 2]))
    assert np.all(power[ok] <= 1e-9 * scale[ok])
    zero = ok & np.all(tw == 0, 1)
    assert np.all(w[zero] == 0)
    CASES["friction_wrench"] += n


WRENCH_KINDS = list(body_kinds())


@pytest.mark.parametrize("kind", WRENCH_KINDS)
@fuzz(2)
@given(seed=SEEDS)
def test_friction_wrench_fuzz(kind, seed):
    check_wrench(kind, seed, 200)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["ring", "annulus", "polygon3", "polygon5", "points3"])
@fuzz(4)
@given(seed=SEEDS)
def test_friction_wrench_fuzz_slow(kind, seed):
    # (the Jacobian in 16 or 24 vertex coordinates takes a minute to compile: values and
    # twist Jacobians only for the larger polygons)
    check_wrench(kind, seed, 800, body_jacobian=kind not in ("polygon8", "polygon12"))


# ------------------------------------------------------------------------ slides

_SLIDE = {}


def slide_fn(kind):
    """Compiled: one slide per lane; ``rtol`` and ``max_steps`` per lane too (traced
    options, so a tighter reference slide shares the program)."""
    if kind not in _SLIDE:
        def one(bp, sp, tw, th, rtol=1e-10, max_steps=4096):
            return tj.slide(build(kind, bp), tj.Surface(*sp), tw, th, rtol=rtol, max_steps=max_steps)

        _SLIDE[kind] = jax.jit(jax.vmap(one))
    return _SLIDE[kind]


def run_slides(kind, params, surf, tw, th, rtol=1e-10, max_steps=4096):
    """The compiled slides of ``kind`` with every lane argument given (one program)."""
    n = len(th)
    return slide_fn(kind)(tuple(params), tuple(surf), tw, th, np.broadcast_to(rtol, (n,)).astype(float),
                          np.broadcast_to(max_steps, (n,)).astype(np.int32))


def rotate(xy, a):
    c, s = np.cos(a), np.sin(a)
    return np.stack([c * xy[:, 0] - s * xy[:, 1], s * xy[:, 0] + c * xy[:, 1]], 1)


def slide_cases(rng, kind, n, invalid=0.15, no_friction=0.05):
    params, extent = random_bodies(rng, kind, n)
    surf = fc.surfaces(rng, n)
    # huge twists (1e3 times generic ones) only for axisymmetric bodies: a polygon's loads
    # change with its orientation, and such a slide turns a million radians -- thousands
    # of steps per thousand turns (honestly reported as max_steps; and a vmapped batch
    # waits for its slowest lane); moderate spins for them too
    if kind in AXISYMMETRIC:
        tw = fc.special_twists(rng, n, extent)
    else:
        tw = fc.special_twists(rng, n, extent, huge=3.0, spin_max=15.0, speed_max=2.0)
    th = fc.unit_angles(rng, n)
    codes = fc.inject(rng, n, INVALID, invalid)
    params, surf, tw, th = make_invalid(rng, codes, params, surf, tw, th)
    free = (codes < 0) & (rng.uniform(size=n) < no_friction)
    surf = (np.where(free, 0.0, surf[0]),) + tuple(surf[1:])
    return params, surf, tw, th, codes, free, extent


AXISYMMETRIC = ("disk", "ring", "annulus")


def check_slide(kind, seed, n, determinism=False):
    """``n`` random slides, each also run at a 10 times tighter tolerance -- for
    axisymmetric bodies scaled by a power of two ``k`` as well (the trajectory scaling
    law: ``d(k w) = k^2 d(w)``, ``t(k w) = k t(w)``; it does not hold where the loads
    depend on the orientation) -- and rotated with its orientation (``d`` rotates with
    the frame): 3 n lanes in one call.  So "converged" is checked against a reference."""
    rng = np.random.default_rng(seed)
    params, surf, tw, th, codes, free, _ = slide_cases(rng, kind, n)
    k = 2.0 ** rng.integers(-3, 4, n) if kind in AXISYMMETRIC else np.ones(n)
    alpha = fc.unit_angles(rng, n)
    tw_rot = np.concatenate([rotate(tw[:, :2], alpha), tw[:, 2:]], 1)
    cat = lambda *xs: np.concatenate(xs)  # noqa: E731
    rtol = cat(np.full(n, 1e-10), np.full(n, 1e-11), np.full(n, 1e-10))
    steps = cat(np.full(n, 4096), np.full(n, 8192), np.full(n, 4096)).astype(np.int32)
    args = (tuple(cat(p, p, p) for p in params), tuple(cat(s, s, s) for s in surf),
            cat(tw, tw * k[:, None], tw_rot), cat(th, th, th + alpha), rtol, steps)
    res = slide_fn(kind)(*args)
    if determinism:  # the same batch twice: the same bits
        assert nan_equal(res, slide_fn(kind)(*args)), f"{kind}: a batch run twice differed (seed {seed})"
    d, t, status = (np.asarray(x) for x in (res.displacement, res.duration, res.status))
    (d0, ds, dr), (t0, ts_, tr), (s0, ss, sr) = (np.split(x, 3) for x in (d, t, status))
    bad, ok = codes >= 0, (codes < 0) & ~free
    moving = ~np.all(tw == 0, 1)
    for s, dd, tt in ((s0, d0, t0), (ss, ds, ts_), (sr, dr, tr)):
        assert np.all(s[bad] == RESULTS.invalid_input), f"{kind}: invalid input not flagged (seed {seed})"
        assert np.all(np.isnan(dd[bad])) and np.all(np.isnan(tt[bad])), f"{kind}: invalid input gave numbers"
        if kind.startswith("points"):
            # the documented limitation: a point set that sticks at a support point and
            # breaks free before rest ends with max_steps (never a false converged,
            # never another failure); rare (9 of 4,920 random 3- and 4-point slides)
            assert np.all((s[ok] == RESULTS.converged) | (s[ok] == RESULTS.max_steps)), \
                f"{kind}: valid slides failed: {s[ok]} (seed {seed})"
            assert np.mean(s[ok] == RESULTS.max_steps) <= 0.02, f"{kind}: too many max_steps (seed {seed})"
            ok = ok & (s == RESULTS.converged)
        else:
            assert np.all(s[ok] == RESULTS.converged), f"{kind}: valid slides not converged: {s[ok]} (seed {seed})"
        # no friction: nothing stops -- never reported as converged (unless nothing moves)
        assert np.all(s[free & moving] == RESULTS.no_dissipation)
    assert np.all(np.isfinite(d0[ok])) and np.all(np.isfinite(t0[ok])) and np.all(t0[ok] >= 0)
    assert np.all(d0[ok & ~moving] == 0) and np.all(t0[ok & ~moving] == 0)
    mag = np.abs(d0[:, :2]).max(1) + np.abs(d0[:, 2])
    # the integrator carries the rotation since the start, so a tiny rotation keeps its
    # relative digits at any theta0 (a 1e-9 m/s twist at theta0 = 0.3 included): only a
    # rounding floor
    atol = 16 * np.finfo(float).tiny * (1 + k**2)
    # against the tight (and, axisymmetric, scaled) reference: rtol 1e-10 is "about 1e-9
    # relative" (README); measured up to 1.4e-8 on slides that turn several radians
    # relative (point sets: a pivot is detected once the pivot point's speed is below 1e3
    # rtol of the rotation speed, so their slides are good to about 1e3 rtol)
    tol = 2e-6 if kind.startswith("points") else 1e-7
    err_s = np.abs(ds - k[:, None] ** 2 * d0).max(1)
    assert np.all(err_s[ok] <= tol * k[ok] ** 2 * mag[ok] + atol[ok]), \
        f"{kind}: a converged slide is off its reference by {np.max(err_s[ok] / (k[ok]**2 * mag[ok] + atol[ok]))}"
    assert np.allclose(ts_[ok], k[ok] * t0[ok], rtol=tol, atol=0)
    # frame covariance: the displacement rotates with the start pose
    err_r = np.abs(np.concatenate([dr[:, :2] - rotate(d0[:, :2], alpha), dr[:, 2:] - d0[:, 2:]], 1)).max(1)
    assert np.all(err_r[ok] <= tol * mag[ok] + atol[ok]), f"{kind}: rotation covariance (seed {seed})"
    CASES["slide"] += n


SLIDE_KINDS = {"disk": 96, "polygon6": 64}  # (point sets: the slow profile)


@pytest.mark.parametrize("kind", list(SLIDE_KINDS))
@fuzz(2)
@given(seed=SEEDS)
def test_slide_fuzz(kind, seed):
    check_slide(kind, seed, SLIDE_KINDS[kind], determinism=True)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["ring", "annulus", "points4"])
@fuzz(2)
@given(seed=SEEDS)
def test_slide_fuzz_slow(kind, seed):
    check_slide(kind, seed, 256)


_SLIDE_JAC = {}


def slide_jacobian_fn(kind):
    """Compiled: the displacement, duration and status of a slide and the Jacobian of the
    displacement and duration in the twist, the orientation and mu, per lane."""
    if kind not in _SLIDE_JAC:
        def one(bp, sp, tw, th):
            def f(t, h, mu):
                r = tj.slide(build(kind, bp), tj.Surface(mu, sp[1], sp[2]), t, h)
                out = jnp.concatenate([r.displacement, r.duration[None]])
                return out, (out, r.status)

            jac, (out, status) = jax.jacfwd(f, argnums=(0, 1, 2), has_aux=True)(tw, th, sp[0])
            return out, status, jnp.concatenate([jac[0], jac[1][:, None], jac[2][:, None]], 1)

        _SLIDE_JAC[kind] = jax.jit(jax.vmap(one))
    return _SLIDE_JAC[kind]


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["annulus", "points3"])
@fuzz(2)
@given(seed=SEEDS)
def test_slide_gradients_fuzz_slow(kind, seed):
    """Finite Jacobians (``jacfwd``) of converged slides in the twist, orientation and mu
    (zero twists, where the slide is not differentiable in the direction, left out)."""
    rng = np.random.default_rng(seed)
    n = 64
    params, surf, tw, th, codes, free, _ = slide_cases(rng, kind, n, invalid=0.0, no_friction=0.0)
    still = np.all(tw == 0, 1)
    tw[still] = [0.5, 0.1, 2.0]
    out, status, jac = (np.asarray(a) for a in slide_jacobian_fn(kind)(params, surf, tw, th))
    assert np.all(status == RESULTS.converged) and np.all(np.isfinite(out))
    assert np.all(np.isfinite(jac)), f"{kind}: non-finite slide Jacobian (seed {seed})"
    CASES["slide (jacfwd)"] += n


# ----------------------------------------------------------------------- impacts

_IMPACT = {}


def impact_fn(law):
    """Compiled: impulse, mode, energy change and the Jacobian of the impulse in all
    seven inputs, per lane."""
    if law not in _IMPACT:
        def one(x):
            def f(x):
                r = tj.impact_impulse(*x, law=law)
                p = jnp.stack([r.Px, r.Py])
                return p, (p, r.mode)

            jac, (p, mode) = jax.jacfwd(f, has_aux=True)(x)
            return p, mode, tj.impact_energy_change(*x[:5], p[0], p[1]), jac

        _IMPACT[law] = jax.jit(jax.vmap(one))
    return _IMPACT[law]


IMPACT_INVALID = ("B", "C0", "S0", "mu_r", "e")


def impact_cases(rng, n, invalid=0.15):
    x = np.stack(fc.impacts(rng, n), 1)
    codes = fc.inject(rng, n, IMPACT_INVALID, invalid)
    for i in np.flatnonzero(codes >= 0):
        what = IMPACT_INVALID[codes[i]]
        if what == "B":  # not positive definite, or not finite
            j = rng.integers(0, 3)
            if rng.uniform() < 0.5:
                x[i, j] = fc.NONFINITE[rng.integers(0, 3)]
            elif j < 2:
                x[i, j] = -abs(x[i, j])
            else:
                x[i, 2] = np.sqrt(x[i, 0] * x[i, 1]) * rng.uniform(1.0, 2.0)
        elif what == "C0":  # separating or grazing, or not finite
            x[i, 3] = (rng.uniform(0, 1), 0.0, fc.NONFINITE[rng.integers(0, 3)])[rng.integers(0, 3)]
        elif what == "S0":
            x[i, 4] = fc.NONFINITE[rng.integers(0, 3)]
        elif what == "mu_r":
            x[i, 5] = fc.bad_value(rng, ("nonfinite", "negative")[rng.integers(0, 2)])
        else:
            x[i, 6] = (-rng.uniform(1e-9, 1), 1 + rng.uniform(1e-9, 1), fc.NONFINITE[rng.integers(0, 3)])[
                rng.integers(0, 3)]
    return x, codes


def check_impacts(seed, n, laws=("poisson", "newton")):
    rng = np.random.default_rng(seed)
    x, codes = impact_cases(rng, n)
    ok, bad = codes < 0, codes >= 0
    for law in laws:
        p, mode, de, jac = (np.asarray(a) for a in impact_fn(law)(jnp.asarray(x)))
        assert np.all(np.isnan(p[bad])) and np.all(mode[bad] == tj.INVALID_IMPACT), f"invalid impacts ({seed})"
        assert np.all(np.isfinite(p[ok])) and np.all(np.isfinite(jac[ok])), f"non-finite impulse ({law}, {seed})"
        assert np.all((mode[ok] >= 0) & (mode[ok] < len(tj.IMPACT_MODES)))
        px, py, mu = p[ok, 0], p[ok, 1], x[ok, 5]
        assert np.all(py >= 0) and np.all(np.abs(px) <= mu * py * (1 + 1e-9) + 1e-300), f"friction cone ({seed})"
        if law == "poisson":  # never gains energy
            scale = (np.abs(px) + py) * (np.abs(x[ok, 3]) + np.abs(x[ok, 4]))
            assert np.all(de[ok] <= 1e-10 * scale), f"Poisson impact gained energy ({seed})"
    CASES["impact_impulse"] += len(laws) * n
    return x, codes


_INVERSE_IMPACT = []


def inverse_impact_fn():
    if not _INVERSE_IMPACT:
        def one(x, px, py):
            st_ = tj.strike_for_impulse(x[0], x[1], x[2], px, py, x[5], x[6])
            again = tj.impact_impulse(x[0], x[1], x[2], st_.C0, st_.S0, x[5], x[6])
            return st_.speed, st_.feasible, st_.status, jnp.stack([again.Px, again.Py])

        _INVERSE_IMPACT.append(jax.jit(jax.vmap(one)))
    return _INVERSE_IMPACT[0]


def check_inverse_impacts(seed, n):
    """Impulses made by forward impacts are producible, and the setting found makes
    them again; invalid lanes give NaN and ``invalid_input``."""
    rng = np.random.default_rng(seed)
    x, codes = impact_cases(rng, n)
    valid_x = np.stack(fc.impacts(np.random.default_rng(seed), n), 1)
    p = np.asarray(impact_fn("poisson")(jnp.asarray(valid_x))[0])
    # invalid lanes: an invalid contact (B, mu_r, e) or a non-finite impulse
    xin, pin = valid_x.copy(), p.copy()
    for i in np.flatnonzero(codes >= 0):
        what = IMPACT_INVALID[codes[i]]
        if what in ("C0", "S0"):
            pin[i, rng.integers(0, 2)] = fc.NONFINITE[rng.integers(0, 3)]
        else:
            xin[i] = x[i]
    speed, feasible, status, again = (np.asarray(a) for a in inverse_impact_fn()(xin, pin[:, 0], pin[:, 1]))
    ok, bad = codes < 0, codes >= 0
    assert np.all(status[bad] == RESULTS.invalid_input) and np.all(np.isnan(speed[bad]))
    assert np.all(feasible[ok]), f"forward impulses reported infeasible (seed {seed})"
    err = np.hypot(*(again[ok] - p[ok]).T) / np.hypot(*p[ok].T)
    assert np.all(err <= 1e-8), f"strike_for_impulse round trip: {err.max()} (seed {seed})"
    CASES["strike_for_impulse"] += n


@fuzz(2)
@given(seed=SEEDS)
def test_impact_fuzz(seed):
    check_impacts(seed, 4000, laws=("poisson",))  # (Newton's law: the slow profile)
    check_inverse_impacts(seed, 1000)


@pytest.mark.slow
@fuzz(20)
@given(seed=SEEDS)
def test_impact_fuzz_slow(seed):
    check_impacts(seed, 5000)
    check_inverse_impacts(seed, 2000)


# ----------------------------------------------------------- strikes, collisions

_COLLIDE = []

STRIKE_INVALID = ("speed", "incidence", "pose", "contact", "normal", "mu_r", "e", "mass", "striker")


def collide_fn():
    """Compiled: a strike and a collision of a random disk and ball per lane."""
    if not _COLLIDE:
        def one(r, m, ms, rs, mu_r, e, s_ang, speed, inc, pose, tw, tws, contact_scale, normal_scale):
            body = tj.disk(r, m)
            ball = tj.Striker.sphere(ms, rs)
            model = tj.ContactModel(mu_r, e)
            u = jnp.stack([jnp.cos(s_ang), jnp.sin(s_ang)])
            kw = dict(contact=r * u * contact_scale, normal=-u * normal_scale, contact_model=model, pose=pose)
            hit = tj.strike(body, ball, speed=speed, incidence=inc, **kw)
            col = tj.collide(body, ball, twist=tw, striker_twist=tws, **kw)
            return hit.twist, hit.status, col.twist, col.striker_twist, col.status, col.C0, body.inertia, ball.inertia

        _COLLIDE.append(jax.jit(jax.vmap(one)))
    return _COLLIDE[0]


def check_collisions(seed, n):
    rng = np.random.default_rng(seed)
    r, m = fc.disks(rng, n)
    ms, rs = rng.uniform(0.005, 0.5, n), rng.uniform(0.003, 0.03, n)
    mu_r, e = rng.uniform(0, 1, n), rng.uniform(0, 1, n)
    s_ang, speed, inc = fc.unit_angles(rng, n), 10.0 ** rng.uniform(-2, 1, n), rng.uniform(-1.5, 1.5, n)
    pose = np.stack([rng.normal(0, 1, n), rng.normal(0, 1, n), fc.unit_angles(rng, n)], 1)
    tw = rng.normal(0, 1, (n, 3)) * [1, 1, 10]
    tws = rng.normal(0, 2, (n, 3)) * [1, 1, 0]
    cs, ns = np.ones(n), 10.0 ** rng.uniform(-1, 1, n)
    codes = fc.inject(rng, n, STRIKE_INVALID, 0.2)
    for i in np.flatnonzero(codes >= 0):
        what, nf = STRIKE_INVALID[codes[i]], fc.NONFINITE[rng.integers(0, 3)]
        if what == "speed":
            speed[i] = (nf, -speed[i], 0.0)[rng.integers(0, 3)]
        elif what == "incidence":
            inc[i] = (nf, np.pi / 2, -2.0)[rng.integers(0, 3)]
        elif what == "pose":
            pose[i, rng.integers(0, 3)] = nf
        elif what == "contact":
            cs[i] = nf
        elif what == "normal":
            ns[i] = (nf, 0.0)[rng.integers(0, 2)]
        elif what == "mu_r":
            mu_r[i] = fc.bad_value(rng, ("nonfinite", "negative")[rng.integers(0, 2)])
        elif what == "e":
            e[i] = (nf, -0.5, 1.5)[rng.integers(0, 3)]
        elif what == "mass":
            m[i] = fc.bad_value(rng, ("nonfinite", "negative", "zero")[rng.integers(0, 3)])
        else:
            ms[i] = fc.bad_value(rng, ("nonfinite", "negative", "zero")[rng.integers(0, 3)])
    # the collision's own inputs: a non-finite twist in a fifth of the invalid lanes
    twist_bad = (codes >= 0) & (rng.uniform(size=n) < 0.2)
    tw[twist_bad, 0] = np.nan
    out = collide_fn()(r, m, ms, rs, mu_r, e, s_ang, speed, inc, pose, tw, tws, cs, ns)
    h_tw, h_st, c_tw, c_stw, c_st, c0, inertia, i_s = (np.asarray(a) for a in out)
    ok, bad = codes < 0, codes >= 0
    speed_only = np.isin(codes, [STRIKE_INVALID.index("speed"), STRIKE_INVALID.index("incidence")]) & ~twist_bad
    assert np.all(h_st[bad] == RESULTS.invalid_input) and np.all(np.isnan(h_tw[bad])), f"strike ({seed})"
    assert np.all(h_st[ok] == RESULTS.converged) and np.all(np.isfinite(h_tw[ok]))
    # collisions: invalid unless only the strike's speed / incidence was bad; separating bodies flagged
    c_bad = bad & ~speed_only
    assert np.all(c_st[c_bad] == RESULTS.invalid_input) and np.all(np.isnan(c_tw[c_bad])), f"collide ({seed})"
    c_ok = ~c_bad
    approaching = c_ok & (c0 < 0)
    assert np.all(c_st[c_ok & ~approaching] == RESULTS.invalid_input)
    assert np.all(c_st[approaching] == RESULTS.converged) and np.all(np.isfinite(c_tw[approaching]))
    # energy of body and ball never grows (Poisson's law)
    def energy(t, mass, inertia):
        return 0.5 * mass * (t[:, 0] ** 2 + t[:, 1] ** 2) + 0.5 * inertia * t[:, 2] ** 2
    e0 = energy(tw, m, inertia) + energy(tws, ms, i_s)
    e1 = energy(c_tw, m, inertia) + energy(c_stw, ms, i_s)
    a = approaching
    assert np.all(e1[a] <= e0[a] * (1 + 1e-10)), f"a collision gained energy (seed {seed})"
    CASES["strike"] += n
    CASES["collide"] += n


@fuzz(2)
@given(seed=SEEDS)
def test_strike_and_collide_fuzz(seed):
    check_collisions(seed, 1000)


@pytest.mark.slow
@fuzz(10)
@given(seed=SEEDS)
def test_strike_and_collide_fuzz_slow(seed):
    check_collisions(seed, 4000)


# ------------------------------------------------------------ inverse sliding

def solve_targets(rng, n):
    """Targets of every kind: random, pure translation, pure rotation, tiny, large, zero."""
    d = 10.0 ** rng.uniform(-2, 0, n)
    a = fc.unit_angles(rng, n)
    t = np.stack([d * np.cos(a), d * np.sin(a), rng.uniform(-10, 10, n)], 1)
    kind = rng.integers(0, 6, n)
    t[kind == 1, 2] = 0.0
    t[kind == 2, :2] = 0.0
    t[kind == 3] *= 1e-6
    t[kind == 4] *= 5.0
    t[kind == 5] = 0.0
    return t


def check_solve_disk(seed, n_lanes=3 * SLIDE_KINDS["disk"]):
    """16 targets (the batch shape of tests/test_inverse.py, so the compiled solve is
    shared) on a random disk and surface: every solve converges (the ratio method does for
    every target) and its twist slides back onto the target."""
    rng = np.random.default_rng(seed)
    r, m = (float(x[0]) for x in fc.disks(rng, 1))
    mu, g, ts = (float(x[0]) for x in fc.surfaces(rng, 1))
    # (Python floats, as in tests/test_inverse.py: weakly typed leaves, the same program)
    body, surf = tj.disk(r, m), tj.Surface(mu, g, ts)
    targets = solve_targets(rng, 16)
    res = tj.solve_slide(body, surf, targets, method="ratio")
    assert bool(np.all(np.asarray(res.converged))), f"ratio method did not converge (seed {seed})"
    tw = np.asarray(res.twist0)
    assert np.all(np.isfinite(tw))
    # slide back in the fuzz's compiled disk slides (lanes padded with copies)
    idx = np.arange(n_lanes) % 16
    full = lambda x: np.full(n_lanes, x)  # noqa: E731
    back = run_slides("disk", (full(r), full(m)), (full(mu), full(g), full(ts)), tw[idx], np.zeros(n_lanes))
    d = np.asarray(back.displacement)[:16]
    tol = 10 * 1e-9
    assert np.all(np.hypot(*(d[:, :2] - targets[:, :2]).T) <= tol * (1 + np.hypot(*targets[:, :2].T)))
    assert np.all(np.abs(d[:, 2] - targets[:, 2]) <= tol * (1 + np.abs(targets[:, 2])))
    CASES["solve_slide"] += 16


@fuzz(2)
@given(seed=SEEDS)
def test_solve_slide_round_trip_fuzz(seed):
    check_solve_disk(seed)


_SOLVE = {}


def solve_fn(kind):
    if kind not in _SOLVE:
        def one(bp, sp, target, th):
            return tj.solve_slide(build(kind, bp), tj.Surface(*sp), target, th)

        _SOLVE[kind] = jax.jit(jax.vmap(one))
    return _SOLVE[kind]


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["ring", "polygon4"])
@fuzz(1)  # (one batch each: a polygon's solve compiles jacfwd of its slide and iterates ~2 min)
@given(seed=SEEDS)
def test_solve_slide_fuzz_slow(kind, seed):
    """Random bodies and targets made by forward slides (reachable), invalid lanes mixed
    in: converged only when a final slide meets the target (no false "converged");
    invalid lanes flagged with NaN twists."""
    rng = np.random.default_rng(seed)
    n = 64
    params, surf, tw, th, codes, free, _ = slide_cases(rng, kind, n, no_friction=0.0)
    valid = codes < 0
    tw = np.where(valid[:, None], tw * 0.3, tw)
    fwd = run_slides(kind, [np.concatenate([p] * 3) for p in params], [np.concatenate([s] * 3) for s in surf],
                     np.concatenate([np.where(valid[:, None], tw, 0.0)] * 3), np.concatenate([th] * 3))
    targets = np.asarray(fwd.displacement)[:n]
    targets = np.where(valid[:, None], targets, np.where(np.isfinite(tw), 0.1, np.nan))
    res = solve_fn(kind)(params, surf, targets, th)
    status, tw0 = np.asarray(res.status), np.asarray(res.twist0)
    bad = codes >= 0
    assert np.all(status[bad] == RESULTS.invalid_input) and np.all(np.isnan(tw0[bad]))
    conv = status == RESULTS.converged
    chk = run_slides(kind, [np.concatenate([p] * 3) for p in params], [np.concatenate([s] * 3) for s in surf],
                     np.concatenate([np.where(conv[:, None], tw0, 0.0)] * 3), np.concatenate([th] * 3))
    d = np.asarray(chk.displacement)[:n]
    tol = 10 * 1e-9
    miss_xy = np.hypot(*(d[:, :2] - targets[:, :2]).T) > tol * (1 + np.hypot(*targets[:, :2].T))
    miss_th = np.abs(d[:, 2] - targets[:, 2]) > tol * (1 + np.abs(targets[:, 2]))
    assert not np.any(conv & (miss_xy | miss_th)), f"{kind}: a false converged (seed {seed})"
    if kind in ("disk", "ring", "annulus"):
        assert np.all(conv[valid]), f"{kind}: axisymmetric solve failed (seed {seed})"
    CASES["solve_slide"] += n


# ------------------------------------------------- concrete invalid input is named

def _eager_cases():
    """``(entry, parameter, call(bad value), kinds of bad value)``; ``call`` gets the bad
    value in the parameter's place (a scalar, or a vector with one bad entry)."""
    disk, poly = tj.disk(0.05, 0.1), tj.rectangle(0.08, 0.05, 0.2)
    surf, ball, cm = tj.Surface(0.25), tj.Striker.sphere(0.03, 0.01), tj.ContactModel(0.2, 0.7)
    at = dict(contact=[-0.05, 0.0], normal=[1.0, 0.0])
    tw = [0.5, 0.1, 3.0]
    pos, nn = ("nonfinite", "negative", "zero"), ("nonfinite", "negative")
    fin = ("nonfinite",)

    def vec(base, i):
        def put(v):
            out = list(base)
            out[i] = v
            return out
        return put

    def mat(base, i, j):
        def put(v):
            out = [list(r) for r in base]
            out[i][j] = v
            return out
        return put

    sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
    cases = [
        ("disk", "radius", lambda v: tj.disk(v, 0.1), pos), ("disk", "mass", lambda v: tj.disk(0.05, v), pos),
        ("ring", "radius", lambda v: tj.ring(v, 0.1), pos), ("ring", "mass", lambda v: tj.ring(0.05, v), pos),
        ("annulus", "inner_radius", lambda v: tj.annulus(v, 0.05, 0.1), pos),
        ("annulus", "outer_radius", lambda v: tj.annulus(0.02, v, 0.1), pos),
        ("annulus", "mass", lambda v: tj.annulus(0.02, 0.05, v), pos),
        ("ellipse", "a", lambda v: tj.ellipse(v, 0.03, 0.1), pos), ("ellipse", "b", lambda v: tj.ellipse(0.05, v, 0.1), pos),
        ("ellipse", "mass", lambda v: tj.ellipse(0.05, 0.03, v), pos),
        ("rectangle", "width", lambda v: tj.rectangle(v, 0.05, 0.2), pos),
        ("rectangle", "height", lambda v: tj.rectangle(0.08, v, 0.2), pos),
        ("rectangle", "mass", lambda v: tj.rectangle(0.08, 0.05, v), pos),
        ("polygon", "vertices", lambda v: tj.polygon(mat(sq, 2, 1)(v), 0.2), fin),
        ("polygon", "mass", lambda v: tj.polygon(sq, v), pos),
        ("points", "points", lambda v: tj.points(mat([[0, 0], [1, 0], [0, 1]], 1, 0)(v), [1, 1, 1]), fin),
        ("points", "masses", lambda v: tj.points([[0, 0], [1, 0], [0, 1]], vec([1, 1, 1], 2)(v)), pos),
        ("barbell", "length", lambda v: tj.barbell(v, 0.1), pos), ("barbell", "mass_each", lambda v: tj.barbell(0.1, v), pos),
        ("pressure_map", "points", lambda v: tj.pressure_map(mat([[-1, 0], [1, 0]], 0, 1)(v), [1, 1], 1, 1), fin),
        ("pressure_map", "weights", lambda v: tj.pressure_map([[-1, 0], [1, 0]], vec([1, 1], 0)(v), 1, 1), nn),
        ("pressure_map", "mass", lambda v: tj.pressure_map([[-1, 0], [1, 0]], [1, 1], v, 1), pos),
        ("pressure_map", "inertia", lambda v: tj.pressure_map([[-1, 0], [1, 0]], [1, 1], 1, v), pos),
        ("radial_support", "radius", lambda v: tj.radial_support(v, 0.1, [1.0, 0.5]), pos),
        ("radial_support", "mass", lambda v: tj.radial_support(0.05, v, [1.0, 0.5]), pos),
        ("radial_support", "weights", lambda v: tj.radial_support(0.05, 0.1, vec([1.0, 0.5], 1)(v)), nn),
        ("Surface", "mu", lambda v: tj.Surface(v), nn), ("Surface", "g", lambda v: tj.Surface(0.2, v), pos),
        ("Surface", "torque_scale", lambda v: tj.Surface(0.2, 9.81, v), pos),
        ("ContactModel", "mu_r", lambda v: tj.ContactModel(v, 0.5), nn),
        ("ContactModel", "e", lambda v: tj.ContactModel(0.2, v), nn + ("above_one",)),
        ("ContactModel", "k", lambda v: tj.ContactModel.power_law(0.2, 0.5, v, 1.0), fin),
        ("ContactModel", "v_ref", lambda v: tj.ContactModel.power_law(0.2, 0.5, 0.1, v), pos),
        ("ContactModel", "e_t", lambda v: tj.ContactModel(0.2, 0.5, "tangential", e_t=v), fin + ("above_one",)),
        ("Striker.sphere", "mass", lambda v: tj.Striker.sphere(v, 0.01), pos),
        ("Striker.sphere", "radius", lambda v: tj.Striker.sphere(0.03, v), pos),
        ("Striker.rod", "mass", lambda v: tj.Striker.rod(v), pos),
        ("Striker.general", "mass", lambda v: tj.Striker.general(v, 1.0), ("nan", "negative", "zero")),
        ("Striker.general", "inertia", lambda v: tj.Striker.general(1.0, v), ("nan", "negative", "zero")),
        ("Striker.general", "offset", lambda v: tj.Striker.general(1.0, 1.0, vec([0.0, -0.01], 1)(v)), fin),
        ("slide", "twist0", lambda v: tj.slide(disk, surf, vec(tw, 2)(v)), fin),
        ("slide", "twist0", lambda v: tj.slide(poly, surf, vec(tw, 0)(v)), fin),
        ("slide", "twist0", lambda v: tj.slide(poly, surf, [tw, vec(tw, 1)(v)]), fin),
        ("slide", "theta0", lambda v: tj.slide(poly, surf, tw, v), fin),
        ("slide_batch", "twists", lambda v: tj.slide_batch(poly, surf, [tw, vec(tw, 1)(v)]), fin),
        ("slide_batch", "theta0", lambda v: tj.slide_batch(poly, surf, [tw, tw], [0.0, v]), fin),
        ("slide_trajectory", "twist0", lambda v: tj.slide_trajectory(disk, surf, vec(tw, 0)(v), num_samples=8), fin),
        ("slide_trajectory", "theta0", lambda v: tj.slide_trajectory(poly, surf, tw, v, num_samples=8), fin),
        ("slide_trajectory", "times", lambda v: tj.slide_trajectory(poly, surf, tw, times=[0.0, v]), fin),
        ("slide_trajectory", "rate", lambda v: tj.slide_trajectory(poly, surf, tw, rate=v, num_samples=8), pos),
        ("solve_slide", "displacement", lambda v: tj.solve_slide(disk, surf, vec([0.1, 0.0, 1.0], 1)(v)), fin),
        ("solve_slide", "displacement", lambda v: tj.solve_slide(poly, surf, vec([0.1, 0.0, 1.0], 2)(v)), fin),
        ("solve_slide", "theta0", lambda v: tj.solve_slide(poly, surf, [0.1, 0.0, 1.0], v), fin),
        ("friction_wrench", "twist", lambda v: tj.friction_wrench(disk, surf, vec(tw, 0)(v)), fin),
        ("friction_wrench", "twist", lambda v: tj.friction_wrench(poly, surf, vec(tw, 2)(v)), fin),
        ("friction_wrench", "theta", lambda v: tj.friction_wrench(poly, surf, tw, v), fin),
        ("strike", "speed", lambda v: tj.strike(disk, ball, speed=v, incidence=0.1, contact_model=cm, **at), pos),
        ("strike", "incidence", lambda v: tj.strike(disk, ball, speed=1.0, incidence=v, contact_model=cm, **at),
         fin + ("right_angle",)),
        ("strike", "contact", lambda v: tj.strike(disk, ball, speed=1.0, incidence=0.1, contact_model=cm,
                                                  contact=[v, 0.0], normal=[1.0, 0.0]), fin),
        ("strike", "normal", lambda v: tj.strike(disk, ball, speed=1.0, incidence=0.1, contact_model=cm,
                                                 contact=[-0.05, 0.0], normal=[v, 0.0]), fin + ("zero",)),
        ("strike", "pose", lambda v: tj.strike(disk, ball, speed=1.0, incidence=0.1, contact_model=cm,
                                               pose=[0.0, v, 0.0], **at), fin),
        ("collide", "twist", lambda v: tj.collide(disk, ball, twist=vec([0, 0, 0], 2)(v), striker_twist=[1, 0, 0],
                                                  contact_model=cm, **at), fin),
        ("collide", "striker_twist", lambda v: tj.collide(disk, ball, twist=[0, 0, 0], striker_twist=[1, v, 0],
                                                          contact_model=cm, **at), fin),
        ("tap", "speed", lambda v: tj.tap(disk, surf, ball, cm, speed=v, incidence=0.1, **at), pos),
        ("tap", "incidence", lambda v: tj.tap(disk, surf, ball, cm, speed=1.0, incidence=v, **at), fin),
        ("tap", "pose", lambda v: tj.tap(disk, surf, ball, cm, pose=[v, 0.0, 0.0], speed=1.0, incidence=0.1, **at), fin),
        ("impact_impulse", "C0", lambda v: tj.impact_impulse(3.0, 2.0, 0.5, v, 0.3, 0.2, 0.6), fin + ("positive",)),
        ("impact_impulse", "S0", lambda v: tj.impact_impulse(3.0, 2.0, 0.5, -1.0, v, 0.2, 0.6), fin),
        ("impact_impulse", "mu_r", lambda v: tj.impact_impulse(3.0, 2.0, 0.5, -1.0, 0.3, v, 0.6), nn),
        ("impact_impulse", "e", lambda v: tj.impact_impulse(3.0, 2.0, 0.5, -1.0, 0.3, 0.2, v), nn + ("above_one",)),
        ("impact_impulse", "B1", lambda v: tj.impact_impulse(v, 2.0, 0.5, -1.0, 0.3, 0.2, 0.6), fin),
        ("impact_impulse", "B3", lambda v: tj.impact_impulse(3.0, 2.0, v, -1.0, 0.3, 0.2, 0.6), fin),
        ("strike_for_impulse", "Px", lambda v: tj.strike_for_impulse(3.0, 2.0, 0.5, v, 1.0, 0.2, 0.6), fin),
        ("strike_for_impulse", "Py", lambda v: tj.strike_for_impulse(3.0, 2.0, 0.5, 0.1, v, 0.2, 0.6), fin),
        ("strike_for_impulse", "mu_r", lambda v: tj.strike_for_impulse(3.0, 2.0, 0.5, 0.1, 1.0, v, 0.6), nn),
        ("strike_for_impulse", "e", lambda v: tj.strike_for_impulse(3.0, 2.0, 0.5, 0.1, 1.0, 0.2, v), nn),
        ("strike_for_twist", "twist", lambda v: tj.strike_for_twist(disk, ball, twist=vec(tw, 1)(v), mu_r=0.2, e=0.5,
                                                                    **at), fin),
        ("strike_for_twist", "pose", lambda v: tj.strike_for_twist(disk, ball, twist=tw, mu_r=0.2, e=0.5,
                                                                   pose=[0.0, 0.0, v], **at), fin),
        ("impact_parameters", "contact", lambda v: tj.impact_parameters(disk, ball, contact=[0.0, v],
                                                                        normal=[1.0, 0.0]), fin),
        ("simulate_trials", "twists0", lambda v: tj.simulate_trials(disk, surf, [vec(tw, 0)(v)]), fin),
        ("fit_summary", "twists0", lambda v: tj.fit_summary(disk, [vec(tw, 0)(v), tw], [[0.1, 0, 1], [0.1, 0, 1]],
                                                            surface=surf), fin),
        ("fit_summary", "displacements", lambda v: tj.fit_summary(disk, [tw, tw], [[0.1, v, 1], [0.1, 0, 1]],
                                                                  surface=surf), fin),
    ]
    return cases


def _bad(rng, kind):
    return {"nonfinite": lambda: fc.NONFINITE[rng.integers(0, 3)], "nan": lambda: np.nan,
            "negative": lambda: -(10.0 ** rng.uniform(-3, 1)), "zero": lambda: 0.0,
            "above_one": lambda: 1.0 + 10.0 ** rng.uniform(-6, 0), "positive": lambda: 10.0 ** rng.uniform(-3, 1),
            "right_angle": lambda: float(rng.choice([-1.0, 1.0])) * (np.pi / 2 + rng.uniform(0, 1))}[kind]()


EAGER = _eager_cases()


def check_eager(seed):
    rng = np.random.default_rng(seed)
    entry, name, call, kinds = EAGER[rng.integers(0, len(EAGER))]
    v = _bad(rng, kinds[rng.integers(0, len(kinds))])
    with pytest.raises((ValueError, TypeError), match=rf"\b{name}\b"):
        call(v)
    CASES["named errors"] += 1


def test_every_eager_invalid_input_is_named():
    """Each entry point and parameter of the table once with each kind of bad value."""
    rng = np.random.default_rng(0)
    for entry, name, call, kinds in EAGER:
        for kind in kinds:
            v = _bad(rng, kind)
            try:
                with pytest.raises((ValueError, TypeError), match=rf"\b{name}\b"):
                    call(v)
            except BaseException as ex:
                raise AssertionError(f"{entry}({name}={v!r}) did not raise naming {name!r}: {ex}") from None
            CASES["named errors"] += 1


@fuzz(150)
@given(seed=SEEDS)
def test_eager_invalid_input_fuzz(seed):
    check_eager(seed)


# ------------------------------------------------ the three defects of issue 15

def _lanes(kind, n, seed=7):
    """``n`` valid lanes of ``kind`` (to be edited), as writable numpy arrays."""
    rng = np.random.default_rng(seed)
    params, extent = random_bodies(rng, kind, n)
    tw = np.tile([0.8, 0.2, 6.0], (n, 1))
    return [np.array(p) for p in params], [np.array(x) for x in fc.surfaces(rng, n)], tw, np.zeros(n)


@pytest.mark.parametrize("kind", ["disk", "polygon6"])
def test_issue15_nan_twist_and_negative_mu_are_not_converged_slides(kind):
    """Was: a NaN in the twist gave displacement (0, 0, 0) with ``converged=True`` (eager
    and under ``jit``, disks and polygons); a traced negative mu slid the body backwards,
    not marked invalid."""
    body = tj.disk(0.05, 0.1) if kind == "disk" else tj.polygon(fc.ellipse_polygon(np.random.default_rng(1), 6), 0.2)
    for bad in (np.nan, np.inf):
        with pytest.raises(ValueError, match="twist0 must be finite"):
            tj.slide(body, tj.Surface(0.25), [bad, 0.0, 1.0])
    with pytest.raises(ValueError, match="mu"):
        tj.Surface(-0.2)
    n = 3 * SLIDE_KINDS[kind]  # the lane count of the fuzz's compiled slides (no new program)
    params, surf, tw, th = _lanes(kind, n)
    tw[0, 0] = np.nan
    tw[1, 2] = np.nan
    surf[0][2] = -0.2
    res = run_slides(kind, params, surf, tw, th)
    status, d = np.asarray(res.status), np.asarray(res.displacement)
    assert list(status[:3]) == [RESULTS.invalid_input] * 3
    assert np.all(np.isnan(d[:3])) and np.all(np.isnan(np.asarray(res.duration)[:3]))
    assert np.all(status[3:] == RESULTS.converged) and np.all(d[3:, 0] > 0)


@pytest.mark.parametrize("kind", ["disk", "polygon6"])
def test_issue15_friction_wrench_of_a_nan_twist_is_all_nan(kind):
    """Was: ``friction_wrench`` of a NaN twist gave ``(nan, nan, -0.0)`` (and under ``jit``
    a finite torque for disks): now a ``ValueError`` (concrete) and NaN in all three
    components (traced), also for a traced invalid surface."""
    params, surf, tw, th = _lanes(kind, 200)
    body = build(kind, [p[0] for p in params])
    with pytest.raises(ValueError, match="twist must be finite"):
        tj.friction_wrench(body, tj.Surface(0.25), [np.nan, 0.0, 1.0])
    tw[0, 0] = np.nan
    tw[1, 2] = np.nan
    surf[0][2] = -0.2
    surf[2][3] = 0.0
    w = np.asarray(wrench_fn(kind, False)(tuple(params), tuple(surf), tw, th)[0])
    assert np.all(np.isnan(w[:4]))
    assert np.all(np.isfinite(w[4:]))


def test_table_slide_rejects_a_nan_twist():
    """``table_slide`` took a NaN twist to a partly finite displacement ``(nan, 0, 0.0076)``."""
    table = tj.axisymmetric_table(tj.disk(0.05, 0.1), tj.Surface(0.25))
    with pytest.raises(ValueError, match="twist must be finite"):
        tj.table_slide(table, [np.nan, 0.0, 1.0])
    with pytest.raises(TypeError, match="table"):
        tj.table_slide(None, [1.0, 0.0, 1.0])


def test_traced_invalid_bodies_and_contact_models_are_flagged():
    """Was: bodies built under ``jit`` with a negative mass or size slid as if valid
    (``converged``), a negative striker or body mass struck as if valid, a traced ``e > 1``
    was clipped to 1 and struck as valid, and ``strike_for_impulse`` called a NaN impulse
    ``unreachable`` (concretely too, without naming it)."""
    # bodies and striker traced through the fuzz's compiled collisions
    n = 1000
    one = np.ones(n)
    out = collide_fn()(0.05 * one, np.r_[-0.1, 0.1, 0.1, 0.1, 0.1 * one[4:]],
                       np.r_[0.03, -0.03, 0.03, 0.03, 0.03 * one[4:]], 0.01 * one, 0.2 * one,
                       np.r_[0.5, 0.5, 1.5, 0.5, 0.5 * one[4:]], np.pi * one, one, 0.1 * one,
                       np.r_[[[0, 0, 0.0]] * 3, [[0, np.nan, 0]], [[0, 0, 0]] * (n - 4)],
                       np.zeros((n, 3)), np.tile([1.0, 0.0, 0.0], (n, 1)), one, one)
    status = np.asarray(out[1])
    assert list(status[:4]) == [RESULTS.invalid_input] * 4 and np.all(status[4:] == RESULTS.converged)
    assert np.all(np.isnan(np.asarray(out[0])[:4]))
    with pytest.raises(ValueError, match="Px"):
        tj.strike_for_impulse(3.0, 2.0, 0.5, np.nan, 1.0, 0.2, 0.6)
    speed, inc, mode, feasible = tj.strike_for_impulse(3.0, 2.0, 0.5, 0.1, 1.0, 0.2, 0.6)  # still unpacks in four
    assert bool(feasible)


# ----------------------------------------------------------------- determinism

@fuzz(3)
@given(seed=SEEDS)
def test_slide_batch_is_deterministic_and_matches_slide(seed):
    """The same batch twice gives the same bits (``slide_batch``), and the numbers of
    ``slide`` (random rectangles; shapes, lanes and leaf types of tests/test_far_field.py:
    compiled once per session)."""
    rng = np.random.default_rng(seed)
    # random rectangles from Python floats: built as tests/test_far_field.py builds its
    # square (the same leaf types, so the same compiled programs)
    body = tj.rectangle(*(float(x) for x in rng.uniform([0.02, 0.02, 0.05], [0.15, 0.15, 1.0])))
    surf = tj.Surface(*(float(x[0]) for x in fc.surfaces(rng, 1)))
    tw = jnp.asarray(fc.special_twists(rng, 12, np.full(12, 0.05), huge=3.0, spin_max=15.0, speed_max=2.0))
    th = jnp.asarray(fc.unit_angles(rng, 12))
    a = tj.slide_batch(body, surf, tw, th, rtol=1e-8, lanes=3)
    b = tj.slide_batch(body, surf, tw, th, rtol=1e-8, lanes=3)
    assert nan_equal(a, b)
    ref = tj.slide(body, surf, tw, th, rtol=1e-8)
    np.testing.assert_array_equal(np.asarray(a.status), np.asarray(ref.status))
    assert bool(np.all(np.asarray(a.converged)))
    np.testing.assert_allclose(np.asarray(a.displacement), np.asarray(ref.displacement), rtol=1e-9, atol=1e-15)
    CASES["slide_batch"] += 12


SHARDED = textwrap.dedent(
    """
    import json, sys
    import jax, jax.numpy as jnp, numpy as np
    jax.config.update("jax_enable_x64", True)
    sys.path.insert(0, sys.argv[1])
    import fuzz_cases as fc
    import tapjax as tj
    rng = np.random.default_rng(int(sys.argv[2]))
    n = int(sys.argv[3])
    body = tj.polygon(fc.ellipse_polygon(rng, 6), 0.2)
    surf = tj.Surface(0.3, torque_scale=1.4)
    tw = fc.special_twists(rng, n, np.full(n, 0.05), huge=3.0, spin_max=15.0, speed_max=2.0)
    th = fc.unit_angles(rng, n)
    bad = rng.uniform(size=n) < 0.1
    tw[bad, 1] = np.nan
    f = jax.jit(lambda t, h: tj.slide_batch(body, surf, t, h, lanes=64))
    g = jax.jit(lambda t, h: tj.slide_batch(body, surf, t, h, lanes=64, devices=jax.local_devices()[:1]))
    a, a2, b = f(tw, th), f(tw, th), g(tw, th)
    task = tj.SlideTask(body, surf, per_element_theta=True)
    ok = ~bad
    vs = tj.vmap_sharded(task, (tw[ok], th[ok]))
    vs1 = tj.vmap_sharded(task, (tw[ok], th[ok]), devices=jax.local_devices()[:1])
    same = lambda x, y: all(np.array_equal(np.asarray(p), np.asarray(q), equal_nan=True)
                            for p, q in zip(jax.tree_util.tree_leaves(x), jax.tree_util.tree_leaves(y)))
    da, db = np.asarray(a.displacement), np.asarray(b.displacement)
    print(json.dumps({
        "devices": jax.local_device_count(),
        "twice_identical": bool(same(a, a2)),
        "status_equal": bool(np.array_equal(np.asarray(a.status), np.asarray(b.status))),
        "invalid_flagged": bool(np.all(np.asarray(a.status)[bad] == tj.RESULTS.invalid_input)
                                and np.all(np.isnan(da[bad]))),
        "converged": bool(np.all(np.asarray(a.status)[ok] == 0)),
        "diff": float(np.max(np.abs(da[ok] - db[ok]))), "scale": float(np.max(np.abs(db[ok]))),
        "vmap_diff": float(np.max(np.abs(np.asarray(vs["displacement"]) - np.asarray(vs1["displacement"])))),
        "vs_slide_batch": float(np.max(np.abs(np.asarray(vs["displacement"]) - db[ok])))}))
    """
)


@pytest.mark.slow
def test_sharded_fuzz_batches_equal_unsharded_ones():
    """Two CPU devices (a fresh process: the device count is fixed when JAX starts):
    ``slide_batch`` split over both equals one device to the integration tolerance with
    the same statuses, invalid traced lanes included; the same batch twice is identical;
    ``vmap_sharded`` likewise."""
    n = 1000
    env = dict(os.environ, JAX_NUM_CPU_DEVICES="2", PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", SHARDED, str(ROOT / "tests"), "5", str(n)], capture_output=True,
                         text=True, env=env, timeout=900)
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert r["devices"] == 2 and r["twice_identical"] and r["status_equal"] and r["invalid_flagged"]
    assert r["converged"]
    assert r["diff"] <= 1e-9 * r["scale"] and r["vmap_diff"] <= 1e-9 * r["scale"]
    assert r["vs_slide_batch"] <= 1e-8 * r["scale"]
    CASES["slide_batch"] += n


# ------------------------------------------------------------------------- taps

_TAP = []


def tap_fn():
    if not _TAP:
        def one(m, mu, speed, inc, pose, s_ang):
            body = tj.rectangle(0.08, 0.05, m)
            u = jnp.stack([jnp.cos(s_ang), jnp.sin(s_ang)])
            return tj.tap(body, tj.Surface(mu, torque_scale=1.3), tj.Striker.sphere(0.03, 0.01),
                          tj.ContactModel(0.2, 0.6), pose=pose, contact=jnp.array([-0.04, 0.0]) + 0.0 * u,
                          normal=jnp.array([1.0, 0.0]), speed=speed, incidence=inc)

        _TAP.append(jax.jit(jax.vmap(one)))
    return _TAP[0]


@pytest.mark.slow
@fuzz(2)
@given(seed=SEEDS)
def test_tap_fuzz_slow(seed):
    rng = np.random.default_rng(seed)
    n = 256
    m, mu = rng.uniform(0.05, 1.0, n), rng.uniform(0.05, 1.0, n)
    speed, inc = 10.0 ** rng.uniform(-2, 0.5, n), rng.uniform(-1.4, 1.4, n)
    pose = np.stack([rng.normal(0, 1, n), rng.normal(0, 1, n), fc.unit_angles(rng, n)], 1)
    codes = fc.inject(rng, n, ("m", "mu", "speed", "inc", "pose"), 0.2)
    for i in np.flatnonzero(codes >= 0):
        what = codes[i]
        if what == 0:
            m[i] = fc.bad_value(rng, ("nonfinite", "negative", "zero")[rng.integers(0, 3)])
        elif what == 1:
            mu[i] = fc.bad_value(rng, ("nonfinite", "negative")[rng.integers(0, 2)])
        elif what == 2:
            speed[i] = fc.bad_value(rng, ("nonfinite", "negative", "zero")[rng.integers(0, 3)])
        elif what == 3:
            inc[i] = (np.nan, np.pi / 2, -2.0)[rng.integers(0, 3)]
        else:
            pose[i, rng.integers(0, 3)] = fc.NONFINITE[rng.integers(0, 3)]
    r = tap_fn()(m, mu, speed, inc, pose, np.zeros(n))
    status, fp = np.asarray(r.status), np.asarray(r.final_pose)
    ok, bad = codes < 0, codes >= 0
    assert np.all(status[bad] == RESULTS.invalid_input) and np.all(np.isnan(fp[bad]))
    assert np.all(status[ok] == RESULTS.converged) and np.all(np.isfinite(fp[ok]))
    CASES["tap"] += n


# --------------------------------------------------------------- case counting

def _check_count(request, needed, minimum):
    total = sum(CASES.values())
    print(f"\nfuzz cases: {dict(sorted(CASES.items()))}; total {total}")
    selected = {item.name.split("[")[0] for item in request.session.items if item.module is request.module}
    if not needed <= selected:
        pytest.skip(f"only part of the fuzz suite ran ({sorted(needed - selected)} not selected)")
    assert total >= minimum, f"{total} generated cases < {minimum}: {dict(CASES)}"


def test_fuzz_case_count(request):
    """At least ``DEFAULT_MIN_CASES`` generated cases in a default run of this module,
    counted by the tests above as they ran (skipped when only some were selected)."""
    _check_count(request, {"test_friction_wrench_fuzz", "test_slide_fuzz", "test_impact_fuzz",
                           "test_strike_and_collide_fuzz", "test_eager_invalid_input_fuzz"}, DEFAULT_MIN_CASES)


@pytest.mark.slow
def test_fuzz_case_count_slow(request):
    """At least ``SLOW_MIN_CASES`` generated cases in the slow profile of this module."""
    _check_count(request, {"test_friction_wrench_fuzz_slow", "test_slide_fuzz_slow", "test_impact_fuzz_slow",
                           "test_strike_and_collide_fuzz_slow"}, SLOW_MIN_CASES)
