r"""Reduced mechanics of axisymmetric slides (thesis section 2.1; layer 2).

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

import jax.numpy as jnp

from .._core.roots import bisect, implicit_root
from .._geometry.body import check_body
from .slide import slide

__all__ = ["eigendirection", "displacement_ratio", "balance", "check_axisymmetric"]


def check_axisymmetric(body):
    check_body(body)
    if not body.is_axisymmetric:
        raise TypeError(f"body must be axisymmetric (disk, ring or annulus), got {type(body).__name__}")


def balance(body, surface, q):
    """Relative decay balance ``B(q) = f(q)/(q R) - tau_s M t(q)/I`` [1/m].

    ``d log(omega/v)/dt = mu g B``: where ``B > 0`` the spin outlives the translation
    (``q`` falls), where ``B < 0`` it dies first (``q`` rises).  ``R`` is the outer radius.
    """
    check_axisymmetric(body)
    return _balance(body, surface, jnp.asarray(q))


def _balance(body, surface, q):
    r = body.extent
    f, t_len = body.axisymmetric_profile(q * r, jnp.ones_like(q))
    return f / (q * r) - surface.torque_scale * body.mass * t_len / body.inertia


def eigendirection(body, surface):
    """The ratio ``omega / v`` [rad/m] at which an axisymmetric slide comes to rest.

    Returns ``(omega_over_v, exists)``.  The stable ratio is the root of
    :func:`balance` where it changes sign from negative to positive as ``q = v/(R omega)``
    grows, found by 80 bisection steps on ``atan(q)``.  It exists when ``B(0+) < 0 <
    B(inf)`` (for a uniform disk: ``3/4 < torque_scale < 2``); otherwise slides end
    tangent to pure translation or pure spin and ``exists`` is False (the value is NaN).
    Works under ``jit`` and ``vmap``; differentiable in forward and reverse mode with
    respect to the body and surface by the implicit function theorem on ``B(q) = 0``
    (the bisection itself is not differentiated).
    """
    check_axisymmetric(body)
    dtype = jnp.result_type(float)
    lo0, hi0 = jnp.asarray(1e-9, dtype), jnp.asarray(jnp.pi / 2 - 1e-9, dtype)
    b_lo = _balance(body, surface, jnp.tan(lo0))
    b_hi = _balance(body, surface, jnp.tan(hi0))
    exists = (b_lo < 0) & (b_hi > 0)
    lo, hi = bisect(lambda x: _balance(body, surface, jnp.tan(x)) < 0, lo0, hi0, 80)

    def residual(x, p):
        b, s = p
        return _balance(b, s, jnp.tan(x))

    x = implicit_root(residual, 0.5 * (lo + hi), (body, surface))
    ratio = 1.0 / (jnp.tan(x) * body.extent)
    return jnp.where(exists, ratio, jnp.nan), exists


def displacement_ratio(body, surface, omega_over_v, **slide_kwargs):
    """``x_f / theta_f`` [m/rad] of a slide started with ``omega0 / v0 = omega_over_v``.

    By trajectory scaling the ratio depends on ``omega0 / v0`` only (section 2.1.6),
    and it decreases monotonically in it.  Vectorise with ``jax.vmap``.
    """
    check_axisymmetric(body)
    w = jnp.asarray(omega_over_v)
    twist = jnp.stack([jnp.ones_like(w), jnp.zeros_like(w), w])
    d = slide(body, surface, twist, **slide_kwargs).displacement
    return d[0] / d[2]
