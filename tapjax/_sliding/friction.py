r"""The friction wrench on a sliding, spinning planar body (layer 2).

Under Coulomb friction the support point at ``r`` (relative to the centre of mass)
moving with velocity ``u(r) = v + omega z x r`` feels the force ``-mu g u_hat dm``,
independent of the speed.  The wrench on the body is

.. math::  F = -\mu g \int \hat u \, dm, \qquad
           \tau = -\mu g \tau_s \int (r \times \hat u)_z \, dm .

The integrals are the body's own business (:meth:`tapjax._geometry.body.Body.unit_loads`:
closed forms for disks, rings, annuli and polygons, exact sums for point supports, a
graded quadrature for ellipses); this module turns them into the world-frame wrench for
a surface.
"""

from __future__ import annotations

import jax.numpy as jnp

from .._core.validation import check_finite, check_twist, finite_leaves
from .._geometry.body import check_body
from .surface import Surface

__all__ = ["friction_wrench", "world_wrench"]


def friction_wrench(body, surface, twist, theta=0.0):
    """Friction force and torque on a body sliding with ``twist``.

    Parameters
    ----------
    body : a tapjax body (:func:`disk`, :func:`polygon`, :func:`ellipse`, :func:`points`, ...).
    surface : :class:`Surface` (``mu``, ``g``, ``torque_scale``).
    twist : ``(vx, vy, omega)``, the world-frame velocity of the centre of mass [m/s]
        and the spin [rad/s].
    theta : orientation of the body in the world frame [rad] (irrelevant for
        axisymmetric bodies).

    Returns
    -------
    ``(fx, fy, tau)``: world-frame force [N] and torque about the centre of mass [N m]
    that friction exerts on the body.  Exact to about 1e-13 relative for the closed-form
    bodies (see :mod:`tapjax._geometry`).  Zero at zero twist (where Coulomb friction is
    static and indeterminate).  Works under ``jit``, ``vmap``, ``jacfwd`` and ``grad``.
    A concrete non-finite twist or orientation raises ``ValueError`` naming it; traced
    invalid input (a non-finite twist, orientation or body, an invalid surface) gives a
    NaN wrench -- all three components.

    Example
    -------
    >>> import tapjax
    >>> w = tapjax.friction_wrench(tapjax.disk(0.05, 0.1), tapjax.Surface(0.25), [1.0, 0.0, 0.0])
    >>> [round(float(x), 6) for x in w]   # pure translation: -mu M g along v
    [-0.24525, 0.0, 0.0]
    """
    check_body(body)
    if not isinstance(surface, Surface):
        raise TypeError(f"surface must be a tapjax.Surface, got {type(surface).__name__}")
    twist = check_twist(twist)
    theta = jnp.asarray(theta, dtype=twist.dtype)
    if theta.shape != ():
        raise ValueError(f"theta must be a scalar, got shape {theta.shape}")
    check_finite(("theta",), (theta,))
    valid = jnp.all(jnp.isfinite(twist)) & jnp.isfinite(theta) & surface.valid() & finite_leaves(body)
    # invalid input is evaluated at a harmless twist and poisoned (no partly finite wrench)
    tw = jnp.where(valid, twist, jnp.array([1.0, 0.0, 0.0], twist.dtype))
    th = jnp.where(valid, theta, 0.0)
    fx, fy, tau = world_wrench(body, surface, tw[0], tw[1], tw[2], jnp.cos(th), jnp.sin(th))
    return jnp.where(valid, jnp.stack([fx, fy, tau]), jnp.nan)


def world_wrench(body, surface, vx, vy, omega, cos_t, sin_t):
    """:func:`friction_wrench` on scalar components (no checks): world-frame twist
    ``(vx, vy, omega)`` and the orientation's ``cos``/``sin``; returns ``(fx, fy, tau)``.
    The integrators' right-hand side (per-element arithmetic fuses best under ``vmap``)."""
    vbx = cos_t * vx + sin_t * vy  # world -> body: rotate by -theta
    vby = -sin_t * vx + cos_t * vy
    force_b, torque = body.unit_loads(jnp.stack([vbx, vby]), omega)
    mug = surface.mu * surface.g
    fx = -mug * (cos_t * force_b[0] - sin_t * force_b[1])
    fy = -mug * (sin_t * force_b[0] + cos_t * force_b[1])
    return fx, fy, -mug * surface.torque_scale * torque
