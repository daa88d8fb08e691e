"""Friction parameters of the support surface (layer 1)."""

from __future__ import annotations

import dataclasses

import jax

from ._bodies import _positive_scalar as _leaf

__all__ = ["Surface"]


@dataclasses.dataclass(frozen=True, init=False)
class Surface:
    """Coulomb friction between the object and its support.

    Parameters
    ----------
    mu : coefficient of friction, ``>= 0`` (with ``mu = 0`` nothing ever stops).
    g : gravitational acceleration [m/s^2], ``> 0``.
    torque_scale : factor multiplying the friction torque, ``> 0`` (the thesis's
        torque scaling factor, Ch. 6: 2.17 for its aluminium square).

    All three are differentiable array leaves, so a sweep over ``mu`` does not
    recompile and ``jax.grad`` with respect to the surface works.  Validation runs in
    the constructor only; pytree operations (``jax.grad`` returning a ``Surface`` of
    cotangents, ``vmap``) rebuild the object without re-validating it.
    """

    mu: jax.Array
    g: jax.Array
    torque_scale: jax.Array

    def __init__(self, mu, g=9.81, torque_scale=1.0):
        object.__setattr__(self, "mu", _leaf("mu", mu, allow_zero=True))
        object.__setattr__(self, "g", _leaf("g", g, allow_zero=False))
        object.__setattr__(self, "torque_scale", _leaf("torque_scale", torque_scale, allow_zero=False))


def _flatten(s):
    children = (s.mu, s.g, s.torque_scale)
    keys = (jax.tree_util.GetAttrKey("mu"), jax.tree_util.GetAttrKey("g"), jax.tree_util.GetAttrKey("torque_scale"))
    return tuple(zip(keys, children)), None


def _unflatten(_, children):
    obj = object.__new__(Surface)
    for name, value in zip(("mu", "g", "torque_scale"), children):
        object.__setattr__(obj, name, value)
    return obj


jax.tree_util.register_pytree_with_keys(Surface, _flatten, _unflatten)
