"""Random cases for the property-based fuzz suite (tests/test_fuzz.py).

Hypothesis draws a seed (and a few discrete choices); these helpers turn it into numpy
arrays of a few hundred cases of fixed shapes, so that each entry point is evaluated in
one vmapped call of one compiled function (JAX compilation, not the physics, dominates
the cost of a test).  Every generator takes a ``numpy.random.Generator``.

Special twists (``special_twists``) are the ones the issue lists: pure spin, pure
translation, the instantaneous centre of rotation (ICR) on the rim, at the centre and at
twice the radius, tiny (1e-9) and huge (1e3) speeds, and the zero twist.

Invalid cases: ``INVALID_*`` name what is made invalid in a lane (a non-finite twist
component, a negative mu, ``g <= 0``, ...); ``inject`` picks lanes and kinds.
"""

from __future__ import annotations

import numpy as np

NONFINITE = (np.nan, np.inf, -np.inf)


def unit_angles(rng, n):
    return rng.uniform(-np.pi, np.pi, n)


def icr_twists(rng, n, distance, spin_max=30.0):
    """Twists whose ICR lies at ``distance`` (n,) from the centre of mass, random spin."""
    w = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-1, np.log10(spin_max), n)
    phi = unit_angles(rng, n)
    cx, cy = distance * np.cos(phi), distance * np.sin(phi)
    # the point c has zero velocity: v + w z x c = 0  ->  v = w (c_y, -c_x)
    return np.stack([w * cy, -w * cx, w], 1)


def special_twists(rng, n, extent, huge=1e3, spin_max=40.0, speed_max=3.0):
    """``(n, 3)`` world-frame twists, a mixture of the special cases and generic ones,
    for a body of the given ``extent`` (n,) [m]; the huge ones are generic ones times
    ``huge``.  Generic speeds up to ``speed_max`` [m/s], spins up to ``spin_max``
    [rad/s]."""
    kind = rng.integers(0, 9, n)
    v = 10.0 ** rng.uniform(-1.0, np.log10(speed_max), n)
    a = unit_angles(rng, n)
    w = rng.uniform(-spin_max, spin_max, n)
    generic = np.stack([v * np.cos(a), v * np.sin(a), w], 1)
    out = generic.copy()
    spin = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-1, np.log10(spin_max), n)
    out[kind == 1] = np.stack([0 * spin, 0 * spin, spin], 1)[kind == 1]  # pure spin (ICR at the centre)
    out[kind == 2] = np.stack([v * np.cos(a), v * np.sin(a), 0 * v], 1)[kind == 2]  # pure translation
    for k, factor in ((3, 1.0), (4, 2.0), (5, rng.uniform(0.05, 0.95, n))):  # ICR on the rim, at 2R, inside
        t = icr_twists(rng, n, factor * extent, spin_max)
        out[kind == k] = t[kind == k]
    scale = np.where(kind == 6, 1e-9, np.where(kind == 7, huge, 1.0))[:, None]
    out[(kind == 6) | (kind == 7)] = (generic * scale)[(kind == 6) | (kind == 7)]
    out[kind == 8] = 0.0 if rng.uniform() < 0.5 else generic[kind == 8]  # the zero twist, sometimes
    return out


def surfaces(rng, n):
    """``(mu, g, torque_scale)`` arrays of valid surfaces (mu > 0)."""
    return rng.uniform(0.05, 1.0, n), rng.uniform(1.0, 20.0, n), rng.uniform(0.5, 2.5, n)


def ellipse_polygon(rng, n_vert, scale=0.05):
    """A random strictly convex polygon with ``n_vert`` vertices: points at sorted angles
    (gaps at least a quarter of the mean) on a random ellipse, rotated and shifted."""
    gaps = rng.uniform(0.25, 1.0, n_vert)
    ang = np.cumsum(gaps) / np.sum(gaps) * 2 * np.pi + rng.uniform(0, 2 * np.pi)
    a, b = scale * rng.uniform(0.4, 1.0), scale * rng.uniform(0.4, 1.0)
    p = np.stack([a * np.cos(ang), b * np.sin(ang)], 1)
    r = rng.uniform(0, 2 * np.pi)
    rot = np.array([[np.cos(r), -np.sin(r)], [np.sin(r), np.cos(r)]])
    return p @ rot.T + rng.normal(0, scale, 2)


def polygons(rng, n, n_vert):
    """``(n, n_vert, 2)`` vertices and ``(n,)`` masses."""
    return np.stack([ellipse_polygon(rng, n_vert) for _ in range(n)]), rng.uniform(0.05, 1.0, n)


def point_sets(rng, n, n_pts):
    """``(n, n_pts, 2)`` support points (not all coincident) and ``(n, n_pts)`` masses."""
    pts = rng.normal(0, 0.04, (n, n_pts, 2))
    return pts, rng.uniform(0.01, 0.5, (n, n_pts))


def annuli(rng, n):
    """``(inner, outer, mass)`` of random annuli."""
    outer = rng.uniform(0.01, 0.2, n)
    return outer * rng.uniform(0.02, 0.95, n), outer, rng.uniform(0.05, 1.0, n)


def disks(rng, n):
    return rng.uniform(0.01, 0.2, n), rng.uniform(0.05, 1.0, n)


def inject(rng, n, kinds, fraction=0.2):
    """``(n,)`` integer codes: -1 for a valid lane, else an index into ``kinds``."""
    bad = rng.uniform(size=n) < fraction
    return np.where(bad, rng.integers(0, len(kinds), n), -1)


def bad_value(rng, kind):
    """A non-finite value for ``"nonfinite"``, a negative one for ``"negative"``, zero
    for ``"zero"``."""
    if kind == "nonfinite":
        return NONFINITE[rng.integers(0, 3)]
    if kind == "negative":
        return -10.0 ** rng.uniform(-3, 1)
    return 0.0


def impacts(rng, n):
    """Random valid impacts: ``B1, B2, B3`` (positive definite), ``C0 < 0``, ``S0``
    (a tenth exactly 0), ``mu_r >= 0`` (some 0), ``e`` in [0, 1] (some 0 and 1)."""
    b1 = 10.0 ** rng.uniform(-1, 2, n)
    b2 = 10.0 ** rng.uniform(-1, 2, n)
    b3 = rng.uniform(-0.999, 0.999, n) * np.sqrt(b1 * b2)
    c0 = -(10.0 ** rng.uniform(-3, 1, n))
    s0 = rng.normal(0, 1, n) * 10.0 ** rng.uniform(-3, 1, n)
    s0[rng.uniform(size=n) < 0.1] = 0.0
    mu = rng.uniform(0, 1.5, n)
    mu[rng.uniform(size=n) < 0.05] = 0.0
    e = rng.uniform(0, 1, n)
    e[rng.uniform(size=n) < 0.05] = 0.0
    e[rng.uniform(size=n) < 0.05] = 1.0
    return b1, b2, b3, c0, s0, mu, e
