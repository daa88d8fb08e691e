"""Complete elliptic integrals in cancellation-free forms (layer 0).

The friction loads on disks, rings and annuli reduce to complete elliptic integrals
of the parameter ``m = k**2``.  Written naively (``(1+m) E - (1-m) K`` and the like)
they lose all precision when ``m`` is small or close to one.  Here every quantity is
built from Carlson's symmetric integrals ``R_F`` and ``R_D``, whose duplication
algorithm is accurate to rounding for every ``m`` in ``[0, 1]``, and the combinations
are chosen so that only positive terms are added.

All functions are elementwise, pure ``jax.numpy``, and differentiable in forward and
reverse mode (the duplication loop has a fixed number of steps).

Identities used (DLMF 19.25.1, with ``m = k**2``):

* ``K(m) = R_F(0, 1-m, 1)``
* ``K - E = (m/3) R_D(0, 1-m, 1)``
* ``E - (1-m) K = (m (1-m) / 3) R_D(0, 1, 1-m)``
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

# Each duplication step brings the three arguments four times closer; starting from
# (0, z, 1) with z as small as 1e-30 the arguments first equalise (square-root growth
# of the small one) in about six steps.  Eighteen steps leave the relative spread
# below 1e-7, and the fifth-order tail series then errs by less than 1e-40.
_DUPLICATION_STEPS = 18
_TINY = 1e-30


def _tiny(dtype):
    return jnp.asarray(max(_TINY, float(jnp.finfo(dtype).tiny) * 1e3), dtype)


def _duplicate(x, y, z):
    sx, sy, sz = jnp.sqrt(x), jnp.sqrt(y), jnp.sqrt(z)
    lam = sx * sy + sy * sz + sz * sx
    return (x + lam) * 0.25, (y + lam) * 0.25, (z + lam) * 0.25, sz, lam


def _rf_tail(x, y, z):
    a = (x + y + z) / 3.0
    dx, dy, dz = 1.0 - x / a, 1.0 - y / a, 1.0 - z / a
    e2 = dx * dy - dz * dz
    e3 = dx * dy * dz
    return (1.0 - e2 / 10.0 + e3 / 14.0 + e2 * e2 / 24.0 - 3.0 * e2 * e3 / 44.0) / jnp.sqrt(a)


def _rd_tail(x, y, z):
    a = (x + y + 3.0 * z) / 5.0
    dx, dy = (a - x) / a, (a - y) / a
    dz = -(dx + dy) / 3.0
    ea = dx * dy
    eb = dz * dz
    ec = ea - eb
    ed = ea - 6.0 * eb
    ee = ed + ec + ec
    series = (
        1.0
        + ed * (-3.0 / 14.0 + 9.0 / 88.0 * ed - 9.0 / 52.0 * dz * ee)
        + dz * (ee / 6.0 + dz * (-9.0 / 22.0 * ec + dz * 3.0 / 26.0 * ea))
    )
    return series / (a * jnp.sqrt(a))


def _first_step(x, y, z):
    """First duplication step, written so that ``x = 0`` (the case used throughout)
    has a finite derivative: ``sqrt(x)`` is never differentiated at zero."""
    xz = x == 0
    sx = jnp.where(xz, 0.0, jnp.sqrt(jnp.where(xz, 1.0, x)))
    sy, sz = jnp.sqrt(y), jnp.sqrt(z)
    lam = sx * sy + sy * sz + sz * sx
    z1 = (z + lam) * 0.25
    total = 1.0 / (sz * (4.0 * z1))
    return (x + lam) * 0.25, (y + lam) * 0.25, z1, total, jnp.full_like(x, 0.25)


def _carlson(x, y, z, want_rf):
    """Duplication loop shared by ``R_F`` and ``R_D`` of the same arguments."""
    x, y, z = jnp.broadcast_arrays(*map(jnp.asarray, (x, y, z)))

    def step(_, c):
        x, y, z, total, fac = c
        x, y, z, sz, lam = _duplicate(x, y, z)
        # the R_D sum uses the pre-duplication z: sz * (z_old + lam) = 4 sz z_new
        total = total + fac / (sz * (4.0 * z))
        return x, y, z, total, fac * 0.25

    x, y, z, total, fac = _first_step(x, y, z)
    x, y, z, total, fac = jax.lax.fori_loop(1, _DUPLICATION_STEPS, step, (x, y, z, total, fac))
    rd = 3.0 * total + fac * _rd_tail(x, y, z)
    rf = _rf_tail(x, y, z) if want_rf else None
    return rf, rd


def carlson_rf(x, y, z):
    """Carlson's ``R_F(x, y, z) = 1/2 int_0^inf dt / sqrt((t+x)(t+y)(t+z))``.

    Arguments must be non-negative with at most one of them zero.
    """
    return _carlson(x, y, z, want_rf=True)[0]


def carlson_rd(x, y, z):
    """Carlson's ``R_D(x, y, z) = 3/2 int_0^inf dt / (sqrt((t+x)(t+y)) (t+z)^{3/2})``.

    ``x, y >= 0`` (at most one zero) and ``z > 0``.
    """
    return _carlson(x, y, z, want_rf=False)[1]


def _m_complement(m):
    """``(m, 1 - m)`` with ``1 - m`` kept away from zero (K diverges at m = 1)."""
    m = jnp.asarray(m)
    mc = jnp.maximum(1.0 - m, _tiny(m.dtype))
    return 1.0 - mc, mc


def elliptic_set(m):
    """``(K, E, ekc, rd)`` at parameter ``m`` from two duplication loops.

    ``ekc = (E - (1-m) K) / m`` (finite on [0, 1]) and ``rd = R_D(0, 1-m, 1)``.
    """
    m, mc = _m_complement(m)
    zero, one = jnp.zeros_like(mc), jnp.ones_like(mc)
    k, rd = _carlson(zero, mc, one, want_rf=True)
    e = k - m / 3.0 * rd
    _, rd2 = _carlson(zero, one, mc, want_rf=False)
    ekc = mc * rd2 / 3.0
    return k, e, ekc, rd


def ellipk(m):
    """Complete elliptic integral of the first kind ``K(m)``, ``0 <= m < 1``."""
    _, mc = _m_complement(m)
    return carlson_rf(jnp.zeros_like(mc), mc, jnp.ones_like(mc))


def ellipe(m):
    """Complete elliptic integral of the second kind ``E(m)``, ``0 <= m <= 1``."""
    m, mc = _m_complement(m)
    zero, one = jnp.zeros_like(mc), jnp.ones_like(mc)
    k, rd = _carlson(zero, mc, one, want_rf=True)
    return k - m / 3.0 * rd


def e_minus_kc(m):
    """``(E(m) - (1-m) K(m)) / m = (1-m) R_D(0, 1, 1-m) / 3``, cancellation free.

    Finite on ``[0, 1]``: pi/4 at m = 0 and 1 at m = 1.
    """
    _, mc = _m_complement(m)
    zero, one = jnp.zeros_like(mc), jnp.ones_like(mc)
    return mc * carlson_rd(zero, one, mc) / 3.0


def _combine(m, k, e, ekc, rd):
    """``C2, S3, Q4`` at ``m`` from :func:`elliptic_set`."""
    m = jnp.minimum(jnp.asarray(m), 1.0)
    c2 = (e + ekc) / 3.0
    s3 = (m * ekc + (3.0 - 2.0 * m) * e) / 3.0
    ms = jnp.minimum(m, _Q4_SERIES_LIMIT)
    series = jnp.zeros_like(ms)
    for c in reversed(_Q4_COEFFS):
        series = series * ms + c
    mb = jnp.maximum(m, _Q4_SERIES_LIMIT)
    i2 = ((2.0 + mb) * k - 2.0 * (1.0 + mb) * e) / (3.0 * mb * mb)
    closed = k - 2.0 * rd / 3.0 + i2
    q4 = jnp.where(m <= _Q4_SERIES_LIMIT, series, closed)
    return c2, s3, q4


def disk_integrals(m):
    """``(C2, S3, Q4)`` at ``m`` (see the functions below) sharing one evaluation."""
    return _combine(m, *elliptic_set(m))


def cos2_sqrt(m):
    """``C2(m) = int_0^{pi/2} cos^2(t) sqrt(1 - m sin^2 t) dt = ((1+m)E - (1-m)K)/(3m)``."""
    return disk_integrals(m)[0]


def sqrt3(m):
    """``S3(m) = int_0^{pi/2} (1 - m sin^2 t)^{3/2} dt = (2(2-m)E - (1-m)K)/3``.

    Evaluated as ``((E - (1-m)K) + (3 - 2m)E)/3``: two non-negative terms.
    """
    return disk_integrals(m)[1]


def cos4_over_sqrt(m):
    """``Q4(m) = int_0^{pi/2} cos^4(t) / sqrt(1 - m sin^2 t) dt``.

    A hypergeometric series for ``m <= 1/4`` (34 terms, error < 1e-17) and the
    ``K, E`` form ``K - 2 (K-E)/m + ((2+m)K - 2(1+m)E)/(3 m^2)`` above it, where the
    cancellation costs at most a factor of about 16.
    """
    return disk_integrals(m)[2]


# Taylor coefficients of (3 pi / 16) 2F1(1/2, 1/2; 3; m), used below m = 1/4.
def _q4_series_coefficients(n):
    coeffs = []
    c = 3.0 * math.pi / 16.0
    for k in range(n):
        coeffs.append(c)
        c = c * (0.5 + k) ** 2 / ((3.0 + k) * (1.0 + k))
    return coeffs


_Q4_COEFFS = _q4_series_coefficients(34)
_Q4_SERIES_LIMIT = 0.25
