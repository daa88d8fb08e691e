r"""The friction wrench on a sliding, spinning planar body (layer 2).

Under Coulomb friction the support point at ``r`` (relative to the centre of mass)
moving with velocity ``u(r) = v + omega z x r`` feels the force ``-mu g u_hat dm``,
independent of the speed.  The wrench on the body is

.. math::  F = -\mu g \int \hat u \, dm, \qquad
           \tau = -\mu g \tau_s \int (r \times \hat u)_z \, dm .

The integrand is discontinuous at the instantaneous centre of rotation (ICR)
``c = z x v / omega``, so plain quadrature converges slowly when the ICR lies on the
support.  Instead we use, per body:

* **disk, ring, annulus** -- closed forms.  Writing the integral in polar coordinates
  about the ICR reduces it to complete elliptic integrals of ``q = |v| / (R |omega|)``
  (inside, ``q <= 1``) or of ``1/q`` (outside).  With ``C2, S3, Q4`` of
  :mod:`tapjax._special` the dimensionless loads of a uniform disk are

  - ``q <= 1``:  ``f = 4 q C2(q^2) / pi``,  ``t = 4 S3(q^2) / (3 pi)``
  - ``q >= 1``:  ``f = 4 C2(1/q^2) / pi``,  ``t = 4 Q4(1/q^2) / (3 pi q)``

  (``F = -mu M g f v_hat``, ``tau = -mu g tau_s M R t sign(omega)``), and of a thin
  ring (after Landen's transformation)

  - ``q <= 1``:  ``f = (2/pi) q (E - (1-m)K)/m |_{m=q^2}``,  ``t = (2/pi) E(q^2)``
  - ``q >= 1``:  ``f = (2/pi) E(1/q^2)``,  ``t = (2/pi) (1/q) (E - (1-m)K)/m |_{m=1/q^2}``.

  An annulus is the difference of two disks.  Every expression adds positive terms
  only, so the loads are accurate to rounding for every twist.
* **convex polygons** -- the exact per-edge elementary closed form of the integral in
  polar coordinates about the ICR (a signed fan of triangles with apex at the ICR,
  each reducing to ``sqrt`` and ``asinh``) while the ICR is within four
  circumradii of the centroid; farther away the integrand is analytic over the
  polygon and a Gauss rule (8 x 8 collapsed points per fan triangle) is exact to
  rounding, while the fan closed form would lose digits to cancellation.
* **point supports** -- the sum over the points (exact by construction); a
  :class:`~tapjax.PressureMap` is evaluated the same way, as quadrature over its points.

All branches are computed and selected with ``jnp.where`` with safe inputs in the
unused branch, so values and gradients are finite at zero twist, pure spin, pure
translation and with the ICR on a support point, an edge, a vertex or the rim.
"""

from __future__ import annotations

import jax.numpy as jnp

from . import _special as sp
from ._bodies import Annulus, Disk, Points, Polygon, PressureMap, Ring, check_body, fan_quadrature
from ._math import check_twist, cross2, perp, rotate, safe_norm, safe_unit

__all__ = ["friction_wrench", "unit_loads", "disk_profile", "ring_profile"]

_FAR_ICR = 4.0  # polygon: closed form while |ICR| <= 4 circumradii, quadrature beyond
_FAR_ORDER = 8


# ------------------------------------------------------------- axisymmetric profiles


def _split(num, den):
    """Gradient-safe ``q = num/den`` (used where ``num <= den``) and ``1/q``."""
    inside = num <= den
    q = jnp.where(inside & (den > 0), num / jnp.where(inside & (den > 0), den, 1.0), 0.0)
    eps = jnp.where(~inside, den / jnp.where(~inside, num, 1.0), 0.0)
    return inside, q, eps


def disk_profile(num, den):
    """Dimensionless loads ``(f, t)`` of a uniform disk for ``q = num / den``.

    ``num = |v|``, ``den = R |omega|``.  ``f`` is the force over ``mu M g``, ``t`` the
    torque over ``mu M g R`` (``tau_s = 1``).  ``f(0) = 0, f(inf) = 1``,
    ``t(0) = 2/3, t(inf) = 0``.
    """
    inside, q, eps = _split(num, den)
    m = jnp.where(inside, q * q, eps * eps)
    c2, s3, q4 = sp.disk_integrals(m)
    f = 4.0 / jnp.pi * c2 * jnp.where(inside, q, 1.0)
    t = 4.0 / (3.0 * jnp.pi) * jnp.where(inside, s3, eps * q4)
    return f, t


def ring_profile(num, den):
    """Dimensionless loads ``(f, t)`` of a thin ring, ``q = |v| / (R |omega|)``.

    ``f(0) = 0, f(inf) = 1``, ``t(0) = 1, t(inf) = 0``.
    """
    inside, q, eps = _split(num, den)
    m = jnp.where(inside, q * q, eps * eps)
    _, e, ekc, _ = sp.elliptic_set(m)
    f = 2.0 / jnp.pi * jnp.where(inside, q * ekc, e)
    t = 2.0 / jnp.pi * jnp.where(inside, e, eps * ekc)
    return f, t


def axisymmetric_profile(body, speed, spin):
    """``(f, t_len)`` of an axisymmetric body: ``int u_hat dm = M f v_hat`` and
    ``int (r x u_hat)_z dm = M t_len sign(omega)`` (``t_len`` in metres)."""
    spin = jnp.abs(spin)
    if isinstance(body, Disk):
        f, t = disk_profile(speed, body.radius * spin)
        return f, t * body.radius
    if isinstance(body, Ring):
        f, t = ring_profile(speed, body.radius * spin)
        return f, t * body.radius
    if isinstance(body, Annulus):
        ri, ro = body.inner_radius, body.outer_radius
        fo, to = disk_profile(speed, ro * spin)
        fi, ti = disk_profile(speed, ri * spin)
        a = ro * ro - ri * ri
        return (ro * ro * fo - ri * ri * fi) / a, (ro**3 * to - ri**3 * ti) / a
    raise TypeError(f"not an axisymmetric body: {type(body).__name__}")


# ------------------------------------------------------------------- point supports


def _point_loads(pts, weights, v, omega):
    """``(int u_hat dw, int (r x u_hat) dw)`` for weighted points (body frame)."""
    u = v[None, :] + omega * perp(pts)
    uh = safe_unit(u)
    force = jnp.sum(weights[:, None] * uh, axis=0)
    torque = jnp.sum(weights * cross2(pts, uh))
    return force, torque


# --------------------------------------------------------------------------- polygons


def _edge_h2asinh(h, t):
    """``h^2 asinh(t/|h|)``, equal to 0 (value and gradient) at ``h = 0``."""
    zero = h == 0
    hs = jnp.where(zero, 1.0, h)
    return jnp.where(zero, 0.0, hs * hs * jnp.arcsinh(t / jnp.abs(hs)))


def _polygon_closed_form(verts, c):
    """``(int e dA, int |r - c| dA)`` over the polygon, ``e = (r - c)/|r - c|``.

    Signed fan of triangles (c, A_i, A_{i+1}); for the edge A -> B with unit tangent
    ``u``, outward normal ``n`` and ``h = (A - c).n``, ``t_A = (A - c).u``:

    * ``int e dA = 1/2 [n h^2 (asinh(t_B/|h|) - asinh(t_A/|h|)) + u h (rho_B - rho_A)]``
    * ``int rho dA = h/6 [t_B rho_B - t_A rho_A + h^2 (asinh(t_B/|h|) - asinh(t_A/|h|))]``
    """
    a = verts
    b = jnp.roll(verts, -1, axis=0)
    d = b - a
    length = safe_norm(d)
    u = d / length[:, None]
    n = jnp.stack([u[:, 1], -u[:, 0]], axis=-1)
    ac = a - c[None, :]
    h = jnp.sum(ac * n, axis=-1)
    ta = jnp.sum(ac * u, axis=-1)
    tb = ta + length
    ra = safe_norm(jnp.stack([ta, h], axis=-1))
    rb = safe_norm(jnp.stack([tb, h], axis=-1))
    drho = length * (ta + tb) / (ra + rb)  # rho_B - rho_A without cancellation
    dg = _edge_h2asinh(h, tb) - _edge_h2asinh(h, ta)
    iv = 0.5 * (n * dg[:, None] + u * (h * drho)[:, None])
    irho = h / 6.0 * (tb * rb - ta * ra + dg)
    return jnp.sum(iv, axis=0), jnp.sum(irho)


def _polygon_loads(body: Polygon, v, omega):
    verts = body.vertices
    density = body.mass / body.area
    ext = body.extent
    speed = safe_norm(v)
    near = (speed <= _FAR_ICR * ext * jnp.abs(omega)) & (omega != 0)
    # closed form, fed a harmless pure spin where it is not used
    v_n = jnp.where(near, v, 0.0)
    w_n = jnp.where(near, omega, 1.0)
    c = perp(v_n) / w_n
    iv, irho = _polygon_closed_form(verts, c)
    sgn = jnp.sign(w_n)
    f_near = density * sgn * perp(iv)
    t_near = density * sgn * (jnp.dot(c, iv) + irho)
    # Gauss rule, fed a harmless pure translation where it is not used
    v_f = jnp.where(near, jnp.array([1.0, 0.0], dtype=v.dtype), v)
    w_f = jnp.where(near, 0.0, omega)
    pts, wts = fan_quadrature(verts, _FAR_ORDER)
    f_far, t_far = _point_loads(pts, wts * density, v_f, w_f)
    return jnp.where(near, f_near, f_far), jnp.where(near, t_near, t_far)


# ------------------------------------------------------------------------- dispatch


def unit_loads(body, v, omega):
    """Body-frame ``(int u_hat dm [kg, 2-vector], int (r x u_hat)_z dm [kg m])``.

    ``v`` is the body-frame velocity of the centre of mass, ``omega`` the spin.  The
    friction force is ``-mu g`` times the first, the torque ``-mu g tau_s`` times the
    second.  Zero where the twist is zero.
    """
    if isinstance(body, (Disk, Ring, Annulus)):
        speed = safe_norm(v)
        f, t = axisymmetric_profile(body, speed, omega)
        return body.mass * f * safe_unit(v), body.mass * t * jnp.sign(omega)
    if isinstance(body, Polygon):
        return _polygon_loads(body, v, omega)
    if isinstance(body, Points):
        return _point_loads(body.points, body.masses, v, omega)
    if isinstance(body, PressureMap):
        return _point_loads(body.points, body.weights * body.mass, v, omega)
    check_body(body)
    raise TypeError(type(body).__name__)


def friction_wrench(body, surface, twist, theta=0.0):
    """Friction force and torque on a body sliding with ``twist``.

    Parameters
    ----------
    body : a tapjax body (:func:`disk`, :func:`polygon`, :func:`points`, ...).
    surface : :class:`Surface` (``mu``, ``g``, ``torque_scale``).
    twist : ``(vx, vy, omega)``, the world-frame velocity of the centre of mass [m/s]
        and the spin [rad/s].
    theta : orientation of the body [rad] (irrelevant for axisymmetric bodies).

    Returns
    -------
    ``(fx, fy, tau)``: world-frame force [N] and torque about the centre of mass [N m]
    that friction exerts on the body.  Exact to about 1e-13 relative (closed forms; see
    the module docstring).  Zero at zero twist (where Coulomb friction is static and
    indeterminate).  Works under ``jit``, ``vmap``, ``jacfwd`` and ``grad``.

    Example
    -------
    >>> import tapjax
    >>> w = tapjax.friction_wrench(tapjax.disk(0.05, 0.1), tapjax.Surface(0.25), [1.0, 0.0, 0.0])
    >>> [round(float(x), 6) for x in w]   # pure translation: -mu M g along v
    [-0.24525, 0.0, 0.0]
    """
    check_body(body)
    twist = check_twist(twist)
    theta = jnp.asarray(theta, dtype=twist.dtype)
    v_body = rotate(twist[:2], -theta)
    force_b, torque = unit_loads(body, v_body, twist[2])
    mug = surface.mu * surface.g
    force = -mug * rotate(force_b, theta)
    tau = -mug * surface.torque_scale * torque
    return jnp.concatenate([force, tau[None]])
