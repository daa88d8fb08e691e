"""Cubic Hermite interpolation (layer 0): slide trajectories between integration nodes,
and the axisymmetric table between its nodes."""

from __future__ import annotations

import jax.numpy as jnp

__all__ = ["hermite_basis", "cubic_hermite"]


def hermite_basis(x):
    """``(h00, h10, h01, h11)`` at the fraction ``x`` of an interval."""
    h00 = (1 + 2 * x) * (1 - x) ** 2
    h10 = x * (1 - x) ** 2
    h01 = x * x * (3 - 2 * x)
    h11 = x * x * (x - 1)
    return h00, h10, h01, h11


def cubic_hermite(t0, t1, y0, y1, d0, d1, t):
    """The cubic through ``(t0, y0)``, ``(t1, y1)`` with slopes ``d0``, ``d1``, at ``t``
    (clamped to the interval; a zero-length interval returns ``y0``)."""
    h = t1 - t0
    hs = jnp.where(h > 0, h, 1.0)
    x = jnp.clip((t - t0) / hs, 0.0, 1.0)
    h00, h10, h01, h11 = hermite_basis(x)
    return h00 * y0 + h10 * hs * d0 + h01 * y1 + h11 * hs * d1
