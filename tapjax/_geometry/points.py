"""Discrete supports: point masses and general pressure maps (layer 1).

Their friction loads are the exact sums over the support points.  Coulomb friction is
set-valued at a point whose velocity vanishes, so these bodies can *pivot* about a
support point; :meth:`support_points` gives the sliding layer what it needs for that.
They have no boundary outline: give the contact point and normal explicitly to strike
them.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .._core.pytree import pytree_dataclass, set_fields
from .._core.validation import concrete, per_point, points_array, scalar
from .body import Body, weighted_point_loads

__all__ = ["Points", "PressureMap", "points", "barbell", "pressure_map"]


def _extent(p):
    return jnp.sqrt(jnp.max(jnp.sum(p**2, axis=-1)))


@pytree_dataclass
class Points(Body):
    """Discrete support: point masses ``masses`` (N,) > 0 [kg] at ``points`` (N, 2).

    The origin is moved to the centre of mass.  At least two distinct points are needed
    (a single point has no rotational inertia).
    """

    points: jax.Array
    masses: jax.Array

    def __post_init__(self):
        p = points_array("points", self.points)
        m = per_point("masses", self.masses, p.shape[0], allow_zero=False)
        p = p - jnp.sum(p * m[:, None], axis=0) / jnp.sum(m)
        cp = concrete(p)
        if cp is not None and np.max(np.sum(cp**2, axis=1)) <= 0:
            raise ValueError("points must not all coincide (the body would have no inertia)")
        set_fields(self, points=p, masses=m)

    @property
    def mass(self):
        return jnp.sum(self.masses)

    @property
    def weights(self):
        return self.masses

    @property
    def inertia(self):
        return jnp.sum(self.masses * jnp.sum(self.points**2, axis=-1))

    @property
    def extent(self):
        return _extent(self.points)

    def unit_loads(self, v, omega):
        return weighted_point_loads(self.points, self.masses, v, omega)

    def support_points(self):
        return self.points, self.masses


@pytree_dataclass
class PressureMap(Body):
    """General weighted support: normal-load ``weights`` at ``points`` (body frame).

    ``points`` (N, 2) are relative to the centre of mass; ``weights`` (N,) >= 0 are the
    fraction of the weight ``M g`` carried at each point (normalised here to sum to one);
    ``mass`` [kg] and ``inertia`` [kg m^2] (about the centre of mass) describe the rigid
    body and are independent of the support.  On a flat surface under gravity alone the
    centre of pressure lies under the centre of mass; a weighted centroid farther than
    1e-6 of the support's extent from the origin raises ``ValueError``.
    """

    points: jax.Array
    weights: jax.Array
    mass: jax.Array
    inertia: jax.Array

    def __post_init__(self):
        p = points_array("points", self.points)
        w = per_point("weights", self.weights, p.shape[0], allow_zero=True)
        w = w / jnp.sum(w)
        cp, cw = concrete(p), concrete(w)
        if cp is not None and cw is not None:
            centre = cw @ cp
            ext = float(np.sqrt(np.max(np.sum(cp**2, axis=1)))) or 1.0
            if np.hypot(*centre) > 1e-6 * ext:
                raise ValueError(
                    f"the centre of pressure {centre.tolist()} must coincide with the centre of "
                    "mass (the origin of points); shift points so that sum(weights * points) = 0")
        set_fields(self, points=p, weights=w, mass=scalar("mass", self.mass, low=0.0),
                   inertia=scalar("inertia", self.inertia, low=0.0))

    @property
    def extent(self):
        return _extent(self.points)

    def unit_loads(self, v, omega):
        return weighted_point_loads(self.points, self.weights * self.mass, v, omega)

    def support_points(self):
        return self.points, self.weights * self.mass


def points(points, masses) -> Points:
    """Point supports (a tripod, a barbell): ``points`` (N, 2), ``masses`` (N,) > 0."""
    return Points(points, masses)


def barbell(length, mass_each) -> Points:
    """Two point masses ``mass_each`` [kg] at the ends of a massless rod of ``length`` [m],
    lying along the body x axis."""
    length = scalar("length", length, low=0.0)
    mass_each = scalar("mass_each", mass_each, low=0.0)
    half = 0.5 * length
    zero = jnp.zeros_like(half)
    return Points(jnp.stack([jnp.stack([-half, zero]), jnp.stack([half, zero])]), jnp.stack([mass_each, mass_each]))


def pressure_map(points, weights, mass, inertia) -> PressureMap:
    """A general support distribution (see :class:`PressureMap`)."""
    return PressureMap(points, weights, mass, inertia)
