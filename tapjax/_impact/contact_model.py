"""The contact model (layer 2): striker-object friction, restitution and the collision
law, as one object that strikes and collisions take and the impact fits return."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .._core.pytree import pytree_dataclass, set_fields
from .._core.validation import concrete, poison, scalar
from .collision_law import impact_impulse, tangential_restitution_impulse

__all__ = ["ContactModel", "CONTACT_LAWS"]

#: Collision laws of a :class:`ContactModel`: Routh's impulse path with Poisson's or
#: Newton's restitution (:func:`tapjax.impact_impulse`), or the end-state tangential
#: restitution law capped by Coulomb friction (:func:`tapjax.tangential_restitution_impulse`;
#: ``e_t = 0`` is the velocity-level LCP model).
CONTACT_LAWS = ("poisson", "newton", "tangential")


@pytree_dataclass(static=("law",))
class ContactModel:
    """Striker-object contact: ``mu_r``, the restitution ``e`` (constant, or the power law
    ``e(v) = e (v / v_ref)^(-k)`` in the normal approach speed ``v = |C0|``, clipped to
    ``[0, 1]``), the collision ``law`` and, for ``law="tangential"``, the tangential
    restitution ``e_t`` in ``[-1, 1]``.

    All numbers are differentiable leaves (``law`` is static), validated on
    construction: ``mu_r >= 0``, ``e`` in ``[0, 1]``, ``v_ref > 0``, finite ``k``,
    ``e_t`` in ``[-1, 1]``.  ``ContactModel(0.2, 0.76)`` is Routh's model with Poisson's
    restitution, as in the thesis; :func:`tapjax.fit_impact_model` returns one fitted to
    measured impacts (``fit.model``), which :func:`tapjax.strike`, :func:`tapjax.collide`
    and :func:`tapjax.tap` accept.
    """

    mu_r: jax.Array
    e: jax.Array
    law: str = "poisson"
    k: jax.Array = 0.0
    v_ref: jax.Array = 1.0
    e_t: jax.Array = 0.0

    def __post_init__(self):
        if self.law not in CONTACT_LAWS:
            raise ValueError(f"law must be one of {CONTACT_LAWS}, got {self.law!r}")
        e = scalar("e", self.e, low=0.0, strict=False)
        ce = concrete(e)
        if ce is not None and float(ce) > 1:
            raise ValueError(f"e (coefficient of restitution) must lie in [0, 1], got {float(ce)}")
        e = poison(e, e <= 1)  # traced e > 1: NaN (the collision laws then flag invalid_input)
        e_t = scalar("e_t", self.e_t)
        cet = concrete(e_t)
        if cet is not None and abs(float(cet)) > 1:
            raise ValueError(f"e_t (tangential restitution) must lie in [-1, 1], got {float(cet)}")
        e_t = poison(e_t, jnp.abs(e_t) <= 1)
        set_fields(self, mu_r=scalar("mu_r", self.mu_r, low=0.0, strict=False), e=e, k=scalar("k", self.k),
                   v_ref=scalar("v_ref", self.v_ref, low=0.0, unit=" m/s"), e_t=e_t)

    @classmethod
    def power_law(cls, mu_r, e0, k, v_ref, law="poisson", e_t=0.0) -> "ContactModel":
        """Restitution ``e0 (v / v_ref)^(-k)`` (the velocity dependence of thesis Table
        6.14; elastic-plastic contact theory gives ``k = 1/4``)."""
        return cls(mu_r, e0, law, k, v_ref, e_t)

    def restitution(self, C0):
        """``e`` at the initial compression velocity ``C0`` (< 0) [m/s]."""
        v = jnp.abs(jnp.asarray(C0))
        ratio = jnp.where(v > 0, v / self.v_ref, 1.0)
        return jnp.clip(self.e * ratio ** (-self.k), 0.0, 1.0)

    def impulse(self, B1, B2, B3, C0, S0):
        """The collision's :class:`ImpactImpulse` ``(Px, Py, mode)`` (contact frame) for
        the compliance ``B1, B2, B3`` and initial velocities ``C0`` (< 0), ``S0``."""
        e = self.restitution(C0)
        if self.law == "tangential":
            return tangential_restitution_impulse(B1, B2, B3, C0, S0, self.mu_r, e, self.e_t)
        return impact_impulse(B1, B2, B3, C0, S0, self.mu_r, e, law=self.law)
