"""Where a displaced striker first touches the body (layer 4, private; thesis Fig. 7.16).

The striker's tip is a ball of radius ``r`` (``r = 0``: a point) moving along the fixed
direction ``d``.  Its centre travels along ``c(lam) = c_start + lam d`` and touches the
body when it lies at ``p(s) - r n(s)`` for a boundary point ``p(s)`` with inward normal
``n(s)`` (body frame, :meth:`Body.boundary_contact`).  The two equations in the boundary
parameter ``s`` and the travel ``lam`` are solved by Newton from the nominal contact
(``s0``, ``lam = 0``); derivatives come from the implicit function theorem, so the
contact point, the normal and the travel are smooth functions of the striker's offset
and angle wherever the contact stays on a smooth piece of the boundary.

Circles give the closed form of Fig. 7.16 to rounding (tested); on a polygon the
contact is followed along the struck edge (the tip's rounded sweep of a vertex is not
modelled: a contact that would leave the edge is flagged by ``on_piece = False``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .._core.roots import implicit_root

__all__ = ["tip_contact"]

_NEWTON_STEPS = 8


def _residual(x, params):
    body, c_start, d, r = params
    p, n = body.boundary_contact(x[0])
    return p - r * n - c_start - x[1] * d


def tip_contact(body, s0, c_start, d, r):
    """``(point, normal, travel, s, on_piece)``: the first contact of a ball tip of radius
    ``r`` whose centre moves from ``c_start`` along the unit ``d`` (body frame), found
    from the nominal boundary parameter ``s0``.  ``travel`` is the distance the tip
    moves from ``c_start`` to the contact (negative: the contact comes before it)."""
    params = (body, c_start, d, r)
    x = jnp.stack([s0, jnp.zeros_like(s0)])

    def step(x, _):
        f = _residual(x, params)
        jx = jax.jacfwd(_residual)(x, params)
        det = jx[0, 0] * jx[1, 1] - jx[0, 1] * jx[1, 0]
        dx = jnp.stack([jx[1, 1] * f[0] - jx[0, 1] * f[1], -jx[1, 0] * f[0] + jx[0, 0] * f[1]]) / det
        return x - dx, None

    x, _ = jax.lax.scan(step, jax.lax.stop_gradient(x), None, length=_NEWTON_STEPS)
    x = implicit_root(_residual, x, params)
    point, normal = body.boundary_contact(x[0])
    on_piece = (jnp.floor(x[0]) == jnp.floor(s0)) | body.is_axisymmetric
    ok = jnp.all(jnp.isfinite(x)) & (jnp.sum(_residual(x, params) ** 2) <= 1e-20 * (1.0 + jnp.sum(c_start**2)))
    # a tip that would reach the body from inside (d pointing outwards) is no contact
    ok = ok & (jnp.sum(normal * d) > 0)
    return point, normal, x[1], x[0], on_piece & ok
