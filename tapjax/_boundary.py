"""Boundary geometry for striking (layer 1): contact points and inward normals.

A body's *support* (what friction acts on) and its *boundary* (where it can be struck)
coincide for the shape constructors: a disk, ring or annulus is struck on its outer
circle, a polygon on its edges.  Point supports and pressure maps carry no boundary --
give the contact point and normal explicitly to :func:`tapjax.strike` for those.

Boundary parameter ``s``:

* circles: the polar angle [rad] of the contact point in the body frame;
* polygons: ``s = i + t`` on edge ``i`` (from vertex ``i`` to ``i + 1``, counter-
  clockwise, vertices as stored by :func:`tapjax.polygon`), ``t`` in ``[0, 1)``.

Normals point *into* the body (the thesis's contact frame, Appendix A).  Everything is
``jit``/``vmap``/``jacfwd``-friendly.
"""

from __future__ import annotations

import jax.numpy as jnp

from ._bodies import Annulus, Disk, Polygon, Ring
from ._math import perp, safe_unit

__all__ = ["boundary_contact", "contact_normal", "outer_radius", "has_boundary"]

_ROUND = (Disk, Ring, Annulus)


def has_boundary(body) -> bool:
    return isinstance(body, _ROUND + (Polygon,))


def _require_boundary(body):
    if not has_boundary(body):
        raise ValueError(
            f"{type(body).__name__} has no boundary outline (only disks, rings, annuli and "
            "polygons do); pass the contact point and inward normal explicitly")


def outer_radius(body):
    if isinstance(body, Annulus):
        return body.outer_radius
    return body.radius


def boundary_contact(body, s):
    """Contact point and inward unit normal at boundary parameter ``s`` (body frame).

    Returns ``(point, normal)``, each of shape ``s.shape + (2,)``.
    """
    _require_boundary(body)
    s = jnp.asarray(s, dtype=jnp.result_type(float))
    if isinstance(body, _ROUND):
        u = jnp.stack([jnp.cos(s), jnp.sin(s)], axis=-1)
        return outer_radius(body) * u, -u
    v = body.vertices
    n = v.shape[0]
    i = jnp.floor(s)
    t = s - i
    i = jnp.mod(i.astype(jnp.int32), n)
    a, b = v[i], v[jnp.mod(i + 1, n)]
    point = a + t[..., None] * (b - a)
    return point, perp(safe_unit(b - a))


def contact_normal(body, point):
    """Inward unit normal of the boundary feature nearest to ``point`` (body frame).

    Circles: ``-point/|point|``.  Polygons: the normal of the nearest edge (at a vertex,
    the lower-numbered of the two edges meeting there).
    """
    _require_boundary(body)
    point = jnp.asarray(point, dtype=jnp.result_type(float))
    if isinstance(body, _ROUND):
        return -safe_unit(point)
    v = body.vertices
    w = jnp.roll(v, -1, axis=0)
    d = w - v
    t = jnp.clip(jnp.sum((point[..., None, :] - v) * d, -1) / jnp.sum(d * d, -1), 0.0, 1.0)
    nearest = v + t[..., None] * d
    dist = jnp.sum((point[..., None, :] - nearest) ** 2, -1)
    k = jnp.argmin(dist, axis=-1)
    return perp(safe_unit(d))[k]
