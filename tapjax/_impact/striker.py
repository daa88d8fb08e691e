"""Strikers (layer 2; thesis Appendix A.1.1, A.3, Section 5.2): the rigid bodies that hit."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .._core.pytree import pytree_dataclass, set_fields
from .._core.validation import scalar, vector

__all__ = ["Striker", "check_striker"]


@pytree_dataclass
class Striker:
    """A rigid striker.

    Attributes
    ----------
    mass : [kg], ``> 0``; ``inf`` for a fixed surface or a very heavy tool.
    inertia : angular inertia about its centre of mass [kg m^2], ``> 0``; ``inf`` for a
        striker that cannot rotate (a rod in linear bearings, Section 5.2.5).
    offset : ``(xs, ys)``, the striker's centre of mass relative to the contact point in
        the contact frame [m] (``ys < 0``: behind the contact).  Kept fixed in that frame,
        so the ``B`` of a contact do not depend on the angle of incidence (the second
        assumption of Appendix A.2: holds exactly for a sphere, for ``offset = (0, ys)``
        and for infinite mass or inertia).

    Use the constructors :meth:`sphere`, :meth:`rod`, :meth:`fixed`, :meth:`general`.
    A registered pytree: the numbers are differentiable leaves; validated on
    construction.
    """

    mass: jax.Array
    inertia: jax.Array
    offset: jax.Array = (0.0, 0.0)

    def __post_init__(self):
        offset = vector("offset", self.offset, 2, " = (xs, ys)")
        if offset.shape != (2,):
            raise ValueError(f"offset must have shape (2,) = (xs, ys), got {offset.shape}")
        set_fields(self, mass=scalar("mass", self.mass, low=0.0, allow_inf=True),
                   inertia=scalar("inertia", self.inertia, low=0.0, allow_inf=True), offset=offset)

    @classmethod
    def general(cls, mass, inertia=float("inf"), offset=(0.0, 0.0)) -> "Striker":
        """Any striker: ``mass`` and ``inertia`` may be ``inf``; ``offset`` as above."""
        return cls(mass, inertia, offset)

    @classmethod
    def sphere(cls, mass, radius) -> "Striker":
        """A solid ball (``I = 2/5 m r^2``) whose centre lies on the contact normal at
        ``radius`` behind the contact: the thesis's wrecking ball (29.3 g)."""
        m = scalar("mass", mass, low=0.0)
        r = scalar("radius", radius, low=0.0)
        return cls(m, 0.4 * m * r**2, jnp.stack([jnp.zeros_like(r), -r]))

    @classmethod
    def rod(cls, mass) -> "Striker":
        """A striker of infinite angular inertia moving along the normal (the second
        spring-loaded tapper, 113.8 g, Section 5.2.5; Eqs. A.44-A.46)."""
        m = scalar("mass", mass, low=0.0)
        return cls(m, jnp.asarray(jnp.inf, m.dtype), jnp.zeros(2, m.dtype))

    @classmethod
    def fixed(cls) -> "Striker":
        """Infinite mass and inertia: a body hitting the ground or a wall."""
        inf = jnp.asarray(jnp.inf, jnp.result_type(float))
        return cls(inf, inf, jnp.zeros(2, inf.dtype))


def check_striker(striker):
    if not isinstance(striker, Striker):
        raise TypeError(f"striker must be a tapjax.Striker (Striker.sphere/rod/fixed/general), got "
                        f"{type(striker).__name__}")
