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

from ._bodies import AXISYMMETRIC, radius_of_gyration
from ._friction import axisymmetric_profile
from ._math import safe_norm, safe_unit
from ._sliding import DEFAULT_MAX_STEPS, DEFAULT_S_MAX, _slide_raw, slide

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
# The table holds their values and psi-derivatives at nodes clustered towards both ends (each node a
# direct slide at tight tolerance, its derivative by forward-mode differentiation of
# the same integration), and a batch of slides becomes a cubic Hermite lookup.

TABLE_NODES = 129
TABLE_RTOL = 1e-12


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class AxisymmetricTable:
    """``X, Theta, T`` and their derivatives at ``psi_j = j (pi/2) / (nodes - 1)``."""

    values: jax.Array  # (nodes, 3)
    slopes: jax.Array  # (nodes, 3)
    k: jax.Array  # radius of gyration
    converged: jax.Array  # every node slide converged


def axisymmetric_table(body, surface, nodes: int = TABLE_NODES, rtol: float = TABLE_RTOL) -> AxisymmetricTable:
    """Build the one-variable displacement table of an axisymmetric body on a surface.

    Cost: ``nodes`` direct slides and their forward-mode derivatives, vectorised.  The
    table is a pytree and can be reused for any number of twists (:func:`table_slide`).
    Forward-mode differentiable with respect to the body and surface leaves.
    """
    _check_axisymmetric(body)
    dtype = jnp.result_type(float)
    k = radius_of_gyration(body).astype(dtype)
    psi = _node_psi(jnp.linspace(0.0, 1.0, nodes, dtype=dtype))

    def node(p):
        twist = jnp.stack([jnp.cos(p), jnp.zeros_like(p), jnp.sin(p) / k])
        disp, dur, ok, _ = _slide_raw(body, surface, twist, jnp.zeros((), dtype), float(rtol), DEFAULT_MAX_STEPS,
                                      DEFAULT_S_MAX)
        return jnp.stack([disp[0], disp[2], dur]), ok

    def with_slope(p):
        (vals, ok), (dvals, _) = jax.jvp(node, (p,), (jnp.ones_like(p),))
        return vals, dvals, ok

    vals, slopes, ok = jax.vmap(with_slope)(psi)
    # At the invariant directions psi = 0 (pure translation) and pi/2 (pure spin) the
    # adaptive steps are taken for a constant direction and do not resolve the tangent
    # dynamics, so the slopes there come from the linear ODEs the table functions obey,
    #   h X' = 2 p X - cos(psi),  h Theta' = 2 p Theta - sin(psi)/k,  h T' = p T - 1,
    # differentiated once at the fixed point where h = 0.
    end = jnp.array([0.0, jnp.pi / 2], dtype)
    p_f, dp_f, dh_f = jax.vmap(lambda q: _reduced_rates(body, surface, k, q))(end)
    v_f = vals[jnp.array([0, -1])]
    s_f, c_f = jnp.sin(end), jnp.cos(end)
    dx = (2 * dp_f * v_f[:, 0] + s_f) / (dh_f - 2 * p_f)
    dth = (2 * dp_f * v_f[:, 1] - c_f / k) / (dh_f - 2 * p_f)
    dt = dp_f * v_f[:, 2] / (dh_f - p_f)
    ends = jnp.stack([dx, dth, dt], axis=1)
    slopes = slopes.at[0].set(ends[0]).at[-1].set(ends[1])
    return AxisymmetricTable(vals, slopes, k, jnp.all(ok))


def _reduced_rates(body, surface, k, psi):
    """``p(psi)``, ``p'(psi)``, ``h'(psi)`` of the reduced flow ``d psi/ds = h/p`` in the
    energy plane ``(v, k omega) = r (cos psi, sin psi)``."""

    def ph(q):
        f, t_len = axisymmetric_profile(body, jnp.cos(q), jnp.sin(q) / k)
        mug = surface.mu * surface.g
        a = mug * f
        b = k * mug * surface.torque_scale * body.mass * t_len / body.inertia
        return jnp.stack([a * jnp.cos(q) + b * jnp.sin(q), a * jnp.sin(q) - b * jnp.cos(q)])

    val, der = jax.jvp(ph, (psi,), (jnp.ones_like(psi),))
    return val[0], der[0], der[1]


def _node_psi(u):
    """Nodes clustered at both invariant directions: ``psi = (pi/4)(1 - cos(pi u))``."""
    return 0.25 * jnp.pi * (1.0 - jnp.cos(jnp.pi * u))


def table_slide(table: AxisymmetricTable, twist):
    """``(displacement (3,), duration)`` of one slide by lookup in ``table``.

    Cubic Hermite interpolation in ``u`` (``psi = (pi/4)(1 - cos(pi u))``), where the
    table functions are smooth up to the invariant directions.
    """
    n = table.values.shape[0]
    du = 1.0 / (n - 1)
    v = twist[:2]
    speed = safe_norm(v)
    spin = twist[2]
    kw = table.k * jnp.abs(spin)
    r = safe_norm(jnp.stack([speed, kw]))
    psi = jnp.arctan2(kw, speed)
    u = jnp.arccos(jnp.clip(1.0 - 4.0 * psi / jnp.pi, -1.0, 1.0)) / jnp.pi
    j = jnp.clip(jnp.floor(u / du).astype(jnp.int32), 0, n - 2)
    x = (u - j * du) / du
    h00 = (1 + 2 * x) * (1 - x) ** 2
    h10 = x * (1 - x) ** 2
    h01 = x * x * (3 - 2 * x)
    h11 = x * x * (x - 1)
    uj = j * du
    dpsi_du0 = 0.25 * jnp.pi * jnp.pi * jnp.sin(jnp.pi * uj)
    dpsi_du1 = 0.25 * jnp.pi * jnp.pi * jnp.sin(jnp.pi * (uj + du))
    val = (h00 * table.values[j] + h10 * du * dpsi_du0 * table.slopes[j] + h01 * table.values[j + 1]
           + h11 * du * dpsi_du1 * table.slopes[j + 1])
    xy = r * r * val[0] * safe_unit(v)
    theta = jnp.sign(spin) * r * r * val[1]
    return jnp.concatenate([xy, theta[None]]), r * val[2]
