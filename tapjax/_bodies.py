"""Planar bodies and their support distributions (layer 1).

Conventions (SI units throughout):

* The body frame has its origin at the centre of mass and the body's orientation
  ``theta`` rotates body-frame vectors into the world frame counter-clockwise.
* For the shape constructors the support (pressure) distribution equals the mass
  distribution -- a uniform pressure, as in the thesis (section 1.3).  A
  :class:`PressureMap` carries a support distribution that differs from the mass
  distribution; its mass and moment of inertia are given separately.

Every body is a frozen dataclass registered as a pytree: the numbers are array leaves
(so one can differentiate with respect to a radius or a vertex), the class is static.
Constructors validate their arguments when the values are concrete (outside ``jit``);
when they are traced only shapes can be checked, and the documented preconditions
are the caller's responsibility.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from ._math import cross2, gauss_legendre_01

__all__ = [
    "Disk",
    "Ring",
    "Annulus",
    "Polygon",
    "Points",
    "PressureMap",
    "disk",
    "ring",
    "annulus",
    "rectangle",
    "polygon",
    "points",
    "barbell",
    "pressure_map",
    "is_axisymmetric",
]


def _pytree(cls):
    cls = dataclasses.dataclass(frozen=True)(cls)
    fields = [f.name for f in dataclasses.fields(cls)]
    return jax.tree_util.register_dataclass(cls, data_fields=fields, meta_fields=[])


def _concrete(x):
    """A numpy copy of ``x`` if it is concrete, ``None`` if it is being traced."""
    try:
        return np.asarray(x, dtype=float)
    except (jax.errors.TracerArrayConversionError, jax.errors.ConcretizationTypeError, TypeError):
        return None


def _positive_scalar(name, value, allow_zero=False):
    """A float scalar leaf, checked finite and > 0 (>= 0 with ``allow_zero``) when concrete."""
    arr = jnp.asarray(value)
    if arr.ndim != 0:
        raise ValueError(f"{name} must be a scalar, got an array of shape {arr.shape}")
    if not jnp.issubdtype(arr.dtype, jnp.floating):
        arr = arr.astype(jnp.result_type(float))
    c = _concrete(arr)
    if c is not None:
        if not np.isfinite(c):
            raise ValueError(f"{name} must be finite, got {float(c)}")
        if c < 0 or (c == 0 and not allow_zero):
            raise ValueError(f"{name} must be {'>= 0' if allow_zero else '> 0'}, got {float(c)}")
    return arr


def _per_point(name, value, n, allow_zero):
    """A float (n,) array matching the points, checked finite and positive when concrete."""
    arr = jnp.asarray(value)
    if not jnp.issubdtype(arr.dtype, jnp.floating):
        arr = arr.astype(jnp.result_type(float))
    if arr.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},) to match points, got {arr.shape}")
    c = _concrete(arr)
    if c is not None:
        if not np.all(np.isfinite(c)):
            raise ValueError(f"{name} must be finite")
        if np.any(c < 0) or (not allow_zero and np.any(c == 0)) or np.sum(c) <= 0:
            raise ValueError(f"{name} must all be {'>= 0 with a positive sum' if allow_zero else '> 0'}")
    return arr


def _points_array(name, value):
    arr = jnp.asarray(value)
    if not jnp.issubdtype(arr.dtype, jnp.floating):
        arr = arr.astype(jnp.result_type(float))
    if arr.ndim != 2 or arr.shape[-1] != 2:
        raise ValueError(f"{name} must have shape (N, 2), got {arr.shape}")
    c = _concrete(arr)
    if c is not None and not np.all(np.isfinite(c)):
        raise ValueError(f"{name} must be finite (found NaN or inf)")
    return arr


# --------------------------------------------------------------------------- classes


@_pytree
class Disk:
    """Uniform disk of ``radius`` [m] and ``mass`` [kg]."""

    radius: jax.Array
    mass: jax.Array

    @property
    def inertia(self):
        return 0.5 * self.mass * self.radius**2

    @property
    def abs_moment(self):
        """``int |r| dm`` about the centre of mass [kg m] (pure-spin torque / (mu g))."""
        return 2.0 / 3.0 * self.mass * self.radius

    @property
    def extent(self):
        return self.radius


@_pytree
class Ring:
    """Thin uniform ring of ``radius`` [m] and ``mass`` [kg]."""

    radius: jax.Array
    mass: jax.Array

    @property
    def inertia(self):
        return self.mass * self.radius**2

    @property
    def abs_moment(self):
        return self.mass * self.radius

    @property
    def extent(self):
        return self.radius


@_pytree
class Annulus:
    """Uniform annulus between ``inner_radius`` and ``outer_radius`` [m]."""

    inner_radius: jax.Array
    outer_radius: jax.Array
    mass: jax.Array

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


@_pytree
class Polygon:
    """Uniform convex polygon.

    ``vertices`` (N, 2) are counter-clockwise and relative to the centroid (the
    constructor :func:`polygon` arranges both).
    """

    vertices: jax.Array
    mass: jax.Array

    @property
    def area(self):
        v, w = self.vertices, jnp.roll(self.vertices, -1, axis=0)
        return 0.5 * jnp.sum(cross2(v, w))

    @property
    def inertia(self):
        v, w = self.vertices, jnp.roll(self.vertices, -1, axis=0)
        c = cross2(v, w)
        j = jnp.sum(c * (jnp.sum(v * v, -1) + jnp.sum(v * w, -1) + jnp.sum(w * w, -1))) / 12.0
        return self.mass * j / self.area

    @property
    def extent(self):
        return jnp.sqrt(jnp.max(jnp.sum(self.vertices**2, axis=-1)))


@_pytree
class Points:
    """Discrete support: point masses at ``points`` (N, 2) relative to the centre of mass."""

    points: jax.Array
    masses: jax.Array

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
        return jnp.sqrt(jnp.max(jnp.sum(self.points**2, axis=-1)))


@_pytree
class PressureMap:
    """General weighted support: normal-load ``weights`` at ``points`` (body frame).

    ``weights`` sum to one (the fraction of the weight ``M g`` carried at each point);
    ``mass`` and ``inertia`` describe the rigid body and are independent of the support.
    Friction loads are evaluated by quadrature over the points.
    """

    points: jax.Array
    weights: jax.Array
    mass: jax.Array
    inertia: jax.Array

    @property
    def extent(self):
        return jnp.sqrt(jnp.max(jnp.sum(self.points**2, axis=-1)))


AXISYMMETRIC = (Disk, Ring, Annulus)
ALL_BODIES = (Disk, Ring, Annulus, Polygon, Points, PressureMap)


def is_axisymmetric(body) -> bool:
    """True for bodies whose support and mass depend on radius only (disk, ring, annulus)."""
    return isinstance(body, AXISYMMETRIC)


def check_body(body, name="body"):
    if not isinstance(body, ALL_BODIES):
        raise TypeError(
            f"{name} must be a tapjax body (disk, ring, annulus, rectangle, polygon, points, "
            f"barbell or pressure_map), got {type(body).__name__}"
        )


def radius_of_gyration(body):
    return jnp.sqrt(body.inertia / body.mass)


# ----------------------------------------------------------------------- constructors


def disk(radius, mass) -> Disk:
    """A uniform disk. ``radius`` [m] > 0, ``mass`` [kg] > 0."""
    return Disk(_positive_scalar("radius", radius), _positive_scalar("mass", mass))


def ring(radius, mass) -> Ring:
    """A thin uniform ring. ``radius`` [m] > 0, ``mass`` [kg] > 0."""
    return Ring(_positive_scalar("radius", radius), _positive_scalar("mass", mass))


def annulus(inner_radius, outer_radius, mass) -> Annulus:
    """A uniform annulus, ``0 < inner_radius < outer_radius`` [m], ``mass`` [kg] > 0.

    For very thin annuli (``inner_radius / outer_radius`` above about 0.999) the loads
    lose accuracy by the factor ``outer / (outer - inner)``; use :func:`ring` instead.
    """
    ri = _positive_scalar("inner_radius", inner_radius)
    ro = _positive_scalar("outer_radius", outer_radius)
    cri, cro = _concrete(ri), _concrete(ro)
    if cri is not None and cro is not None and not cri < cro:
        raise ValueError(
            f"inner_radius must be < outer_radius, got inner_radius={float(cri)}, "
            f"outer_radius={float(cro)}"
        )
    return Annulus(ri, ro, _positive_scalar("mass", mass))


def _polygon_arrays(v):
    """Orientation-normalised, centroid-centred vertices (pure jnp, traceable)."""
    w = jnp.roll(v, -1, axis=0)
    signed = 0.5 * jnp.sum(cross2(v, w))
    v = jnp.where(signed < 0, v[::-1], v)
    w = jnp.roll(v, -1, axis=0)
    c = cross2(v, w)
    area = 0.5 * jnp.sum(c)
    centroid = jnp.sum((v + w) * c[:, None], axis=0) / (6.0 * area)
    return v - centroid


def polygon(vertices, mass) -> Polygon:
    """A uniform convex polygon from ``vertices`` (N >= 3, any frame, either winding).

    The centroid becomes the body-frame origin and the vertices are stored
    counter-clockwise.  Non-convex, self-intersecting or degenerate (zero-area,
    repeated-vertex) polygons raise ``ValueError``.
    """
    v = _points_array("vertices", vertices)
    if v.shape[0] < 3:
        raise ValueError(f"vertices must hold at least 3 points, got {v.shape[0]}")
    cv = _concrete(v)
    if cv is not None:
        scale = float(np.max(np.abs(cv - cv.mean(0)))) or 1.0
        edges = np.roll(cv, -1, axis=0) - cv
        lengths = np.hypot(edges[:, 0], edges[:, 1])
        if np.any(lengths <= 1e-12 * scale):
            raise ValueError("vertices contain repeated consecutive points (a zero-length edge)")
        area2 = np.sum(cv[:, 0] * np.roll(cv[:, 1], -1) - np.roll(cv[:, 0], -1) * cv[:, 1])
        if abs(area2) <= 1e-12 * scale**2:
            raise ValueError("vertices describe a degenerate polygon with zero area")
        turns = edges[:, 0] * np.roll(edges[:, 1], -1) - edges[:, 1] * np.roll(edges[:, 0], -1)
        sgn = np.sign(area2)
        if np.any(turns * sgn < -1e-12 * scale**2):
            raise ValueError("vertices must describe a convex polygon (found a reflex vertex)")
        # total turning of exactly one revolution rules out self-intersecting stars
        ang = np.arctan2(edges[:, 1], edges[:, 0])
        turning = np.sum(np.angle(np.exp(1j * (np.roll(ang, -1) - ang))))
        if abs(abs(turning) - 2 * math.pi) > 1e-6:
            raise ValueError("vertices must describe a simple convex polygon (edges cross)")
    return Polygon(_polygon_arrays(v), _positive_scalar("mass", mass))


def rectangle(width, height, mass) -> Polygon:
    """A uniform ``width`` x ``height`` rectangle (along body x and y) of ``mass``."""
    w = _positive_scalar("width", width)
    h = _positive_scalar("height", height)
    m = _positive_scalar("mass", mass)
    hw, hh = 0.5 * w, 0.5 * h
    verts = jnp.stack([jnp.stack([-hw, -hh]), jnp.stack([hw, -hh]), jnp.stack([hw, hh]), jnp.stack([-hw, hh])])
    return Polygon(verts, m)


def points(points, masses) -> Points:
    """Point supports (a tripod, a barbell): ``points`` (N, 2), ``masses`` (N,) > 0.

    The origin is moved to the centre of mass.  At least two distinct points are needed
    (a single point has no rotational inertia).
    """
    p = _points_array("points", points)
    m = _per_point("masses", masses, p.shape[0], allow_zero=False)
    com = jnp.sum(p * m[:, None], axis=0) / jnp.sum(m)
    p = p - com
    cp = _concrete(p)
    if cp is not None and np.max(np.sum(cp**2, axis=1)) <= 0:
        raise ValueError("points must not all coincide (the body would have no inertia)")
    return Points(p, m)


def barbell(length, mass_each) -> Points:
    """Two point masses ``mass_each`` [kg] at the ends of a massless rod of ``length`` [m],
    lying along the body x axis."""
    length = _positive_scalar("length", length)
    mass_each = _positive_scalar("mass_each", mass_each)
    half = 0.5 * length
    zero = jnp.zeros_like(half)
    p = jnp.stack([jnp.stack([-half, zero]), jnp.stack([half, zero])])
    return Points(p, jnp.stack([mass_each, mass_each]))


def pressure_map(points, weights, mass, inertia) -> PressureMap:
    """A general support distribution.

    ``points`` (N, 2) are body-frame support points relative to the centre of mass,
    ``weights`` (N,) >= 0 the normal load they carry (normalised here to sum to one),
    ``mass`` [kg] and ``inertia`` [kg m^2] (about the centre of mass) are given
    separately.  For a body resting on a flat surface under gravity alone, the centre
    of pressure must lie under the centre of mass; a weighted centroid farther than
    1e-6 of the support's extent from the origin raises ``ValueError``.
    """
    p = _points_array("points", points)
    w = _per_point("weights", weights, p.shape[0], allow_zero=True)
    w = w / jnp.sum(w)
    cp, cw = _concrete(p), _concrete(w)
    if cp is not None and cw is not None:
        centre = cw @ cp
        ext = float(np.sqrt(np.max(np.sum(cp**2, axis=1)))) or 1.0
        if np.hypot(*centre) > 1e-6 * ext:
            raise ValueError(
                f"the centre of pressure {centre.tolist()} must coincide with the centre of "
                "mass (the origin of points); shift points so that sum(weights * points) = 0"
            )
    return PressureMap(p, w, _positive_scalar("mass", mass), _positive_scalar("inertia", inertia))


def fan_quadrature(vertices, n):
    """Gauss points and area weights over a convex polygon (fan of triangles from the
    origin, collapsed-square Gauss-Legendre ``n x n`` per triangle).  Exact for
    polynomials of degree ``2n - 1``; used where the friction integrand is analytic."""
    x, w = gauss_legendre_01(n)
    xi, eta = np.meshgrid(x, x, indexing="ij")
    wxi, weta = np.meshgrid(w, w, indexing="ij")
    xi, eta, wq = xi.ravel(), eta.ravel(), (wxi * weta * xi).ravel()  # Duffy Jacobian xi
    a = vertices
    b = jnp.roll(vertices, -1, axis=0)
    pts = xi[None, :, None] * ((1 - eta)[None, :, None] * a[:, None, :] + eta[None, :, None] * b[:, None, :])
    jac = cross2(a, b)  # twice the triangle area
    weights = jac[:, None] * wq[None, :]
    return pts.reshape(-1, 2), weights.reshape(-1)
