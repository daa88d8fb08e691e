r"""Reduced mechanics of axisymmetric slides (thesis section 2.1; layer 3).

For a disk, ring or annulus the friction force is parallel to ``v`` and both loads
depend only on ``q = |v| / (R |omega|)``:

.. math::  \dot v = -\mu g f(q), \qquad \dot\omega = -\mu g \tau_s M t(q) / I .

The ratio ``omega / v`` is preserved exactly when ``tau_s M R q t(q) = I f(q)``; the
root in ``(0, inf)`` is the *eigendirection* along which slides come to rest (the
thesis's observation that ``v`` and ``omega`` vanish together).  Trajectory scaling
(velocities times ``k`` give displacements times ``k^2``), the monotonicity
implications 2.16-2.19 and the monotone map ``omega0/v0 -> x_f/theta_f`` (section
2.1.6) follow from this structure; the functions here expose them and the tests check
them with :func:`tapjax.slide`.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from ._bodies import AXISYMMETRIC, Annulus, Disk, Ring, radius_of_gyration
from ._friction import axisymmetric_profile
from ._math import safe_norm, safe_unit
from ._sliding import _rk_step, slide

__all__ = ["eigendirection", "displacement_ratio", "balance", "AxisymmetricTable", "axisymmetric_table", "table_slide"]


def _check_axisymmetric(body):
    if not isinstance(body, AXISYMMETRIC):
        raise TypeError(
            f"body must be axisymmetric (disk, ring or annulus), got {type(body).__name__}"
        )


def balance(body, surface, q):
    """Relative decay balance ``B(q) = f(q)/(q R) - tau_s M t(q)/I`` [1/m].

    ``d log(omega/v)/dt = mu g B``: where ``B > 0`` the spin outlives the translation
    (``q`` falls), where ``B < 0`` it dies first (``q`` rises).  ``R`` is the outer radius.
    """
    _check_axisymmetric(body)
    q = jnp.asarray(q)
    r = body.extent
    f, t_len = axisymmetric_profile(body, q * r, jnp.ones_like(q))
    return f / (q * r) - surface.torque_scale * body.mass * t_len / body.inertia


def eigendirection(body, surface):
    """The ratio ``omega / v`` [rad/m] at which an axisymmetric slide comes to rest.

    Returns ``(omega_over_v, exists)``.  The stable ratio is the root of
    :func:`balance` where it changes sign from negative to positive as ``q = v/(R omega)``
    grows, found by 80 bisection steps on ``atan(q)``.  It exists when ``B(0+) < 0 <
    B(inf)`` (for a uniform disk: ``3/4 < torque_scale < 2``); otherwise slides end
    tangent to pure translation or pure spin and ``exists`` is False (the value is NaN).
    Works under ``jit``; differentiable by the implicit function theorem is not provided
    (the bisection has zero derivative).
    """
    _check_axisymmetric(body)
    dtype = jnp.result_type(float)
    lo0, hi0 = jnp.asarray(1e-9, dtype), jnp.asarray(jnp.pi / 2 - 1e-9, dtype)
    b_lo = balance(body, surface, jnp.tan(lo0))
    b_hi = balance(body, surface, jnp.tan(hi0))
    exists = (b_lo < 0) & (b_hi > 0)

    def step(_, c):
        lo, hi = c
        mid = 0.5 * (lo + hi)
        neg = balance(body, surface, jnp.tan(mid)) < 0
        return jnp.where(neg, mid, lo), jnp.where(neg, hi, mid)

    lo, hi = jax.lax.fori_loop(0, 80, step, (lo0, hi0))
    q = jnp.tan(0.5 * (lo + hi))
    ratio = 1.0 / (q * body.extent)
    return jnp.where(exists, ratio, jnp.nan), exists


def displacement_ratio(body, surface, omega_over_v, **slide_kwargs):
    """``x_f / theta_f`` [m/rad] of a slide started with ``omega0 / v0 = omega_over_v``.

    By trajectory scaling the ratio depends on ``omega0 / v0`` only (section 2.1.6),
    and it decreases monotonically in it.  Vectorise with ``jax.vmap``.
    """
    _check_axisymmetric(body)
    w = jnp.asarray(omega_over_v)
    twist = jnp.stack([jnp.ones_like(w), jnp.zeros_like(w), w])
    d = slide(body, surface, twist, **slide_kwargs).displacement
    return d[0] / d[2]


# ------------------------------------------------------------------ table fast path
#
# By trajectory scaling (section 2.1.6) an axisymmetric slide from the twist
# (v, omega) with r = sqrt(v^2 + k^2 omega^2) and psi = atan2(k |omega|, v) moves
#
#     x_f = r^2 X(psi),   theta_f = sign(omega) r^2 Theta(psi),   t_f = r T(psi),
#
# with X, Theta, T functions of one variable on [0, pi/2] for a given body and surface.
# The table holds their values and psi-derivatives at equally spaced nodes in segments (each node a
# direct slide at tight tolerance, its derivative by forward-mode differentiation of
# the same integration), and a batch of slides becomes a cubic Hermite lookup.

TABLE_NODES = 97  # per segment
TABLE_RTOL = 1e-12


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class AxisymmetricTable:
    """``X, Theta, T`` and their ``psi``-derivatives on segments of ``[0, pi/2]``.

    The segments end at the invariant directions, 0.05 rad from them (short uniform end
    segments resolve the non-integer power laws there) and at the directions where the
    instantaneous centre starts on a rim (``tan psi = k / R_rim``), where the loads'
    derivative is log-singular and the table functions are not smooth; inside each
    segment the nodes are graded quadratically towards rim ends.
    """

    breaks: jax.Array  # (S + 1,)
    values: jax.Array  # (S, nodes, 3)
    slopes: jax.Array  # (S, nodes, 3)
    k: jax.Array  # radius of gyration
    converged: jax.Array  # every node slide converged


_END_SEGMENT = 0.05  # rad: short uniform segments at pure translation and pure spin


def _segment_kinds(n_seg):
    """Node grading per segment: 0 towards its right end (a rim), 1 towards its left
    end, 2 towards both, 3 uniform.  Short uniform end segments resolve the power laws
    ``psi^beta`` (non-integer ``beta``) at the unstable invariant directions."""
    return np.array([3, 0] + [2] * (n_seg - 4) + [1, 3])


def _grade(kind, u):
    """``(g(u), g'(u))`` mapping equally spaced ``u`` to node fractions in a segment:
    quadratic grading towards a rim end (``(psi - psi_rim) ~ u^2``), linear elsewhere."""
    right = (1.0 - (1.0 - u) ** 2, 2.0 * (1.0 - u))
    left = (u * u, 2.0 * u)
    both = (0.5 * (1.0 - jnp.cos(jnp.pi * u)), 0.5 * jnp.pi * jnp.sin(jnp.pi * u))
    g = jnp.select([kind == 0, kind == 1, kind == 2], [right[0], left[0], both[0]], u)
    dg = jnp.select([kind == 0, kind == 1, kind == 2], [right[1], left[1], both[1]], jnp.ones_like(u))
    return g, dg


def _ungrade(kind, g):
    right = 1.0 - jnp.sqrt(jnp.clip(1.0 - g, 0.0, 1.0))
    left = jnp.sqrt(jnp.clip(g, 0.0, 1.0))
    both = jnp.arccos(jnp.clip(1.0 - 2.0 * g, -1.0, 1.0)) / jnp.pi
    return jnp.select([kind == 0, kind == 1, kind == 2], [right, left, both], g)


def table_eligible(body) -> bool:
    """Disks and annuli are tabulated; rings are not (see :func:`axisymmetric_table`)."""
    return isinstance(body, (Disk, Annulus))


def _rim_radii(body):
    if isinstance(body, Annulus):
        return [body.outer_radius, body.inner_radius]
    return [body.extent]


def axisymmetric_table(body, surface, nodes: int = TABLE_NODES, rtol: float = TABLE_RTOL) -> AxisymmetricTable:
    """Build the one-variable displacement table of an axisymmetric body on a surface.

    The node values come from the linear ODEs the table functions obey in ``psi``
    (see ``_psi_integration``), integrated by adaptive Dormand-Prince passes outward
    from the stable invariant direction at relative tolerance ``rtol``; the slopes come
    from the same ODEs (closed forms at the invariant directions).  ``nodes`` per
    segment: four segments for a disk, five for an annulus (short ends at pure
    translation and pure spin, and a break at each rim).  Cost: a few thousand load
    evaluations (milliseconds).  The table is a pytree and serves any number of twists
    (:func:`table_slide`).  Forward-mode differentiable with respect to the body and
    surface leaves.  ``converged`` is False when an integration pass ran out of steps or
    the sign structure of the reduced flow is not the one handled (more than one
    interior invariant direction).  Rings are not tabulated: their slides end
    with the instantaneous centre on the ring itself, where the table functions are
    not smooth; :func:`tapjax.slide` integrates them directly.
    """
    _check_axisymmetric(body)
    if isinstance(body, Ring):
        raise TypeError("rings are integrated directly (their eigendirection lies on the rim)")
    dtype = jnp.result_type(float)
    k = radius_of_gyration(body).astype(dtype)
    d = _END_SEGMENT
    # _rim_radii lists radii in decreasing order, so these directions increase
    rims = [jnp.clip(jnp.arctan(k / r), 2 * d, jnp.pi / 2 - 2 * d) for r in _rim_radii(body)]
    breaks = jnp.stack([jnp.zeros((), dtype), jnp.asarray(d, dtype)] + rims
                       + [jnp.asarray(jnp.pi / 2 - d, dtype), jnp.asarray(jnp.pi / 2, dtype)])
    u = jnp.linspace(0.0, 1.0, nodes, dtype=dtype)
    lo, hi = breaks[:-1, None], breaks[1:, None]
    kinds = jnp.asarray(_segment_kinds(len(rims) + 3))
    psi = lo + (hi - lo) * jax.vmap(lambda kd: _grade(kd, u)[0])(kinds)
    # a slide started with the ICR exactly on a rim samples the log-singular derivative of
    # the loads at its first stage, which spoils the forward-mode slope there; the rim
    # nodes sit 1e-9 rad inside their segments instead (the functions are C^1 there)
    nudge = jnp.zeros_like(psi).at[1:, 0].set(1e-9).at[:-1, -1].set(-1e-9)
    psi = psi + nudge

    nodes_flat = psi.reshape(-1)
    vals, slopes, ok = _psi_integration(body, surface, k, nodes_flat, float(rtol))
    shape = psi.shape + (3,)
    return AxisymmetricTable(breaks, vals.reshape(shape), slopes.reshape(shape), k, ok)


# The table functions obey linear ODEs in psi.  Along a slide the energy-plane state
# (v, k omega) = r (cos psi, sin psi) moves as dr/dt = -p(psi), dpsi/dt = h(psi)/r, and the
# remaining displacement from any intermediate state is r^2 X(psi) (translation),
# r^2 Theta(psi) (rotation) and r T(psi) (time).  Differentiating along the slide,
#
#     h X' = 2 p X - cos(psi),   h Theta' = 2 p Theta - sin(psi)/k,   h T' = p T - 1.
#
# Where h = 0 (pure translation, pure spin and the eigendirection psi*) the direction is
# invariant and the values are closed forms: X = cos/(2p), Theta = sin/(2kp), T = 1/p.
# Integrated *outward* from the stable invariant direction s (where the flow of psi
# ends) these ODEs are contracting (perturbations decay like |psi - s|^(-2p/|h'|)), so a
# single adaptive pass in each direction gives the whole table to the integrator's
# tolerance -- a few thousand load evaluations instead of hundreds of slides.


def _psi_fixed(body, surface, k, s):
    """Values and slopes of ``(X, Theta, T)`` at an invariant direction ``s`` (h(s) = 0):
    the ODEs differentiated once there, ``X'(h' - 2p) = 2p'X + sin s`` etc."""
    p, dp, dh = _reduced_rates(body, surface, k, s)
    val = jnp.stack([jnp.cos(s) / (2 * p), jnp.sin(s) / (2 * k * p), 1.0 / p])
    der = jnp.stack([(2 * dp * val[0] + jnp.sin(s)) / (dh - 2 * p),
                     (2 * dp * val[1] - jnp.cos(s) / k) / (dh - 2 * p),
                     dp * val[2] / (dh - p)])
    return val, der


def _stable_direction(body, surface, k, grid=512):
    """The direction ``s`` where the reduced flow ``dpsi/dt = h/r`` ends, and whether the
    sign structure of ``h`` on ``(0, pi/2)`` is one this table handles (at most one
    interior sign change, from + to -)."""
    dtype = k.dtype
    g = (jnp.arange(grid, dtype=dtype) + 0.5) * (jnp.pi / 2 / grid)
    h = jax.vmap(lambda q: _reduced_ph(body, surface, k, q)[1])(g)
    down = (h[:-1] > 0) & (h[1:] <= 0)
    up = (h[:-1] < 0) & (h[1:] >= 0)
    n_down = jnp.sum(down)
    ok = (n_down <= 1) & ~jnp.any(up) & jnp.all(jnp.isfinite(h))
    i = jnp.argmax(down)

    def bisect(_, c):
        lo, hi = c
        mid = 0.5 * (lo + hi)
        pos = _reduced_ph(body, surface, k, mid)[1] > 0
        return jnp.where(pos, mid, lo), jnp.where(pos, hi, mid)

    lo, hi = jax.lax.fori_loop(0, 64, bisect, (g[i], g[i + 1]))
    interior = 0.5 * (lo + hi)
    end = jnp.where(h[grid // 2] > 0, jnp.pi / 2, 0.0).astype(dtype)
    return jnp.where(n_down == 1, interior, end), ok


def _psi_integration(body, surface, k, nodes, rtol, max_steps=20000):
    """``(X, Theta, T)`` and their slopes at the ascending ``nodes`` (first 0, last pi/2)
    by adaptive Dormand-Prince passes outward from the stable direction."""
    dtype = k.dtype
    s, ok_struct = _stable_direction(body, surface, k)
    y_s, d_s = _psi_fixed(body, surface, k, s)
    y_0, d_0 = _psi_fixed(body, surface, k, jnp.zeros((), dtype))
    y_1, d_1 = _psi_fixed(body, surface, k, jnp.asarray(jnp.pi / 2, dtype))
    yref = jnp.stack([y_0[0], y_1[1], jnp.maximum(y_0[2], y_1[2])])

    def rhs(q, y):
        p, h = _reduced_ph(body, surface, k, q)
        num = jnp.stack([2 * p * y[0] - jnp.cos(q), 2 * p * y[1] - jnp.sin(q) / k, p * y[2] - 1.0])
        near = jnp.abs(h) <= 1e-8 * jnp.abs(p)
        return jnp.where(near, d_s, num / jnp.where(near, 1.0, h))

    def step(q, y, hs):
        y1, err, _ = _rk_step(lambda qq, yy: (rhs(qq, yy), None), q, y, hs)
        return y1, err

    def advance(carry, target):
        q0, y0, hs0, n0 = carry

        def cond(c):
            q, _, _, n = c
            return (q != target) & (n < max_steps)

        def body_fn(c):
            q, y, hs, n = c
            sgn = jnp.sign(target - q)
            hmag = jnp.minimum(hs, jnp.abs(target - q))
            y1, err = step(q, y, sgn * hmag)
            en = jnp.max(jnp.abs(err) / (rtol * (jnp.abs(y) + 1e-8 * yref)))
            en = jnp.where(jnp.isfinite(en), en, jnp.inf)
            acc = en <= 1.0
            fac = jnp.clip(0.9 * jnp.where(en > 0, en, 1e-10) ** -0.2, 0.2, 5.0)
            last = hmag >= jnp.abs(target - q)
            q1 = jnp.where(acc, jnp.where(last, target, q + sgn * hmag), q)
            return q1, jnp.where(acc, y1, y), hmag * fac, n + 1

        q, y, hs, n = jax.lax.while_loop(cond, body_fn, (q0, y0, hs0, n0))
        return (q, y, jnp.maximum(hs, 1e-6), n), (y, q == target)

    inner = nodes[1:-1]
    h0 = jnp.asarray(1e-3, dtype)
    c0 = (s, y_s, h0, jnp.asarray(0))
    (_, _, _, n_up), (y_up, ok_up) = jax.lax.scan(advance, c0, jnp.maximum(inner, s))
    (_, _, _, n_dn), (y_dn, ok_dn) = jax.lax.scan(advance, c0, jnp.minimum(inner, s)[::-1])
    y_dn, ok_dn = y_dn[::-1], ok_dn[::-1]
    above = (inner >= s)[:, None]
    y_in = jnp.where(above, y_up, y_dn)
    ok_in = jnp.where(above[:, 0], ok_up, ok_dn)
    d_in = jax.vmap(rhs)(inner, y_in)
    vals = jnp.concatenate([y_0[None], y_in, y_1[None]])
    slopes = jnp.concatenate([d_0[None], d_in, d_1[None]])
    ok = ok_struct & jnp.all(ok_in) & jnp.all(jnp.isfinite(vals)) & jnp.all(jnp.isfinite(slopes))
    return vals, slopes, ok


def _reduced_ph(body, surface, k, q):
    f, t_len = axisymmetric_profile(body, jnp.cos(q), jnp.sin(q) / k)
    mug = surface.mu * surface.g
    a = mug * f
    b = k * mug * surface.torque_scale * body.mass * t_len / body.inertia
    return a * jnp.cos(q) + b * jnp.sin(q), a * jnp.sin(q) - b * jnp.cos(q)


def _reduced_rates(body, surface, k, psi):
    """``p(psi)``, ``p'(psi)``, ``h'(psi)`` of the reduced flow ``d psi/ds = h/p`` in the
    energy plane ``(v, k omega) = r (cos psi, sin psi)``."""

    def ph(q):
        return jnp.stack(_reduced_ph(body, surface, k, q))

    val, der = jax.jvp(ph, (psi,), (jnp.ones_like(psi),))
    return val[0], der[0], der[1]


def table_slide(table: AxisymmetricTable, twist):
    """``(displacement (3,), duration)`` of one slide by lookup in ``table``.

    Cubic Hermite interpolation in the node coordinate of the segment that holds
    ``psi = atan2(k |omega|, |v|)``; the grading is linear at the invariant directions
    (so ``Theta ~ C psi`` near pure translation keeps its relative accuracy) and
    quadratic towards the rims.
    """
    n_seg, n = table.values.shape[:2]
    du = 1.0 / (n - 1)
    v = twist[:2]
    speed = safe_norm(v)
    spin = twist[2]
    kw = table.k * jnp.abs(spin)
    r = safe_norm(jnp.stack([speed, kw]))
    psi = jnp.arctan2(kw, speed)
    seg = jnp.clip(jnp.sum(psi >= table.breaks[1:-1]), 0, n_seg - 1)
    a, b = table.breaks[seg], table.breaks[seg + 1]
    width = b - a
    kind = jnp.asarray(_segment_kinds(n_seg))[seg]
    u = _ungrade(kind, jnp.clip((psi - a) / width, 0.0, 1.0))
    j = jnp.clip(jnp.floor(u / du).astype(jnp.int32), 0, n - 2)
    x = (u - j * du) / du
    h00 = (1 + 2 * x) * (1 - x) ** 2
    h10 = x * (1 - x) ** 2
    h01 = x * x * (3 - 2 * x)
    h11 = x * x * (x - 1)
    d0 = width * _grade(kind, j * du)[1]
    d1 = width * _grade(kind, (j + 1) * du)[1]
    vals, slopes = table.values[seg], table.slopes[seg]
    val = h00 * vals[j] + h10 * du * d0 * slopes[j] + h01 * vals[j + 1] + h11 * du * d1 * slopes[j + 1]
    xy = r * r * val[0] * safe_unit(v)
    theta = jnp.sign(spin) * r * r * val[1]
    return jnp.concatenate([xy, theta[None]]), r * val[2]
