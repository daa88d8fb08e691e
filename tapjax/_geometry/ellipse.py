r"""Uniform ellipse: mass properties, friction loads by quadrature, smooth boundary (layer 1).

The ellipse ``x^2/a^2 + y^2/b^2 <= 1`` (semi-axes ``a`` along body x, ``b`` along body y)
with uniform support -- the object of the MIT planar-impact dataset is one.

Loads.  About the instantaneous centre of rotation ``c = z x v / omega`` every support
point moves perpendicular to ``e = (r - c)/|r - c|``, so in polar coordinates
``(rho, phi)`` about ``c`` the inner integral is elementary:

.. math::  \int \hat u\, dA = \mathrm{sgn}(\omega)\, z \times \int e\,
           \frac{R_2^2 - R_1^2}{2}\, d\phi, \qquad
           \int (r \times \hat u)_z\, dA = \mathrm{sgn}(\omega) \Big[ c \cdot \int e\,
           \frac{R_2^2 - R_1^2}{2}\, d\phi + \int \frac{R_2^3 - R_1^3}{3}\, d\phi \Big],

``[R_1, R_2]`` the chord of the ray ``c + rho e`` in the ellipse: the roots of
``A rho^2 + 2 B rho + C = 0`` with ``A = e.De``, ``B = e.Dc``, ``C = c.Dc - 1``,
``D = diag(1/a^2, 1/b^2)``.  What is left is a 1-D integral in ``phi`` whose only
difficulties are known in advance:

* ``c`` inside (``C <= 0``): ``R_2 = (sqrt(B^2 - AC) - B)/A`` (evaluated as
  ``-C/(B + sqrt(...))`` where ``B > 0``) is smooth but has a near-kink of width
  ``sqrt(A|C|)/|Dc|`` where ``B = 0`` -- sharp when ``c`` approaches the rim.  The circle
  of directions is split there (two half-turns) and each half is integrated by a
  composite Gauss rule graded geometrically towards both ends down to that width;
* ``c`` outside (``C > 0``): only the directions between the two tangents from ``c``
  contribute; ``R_2 - R_1 = 2 sqrt(B^2 - AC)/A`` vanishes like a square root at the
  tangents, which the substitution ``phi = mid + half sin(theta)`` removes, and the
  zeros of ``B^2 - AC`` just beyond the tangents (close when ``c`` is near the rim)
  set the grading width;
* ``c`` farther than four semi-major axes from the centre (and pure translation): the
  integrand is analytic over the ellipse and a polar Gauss rule over the ellipse itself
  (12 Gauss-Legendre radii x 24 angles) is used, which also avoids the cancellation in
  the torque's two terms.

Accuracy against adaptive quadrature (``tests/reference.py``): about 1e-14 of ``M``
(force) and ``M max(a, b)`` (torque) for every ICR location, on and near the rim
included, with the default angular resolution (``panels``) for aspect ratios 1.4 to 10
(``tests/test_ellipse.py`` asserts 1e-9); with ``a = b`` it reproduces the disk's closed
form.  Forward- and reverse-mode differentiable, finite gradients everywhere.

Boundary.  Parameter ``s`` (the eccentric anomaly): the point ``(a cos s, b sin s)``,
inward normal ``-(b cos s, a sin s)/|.|``.  The impact-cone geometry is the generic
smooth-convex path of :class:`~tapjax._geometry.body.SmoothBoundary`.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from .._core.pytree import pytree_dataclass, set_fields
from .._core.quadrature import gauss_legendre_01
from .._core.safe_math import rotate, safe_div, safe_norm, safe_sqrt, safe_unit
from .._core.validation import concrete, scalar
from .body import Body, SmoothBoundary, quadrature_far_loads, uniform_region_loads

__all__ = ["Ellipse", "ellipse"]

_FAR_ICR = 4.0  # polar Gauss rule over the ellipse beyond 4 semi-major axes
_GRADED, _ORDER = 16, 8  # _graded_rule: panels graded towards each end, Gauss points per panel
_FLOOR = 1e-8  # narrowest near-kink resolved (relative); narrower ones change the loads by ~1e-16
_FAR_RADII, _FAR_ANGLES = 12, 24


def _graded_rule(width, graded, uniform, order, dtype, floor=1e-10):
    """Nodes and weights on ``[0, 1]`` for integrands with a feature of size ``width``
    (traced) at both ends -- a near-kink, or a singularity that close outside the
    interval -- and otherwise analytic in a strip around the interval.

    Each half is cut into ``uniform`` equal panels; the panel at the end is cut further
    into ``graded`` panels whose breakpoints grow geometrically from ``width`` (clipped to
    ``[floor, 1 / (2 uniform)]``), so every one of them sees the end feature at a fixed
    multiple of its own length.  Every panel carries ``order`` Gauss-Legendre points:
    ``2 (graded + uniform - 1) order`` nodes in all (a static size).  Features narrower
    than ``floor`` are not resolved (their contribution to the integrals here is of the
    order of ``floor^2``).
    """
    x, w = gauss_legendre_01(order)
    x, w = jnp.asarray(x, dtype), jnp.asarray(w, dtype)
    h0 = 0.5 / uniform
    width = jnp.clip(width, floor, h0)
    k = jnp.arange(graded, dtype=dtype) / (graded - 1)
    fine = width * (h0 / width) ** k  # width ... h0
    coarse = h0 * jnp.arange(2, uniform + 1, dtype=dtype)
    edges = jnp.concatenate([jnp.zeros(1, dtype), fine, coarse])
    lo, hi = edges[:-1], edges[1:]
    nodes = (lo[:, None] + (hi - lo)[:, None] * x[None, :]).reshape(-1)
    weights = ((hi - lo)[:, None] * w[None, :]).reshape(-1)
    return jnp.concatenate([nodes, 1.0 - nodes[::-1]]), jnp.concatenate([weights, weights[::-1]])


def _chord_moments_inside(A, B, C):
    """``(R^2/2, R^3/3)`` for a ray from inside (``C <= 0``): ``R`` the positive root."""
    S = safe_sqrt(B * B - A * C)
    R = jnp.where(B > 0, -C / jnp.where(B > 0, B + S, 1.0), (S - B) / A)
    return 0.5 * R * R, R * R * R / 3.0


def _chord_moments_outside(A, B, C):
    """``((R2^2 - R1^2)/2, (R2^3 - R1^3)/3)`` for a ray from outside, cancellation free:
    ``R2 - R1 = 2S/A``, ``R1 + R2 = -2B/A``, ``R1 R2 = C/A``."""
    S = safe_sqrt(B * B - A * C)
    chord = 2.0 * S / A
    return -chord * B / A, chord * (4.0 * B * B / (A * A) - C / A) / 3.0


def _directions(phi):
    return jnp.stack([jnp.cos(phi), jnp.sin(phi)], axis=-1)


def _quadratic(dinv, c, e):
    A = jnp.sum(e * e * dinv, -1)
    B = jnp.sum(e * c * dinv, -1)
    return A, B


def _inside(a, b, c, panels):
    """``(int e (R^2/2) dphi, int R^3/3 dphi)`` for ``c`` inside or on the ellipse."""
    dtype = c.dtype
    dinv = jnp.stack([1.0 / (a * a), 1.0 / (b * b)])
    g = c * dinv
    C = jnp.sum(c * g) - 1.0
    gn = safe_norm(g)
    gs = jnp.where(gn > 0, g, jnp.array([1.0, 0.0], dtype))
    phi0 = jnp.arctan2(gs[1], gs[0]) + 0.5 * jnp.pi  # B = 0 there and half a turn later
    e0 = _directions(phi0)
    A0 = jnp.sum(e0 * e0 * dinv)
    width = safe_div(safe_sqrt(-A0 * C), gn * jnp.pi, 0.5)
    # where the circle of directions is cut and how the rule is graded changes the
    # quadrature error, not the integral: no derivative flows through the placement
    phi0, width = jax.lax.stop_gradient(phi0), jax.lax.stop_gradient(width)
    x, w = _graded_rule(width, _GRADED, panels, _ORDER, dtype, _FLOOR)
    phi = jnp.concatenate([phi0 + jnp.pi * x, phi0 + jnp.pi * (1.0 + x)])
    wt = jnp.pi * jnp.concatenate([w, w])
    e = _directions(phi)
    A, B = _quadratic(dinv, c, e)
    m2, m3 = _chord_moments_inside(A, B, C)
    return jnp.sum((wt * m2)[:, None] * e, 0), jnp.sum(wt * m3)


def _outside(a, b, c, panels):
    """The same integrals for ``c`` outside the ellipse (between the two tangents)."""
    dtype = c.dtype
    ab = jnp.stack([a, b])
    dinv = 1.0 / (ab * ab)
    C = jnp.sum(c * c * dinv) - 1.0
    cp = c / ab  # the problem mapped to the unit circle: |cp| > 1
    rp = safe_norm(cp)
    beta = jnp.arcsin(jnp.clip(1.0 / rp, 0.0, 1.0))
    toward = -cp / rp
    ends = jnp.stack([rotate(toward, -beta), rotate(toward, beta)]) * ab  # tangent directions
    mid = -c / safe_norm(c)
    offs = jnp.arctan2(mid[0] * ends[:, 1] - mid[1] * ends[:, 0], ends @ mid)  # (-, +)
    centre, half = 0.5 * (offs[0] + offs[1]), 0.5 * (offs[1] - offs[0])
    gap = jnp.maximum(jnp.pi - 2.0 * half, 0.0)  # to the zeros of B^2 - AC beyond the tangents
    width = safe_sqrt(2.0 * gap / half) / jnp.pi
    # the integrand vanishes at the tangents, so moving them contributes nothing (Leibniz):
    # derivatives flow through the integrand only
    centre, half, width = (jax.lax.stop_gradient(q) for q in (centre, half, width))
    mid = jax.lax.stop_gradient(mid)
    x, w = _graded_rule(width, _GRADED, panels, _ORDER, dtype, _FLOOR)
    theta = jnp.pi * (x - 0.5)
    phi = jnp.arctan2(mid[1], mid[0]) + centre + half * jnp.sin(theta)
    wt = jnp.pi * w * half * jnp.cos(theta)
    e = _directions(phi)
    A, B = _quadratic(dinv, c, e)
    m2, m3 = _chord_moments_outside(A, B, C)
    return jnp.sum((wt * m2)[:, None] * e, 0), jnp.sum(wt * m3)


def _far_rule(a, b, dtype):
    """Polar Gauss points and area weights over the ellipse."""
    rho, wr = gauss_legendre_01(_FAR_RADII)
    th = (np.arange(_FAR_ANGLES) + 0.5) * (2 * np.pi / _FAR_ANGLES)
    rr, tt = np.meshgrid(rho, th, indexing="ij")
    ww = np.meshgrid(wr * rho, np.full(_FAR_ANGLES, 2 * np.pi / _FAR_ANGLES), indexing="ij")
    unit = jnp.asarray(np.stack([rr.ravel() * np.cos(tt.ravel()), rr.ravel() * np.sin(tt.ravel())], -1), dtype)
    weights = jnp.asarray((ww[0] * ww[1]).ravel(), dtype)
    return unit * jnp.stack([a, b]), weights * a * b


@pytree_dataclass(static=("panels",))
class Ellipse(SmoothBoundary, Body):
    """Uniform ellipse with semi-axes ``a`` (body x) and ``b`` (body y) [m] > 0 and
    ``mass`` [kg] > 0.  See the module docstring for the loads and the boundary.

    ``panels`` (static) is the number of equal angular panels per quarter turn of the
    loads' quadrature: the rays' lengths vary on an angular scale of about
    ``min(a, b) / max(a, b)``, so by default it is ``4 max(a, b) / min(a, b)`` (at least
    16, at most 200) for concrete semi-axes and 64 (enough up to an aspect ratio of 16)
    when they are traced.
    """

    a: jax.Array
    b: jax.Array
    mass: jax.Array
    panels: int = None

    has_boundary = True

    def __post_init__(self):
        a, b = scalar("a", self.a, low=0.0), scalar("b", self.b, low=0.0)
        panels = self.panels
        if panels is None:
            ca, cb = concrete(a), concrete(b)
            aspect = None if ca is None or cb is None else max(ca, cb) / min(ca, cb)
            panels = 64 if aspect is None else int(min(200, max(16, math.ceil(4.0 * float(aspect)))))
        if not (isinstance(panels, (int, np.integer)) and panels >= 4):
            raise ValueError(f"panels must be an integer >= 4, got {panels!r}")
        set_fields(self, a=a, b=b, mass=scalar("mass", self.mass, low=0.0), panels=int(panels))

    @property
    def area(self):
        return jnp.pi * self.a * self.b

    @property
    def inertia(self):
        return 0.25 * self.mass * (self.a**2 + self.b**2)

    @property
    def extent(self):
        return jnp.maximum(self.a, self.b)

    def unit_loads(self, v, omega):
        a, b = self.a, self.b

        def polar_integrals(c):
            inside = jnp.sum((c / jnp.stack([a, b])) ** 2) <= 1.0
            iv_in, ir_in = _inside(a, b, jnp.where(inside, c, 0.0), self.panels)
            iv_out, ir_out = _outside(a, b, jnp.where(inside, jnp.stack([2.0 * a, jnp.zeros_like(a)]), c), self.panels)
            return jnp.where(inside, iv_in, iv_out), jnp.where(inside, ir_in, ir_out)

        return uniform_region_loads(v, omega, self.extent, self.mass / self.area, polar_integrals,
                                    quadrature_far_loads(lambda: _far_rule(a, b, v.dtype)), _FAR_ICR)

    # ---------------------------------------------------------------- boundary

    def boundary_contact(self, s):
        s = jnp.asarray(s, dtype=jnp.result_type(float))
        point = jnp.stack([self.a * jnp.cos(s), self.b * jnp.sin(s)], axis=-1)
        normal = -safe_unit(jnp.stack([self.b * jnp.cos(s), self.a * jnp.sin(s)], axis=-1))
        return point, normal

    def contact_normal(self, point):
        """The inward normal at the boundary point of parameter
        ``atan2(y/b, x/a)`` (exact for points on the boundary)."""
        point = jnp.asarray(point, dtype=jnp.result_type(float))
        s = jnp.arctan2(point[..., 1] / self.b, point[..., 0] / self.a)
        return self.boundary_contact(s)[1]

    def boundary_parameter(self, angle):
        return jnp.arctan2(self.b * jnp.sin(angle), self.a * jnp.cos(angle))


def ellipse(a, b, mass, panels=None) -> Ellipse:
    """A uniform ellipse with semi-axes ``a`` (along body x) and ``b`` (along body y) [m]
    and ``mass`` [kg] (``panels``: the quadrature's angular resolution, see
    :class:`Ellipse`)."""
    return Ellipse(a, b, mass, panels)
