r"""Vibratory tapping as the bouncing ball (thesis section 8.1.3; layer 4).

In the frame moving at the striker's mean velocity ``V`` a tapped object that never stops
between impacts is a ball on a table vibrating as ``A sin(omega t)`` (Eq. 8.5) under the
"gravity" ``g_eff = mu g`` (friction).  The return map takes the table phase ``phi`` of
an impact and the velocity ``v`` just after it to the next pair:

* **high bounce** (Holmes): the table's displacement is neglected against the flight,

  .. math::  \phi' = \phi + 2\omega v / g_{eff}, \qquad v' = e v + (1 + e) A\omega\cos\phi' ;

* **exact** (Bapat et al.): the next impact where the parabola meets the table, found by
  :func:`tapjax.simulate_bouncing`.

(n,1) motions (one impact every ``n`` table periods) are the fixed points ``v* = n pi
g_eff / omega`` (flight time ``2 pi n / omega``), ``cos phi* = (1 - e) v* / ((1 + e) A
omega)`` on the branch ``sin phi* > 0`` -- the same point in both mechanics, since the
ball returns to the height it left.  In the high-bounce map the Jacobian there has
determinant ``e`` and trace ``1 + e - 2 (1 + e) A omega^2 sin phi* / g_eff``; both
eigenvalues lie inside the unit circle iff ``0 < A omega^2 sin phi* < g_eff``, so

.. math::  \frac{n\pi g_{eff}}{\omega^2}\frac{1-e}{1+e} < A <
           \frac{g_{eff}}{\omega^2}\sqrt{1 + \Bigl(n\pi\frac{1-e}{1+e}\Bigr)^2}

(Eq. 8.8; the extraction of the thesis dropped the ``pi`` of the lower bound -- its
example ``A > 0.856 / omega^2`` for ``n = 1``, ``e = 0.8``, ``mu = 0.25`` is
``pi 0.25 9.81 0.2 / 1.8 = 0.8561`` -- and the upper bound).  At the lower bound the
fixed point is born (a saddle-node: ``phi* = 0``); at the upper one an eigenvalue passes
``-1`` (period doubling).  For tapping the equivalence also needs the object never to
stop: ``V > v* = n pi mu g / omega`` (:func:`continuous_tapping_speed`).  The exact band
(``method="exact"``) keeps the lower bound and finds the period-doubling amplitude from
the eigenvalues of the exact map's Jacobian (``jax.jacfwd`` through the event-driven
simulation).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from .._core.pytree import pytree_dataclass
from .._core.validation import as_float, concrete
from .one_d import StrikerMotion, simulate_bouncing

__all__ = ["TappingBand", "FixedPoint", "holmes_map", "exact_map", "fixed_point", "return_map_jacobian",
           "stable_tapping_band", "continuous_tapping_speed", "periodicity"]

TWO_PI = 2.0 * math.pi


@pytree_dataclass(tuple_like=True)
class TappingBand:
    """Striker amplitudes ``(a_min, a_max)`` [m] of stable (n,1) tapping (unpacks as a
    pair)."""

    a_min: jax.Array
    a_max: jax.Array


@pytree_dataclass
class FixedPoint:
    """An (n,1) fixed point: impact ``phase`` [rad] of the table and the ``velocity``
    [m/s] just after the impact, and whether it ``exists`` (NaN values otherwise)."""

    phase: jax.Array
    velocity: jax.Array
    exists: jax.Array


def _positive(name, x, low=0.0, high=None, strict=True):
    """``x`` as a float array; concrete values checked (``ValueError`` naming ``name``)."""
    x = as_float(x)
    c = concrete(x)
    if c is not None:
        bad = ~np.isfinite(c) | ((c <= low) if strict else (c < low))
        if high is not None:
            bad |= c >= high
        if np.any(bad):
            rng = f"in [{low:g}, {high:g})" if high is not None else f"{'>' if strict else '>='} {low:g}"
            raise ValueError(f"{name} must be finite and {rng}, got {c}")
    return x


def _check_common(e, omega, g):
    e = _positive("e (no periodic bouncing is stable without dissipation)", e, 0.0, 1.0, strict=False)
    return e, _positive("omega", omega), _positive("g", g)


def holmes_map(phase, velocity, amplitude, omega, e, g):
    """The high-bounce return map: ``(phase', velocity')`` (phase mod 2 pi) from the
    table phase [rad] of an impact and the ball's velocity [m/s] just after it; ``g`` is
    the effective gravity (``mu g`` for tapping).  Pure ``jax.numpy``: every AD mode."""
    ph = phase + 2.0 * omega * velocity / g
    v = e * velocity + (1.0 + e) * amplitude * omega * jnp.cos(ph)
    return jnp.mod(ph, TWO_PI), v


def exact_map(phase, velocity, amplitude, omega, e, g, **sim_kwargs):
    """The exact return map ``(phase', velocity', status)``: the ball leaves the table at
    table phase ``phase`` [rad] with velocity ``velocity`` [m/s] (above the table's) and
    lands where its parabola meets ``A sin(phase + omega t)`` -- one event of
    :func:`tapjax.simulate_bouncing`.  ``jit``/``vmap``/forward mode."""
    table = StrikerMotion(amplitude, omega, 0.0, phase)
    r = simulate_bouncing(table, g, e, n_impacts=1, velocity0=velocity, **sim_kwargs)
    return r.impact_phase[0], r.velocity_after[0], r.status


def fixed_point(amplitude, omega, e, g, n=1):
    """The (n,1) fixed point (module docstring) on the branch ``sin phase > 0``."""
    v = n * math.pi * g / omega
    c = (1.0 - e) * v / ((1.0 + e) * amplitude * omega)
    exists = (c <= 1.0) & (amplitude > 0)
    ph = jnp.arccos(jnp.clip(c, -1.0, 1.0))
    return FixedPoint(jnp.where(exists, ph, jnp.nan), jnp.where(exists, v, jnp.nan), exists)


def return_map_jacobian(amplitude, omega, e, g, n=1, method="high_bounce"):
    """The Jacobian ``d(phase', velocity') / d(phase, velocity)`` (2, 2) of the return map
    at the (n,1) fixed point: closed form (``"high_bounce"``) or ``jax.jacfwd`` through
    the exact map (``"exact"``).  The fixed point is stable iff both eigenvalues lie
    inside the unit circle."""
    fp = fixed_point(amplitude, omega, e, g, n)
    if method == "high_bounce":
        s = (1.0 + e) * amplitude * omega * jnp.sin(fp.phase)
        k = 2.0 * omega / g
        return jnp.array([[1.0, k], [-s, e - s * k]])
    if method != "exact":
        raise ValueError(f"method must be 'high_bounce' or 'exact', got {method!r}")

    def m(z):
        ph, v, _ = exact_map(z[0], z[1], amplitude, omega, e, g)
        # the phase advance is n periods plus the change: unwrap around the fixed phase
        return jnp.stack([ph, v])

    return jax.jacfwd(m)(jnp.stack([fp.phase, fp.velocity]))


def continuous_tapping_speed(mu, omega, n=1, g=9.81):
    """``v* = n pi mu g / omega`` [m/s]: the striker's mean speed must exceed it for the
    (n,1) tapping object never to stop between impacts (the bouncing-ball equivalence)."""
    return n * math.pi * mu * g / omega


def stable_tapping_band(e, mu, omega, n=1, g=9.81, *, method="high_bounce", tol=1e-10):
    """Striker amplitudes ``(A_min, A_max)`` [m] for stable period-n ((n,1)) tapping.

    e : restitution in ``[0, 1)``.  mu : support friction (``g_eff = mu g``).
    omega : the striker's angular frequency [rad/s].  n : impacts every ``n`` periods.

    ``method="high_bounce"`` (default): Eq. 8.8 re-derived (module docstring), closed
    form, every AD mode, ``jit``/``vmap``.  ``method="exact"``: the exact mechanics --
    the same ``A_min`` and the amplitude where the exact map's Jacobian (``jacfwd``
    through the event-driven simulator) has an eigenvalue at ``-1``, by bisection to
    relative ``tol`` (concrete arguments only; not differentiable).  The striker's mean
    speed must also exceed :func:`continuous_tapping_speed`.
    """
    e, omega, g = _check_common(e, omega, g)
    mu = _positive("mu", mu)
    if not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be a positive int, got {n!r}")
    geff = mu * g
    r = n * math.pi * (1.0 - e) / (1.0 + e)
    a_min = geff / omega ** 2 * r
    a_max = geff / omega ** 2 * jnp.sqrt(1.0 + r * r)
    if method == "high_bounce":
        return TappingBand(a_min, a_max)
    if method != "exact":
        raise ValueError(f"method must be 'high_bounce' or 'exact', got {method!r}")
    if any(concrete(x) is None for x in (e, mu, omega, g)):
        raise ValueError("stable_tapping_band(method='exact') needs concrete e, mu, omega and g (it bisects)")

    def margin(amp):  # the characteristic polynomial at -1: 1 + tr + det (> 0 before doubling)
        jac = np.asarray(_exact_jac(amp, omega, e, geff, n))
        return 1.0 + np.trace(jac) + np.linalg.det(jac)

    lo, hi = float(a_min) * (1 + 1e-6), float(a_max) * 1.5
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if margin(mid) > 0:
            lo = mid
        else:
            hi = mid
        if hi - lo <= tol * hi:
            break
    return TappingBand(a_min, jnp.asarray(0.5 * (lo + hi), a_min.dtype))


@jax.jit
def _exact_jac_jit(amp, omega, e, geff):
    return return_map_jacobian(amp, omega, e, geff, 1, method="exact")


def _exact_jac(amp, omega, e, geff, n):
    if n == 1:
        return _exact_jac_jit(amp, omega, e, geff)
    return return_map_jacobian(amp, omega, e, geff, n, method="exact")


def periodicity(result, tail=24, rtol=1e-6, max_period=8):
    """The period (in impacts) of the end of a simulation: ``0`` when the object ended in
    contact with the striker (pushed or resting against it, also when that ended the
    simulation before ``n_impacts``), ``p`` in ``1..max_period``
    when the last ``tail`` impacts repeat with lag ``p`` (phases to ``rtol * 2 pi``,
    velocities to ``rtol`` relative to their largest), ``-1`` otherwise (chaos, a long
    transient).  Works on batched results."""
    ph = result.impact_phase[..., -tail - max_period:]
    v = result.velocity_after[..., -tail - max_period:]
    scale = jnp.max(jnp.abs(v), axis=-1, keepdims=True)
    found = jnp.full(result.count.shape, -1)
    for p in range(max_period, 0, -1):
        dph = jnp.abs(ph[..., p:] - ph[..., :-p])
        dph = jnp.minimum(dph, TWO_PI - dph)
        ok = jnp.all(dph <= rtol * TWO_PI, axis=-1) & jnp.all(jnp.abs(v[..., p:] - v[..., :-p]) <= rtol * scale, axis=-1)
        found = jnp.where(ok, p, found)
    full = result.count >= result.impact_phase.shape[-1]
    return jnp.where(result.in_contact | ~full, 0, found)
