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

import jax.numpy as jnp

# Each duplication step brings the three arguments four times closer; starting from
# (0, z, 1) with z as small as 1e-30 the arguments first equalise (square-root growth
# of the small one) in about six steps.  Eighteen steps leave the relative spread
# below 1e-7, and the fifth-order tail series then errs by less than 1e-40.
_DUPLICATION_STEPS = 18
_TINY = 1e-30


def _tiny(dtype):
    return jnp.asarray(max(_TINY, float(jnp.finfo(dtype).tiny) * 1e3), dtype)


def carlson_rf(x, y, z):
    """Carlson's ``R_F(x, y, z) = 1/2 int_0^inf dt / sqrt((t+x)(t+y)(t+z))``.

    Arguments must be non-negative with at most one of them zero.
    """
    x, y, z = jnp.broadcast_arrays(*map(jnp.asarray, (x, y, z)))
    for _ in range(_DUPLICATION_STEPS):
        sx, sy, sz = jnp.sqrt(x), jnp.sqrt(y), jnp.sqrt(z)
        lam = sx * sy + sy * sz + sz * sx
        x, y, z = (x + lam) * 0.25, (y + lam) * 0.25, (z + lam) * 0.25
    a = (x + y + z) / 3.0
    dx, dy, dz = 1.0 - x / a, 1.0 - y / a, 1.0 - z / a
    e2 = dx * dy - dz * dz
    e3 = dx * dy * dz
    series = 1.0 - e2 / 10.0 + e3 / 14.0 + e2 * e2 / 24.0 - 3.0 * e2 * e3 / 44.0
    return series / jnp.sqrt(a)


def carlson_rd(x, y, z):
    """Carlson's ``R_D(x, y, z) = 3/2 int_0^inf dt / (sqrt((t+x)(t+y)) (t+z)^{3/2})``.

    ``x, y >= 0`` (at most one zero) and ``z > 0``.
    """
    x, y, z = jnp.broadcast_arrays(*map(jnp.asarray, (x, y, z)))
    total = jnp.zeros_like(x)
    fac = jnp.ones_like(x)
    for _ in range(_DUPLICATION_STEPS):
        sx, sy, sz = jnp.sqrt(x), jnp.sqrt(y), jnp.sqrt(z)
        lam = sx * sy + sy * sz + sz * sx
        total = total + fac / (sz * (z + lam))
        fac = fac * 0.25
        x, y, z = (x + lam) * 0.25, (y + lam) * 0.25, (z + lam) * 0.25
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
    return 3.0 * total + fac * series / (a * jnp.sqrt(a))


def _m_complement(m):
    """``(m, 1 - m)`` with ``1 - m`` kept away from zero (K diverges at m = 1)."""
    m = jnp.asarray(m)
    mc = jnp.maximum(1.0 - m, _tiny(m.dtype))
    return 1.0 - mc, mc


def ellipk(m):
    """Complete elliptic integral of the first kind ``K(m)``, ``0 <= m < 1``."""
    _, mc = _m_complement(m)
    return carlson_rf(jnp.zeros_like(mc), mc, jnp.ones_like(mc))


def ellipe(m):
    """Complete elliptic integral of the second kind ``E(m)``, ``0 <= m <= 1``."""
    m, mc = _m_complement(m)
    zero, one = jnp.zeros_like(mc), jnp.ones_like(mc)
    return carlson_rf(zero, mc, one) - m / 3.0 * carlson_rd(zero, mc, one)


def e_minus_kc(m):
    """``(E(m) - (1-m) K(m)) / (m (1-m)) = R_D(0, 1, 1-m) / 3``, cancellation free.

    Returned multiplied by ``(1 - m)``, i.e. ``(E - (1-m) K) / m``, which is finite on
    ``[0, 1]`` (it tends to 1 as m -> 1 and to pi/4 as m -> 0).
    """
    _, mc = _m_complement(m)
    zero, one = jnp.zeros_like(mc), jnp.ones_like(mc)
    return mc * carlson_rd(zero, one, mc) / 3.0


def cos2_sqrt(m):
    """``C2(m) = int_0^{pi/2} cos^2(t) sqrt(1 - m sin^2 t) dt = ((1+m)E - (1-m)K)/(3m)``."""
    return (ellipe(m) + e_minus_kc(m)) / 3.0


def sqrt3(m):
    """``S3(m) = int_0^{pi/2} (1 - m sin^2 t)^{3/2} dt = (2(2-m)E - (1-m)K)/3``."""
    m, mc = _m_complement(m)
    zero, one = jnp.zeros_like(mc), jnp.ones_like(mc)
    e = carlson_rf(zero, mc, one) - m / 3.0 * carlson_rd(zero, mc, one)
    # 2(2-m)E - (1-m)K = (E - (1-m)K) + (3 - 2m)E: two non-negative terms.
    ekc = m * e_minus_kc(m)
    return (ekc + (3.0 - 2.0 * m) * e) / 3.0


# Taylor coefficients of (3 pi / 16) 2F1(1/2, 1/2; 3; m), used below m = 1/4.
def _q4_series_coefficients(n):
    coeffs = []
    c = 3.0 * jnp.pi / 16.0
    for k in range(n):
        coeffs.append(float(c))
        c = c * (0.5 + k) ** 2 / ((3.0 + k) * (1.0 + k))
    return coeffs


_Q4_COEFFS = _q4_series_coefficients(34)
_Q4_SERIES_LIMIT = 0.25


def cos4_over_sqrt(m):
    """``Q4(m) = int_0^{pi/2} cos^4(t) / sqrt(1 - m sin^2 t) dt``.

    A hypergeometric series for ``m <= 1/4`` (34 terms, error < 1e-17) and the
    ``K, E`` form ``K - 2 (K-E)/m + ((2+m)K - 2(1+m)E)/(3 m^2)`` above it, where the
    cancellation costs at most a factor of about 16.
    """
    m = jnp.asarray(m)
    # Series branch (evaluated at a clipped m so the unused branch stays finite).
    ms = jnp.minimum(m, _Q4_SERIES_LIMIT)
    series = jnp.zeros_like(ms)
    for c in reversed(_Q4_COEFFS):
        series = series * ms + c
    # Closed-form branch, at m clipped from below.
    mb, mc = _m_complement(jnp.maximum(m, _Q4_SERIES_LIMIT))
    zero, one = jnp.zeros_like(mc), jnp.ones_like(mc)
    k = carlson_rf(zero, mc, one)
    rd = carlson_rd(zero, mc, one)
    k_minus_e = mb / 3.0 * rd
    e = k - k_minus_e
    i1 = rd / 3.0  # int sin^2 / sqrt
    i2 = ((2.0 + mb) * k - 2.0 * (1.0 + mb) * e) / (3.0 * mb * mb)  # int sin^4 / sqrt
    closed = k - 2.0 * i1 + i2
    return jnp.where(m <= _Q4_SERIES_LIMIT, series, closed)
