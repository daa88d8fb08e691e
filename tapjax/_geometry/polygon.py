r"""Uniform convex polygons: geometry, exact friction loads, edges as boundary (layer 1).

Loads.  The integrand ``u_hat`` is discontinuous at the instantaneous centre of rotation
(ICR) ``c = z x v / omega``.  While the ICR is within eight circumradii of the centroid
the loads use the exact per-edge elementary closed form of the integral in polar
coordinates about the ICR (a signed fan of triangles with apex at the ICR, each reducing
to square roots and one ``asinh``, written without cancellation inside an edge: the
difference of two ``asinh`` is one ``asinh`` of a cancellation-free argument).  The sum
over edges still cancels as the ICR recedes (torque error about ``eps (|c|/R)^2``:
measured 2e-14 at eight circumradii), so beyond that the loads come from the
inverse-distance expansion of :mod:`.far_field` (the polygon's complex moments, exact by
a Gauss rule; 2e-15 at eight circumradii, rounding farther out, pure translation
included).  Both branches are computed with harmless inputs in the unused one and
selected with ``jnp.where``.  The far-field coefficients are body constants:
:meth:`Polygon.prepared` computes them once for the integrators' loops.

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

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
from jax.custom_derivatives import SymbolicZero

from .._core.pytree import pytree_dataclass, set_fields
from .._core.quadrature import gauss_legendre_01
from .._core.safe_math import asinh, cross2, perp, safe_hypot, safe_sqrt, safe_unit
from .._core.validation import concrete, points_array, scalar
from .body import Body, uniform_region_loads
from .far_field import (FAR_ORDER, FAR_RATIO, far_field_coefficients, far_field_jacobian, far_field_loads,
                        region_moments)

__all__ = ["Polygon", "polygon", "rectangle", "fan_quadrature", "normalised_vertices", "polygon_moments"]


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


def _closed_form(verts, c, with_jacobian=False):
    """``(int e dA, int |r - c| dA)`` over the polygon, ``e = (r - c)/|r - c|``.

    Signed fan of triangles (c, A_i, A_{i+1}); for the edge A -> B of length ``L`` with
    unit tangent ``u``, outward normal ``n``, ``h = (A - c).n``, ``t_A = (A - c).u``,
    ``t_B = t_A + L`` and ``rho = |. - c|`` at the vertices (computed once per vertex):

    * ``int e dA = 1/2 [n h^2 D + u h (rho_B - rho_A)]``,
    * ``int rho dA = h/6 [t_B rho_B - t_A rho_A + h^2 D]``,

    with ``D = asinh(t_B/|h|) - asinh(t_A/|h|) = asinh(X)``: ``X = L (t_A + t_B) /
    (t_B rho_A + t_A rho_B)`` when ``t_A, t_B`` have one sign, ``X = (t_B rho_A - t_A
    rho_B) / h^2`` otherwise -- both free of cancellation, so are
    ``rho_B - rho_A = L (t_A + t_B)/(rho_A + rho_B)`` and ``t_B rho_B - t_A rho_A =
    L rho_B + t_A (rho_B - rho_A)``.  ``h^2 D`` vanishes with ``h`` (value and gradient;
    below ``|h| = 1e-100`` m it is set to its limit 0).

    ``with_jacobian=True`` also returns ``d(int e dA)/dc`` (2 x 2) from the same edge
    quantities: since ``d e(r - c)/dc_j = -d e/dr_j``, the divergence theorem makes it
    ``-sum_edges (int_edge e ds) n^T`` (the singularity at ``c`` is integrable and its
    small circle contributes nothing), and along a straight edge ``int e ds = u (rho_B -
    rho_A) + n h D`` -- no new transcendental.  (``d(int rho dA)/dc = -int e dA``.)
    """
    a = verts
    d = jnp.roll(verts, -1, axis=0) - a
    length = jnp.sqrt(jnp.sum(d * d, -1))
    u = d / length[:, None]
    ux, uy = u[:, 0], u[:, 1]
    ax, ay = a[:, 0] - c[0], a[:, 1] - c[1]
    # (unscaled: an underflowing square means the ICR is within 1e-154 m of a vertex,
    # where that vertex's terms vanish to far below rounding anyway)
    ra = safe_sqrt(ax * ax + ay * ay)
    rb = jnp.roll(ra, -1)
    h = ax * uy - ay * ux
    ta = ax * ux + ay * uy
    tb = ta + length
    rsum = ra + rb
    drho = length * (ta + tb) / jnp.where(rsum > 0, rsum, 1.0)
    same = ta * tb > 0
    tiny = jnp.abs(h) <= 1e-100
    h2 = h * h
    x = jnp.where(same, length * (ta + tb) / jnp.where(same, tb * ra + ta * rb, 1.0),
                  (tb * ra - ta * rb) / jnp.where(tiny, 1.0, h2))
    ash = asinh(x)  # (one logarithm: jnp.arcsinh takes two under vmap)
    dg = jnp.where(tiny, 0.0, h2 * ash)
    hd = h * drho
    ivx = 0.5 * jnp.sum(uy * dg + ux * hd)
    ivy = 0.5 * jnp.sum(-ux * dg + uy * hd)
    irho = jnp.sum(h / 6.0 * (length * rb + ta * drho + dg))
    if not with_jacobian:
        return jnp.stack([ivx, ivy]), irho
    # int_edge e ds = u drho + n h D, outward normal n = (uy, -ux)
    hD = jnp.where(tiny, 0.0, h * ash)
    ex, ey = ux * drho + uy * hD, uy * drho - ux * hD
    jac = -jnp.stack([jnp.stack([jnp.sum(ex * uy), -jnp.sum(ex * ux)]),
                      jnp.stack([jnp.sum(ey * uy), -jnp.sum(ey * ux)])])
    return jnp.stack([ivx, ivy]), irho, jac


def polygon_moments(vertices, order=FAR_ORDER):
    """Complex area moments ``int z^j conj(z)^k dA`` (``j <= order``, ``k <= order + 1``)
    of the polygon, exact (a Gauss rule of degree ``2 order + 3`` on the fan of
    triangles from the centroid)."""
    return region_moments(*fan_quadrature(vertices, order + 2), order)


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
        return self.prepared().unit_loads(v, omega)

    def prepared(self):
        return PolygonLoads(self, far_field_coefficients(polygon_moments(self.vertices)))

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

    def contact_parameter(self, point, normal):
        """``i + t`` on the nearest edge ``i`` (``t`` in ``[0, 1)`` along it); at a vertex
        (two edges as near) the edge whose normal is closest to ``normal``."""
        point = jnp.asarray(point, dtype=jnp.result_type(float))
        normal = jnp.asarray(normal, point.dtype)
        v, w, normals = self._edges()
        d = w - v
        t = jnp.clip(jnp.sum((point[..., None, :] - v) * d, -1) / jnp.sum(d * d, -1), 0.0, 1.0)
        dist = jnp.sum((point[..., None, :] - (v + t[..., None] * d)) ** 2, -1)
        near = dist <= jnp.min(dist, -1, keepdims=True) + 1e-24 * (1.0 + jnp.sum(point**2, -1, keepdims=True))
        i = jnp.argmax(jnp.where(near, jnp.sum(normal[..., None, :] * normals, -1), -jnp.inf), axis=-1)
        ti = jnp.take_along_axis(t, i[..., None], -1)[..., 0]
        return i.astype(t.dtype) + jnp.minimum(ti, 1.0 - 1e-12)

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


@pytree_dataclass
class PolygonLoads(Body):
    """A :class:`Polygon` with its far-field coefficients computed (what
    :meth:`Polygon.prepared` returns; integrators evaluate its loads in their loops).
    Same mass properties, loads and support as the polygon."""

    polygon: Polygon
    far_coefficients: jax.Array

    @property
    def mass(self):
        return self.polygon.mass

    @property
    def inertia(self):
        return self.polygon.inertia

    @property
    def extent(self):
        return self.polygon.extent

    def prepared(self):
        return self

    def unit_loads(self, v, omega):
        poly = self.polygon
        return polygon_loads(poly.vertices, poly.mass, self.far_coefficients, v, omega)


def _plain_loads(verts, mass, coef, v, omega):
    poly = Polygon.__new__(Polygon)  # (no validation: the fields are already normalised)
    object.__setattr__(poly, "vertices", verts)
    object.__setattr__(poly, "mass", mass)
    return uniform_region_loads(v, omega, poly.extent, mass / poly.area, lambda c: _closed_form(verts, c),
                                lambda vf, wf: far_field_loads(coef, vf, wf), FAR_RATIO)


def _twist_jacobian(verts, mass, coef, v, omega):
    """``d(force (2,), torque)/d(v, omega)`` (3 x 3) of the polygon's unit loads.

    Near field: the closed form's own edge quantities (:func:`_closed_form` with its
    Jacobian) through the ICR ``c = (-v_y, v_x)/omega``.  Far field: the series with
    its partial derivatives in one Horner pass (:func:`.far_field.far_field_jacobian`).
    """
    dtype = v.dtype
    area = 0.5 * jnp.sum(cross2(verts, jnp.roll(verts, -1, axis=0)))
    extent = jnp.sqrt(jnp.max(jnp.sum(verts**2, axis=-1)))
    density = mass / area
    # (the same operations as uniform_region_loads: the compiler shares them with the value)
    speed = safe_hypot(v[0], v[1])
    near = (speed <= FAR_RATIO * extent * jnp.abs(omega)) & (omega != 0)
    vx, vy = jnp.where(near, v[0], 0.0), jnp.where(near, v[1], 0.0)
    w_n = jnp.where(near, omega, 1.0)
    c = jnp.stack([-vy / w_n, vx / w_n])
    iv, _, div = _closed_form(verts, c, with_jacobian=True)
    sgn = jnp.sign(w_n)
    d_load_dc = density * sgn * jnp.stack([-div[1], div[0], div.T @ c])  # (3, 2): fx, fy, torque wrt c
    dc = jnp.stack([jnp.stack([jnp.zeros((), dtype), -1.0 / w_n, -c[0] / w_n]),
                    jnp.stack([1.0 / w_n, jnp.zeros((), dtype), -c[1] / w_n])])  # (2, 3): dc/domega = -c/omega
    j_near = d_load_dc @ dc
    # far field (fed a harmless pure translation where it is not used)
    v_f = jnp.stack([jnp.where(near, 1.0, v[0]), jnp.where(near, 0.0, v[1])])
    j_far = density * far_field_jacobian(coef, v_f, jnp.where(near, 0.0, omega))
    moving = (speed > 0) | (omega != 0)
    return jnp.where(moving, jnp.where(near, j_near, j_far), 0.0)


@jax.custom_jvp
def polygon_loads(verts, mass, coef, v, omega):
    """:meth:`Polygon.unit_loads`: body-frame ``(int u_hat dm [kg, (2,)], int (r x
    u_hat)_z dm [kg m])`` of the uniform polygon of ``mass`` with counter-clockwise
    ``verts`` relative to its centroid (``coef``: its far-field coefficients).

    Custom forward derivative: with respect to ``(v, omega)`` it is
    :func:`_twist_jacobian`, computed from the primal values once for all tangents (a
    slide's ``jacfwd`` pushes three through every load evaluation); tangents of
    ``verts``, ``mass`` or ``coef`` go through the formulas by autodiff.  The rule is
    linear in the tangents, so reverse mode transposes it."""
    return _plain_loads(verts, mass, coef, v, omega)


@functools.partial(polygon_loads.defjvp, symbolic_zeros=True)
def _polygon_loads_jvp(primals, tangents):
    verts, mass, coef, v, omega = primals
    dverts, dmass, dcoef, dv, domega = tangents
    zero = lambda t: isinstance(t, SymbolicZero)  # noqa: E731
    force, torque = _plain_loads(verts, mass, coef, v, omega)
    out = jnp.zeros(3, force.dtype)
    if not (zero(dv) and zero(domega)):
        dx = jnp.stack([jnp.zeros((), v.dtype) if zero(dv) else dv[0], jnp.zeros((), v.dtype) if zero(dv) else dv[1],
                        jnp.zeros((), v.dtype) if zero(domega) else domega])
        out = out + _twist_jacobian(verts, mass, coef, v, omega) @ dx
    if not (zero(dverts) and zero(dmass) and zero(dcoef)):
        inst = lambda t, p: jnp.zeros_like(p) if zero(t) else t  # noqa: E731
        f_dot, t_dot = jax.jvp(lambda a, b, c: _plain_loads(a, b, c, v, omega), (verts, mass, coef),
                               (inst(dverts, verts), inst(dmass, mass), inst(dcoef, coef)))[1]
        out = out + jnp.concatenate([f_dot, t_dot[None]])
    return (force, torque), (out[:2], out[2])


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
