r"""Axisymmetric bodies -- disk, ring, annulus -- and their exact friction loads (layer 1).

Support and mass are uniform (the thesis's uniform pressure, section 1.3).  Writing the
friction integral in polar coordinates about the instantaneous centre of rotation (ICR)
reduces it to complete elliptic integrals of ``q = |v| / (R |omega|)`` (inside the rim,
``q <= 1``) or of ``1/q`` (outside).  With ``C2, S3, Q4`` of
:mod:`tapjax._core.special` the dimensionless loads of a uniform disk are

- ``q <= 1``:  ``f = 4 q C2(q^2) / pi``,  ``t = 4 S3(q^2) / (3 pi)``
- ``q >= 1``:  ``f = 4 C2(1/q^2) / pi``,  ``t = 4 Q4(1/q^2) / (3 pi q)``

(``int u_hat dm = M f v_hat``, ``int (r x u_hat)_z dm = M R t sign(omega)``), and of a
thin ring (after Landen's transformation)

- ``q <= 1``:  ``f = (2/pi) q (E - (1-m)K)/m |_{m=q^2}``,  ``t = (2/pi) E(q^2)``
- ``q >= 1``:  ``f = (2/pi) E(1/q^2)``,  ``t = (2/pi) (1/q) (E - (1-m)K)/m |_{m=1/q^2}``.

An annulus is the difference of two disks.  Every expression adds positive terms only,
so the loads are accurate to rounding for every twist; both branches are computed with
safe inputs and selected with ``jnp.where`` (finite values and gradients at zero twist,
pure spin, pure translation and with the ICR on the rim).

The outer circle is the striking boundary (parameter ``s`` = polar angle of the contact
point, body frame; inward normal ``-(cos s, sin s)``); an ``allowed`` arc is
``(start, length)`` in ``s``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .._core import special as sp
from .._core.pytree import pytree_dataclass, set_fields
from .._core.safe_math import safe_norm, safe_unit
from .._core.validation import concrete, poison, scalar
from .body import Body, SmoothBoundary

__all__ = ["Disk", "Ring", "Annulus", "RadialSupport", "disk", "ring", "annulus", "radial_support", "disk_profile",
           "ring_profile"]


def _split(num, den):
    """Gradient-safe ``q = num/den`` (used where ``num <= den``) and ``1/q``."""
    inside = num <= den
    q = jnp.where(inside & (den > 0), num / jnp.where(inside & (den > 0), den, 1.0), 0.0)
    eps = jnp.where(~inside, den / jnp.where(~inside, num, 1.0), 0.0)
    return inside, q, eps


def disk_profile(num, den):
    """Dimensionless loads ``(f, t)`` of a uniform disk for ``q = num / den``.

    ``num = |v|``, ``den = R |omega|``.  ``f`` is the force over ``mu M g``, ``t`` the
    torque over ``mu M g R`` (``tau_s = 1``).  ``f(0) = 0, f(inf) = 1``,
    ``t(0) = 2/3, t(inf) = 0``.
    """
    inside, q, eps = _split(num, den)
    m = jnp.where(inside, q * q, eps * eps)
    c2, s3, q4 = sp.disk_integrals(m)
    f = 4.0 / jnp.pi * c2 * jnp.where(inside, q, 1.0)
    t = 4.0 / (3.0 * jnp.pi) * jnp.where(inside, s3, eps * q4)
    return f, t


def ring_profile(num, den):
    """Dimensionless loads ``(f, t)`` of a thin ring, ``q = |v| / (R |omega|)``.

    ``f(0) = 0, f(inf) = 1``, ``t(0) = 1, t(inf) = 0``.
    """
    inside, q, eps = _split(num, den)
    m = jnp.where(inside, q * q, eps * eps)
    _, e, ekc, _ = sp.elliptic_set(m)
    f = 2.0 / jnp.pi * jnp.where(inside, q * ekc, e)
    t = 2.0 / jnp.pi * jnp.where(inside, e, eps * ekc)
    return f, t


class _Axisymmetric(SmoothBoundary, Body):
    """Shared behaviour: loads from the reduced profile, the outer circle as boundary."""

    is_axisymmetric = True
    has_boundary = True

    def axisymmetric_profile(self, speed, spin):
        """``(f, t_len)`` with ``int u_hat dm = M f v_hat`` and
        ``int (r x u_hat)_z dm = M t_len sign(omega)`` (``t_len`` in metres), for the
        speed ``|v|`` and the spin ``omega`` (its sign does not matter)."""
        raise NotImplementedError

    def unit_loads(self, v, omega):
        f, t = self.axisymmetric_profile(safe_norm(v), jnp.abs(omega))
        return self.mass * f * safe_unit(v), self.mass * t * jnp.sign(omega)

    @property
    def boundary_radius(self):
        """Radius of the outer circle (the striking boundary) [m]."""
        return self.extent

    def boundary_contact(self, s):
        s = jnp.asarray(s, dtype=jnp.result_type(float))
        u = jnp.stack([jnp.cos(s), jnp.sin(s)], axis=-1)
        return self.boundary_radius * u, -u

    def contact_normal(self, point):
        return -safe_unit(jnp.asarray(point, dtype=jnp.result_type(float)))

    def boundary_parameter(self, angle):
        return angle

    def contact_parameter(self, point, normal):
        """The polar angle of ``point`` (the circle's parameter)."""
        point = jnp.asarray(point, jnp.result_type(float))
        return jnp.arctan2(point[..., 1], point[..., 0])


class _OneRadius(_Axisymmetric):
    """Validation and geometry of the bodies described by ``radius`` and ``mass``."""

    def __post_init__(self):
        set_fields(self, radius=scalar("radius", self.radius, low=0.0), mass=scalar("mass", self.mass, low=0.0))

    @property
    def extent(self):
        return self.radius

    @property
    def rim_radii(self):
        return (self.radius,)


@pytree_dataclass
class Disk(_OneRadius):
    """Uniform disk of ``radius`` [m] > 0 and ``mass`` [kg] > 0."""

    radius: jax.Array
    mass: jax.Array

    tabulable = True

    @property
    def inertia(self):
        return 0.5 * self.mass * self.radius**2

    @property
    def abs_moment(self):
        """``int |r| dm`` about the centre of mass [kg m] (pure-spin torque / (mu g))."""
        return 2.0 / 3.0 * self.mass * self.radius

    def axisymmetric_profile(self, speed, spin):
        f, t = disk_profile(speed, self.radius * spin)
        return f, t * self.radius


@pytree_dataclass
class Ring(_OneRadius):
    """Thin uniform ring of ``radius`` [m] > 0 and ``mass`` [kg] > 0.  Not tabulable: its
    slides end with the instantaneous centre on the ring itself."""

    radius: jax.Array
    mass: jax.Array

    @property
    def inertia(self):
        return self.mass * self.radius**2

    @property
    def abs_moment(self):
        return self.mass * self.radius

    def axisymmetric_profile(self, speed, spin):
        f, t = ring_profile(speed, self.radius * spin)
        return f, t * self.radius


@pytree_dataclass
class Annulus(_Axisymmetric):
    """Uniform annulus, ``0 < inner_radius < outer_radius`` [m], ``mass`` [kg] > 0.

    For very thin annuli (``inner_radius / outer_radius`` above about 0.999) the loads
    lose accuracy by the factor ``outer / (outer - inner)``; use :func:`ring` instead.
    """

    inner_radius: jax.Array
    outer_radius: jax.Array
    mass: jax.Array

    tabulable = True

    def __post_init__(self):
        ri = scalar("inner_radius", self.inner_radius, low=0.0)
        ro = scalar("outer_radius", self.outer_radius, low=0.0)
        cri, cro = concrete(ri), concrete(ro)
        if cri is not None and cro is not None and not cri < cro:
            raise ValueError(f"inner_radius must be < outer_radius, got inner_radius={float(cri)}, "
                             f"outer_radius={float(cro)}")
        ri, ro = poison(ri, ri < ro), poison(ro, ri < ro)
        set_fields(self, inner_radius=ri, outer_radius=ro, mass=scalar("mass", self.mass, low=0.0))

    @property
    def inertia(self):
        return 0.5 * self.mass * (self.inner_radius**2 + self.outer_radius**2)

    @property
    def abs_moment(self):
        ri, ro = self.inner_radius, self.outer_radius
        return 2.0 / 3.0 * self.mass * (ro**3 - ri**3) / (ro**2 - ri**2)

    @property
    def extent(self):
        return self.outer_radius

    @property
    def rim_radii(self):
        """Rim radii in decreasing order."""
        return (self.outer_radius, self.inner_radius)

    def axisymmetric_profile(self, speed, spin):
        ri, ro = self.inner_radius, self.outer_radius
        fo, to = disk_profile(speed, ro * spin)
        fi, ti = disk_profile(speed, ri * spin)
        a = ro * ro - ri * ri
        return (ro * ro * fo - ri * ri * fi) / a, (ro**3 * to - ri**3 * ti) / a


@pytree_dataclass
class RadialSupport(_Axisymmetric):
    r"""A disk-shaped body whose **support** (normal load) is spread radially in a chosen
    way, independently of its mass distribution -- the support family a slide fit
    estimates (:func:`tapjax.fit_slides` with ``"rim_fraction"``).

    ``radius`` [m] > 0 and ``mass`` [kg] > 0; ``inertia`` [kg m^2] about the centre
    (default ``M R^2 / 2``, a uniform disk's).  ``weights`` (K + 1,) >= 0 (normalised to
    sum 1): the fraction of the normal load carried with uniform pressure by each of K
    equal-width annular bins ``[k R/K, (k+1) R/K]`` (bin 0 a disk), the last entry by a
    thin rim at ``R``.  ``weights = (1, 0)`` is the uniform disk of the thesis,
    ``(0, 1)`` a thin ring's support (a puck on its rim, as point-contact engines model
    it).  The loads are the weighted sums of the bins' exact ones (friction is linear in
    the pressure), so they are exact too; ``weights`` are differentiable leaves (their
    number is the static shape).  Not tabulable (slides with rim weight end with the
    instantaneous centre on the rim).
    """

    radius: jax.Array
    mass: jax.Array
    weights: jax.Array
    inertia: jax.Array = None

    def __post_init__(self):
        radius = scalar("radius", self.radius, low=0.0)
        mass = scalar("mass", self.mass, low=0.0)
        w = jnp.asarray(self.weights, dtype=jnp.result_type(float))
        if w.ndim != 1 or w.shape[0] < 2:
            raise ValueError(f"weights must be a 1-D array of K + 1 >= 2 load fractions (K bins and the rim), "
                             f"got shape {w.shape}")
        cw = concrete(w)
        if cw is not None and not (bool(jnp.all(jnp.isfinite(cw))) and bool(jnp.all(cw >= 0))
                                   and float(jnp.sum(cw)) > 0):
            raise ValueError(f"weights must be finite, >= 0 and not all zero, got {cw.tolist()}")
        w = poison(w, jnp.all(jnp.isfinite(w)) & jnp.all(w >= 0) & (jnp.sum(w) > 0))
        inertia = 0.5 * mass * radius**2 if self.inertia is None else scalar("inertia", self.inertia, low=0.0)
        set_fields(self, radius=radius, mass=mass, weights=w, inertia=inertia)

    @property
    def extent(self):
        return self.radius

    @property
    def rim_radii(self):
        k = self.weights.shape[0] - 1
        return tuple(self.radius * (k - i) / k for i in range(k))

    @property
    def load_fractions(self):
        """The normalised ``weights``."""
        return self.weights / jnp.sum(self.weights)

    @property
    def abs_moment(self):
        w, k, r = self.load_fractions, self.weights.shape[0] - 1, self.radius
        edges = [r * i / k for i in range(k + 1)]
        parts = [2.0 / 3.0 * (edges[i + 1]**3 - edges[i]**3) / (edges[i + 1]**2 - edges[i]**2) for i in range(k)]
        return self.mass * (sum(w[i] * parts[i] for i in range(k)) + w[k] * r)

    def axisymmetric_profile(self, speed, spin):
        w, k, r = self.load_fractions, self.weights.shape[0] - 1, self.radius
        # disks at the bin edges (edge 0 has no disk), then the annuli as differences
        fd, td = [jnp.zeros_like(speed)], [jnp.zeros_like(speed)]
        for i in range(1, k + 1):
            ri = r * i / k
            f, t = disk_profile(speed, ri * spin)
            fd.append(ri * ri * f)
            td.append(ri**3 * t)
        f_tot, t_tot = 0.0, 0.0
        for i in range(k):
            a = (r * (i + 1) / k) ** 2 - (r * i / k) ** 2
            f_tot = f_tot + w[i] * (fd[i + 1] - fd[i]) / a
            t_tot = t_tot + w[i] * (td[i + 1] - td[i]) / a
        fr, tr = ring_profile(speed, r * spin)
        return f_tot + w[k] * fr, t_tot + w[k] * tr * r


def disk(radius, mass) -> Disk:
    """A uniform disk. ``radius`` [m] > 0, ``mass`` [kg] > 0."""
    return Disk(radius, mass)


def ring(radius, mass) -> Ring:
    """A thin uniform ring. ``radius`` [m] > 0, ``mass`` [kg] > 0."""
    return Ring(radius, mass)


def annulus(inner_radius, outer_radius, mass) -> Annulus:
    """A uniform annulus, ``0 < inner_radius < outer_radius`` [m], ``mass`` [kg] > 0."""
    return Annulus(inner_radius, outer_radius, mass)



def radial_support(radius, mass, weights, inertia=None) -> RadialSupport:
    """A disk-shaped body with the radial support ``weights`` (K bins + rim; see
    :class:`RadialSupport`); ``inertia`` defaults to the uniform disk's."""
    return RadialSupport(radius, mass, weights, inertia)
