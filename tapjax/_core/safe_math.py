"""Gradient-safe elementary maths and planar vector helpers (layer 0).

Everything here is safe to differentiate at the points where the naive expression has
an undefined derivative (a norm at zero, a division by zero in an unused branch):
the "double where" pattern keeps NaNs out of both the values and the gradients.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

__all__ = ["safe_norm", "safe_hypot", "safe_unit", "safe_div", "safe_sqrt", "asinh", "cross2", "perp", "rotate"]


def _scaled(x, axis):
    """``x`` divided by its largest magnitude along ``axis`` (1 where that is 0): squares
    of tiny or huge components then neither underflow to subnormals -- which XLA's CPU
    backend flushes to zero -- nor overflow."""
    m = jnp.max(jnp.abs(x), axis=axis, keepdims=True)
    # a constant for differentiation: the norm and the unit vector are homogeneous, so
    # the scale's own derivative cancels -- and differentiating it would overflow
    # (1/m^2) for tiny vectors
    ms = jax.lax.stop_gradient(jnp.where(m > 0, m, 1.0))
    return x / ms, ms


def safe_norm(x, axis=-1):
    """Euclidean norm with a zero (not NaN) gradient at ``x = 0``, accurate for any
    magnitude (scaled by the largest component before squaring)."""
    x = jnp.asarray(x)
    y, ms = _scaled(x, axis)
    sq = jnp.sum(y * y, axis=axis)
    positive = sq > 0
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, sq, 1.0)), 0.0) * jnp.squeeze(ms, axis)


def safe_hypot(*xs):
    """``sqrt(sum x_i^2)`` of scalar components (as :func:`safe_norm`: zero gradient at
    0, scaled against under- and overflow), written as per-element arithmetic with no
    reduction over a short axis -- the form XLA fuses best inside ``vmap``."""
    m = jnp.abs(xs[0])
    for x in xs[1:]:
        m = jnp.maximum(m, jnp.abs(x))
    ms = jax.lax.stop_gradient(jnp.where(m > 0, m, 1.0))  # (see _scaled)
    inv = 1.0 / ms
    sq = sum((x * inv) * (x * inv) for x in xs)
    positive = sq > 0
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, sq, 1.0)), 0.0) * ms


def safe_unit(x, axis=-1):
    """``x / |x|``, and the zero vector (with zero gradient) where ``x = 0``; accurate for
    any magnitude."""
    x = jnp.asarray(x)
    y, _ = _scaled(x, axis)
    sq = jnp.sum(y * y, axis=axis, keepdims=True)
    positive = sq > 0
    inv = jnp.where(positive, 1.0 / jnp.sqrt(jnp.where(positive, sq, 1.0)), 0.0)
    return y * inv


def safe_div(num, den, fallback=0.0):
    """``num / den`` where ``den != 0``, otherwise ``fallback`` (gradient-safe)."""
    ok = den != 0
    return jnp.where(ok, num / jnp.where(ok, den, 1.0), fallback)


def safe_sqrt(x):
    """``sqrt(max(x, 0))`` with a zero (not infinite) gradient at ``x <= 0``."""
    positive = x > 0
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, x, 1.0)), 0.0)


@jax.custom_jvp
def asinh(x):
    """``asinh(x)`` with one logarithm: ``sign(x) log1p(a + a g)``, ``a = |x|``, ``g = a /
    (1 + sqrt(1 + a^2))`` below 1 and ``1 / (1/a + sqrt(1/a^2 + 1))`` from 1 on (the same
    value, without ``a^2`` overflowing).  ``jnp.arcsinh`` evaluates a ``log`` and a
    ``log1p`` branch and selects: under ``vmap`` both run, and in the polygon loads (one
    ``asinh`` per edge) that second logarithm cost about a seventh of a heptagon slide.
    Within 2.2e-16 relative of ``jnp.arcsinh`` for ``|x|`` from 1e-300 to 1e300
    (tests/test_friction.py); finite up to ``|x|`` about 9e307.  Derivative ``1 / sqrt(1
    + x^2)`` (also at 0, where the formula's ``|x|`` has none)."""
    a = jnp.abs(x)
    small = a < 1.0
    m = jnp.where(small, a, 1.0 / jnp.where(small, 1.0, a))
    q = jnp.sqrt(1.0 + m * m)
    g = jnp.where(small, a / (1.0 + q), 1.0 / (m + q))
    return jnp.sign(x) * jnp.log1p(a + a * g)


@asinh.defjvp
def _asinh_jvp(primals, tangents):
    (x,), (dx,) = primals, tangents
    return asinh(x), dx / jnp.sqrt(1.0 + x * x)


def cross2(a, b):
    """z component of the cross product of planar vectors (last axis of size 2)."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def perp(a):
    """``z_hat x a``: the planar vector rotated by +90 degrees."""
    return jnp.stack([-a[..., 1], a[..., 0]], axis=-1)


def rotate(a, theta):
    """Rotate planar vectors ``a`` (last axis of size 2) counter-clockwise by ``theta``."""
    c, s = jnp.cos(theta), jnp.sin(theta)
    return jnp.stack([c * a[..., 0] - s * a[..., 1], s * a[..., 0] + c * a[..., 1]], axis=-1)
