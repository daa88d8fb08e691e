r"""Uniform convex polygons: geometry, exact friction loads, edges as boundary (layer 1).

Loads.  The integrand ``u_hat`` is discontinuous at the instantaneous centre of rotation
(ICR) ``c = z x v / omega``.  While the ICR is within four circumradii of the centroid
the loads use the exact per-edge elementary closed form of the integral in polar
coordinates about the ICR (a signed fan of triangles with apex at the ICR, each reducing
to ``sqrt`` and ``asinh``); farther away the integrand is analytic over the polygon and
a Gauss rule (8 x 8 collapsed points per fan triangle from the centroid) is exact to
rounding, while the fan closed form would lose digits to cancellation.  Both branches
are computed with harmless inputs in the unused one and selected with ``jnp.where``.

Boundary.  Parameter ``s = i + t`` on edge ``i`` (from vertex ``i`` to ``i + 1``,
counter-clockwise as stored), ``t`` in ``[0, 1)``; inward normals.  An ``allowed``
restriction is a boolean mask over the edges.  A push along ``d`` is admissible on an
edge whose inward normal is within the cone's half-angle of ``d``; along an edge the
moment arm is linear in the contact position, so each admissible edge contributes the
interval between its end values, and since a convex polygon's edge normals are sorted by
angle the contributing edges are consecutive and their intervals meet at shared
vertices.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from .._core.pytree import pytree_dataclass, set_fields
from .._core.quadrature import gauss_legendre_01
from .._core.safe_math import cross2, perp, safe_norm, safe_unit
from .._core.validation import concrete, points_array, scalar
from .body import Body, uniform_region_loads

__all__ = ["Polygon", "polygon", "rectangle", "fan_quadrature", "normalised_vertices"]

_FAR_ICR = 4.0  # closed form while |ICR| <= 4 circumradii, quadrature beyond
_FAR_ORDER = 8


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


def _edge_h2asinh(h, t):
    """``h^2 asinh(t/|h|)``, equal to 0 (value and gradient) at ``h = 0``."""
    zero = h == 0
    hs = jnp.where(zero, 1.0, h)
    return jnp.where(zero, 0.0, hs * hs * jnp.arcsinh(t / jnp.abs(hs)))


def _closed_form(verts, c):
    """``(int e dA, int |r - c| dA)`` over the polygon, ``e = (r - c)/|r - c|``.

    Signed fan of triangles (c, A_i, A_{i+1}); for the edge A -> B with unit tangent
    ``u``, outward normal ``n`` and ``h = (A - c).n``, ``t_A = (A - c).u``:

    * ``int e dA = 1/2 [n h^2 (asinh(t_B/|h|) - asinh(t_A/|h|)) + u h (rho_B - rho_A)]``
    * ``int rho dA = h/6 [t_B rho_B - t_A rho_A + h^2 (asinh(t_B/|h|) - asinh(t_A/|h|))]``
    """
    a = verts
    b = jnp.roll(verts, -1, axis=0)
    d = b - a
    length = safe_norm(d)
    u = d / length[:, None]
    n = jnp.stack([u[:, 1], -u[:, 0]], axis=-1)
    ac = a - c[None, :]
    h = jnp.sum(ac * n, axis=-1)
    ta = jnp.sum(ac * u, axis=-1)
    tb = ta + length
    ra = safe_norm(jnp.stack([ta, h], axis=-1))
    rb = safe_norm(jnp.stack([tb, h], axis=-1))
    drho = length * (ta + tb) / (ra + rb)  # rho_B - rho_A without cancellation
    dg = _edge_h2asinh(h, tb) - _edge_h2asinh(h, ta)
    iv = 0.5 * (n * dg[:, None] + u * (h * drho)[:, None])
    irho = h / 6.0 * (tb * rb - ta * ra + dg)
    return jnp.sum(iv, axis=0), jnp.sum(irho)


def normalised_vertices(v):
    """Counter-clockwise, centroid-centred vertices (pure ``jnp``, traceable)."""
    w = jnp.roll(v, -1, axis=0)
    signed = 0.5 * jnp.sum(cross2(v, w))
    v = jnp.where(signed < 0, v[::-1], v)
    w = jnp.roll(v, -1, axis=0)
    c = cross2(v, w)
    area = 0.5 * jnp.sum(c)
    centroid = jnp.sum((v + w) * c[:, None], axis=0) / (6.0 * area)
    return v - centroid


def _check_convex(cv):
    """``ValueError`` for non-convex, self-intersecting or degenerate vertex lists."""
    scale = float(np.max(np.abs(cv - cv.mean(0)))) or 1.0
    edges = np.roll(cv, -1, axis=0) - cv
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    if np.any(lengths <= 1e-12 * scale):
        raise ValueError("vertices contain repeated consecutive points (a zero-length edge)")
    area2 = np.sum(cv[:, 0] * np.roll(cv[:, 1], -1) - np.roll(cv[:, 0], -1) * cv[:, 1])
    if abs(area2) <= 1e-12 * scale**2:
        raise ValueError("vertices describe a degenerate polygon with zero area")
    turns = edges[:, 0] * np.roll(edges[:, 1], -1) - edges[:, 1] * np.roll(edges[:, 0], -1)
    if np.any(turns * np.sign(area2) < -1e-12 * scale**2):
        raise ValueError("vertices must describe a convex polygon (found a reflex vertex)")
    # total turning of exactly one revolution rules out self-intersecting stars
    ang = np.arctan2(edges[:, 1], edges[:, 0])
    turning = np.sum(np.angle(np.exp(1j * (np.roll(ang, -1) - ang))))
    if abs(abs(turning) - 2 * math.pi) > 1e-6:
        raise ValueError("vertices must describe a simple convex polygon (edges cross)")


@pytree_dataclass
class Polygon(Body):
    """Uniform convex polygon of ``mass`` [kg] > 0.

    ``vertices`` (N >= 3, 2): any frame, either winding; stored counter-clockwise and
    relative to the centroid (the body-frame origin).  Non-convex, self-intersecting or
    degenerate polygons raise ``ValueError`` (checked when the vertices are concrete).
    """

    vertices: jax.Array
    mass: jax.Array

    has_boundary = True

    def __post_init__(self):
        v = points_array("vertices", self.vertices)
        if v.shape[0] < 3:
            raise ValueError(f"vertices must hold at least 3 points, got {v.shape[0]}")
        cv = concrete(v)
        if cv is not None:
            _check_convex(cv)
        set_fields(self, vertices=normalised_vertices(v), mass=scalar("mass", self.mass, low=0.0))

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

    # ------------------------------------------------------------------ loads

    def unit_loads(self, v, omega):
        verts = self.vertices
        return uniform_region_loads(v, omega, self.extent, self.mass / self.area, lambda c: _closed_form(verts, c),
                                    lambda: fan_quadrature(verts, _FAR_ORDER), _FAR_ICR)

    # --------------------------------------------------------------- boundary

    def _edges(self):
        v = self.vertices
        w = jnp.roll(v, -1, axis=0)
        return v, w, perp(safe_unit(w - v))

    def boundary_contact(self, s):
        s = jnp.asarray(s, dtype=jnp.result_type(float))
        v, w, normals = self._edges()
        n = v.shape[0]
        i = jnp.floor(s)
        t = s - i
        i = jnp.mod(i.astype(jnp.int32), n)
        return v[i] + t[..., None] * (w[i] - v[i]), normals[i]

    def contact_normal(self, point):
        """The normal of the nearest edge (at a vertex, the lower-numbered of the two)."""
        point = jnp.asarray(point, dtype=jnp.result_type(float))
        v, w, normals = self._edges()
        d = w - v
        t = jnp.clip(jnp.sum((point[..., None, :] - v) * d, -1) / jnp.sum(d * d, -1), 0.0, 1.0)
        nearest = v + t[..., None] * d
        dist = jnp.sum((point[..., None, :] - nearest) ** 2, -1)
        return normals[jnp.argmin(dist, axis=-1)]

    def edge_moment_arm_ranges(self, direction, half_angle, allowed=None):
        direction = jnp.asarray(direction, jnp.result_type(float))
        v, w, normals = self._edges()
        cos_lim = jnp.cos(jnp.asarray(half_angle, direction.dtype))
        in_cone = jnp.sum(direction[..., None, :] * normals, -1) >= cos_lim * (1.0 - 1e-14)
        if allowed is not None:
            in_cone = in_cone & jnp.asarray(allowed, dtype=bool)
        ra = cross2(v, direction[..., None, :])
        rb = cross2(w, direction[..., None, :])
        return jnp.minimum(ra, rb), jnp.maximum(ra, rb), in_cone

    def moment_arm_range(self, direction, half_angle, allowed=None):
        lo, hi, ok = self.edge_moment_arm_ranges(direction, half_angle, allowed)
        return (jnp.min(jnp.where(ok, lo, jnp.inf), -1), jnp.max(jnp.where(ok, hi, -jnp.inf), -1),
                jnp.any(ok, -1))

    def contact_for_moment_arm(self, arm, direction, half_angle, allowed=None):
        """Solves the linear arm along each admissible edge and returns the solution
        farthest from its edge's ends."""
        direction = jnp.asarray(direction, jnp.result_type(float))
        arm = jnp.asarray(arm, direction.dtype)
        v, w, normals = self._edges()
        n = v.shape[0]
        _, _, ok = self.edge_moment_arm_ranges(direction, half_angle, allowed)
        den = cross2(w - v, direction[..., None, :])
        t = (arm[..., None] - cross2(v, direction[..., None, :])) / jnp.where(den != 0, den, 1.0)
        good = ok & (den != 0) & (t >= -1e-12) & (t <= 1.0 + 1e-12)
        score = jnp.where(good, -jnp.abs(t - 0.5), -jnp.inf)
        i = jnp.argmax(score, -1)
        found = jnp.any(good, -1)
        ti = jnp.clip(jnp.take_along_axis(t, i[..., None], -1)[..., 0], 0.0, 1.0)
        point = v[i] + ti[..., None] * (w[i] - v[i])
        nan = jnp.nan
        f = found[..., None]
        s = jnp.mod(i.astype(direction.dtype) + ti, n)
        return jnp.where(found, s, nan), jnp.where(f, point, nan), jnp.where(f, normals[i], nan), found


def polygon(vertices, mass) -> Polygon:
    """A uniform convex polygon from ``vertices`` (N >= 3, any frame, either winding).

    The centroid becomes the body-frame origin and the vertices are stored
    counter-clockwise.  Non-convex, self-intersecting or degenerate (zero-area,
    repeated-vertex) polygons raise ``ValueError``.
    """
    return Polygon(vertices, mass)


def rectangle(width, height, mass) -> Polygon:
    """A uniform ``width`` x ``height`` rectangle (along body x and y) of ``mass``."""
    w = scalar("width", width, low=0.0)
    h = scalar("height", height, low=0.0)
    hw, hh = 0.5 * w, 0.5 * h
    verts = jnp.stack([jnp.stack([-hw, -hh]), jnp.stack([hw, -hh]), jnp.stack([hw, hh]), jnp.stack([-hw, hh])])
    return Polygon(verts, mass)
