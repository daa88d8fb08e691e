"""Boundary geometry for striking (layer 1): contact points and inward normals.

A body's *support* (what friction acts on) and its *boundary* (where it can be struck)
coincide for the shape constructors: a disk, ring or annulus is struck on its outer
circle, an ellipse on its outline, a polygon on its edges.  Point supports and pressure
maps carry no boundary -- give the contact point and normal explicitly to
:func:`tapjax.strike` for those.  Each body class defines its boundary parameter ``s``
(circles: polar angle; ellipses: eccentric anomaly; polygons: edge index + fraction).
Normals point *into* the body (the thesis's contact frame, Appendix A).
"""

from __future__ import annotations

from .body import check_body

__all__ = ["boundary_contact", "contact_normal"]


def boundary_contact(body, s):
    """Contact point and inward unit normal at boundary parameter ``s`` (body frame).

    Returns ``(point, normal)``, each of shape ``s.shape + (2,)``.  ``jit``/``vmap``/
    ``jacfwd``-friendly.
    """
    check_body(body)
    body.require_boundary()
    return body.boundary_contact(s)


def contact_normal(body, point):
    """Inward unit normal of the boundary at (or nearest to) ``point`` (body frame).

    Circles: ``-point/|point|``; polygons: the normal of the nearest edge (at a vertex,
    the lower-numbered of the two edges meeting there); ellipses: the normal at the
    boundary point of parameter ``atan2(y/b, x/a)``.
    """
    check_body(body)
    body.require_boundary()
    return body.contact_normal(point)
