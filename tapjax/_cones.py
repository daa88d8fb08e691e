"""What a strike can produce: velocity ratios, directed ratio sets, impact cones and the
contact-point mapping (layer 4; thesis Sections 3.2-3.3).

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

Parts of the boundary can be excluded: ``allowed`` is a boolean mask over a polygon's
edges, or an arc ``(start, length)`` [rad] of contact angles on a circle.
All functions are ``jit``/``vmap``-friendly (exclusion masks are array leaves).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from ._bodies import Polygon, check_body
from ._boundary import _ROUND, _require_boundary, outer_radius
from ._math import cross2, perp, safe_unit

__all__ = [
    "RatioSet",
    "ContactChoice",
    "velocity_ratio",
    "directed_ratio_set",
    "edge_ratio_sets",
    "in_impact_cone",
    "contact_point_mapping",
]

_TWO_PI = 2.0 * jnp.pi


class RatioSet(NamedTuple):
    """``K(eta)`` as an interval ``[lower, upper]`` [rad/m] and whether it is nonempty
    (``feasible``); ``lower``/``upper`` are NaN where it is empty."""

    lower: jax.Array
    upper: jax.Array
    feasible: jax.Array


class ContactChoice(NamedTuple):
    """Where to strike (Eq. 3.6): boundary parameter ``s``, body-frame ``point`` and
    inward ``normal``, and ``found`` (False: the ratio is not reachable in that direction;
    the other fields are then NaN)."""

    s: jax.Array
    point: jax.Array
    normal: jax.Array
    found: jax.Array


def _mu(mu_r):
    return jnp.asarray(mu_r, dtype=jnp.result_type(float))


def velocity_ratio(body, contact, impulse):
    """``omega0 / |v0| = (M/I) (r x P_hat)_z`` [rad/m] for impulse ``impulse`` (any
    magnitude) applied at ``contact`` (body frame), Eq. 3.3."""
    check_body(body)
    contact = jnp.asarray(contact, dtype=jnp.result_type(float))
    return body.mass / body.inertia * cross2(contact, safe_unit(jnp.asarray(impulse, contact.dtype)))


def _direction(eta):
    eta = jnp.asarray(eta, dtype=jnp.result_type(float))
    return eta, jnp.stack([jnp.cos(eta), jnp.sin(eta)], -1)


def _circle_psi_window(eta, gamma, allowed):
    """The interval of psi in [-gamma, gamma] whose contacts lie in the allowed arc
    (hull of up to two pieces) and whether it is nonempty."""
    if allowed is None:
        return -gamma, gamma, jnp.ones_like(eta, dtype=bool), jnp.ones_like(eta, dtype=bool)
    start, length = (jnp.asarray(a, dtype=eta.dtype) for a in allowed)
    d = jnp.mod(start - (eta + jnp.pi - gamma), _TWO_PI)
    lo1, hi1 = jnp.maximum(0.0, d), jnp.minimum(2 * gamma, d + length)
    lo2, hi2 = jnp.maximum(0.0, d - _TWO_PI), jnp.minimum(2 * gamma, d + length - _TWO_PI)
    ok1, ok2 = hi1 >= lo1, hi2 >= lo2
    lo = jnp.where(ok2, lo2, lo1)
    hi = jnp.where(ok1, hi1, hi2)
    contiguous = ~(ok1 & ok2) | (hi2 >= lo1)
    return lo - gamma, hi - gamma, ok1 | ok2, contiguous


def edge_ratio_sets(body, eta, mu_r, allowed=None):
    """Per-edge contributions to ``K(eta)`` for a polygon: ``(lower, upper, feasible)``,
    each of shape ``eta.shape + (N,)``."""
    if not isinstance(body, Polygon):
        raise ValueError("edge_ratio_sets needs a polygon")
    eta, u = _direction(eta)
    mu = _mu(mu_r)
    v = body.vertices
    w = jnp.roll(v, -1, axis=0)
    nrm = perp(safe_unit(w - v))  # inward normals (CCW polygon)
    cos_lim = 1.0 / jnp.sqrt(1.0 + mu * mu)
    in_cone = jnp.sum(u[..., None, :] * nrm, -1) >= cos_lim * (1.0 - 1e-14)
    if allowed is not None:
        in_cone = in_cone & jnp.asarray(allowed, dtype=bool)
    k = body.mass / body.inertia
    ra = k * cross2(v, u[..., None, :])
    rb = k * cross2(w, u[..., None, :])
    return jnp.minimum(ra, rb), jnp.maximum(ra, rb), in_cone


def directed_ratio_set(body, eta, mu_r, allowed=None) -> RatioSet:
    """``K(eta)``: the velocity ratios ``omega0/|v0|`` [rad/m] a strike can give with the
    translational velocity along angle ``eta`` [rad, body frame] (Eqs. 3.4, 3.7, 3.9).

    ``body``: a disk, ring, annulus (struck on its outer circle) or polygon.
    ``allowed``: polygon edge mask (N,) or circle arc ``(start, length)``.
    """
    check_body(body)
    _require_boundary(body)
    eta, u = _direction(eta)
    mu = _mu(mu_r)
    nan = jnp.nan
    if isinstance(body, _ROUND):
        gamma = jnp.arctan(mu) * jnp.ones_like(eta)
        lo, hi, ok, _ = _circle_psi_window(eta, gamma, allowed)
        scale = body.mass * outer_radius(body) / body.inertia
        return RatioSet(jnp.where(ok, scale * jnp.sin(lo), nan), jnp.where(ok, scale * jnp.sin(hi), nan), ok)
    lo, hi, ok = edge_ratio_sets(body, eta, mu, allowed)
    any_ok = jnp.any(ok, -1)
    lower = jnp.min(jnp.where(ok, lo, jnp.inf), -1)
    upper = jnp.max(jnp.where(ok, hi, -jnp.inf), -1)
    return RatioSet(jnp.where(any_ok, lower, nan), jnp.where(any_ok, upper, nan), any_ok)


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

    Circles use Eq. 3.8 (``s`` = contact angle).  Polygons solve the linear ratio along
    each admissible edge and return the solution farthest from the edge's ends (``s`` =
    edge index + fraction).
    """
    check_body(body)
    _require_boundary(body)
    eta, u = _direction(eta)
    ratio = jnp.asarray(ratio, dtype=eta.dtype)
    mu = _mu(mu_r)
    nan = jnp.nan
    if isinstance(body, _ROUND):
        R = outer_radius(body)
        q = ratio * body.inertia / (body.mass * R)
        gamma = jnp.arctan(mu) * jnp.ones_like(eta)
        lo, hi, ok, _ = _circle_psi_window(eta, gamma, allowed)
        psi = jnp.arcsin(jnp.clip(q, -1.0, 1.0))
        found = ok & (jnp.abs(q) <= 1.0) & (psi >= lo - 1e-12) & (psi <= hi + 1e-12)
        phi = jnp.mod(eta + jnp.pi + psi, _TWO_PI)
        e_r = jnp.stack([jnp.cos(phi), jnp.sin(phi)], -1)
        f = found[..., None]
        return ContactChoice(jnp.where(found, phi, nan), jnp.where(f, R * e_r, nan), jnp.where(f, -e_r, nan), found)
    v = body.vertices
    n = v.shape[0]
    w = jnp.roll(v, -1, axis=0)
    _, _, ok = edge_ratio_sets(body, eta, mu, allowed)
    target = ratio * body.inertia / body.mass
    den = cross2(w - v, u[..., None, :])
    t = (target[..., None] - cross2(v, u[..., None, :])) / jnp.where(den != 0, den, 1.0)
    good = ok & (den != 0) & (t >= -1e-12) & (t <= 1.0 + 1e-12)
    score = jnp.where(good, -jnp.abs(t - 0.5), -jnp.inf)
    i = jnp.argmax(score, -1)
    found = jnp.any(good, -1)
    ti = jnp.clip(jnp.take_along_axis(t, i[..., None], -1)[..., 0], 0.0, 1.0)
    point = v[i] + ti[..., None] * (w[i] - v[i])
    normal = perp(safe_unit(w - v))[i]
    f = found[..., None]
    s = i.astype(eta.dtype) + ti
    return ContactChoice(jnp.where(found, jnp.mod(s, n), nan), jnp.where(f, point, nan), jnp.where(f, normal, nan), found)
