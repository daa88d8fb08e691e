"""The body protocol (layer 1): what every planar body knows about itself.

Conventions (SI units throughout): the **body frame** has its origin at the centre of
mass; a body's orientation ``theta`` rotates body-frame vectors into the **world frame**
counter-clockwise.  Everything a body computes is in its own frame.

A body class is a :func:`~tapjax._core.pytree.pytree_dataclass` (its numbers are
differentiable leaves) that subclasses :class:`Body` and provides

* mass properties: ``mass`` [kg], ``inertia`` [kg m^2] about the centre of mass,
  ``extent`` [m] (the largest distance of a support point from the centre of mass);
* its **friction loads**: :meth:`Body.unit_loads` -- ``int u_hat dm`` and
  ``int (r x u_hat)_z dm`` for a body-frame twist, exact or by a quadrature accurate to
  its stated tolerance (the sliding layer multiplies by ``-mu g`` and the torque scale);
* its **support description**: :meth:`Body.support_points` (discrete supports can pivot
  about a point; continuous ones return ``None``), and for axisymmetric bodies the
  reduced profile ``axisymmetric_profile(speed, spin)`` and ``rim_radii``;
* its **boundary** (where it can be struck): :meth:`Body.boundary_contact`,
  :meth:`Body.contact_normal`, and the two geometric questions the impact-cone analysis
  asks -- :meth:`Body.moment_arm_range` and :meth:`Body.contact_for_moment_arm`.  Smooth
  convex outlines get both from :class:`SmoothBoundary` (generic: it needs only a
  parametrisation and the parameter of a given normal direction).

Nothing outside this package dispatches on a body's type: the physics layers call these
methods (and the class flags ``is_axisymmetric``, ``tabulable``, ``has_boundary``).
"""

from __future__ import annotations

from typing import ClassVar

import jax.numpy as jnp

from .._core.roots import bisect, implicit_root
from .._core.safe_math import cross2, perp, safe_hypot, safe_unit

__all__ = ["Body", "SmoothBoundary", "check_body", "is_axisymmetric", "weighted_point_loads", "uniform_region_loads",
           "quadrature_far_loads"]

_TWO_PI = 2.0 * jnp.pi


class Body:
    """Base class of every tapjax body (see the module docstring for the protocol)."""

    is_axisymmetric: ClassVar[bool] = False  # support and mass depend on radius only
    tabulable: ClassVar[bool] = False  # slides can be tabulated in one variable (Disk, Annulus)
    has_boundary: ClassVar[bool] = False  # an outline that can be struck

    @property
    def radius_of_gyration(self):
        """``sqrt(I / M)`` [m]."""
        return jnp.sqrt(self.inertia / self.mass)

    @property
    def extent(self):
        raise NotImplementedError

    def unit_loads(self, v, omega):
        """Body-frame ``(int u_hat dm [kg, (2,)], int (r x u_hat)_z dm [kg m])`` for the
        centre-of-mass velocity ``v`` (body frame) and spin ``omega``; zero where the twist
        is zero.  Finite values and gradients for every twist."""
        raise NotImplementedError

    def support_points(self):
        """``(points (N, 2), normal loads / g (N,) [kg])`` of a discrete support, about
        which the body can pivot; ``None`` for continuous supports."""
        return None

    def prepared(self):
        """A body with the same loads and mass properties whose load evaluation reuses
        constants computed here once (a polygon's far-field coefficients); integrators
        call it outside their loops.  Differentiable like the body itself.  Default: the
        body."""
        return self

    # ---------------------------------------------------------------- boundary

    def require_boundary(self):
        if not self.has_boundary:
            raise ValueError(
                f"{type(self).__name__} has no boundary outline (disks, rings, annuli, ellipses "
                "and polygons do); pass the contact point and inward normal explicitly")

    def boundary_contact(self, s):
        """Contact point and inward unit normal at boundary parameter ``s`` (body frame),
        each of shape ``s.shape + (2,)``."""
        self.require_boundary()
        raise NotImplementedError

    def contact_normal(self, point):
        """Inward unit normal of the boundary at (or nearest to) ``point`` (body frame)."""
        self.require_boundary()
        raise NotImplementedError

    def contact_parameter(self, point, normal):
        """The boundary parameter ``s`` of the contact ``point`` with inward unit ``normal``
        (body frame): ``boundary_contact(s)`` gives them back (for a point on the
        boundary)."""
        self.require_boundary()
        raise NotImplementedError

    def moment_arm_range(self, direction, half_angle, allowed=None):
        """Range ``(lower, upper, feasible)`` [m] of the moment arm ``(r x d)_z`` over the
        boundary points ``r`` whose inward normal lies within ``half_angle`` of the unit
        ``direction`` ``d`` (..., 2) -- the points where a push along ``d`` is inside a
        friction cone of that half-angle.  ``allowed`` restricts the boundary."""
        self.require_boundary()
        raise NotImplementedError

    def contact_for_moment_arm(self, arm, direction, half_angle, allowed=None):
        """A boundary point with moment arm ``arm`` among those of
        :meth:`moment_arm_range`: ``(s, point, normal, found)``."""
        self.require_boundary()
        raise NotImplementedError

    def edge_moment_arm_ranges(self, direction, half_angle, allowed=None):
        """Per-edge ``(lower, upper, in_cone)`` of :meth:`moment_arm_range` (polygons)."""
        raise ValueError(f"edge_ratio_sets needs a polygon, not a {type(self).__name__}")


def check_body(body, name="body"):
    """``TypeError`` unless ``body`` is a tapjax body."""
    if not isinstance(body, Body):
        raise TypeError(
            f"{name} must be a tapjax body (disk, ring, annulus, ellipse, rectangle, polygon, points, "
            f"barbell or pressure_map), got {type(body).__name__}")


def is_axisymmetric(body) -> bool:
    """True for bodies whose support and mass depend on radius only (disk, ring, annulus)."""
    check_body(body)
    return body.is_axisymmetric


def weighted_point_loads(pts, weights, v, omega):
    """``(sum w u_hat, sum w (r x u_hat))`` over weighted points (body frame): the exact
    loads of a discrete support, and quadrature rules where the integrand is smooth."""
    u = v[None, :] + omega * perp(pts)
    uh = safe_unit(u)
    force = jnp.sum(weights[:, None] * uh, axis=0)
    torque = jnp.sum(weights * cross2(pts, uh))
    return force, torque


def uniform_region_loads(v, omega, extent, density, polar_integrals, far_loads, far=4.0):
    """Loads of a uniform planar region (a polygon, an ellipse) from its polar integrals
    about the instantaneous centre ``c = z x v / omega`` while ``|c| <= far * extent``,
    from ``far_loads`` beyond (and for pure translation).

    ``polar_integrals(c)`` returns ``(int e (R2^2 - R1^2)/2 dphi, int (R2^3 - R1^3)/3
    dphi)`` about ``c``; then ``int u_hat dA = sgn(omega) z x (first)`` and
    ``int (r x u_hat)_z dA = sgn(omega) (c . first + second)``.  ``far_loads(v, omega)``
    returns ``(int u_hat dA, int (r x u_hat)_z dA)`` per unit density where the ICR is far
    (the integrand is analytic there: a quadrature rule, or the inverse-distance
    expansion of :mod:`.far_field`).  Both branches are evaluated with harmless inputs
    in the unused one and selected with ``jnp.where`` (finite values and gradients
    everywhere).
    """
    speed = safe_hypot(v[0], v[1])
    near = (speed <= far * extent * jnp.abs(omega)) & (omega != 0)
    # polar integrals, fed a harmless pure spin where they are not used
    vx, vy = jnp.where(near, v[0], 0.0), jnp.where(near, v[1], 0.0)
    w_n = jnp.where(near, omega, 1.0)
    cx, cy = -vy / w_n, vx / w_n
    iv, irho = polar_integrals(jnp.stack([cx, cy]))
    sgn = jnp.sign(w_n)
    fx_near, fy_near = -density * sgn * iv[1], density * sgn * iv[0]
    t_near = density * sgn * (cx * iv[0] + cy * iv[1] + irho)
    # the far field, fed a harmless pure translation where it is not used
    v_f = jnp.stack([jnp.where(near, 1.0, v[0]), jnp.where(near, 0.0, v[1])])
    w_f = jnp.where(near, 0.0, omega)
    f_far, t_far = far_loads(v_f, w_f)
    force = jnp.stack([jnp.where(near, fx_near, density * f_far[0]), jnp.where(near, fy_near, density * f_far[1])])
    return force, jnp.where(near, t_near, density * t_far)


def quadrature_far_loads(rule):
    """``far_loads`` for :func:`uniform_region_loads` from a quadrature ``rule() ->
    (points, area weights)`` over the region."""

    def loads(v, omega):
        pts, wts = rule()
        return weighted_point_loads(pts, wts, v, omega)

    return loads


def _arc_window(s_lo, width, allowed, dtype):
    """Offsets ``[lo, hi]`` in ``[0, width]`` of the part of the parameter window
    ``[s_lo, s_lo + width]`` (mod 2 pi) inside the allowed arc ``(start, length)``: the
    hull of up to two pieces, and whether it is nonempty."""
    if allowed is None:
        return jnp.zeros_like(width), width, jnp.ones(jnp.shape(width), bool)
    start, length = (jnp.asarray(a, dtype=dtype) for a in allowed)
    d = jnp.mod(start - s_lo, _TWO_PI)
    lo1, hi1 = jnp.maximum(0.0, d), jnp.minimum(width, d + length)
    lo2, hi2 = jnp.maximum(0.0, d - _TWO_PI), jnp.minimum(width, d + length - _TWO_PI)
    ok1, ok2 = hi1 >= lo1, hi2 >= lo2
    lo = jnp.where(ok2, lo2, lo1)
    hi = jnp.where(ok1, hi1, hi2)
    return lo, hi, ok1 | ok2


class SmoothBoundary:
    """Generic boundary geometry of a smooth, strictly convex outline.

    A subclass provides :meth:`boundary_contact` for a periodic parameter ``s`` (period
    2 pi, increasing counter-clockwise) and ``boundary_parameter(angle)``: the ``s`` whose
    *outward* normal points at ``angle``.  Then, for a push along ``d`` within a cone of
    half-angle ``g``:

    * the admissible contacts form one arc, from the point whose outward normal points at
      ``angle(d) + pi - g`` to the one at ``angle(d) + pi + g``;
    * along it the moment arm ``(r x d)_z`` *increases* strictly: its derivative is
      ``|r'| (t x d)_z = |r'| cos(alpha) > 0`` (``t`` the unit tangent, ``alpha`` the angle
      between ``d`` and the inward normal, ``|alpha| <= g < pi/2``);

    so the range of arms is given by the two ends, and the contact for a wanted arm by a
    monotone 1-D root find (bisection to rounding, derivatives by the implicit function
    theorem).  ``allowed`` is an arc ``(start, length)`` of the parameter ``s``.
    """

    def _arm(self, s, direction):
        return cross2(self.boundary_contact(s)[0], direction)

    def contact_parameter(self, point, normal):
        """``boundary_parameter`` of the outward normal ``-normal``."""
        normal = jnp.asarray(normal, jnp.result_type(float))
        return self.boundary_parameter(jnp.arctan2(-normal[..., 1], -normal[..., 0]))

    def _window(self, direction, half_angle, allowed):
        direction = jnp.asarray(direction)
        eta = jnp.arctan2(direction[..., 1], direction[..., 0])
        g = jnp.asarray(half_angle, direction.dtype) * jnp.ones_like(eta)
        s_lo = self.boundary_parameter(eta + jnp.pi - g)
        s_hi = self.boundary_parameter(eta + jnp.pi + g)
        width = jnp.mod(s_hi - s_lo, _TWO_PI)
        width = jnp.where((width == 0) & (g > 0), _TWO_PI, width)
        lo, hi, ok = _arc_window(s_lo, width, allowed, direction.dtype)
        return s_lo + lo, s_lo + hi, ok

    def moment_arm_range(self, direction, half_angle, allowed=None):
        self.require_boundary()
        direction = jnp.asarray(direction, jnp.result_type(float))
        s_a, s_b, ok = self._window(direction, half_angle, allowed)
        return self._arm(s_a, direction), self._arm(s_b, direction), ok

    def parameter_for_arm(self, arm, direction, s_a, s_b):
        """``s`` in ``[s_a, s_b]`` with moment arm ``arm`` (the arm increases along the
        arc; clamped to the ends).  Generic: 64 bisection halvings, derivatives by the
        implicit function theorem.  Subclasses with a closed form may override."""

        def below(s):
            return self._arm(s, direction) < arm

        lo, hi = bisect(below, s_a, s_b, 64)
        s = 0.5 * (lo + hi)

        def residual(s, p):
            body, d, a = p
            return cross2(body.boundary_contact(s)[0], d) - a

        return implicit_root(residual, s, (self, direction, arm), elementwise=True)

    def contact_for_moment_arm(self, arm, direction, half_angle, allowed=None):
        self.require_boundary()
        direction = jnp.asarray(direction, jnp.result_type(float))
        arm = jnp.asarray(arm, direction.dtype)
        s_a, s_b, ok = self._window(direction, half_angle, allowed)
        lo, hi = self._arm(s_a, direction), self._arm(s_b, direction)
        tol = 1e-12 * self.extent
        found = ok & (arm >= lo - tol) & (arm <= hi + tol)
        a = jnp.clip(arm, lo, hi)
        s = jnp.mod(self.parameter_for_arm(a, direction, s_a, s_b), _TWO_PI)
        point, normal = self.boundary_contact(s)
        nan = jnp.nan
        f = found[..., None]
        return jnp.where(found, s, nan), jnp.where(f, point, nan), jnp.where(f, normal, nan), found
