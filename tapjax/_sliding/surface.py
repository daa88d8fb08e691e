"""Friction parameters of the support surface (layer 2)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .._core.pytree import pytree_dataclass, set_fields
from .._core.validation import scalar

__all__ = ["Surface"]


@pytree_dataclass
class Surface:
    """Coulomb friction between the object and its support.

    Parameters
    ----------
    mu : coefficient of friction, ``>= 0`` (with ``mu = 0`` nothing ever stops).
    g : gravitational acceleration [m/s^2], ``> 0``.
    torque_scale : factor multiplying the friction torque, ``> 0`` (the thesis's
        torque scaling factor, Ch. 6: 2.17 for its aluminium square).

    All three are differentiable array leaves, so a sweep over ``mu`` does not
    recompile and ``jax.grad`` with respect to the surface works.  Validated when
    constructed (and by ``replace``); traced invalid values are flagged by the solvers'
    ``invalid_input`` status.
    """

    mu: jax.Array
    g: jax.Array = 9.81
    torque_scale: jax.Array = 1.0

    def __post_init__(self):
        set_fields(self, mu=scalar("mu", self.mu, low=0.0, strict=False), g=scalar("g", self.g, low=0.0),
                   torque_scale=scalar("torque_scale", self.torque_scale, low=0.0))

    def valid(self):
        """Traced validity: finite, ``mu >= 0``, ``g > 0``, ``torque_scale > 0``."""
        ok = jnp.isfinite(self.mu) & jnp.isfinite(self.g) & jnp.isfinite(self.torque_scale)
        return ok & (self.mu >= 0) & (self.g > 0) & (self.torque_scale > 0)
