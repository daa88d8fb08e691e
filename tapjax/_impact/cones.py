"""What a strike can produce: velocity ratios, directed ratio sets, impact cones and the
contact-point mapping (layer 2; thesis Sections 3.2-3.3).

An impulse ``P`` at boundary point ``r`` (body frame, relative to the centre of mass)
gives ``M v0 = P`` and ``I omega0 = (r x P)_z`` (Eqs. 3.1-3.2), so the *velocity ratio*
``omega0/|v0| = (M/I) (r x P_hat)_z`` (Eq. 3.3) depends on the impulse direction and the
contact only.  Appendix A: any impulse inside the striker-object friction cone
(half-angle ``atan mu_r`` about the inward normal) can be produced.  Hence for a wanted
velocity direction ``v_hat`` (angle ``eta`` in the body frame) the reachable ratios are

    K(eta) = { (M/I) (r(s) x v_hat)_z : v_hat inside the friction cone at s }   (Eq. 3.4)

and the *impact cone* in the ``(|v0|, omega0)`` plane is the set of rays with
``omega0/|v0|`` in ``K(eta)``.

* Circle of radius ``R`` (Eq. 3.7): writing the contact angle ``phi = eta + pi + psi``
  with ``|psi| <= atan mu_r``, the ratio is ``(M R / I) sin(psi)``, so
  ``K = [-(M R/I) mu_r/sqrt(1+mu_r^2), +(M R/I) mu_r/sqrt(1+mu_r^2)]`` for every
  direction, and the contact-point mapping (Eqs. 3.6, 3.8) is
  ``phi = eta + pi + asin(ratio I / (M R))``.
* Convex polygon (Eq. 3.9 for a square): an edge contributes when ``v_hat`` is inside
  its friction cone; along the edge the ratio is linear in the contact position, so the
  edge contributes the interval between its end values.  Because a convex polygon's edge
  normals are sorted by angle, the contributing edges are consecutive and neighbouring
  intervals meet at the shared vertex: ``K(eta)`` is one interval (unless excluded edges
  leave a gap, which :func:`edge_ratio_sets` exposes).

* Any smooth strictly convex outline (an ellipse): the admissible contacts form one arc
  and the ratio increases along it, so ``K`` is given by the arc's two ends (the generic
  path of :class:`tapjax._geometry.body.SmoothBoundary`; circles use it too).

The geometry -- the range of moment arms ``(r x v_hat)_z`` over the admissible contacts,
and the contact with a given arm -- is asked of the body (:meth:`moment_arm_range`,
:meth:`contact_for_moment_arm`); ``K`` is ``(M/I)`` times it.  Parts of the boundary can
be excluded: ``allowed`` is a boolean mask over a polygon's edges, or an arc
``(start, length)`` [rad] of the boundary parameter of a smooth outline (the contact
angle on a circle).  All functions are ``jit``/``vmap``-friendly (exclusion masks are
array leaves).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .._core.pytree import pytree_dataclass
from .._core.safe_math import cross2, safe_unit
from .._geometry.body import check_body

__all__ = [
    "RatioSet",
    "ContactChoice",
    "velocity_ratio",
    "directed_ratio_set",
    "edge_ratio_sets",
    "in_impact_cone",
    "contact_point_mapping",
]


@pytree_dataclass
class RatioSet:
    """``K(eta)`` as an interval ``[lower, upper]`` [rad/m] and whether it is nonempty
    (``feasible``); ``lower``/``upper`` are NaN where it is empty."""

    lower: jax.Array
    upper: jax.Array
    feasible: jax.Array


@pytree_dataclass
class ContactChoice:
    """Where to strike (Eq. 3.6): boundary parameter ``s``, body-frame ``point`` and
    inward ``normal``, and ``found`` (False: the ratio is not reachable in that direction;
    the other fields are then NaN)."""

    s: jax.Array
    point: jax.Array
    normal: jax.Array
    found: jax.Array


def _half_angle(mu_r):
    return jnp.arctan(jnp.asarray(mu_r, dtype=jnp.result_type(float)))


def velocity_ratio(body, contact, impulse):
    """``omega0 / |v0| = (M/I) (r x P_hat)_z`` [rad/m] for impulse ``impulse`` (any
    magnitude) applied at ``contact`` (body frame), Eq. 3.3."""
    check_body(body)
    contact = jnp.asarray(contact, dtype=jnp.result_type(float))
    return body.mass / body.inertia * cross2(contact, safe_unit(jnp.asarray(impulse, contact.dtype)))


def _direction(eta):
    eta = jnp.asarray(eta, dtype=jnp.result_type(float))
    return eta, jnp.stack([jnp.cos(eta), jnp.sin(eta)], -1)


def edge_ratio_sets(body, eta, mu_r, allowed=None):
    """Per-edge contributions to ``K(eta)`` for a polygon: ``(lower, upper, feasible)``,
    each of shape ``eta.shape + (N,)``."""
    check_body(body)
    eta, u = _direction(eta)
    lo, hi, ok = body.edge_moment_arm_ranges(u, _half_angle(mu_r), allowed)
    k = body.mass / body.inertia
    return k * lo, k * hi, ok


def directed_ratio_set(body, eta, mu_r, allowed=None) -> RatioSet:
    """``K(eta)``: the velocity ratios ``omega0/|v0|`` [rad/m] a strike can give with the
    translational velocity along angle ``eta`` [rad, body frame] (Eqs. 3.4, 3.7, 3.9).

    ``body``: anything with a boundary (disk, ring, annulus -- struck on the outer circle
    --, ellipse, polygon).  ``allowed``: polygon edge mask (N,) or arc ``(start, length)``
    of the boundary parameter.
    """
    check_body(body)
    body.require_boundary()
    eta, u = _direction(eta)
    lo, hi, ok = body.moment_arm_range(u, _half_angle(mu_r), allowed)
    k = body.mass / body.inertia
    nan = jnp.nan
    return RatioSet(jnp.where(ok, k * lo, nan), jnp.where(ok, k * hi, nan), ok)


def in_impact_cone(body, twist, mu_r, allowed=None):
    """Whether a single strike can give the body (at rest) the initial ``twist``
    ``(vx, vy, omega)`` (body frame): ``omega/|v| in K(atan2(vy, vx))`` (Eq. 3.5)."""
    twist = jnp.asarray(twist, dtype=jnp.result_type(float))
    v = twist[..., :2]
    speed = jnp.sqrt(jnp.sum(v * v, -1))
    ratio = twist[..., 2] / jnp.where(speed > 0, speed, 1.0)
    k = directed_ratio_set(body, jnp.arctan2(v[..., 1], v[..., 0]), mu_r, allowed)
    tol = 1e-12 * (1.0 + jnp.abs(ratio))
    return (speed > 0) & k.feasible & (ratio >= k.lower - tol) & (ratio <= k.upper + tol)


def contact_point_mapping(body, ratio, eta, mu_r, allowed=None) -> ContactChoice:
    """``B(ratio, eta)`` (Eq. 3.6): a boundary point where an impulse along ``eta`` gives
    ``omega0/|v0| = ratio`` [rad/m], with the impulse inside the friction cone.

    Circles give Eq. 3.8 (``s`` = contact angle), smooth outlines the unique contact on
    the admissible arc; polygons solve the linear ratio along each admissible edge and
    return the solution farthest from the edge's ends (``s`` = edge index + fraction).
    """
    check_body(body)
    body.require_boundary()
    eta, u = _direction(eta)
    ratio = jnp.asarray(ratio, dtype=eta.dtype)
    arm = ratio * body.inertia / body.mass
    s, point, normal, found = body.contact_for_moment_arm(arm, u, _half_angle(mu_r), allowed)
    return ContactChoice(s, point, normal, found)
