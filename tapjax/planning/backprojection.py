r"""The reachable displacement cone, its backprojection and the two-tap set of an
axisymmetric body (layer 4; thesis section 4.1, Figs. 4.1-4.2).

Re-derived
----------
A disk slides along its initial velocity and, by trajectory scaling (section 2.1.6),
the displacement ratio ``theta_f / x_f`` of a slide depends on ``omega0 / v0`` only,
monotonically; the impact cone ``|omega0 / v0| <= (M R / I) mu_r / sqrt(1 + mu_r^2)``
(Eq. 3.7) therefore maps to the *reachable displacement cone* ``|theta| <= c x`` in
every direction (``c`` = :func:`tapjax.max_rotation_ratio`; narrowed where the
device's incidence limit binds: the incidence depends on the ratio only).  The twist,
hence the striker speed, grows with ``sqrt(x)`` at a fixed ratio, so the device's speed
range ``[v_min, v_max]`` is the translation range ``[(v_min / s1(r))^2, (v_max /
s1(r))^2]`` of the ratio ``r = |theta| / x``, ``s1(r)`` the striker speed of a 1 m tap
of that ratio.  :class:`ReachableCone` holds ``c`` and ``s1`` on a grid of ratios
(interpolated linearly in between: exact on the grid, about ``1e-4`` relative in the
translation limits between its points for the default grid).

* The *backprojection* of a goal -- the states that reach it in one tap -- is the
  reflection of the cone through the goal, ``{goal - d : d in cone}`` (the cone is the
  same in every direction and at every orientation): :meth:`ReachableCone.backprojects`.
* Two taps (Fig. 4.1): along the line from start to goal (distance ``D``, rotation
  ``A``), a subgoal ``(x1, theta1)`` is feasible iff ``(x1, theta1)`` and ``(D - x1, A -
  theta1)`` are both in the cone: :func:`two_tap_region` rasterises that intersection of
  the cone at the start with the backprojection of the goal.  The Minkowski sum of the
  cones of opposite directions covers the whole ``(x, theta)`` plane (without speed
  limits): every configuration is reachable in two taps.
* Small-time local controllability (Fig. 4.2): a tap ``+a`` and a tap ``-b`` along one
  line (``0 < a, b <= eps``), with ``|theta_a| <= c a`` and ``|theta_b| <= c b``, end at
  ``(a - b, theta_a + theta_b)``; the largest ``a + b`` for a final ``x = a - b`` is
  ``2 eps - |x|``, so without speed limits the set is ``{|x| < eps, |theta| <= c (2 eps
  - |x|)}`` (the hexagon of Fig. 4.2), which holds the neighbourhood ``|x| < eps,
  |theta| <= c eps`` of the start, however small ``eps``: STLC.  A device with a
  minimum translation ``x_min`` reaches nothing but the start inside ``eps < x_min``:
  the mechanics is STLC, a real device only down to its smallest tap.
  :func:`local_two_tap_set` rasterises the set for a device.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .._core.pytree import pytree_dataclass
from .._core.status import RESULTS
from .._sliding.integrator import DEFAULT_RTOL
from .sensitivity import tap_sensitivity
from .reachability import (_SPEED_SLACK, _displacement, _unit_taps, check_axisymmetric_planning,
                           max_rotation_ratio, wrap_angle)

__all__ = ["ReachableCone", "reachable_cone", "two_tap_region", "local_two_tap_set"]


@pytree_dataclass
class ReachableCone:
    """The one-tap reachable displacement cone of an axisymmetric body and a device
    (:func:`reachable_cone`; module docstring) -- the one tabulation of the unit taps
    that the Ch. 4 tools and the planners of :mod:`tapjax.planning.error_planners` share.

    c : the largest ``|theta / x|`` [rad/m] (the impact cone's edge, or the incidence
        limit's, interpolated between grid ratios; a planner narrows it by its margin,
        :meth:`narrowed`); c_cone : the impact cone's edge alone [rad/m];
    ratios : (n,) grid of ``theta / x`` in ``[0, c_cone)`` [rad/m]; unit_speed : (n,) the
        striker speed of a 1 m tap at each ratio [m/s] (speeds scale with ``sqrt(x)``);
    incidence : (n,) its angle of incidence [rad]; speed_min, speed_max : the device's
        range [m/s]; status : ``converged`` when every unit tap on the grid solved;
    jac_a, jac_b : (n, 3, 3) or None: the striker Jacobian ``d(x, y, theta) / d(i, j,
        beta)`` of a tap of length ``L`` at each ratio is ``L jac_a + jac_b`` (tap frame,
        ``x`` along the tap; SI units); jac_p : (n, 3, 3) or None: ``d(x, y, theta) /
        d(mu, torque_scale, e)`` per metre of tap (``reachable_cone(...,
        jacobians=True)``; affine / linear in ``L`` by trajectory scaling, see
        :mod:`tapjax.planning.error_planners`).
    """

    c: jax.Array
    c_cone: jax.Array
    ratios: jax.Array
    unit_speed: jax.Array
    incidence: jax.Array
    speed_min: jax.Array
    speed_max: jax.Array
    status: jax.Array
    jac_a: jax.Array | None = None
    jac_b: jax.Array | None = None
    jac_p: jax.Array | None = None

    @property
    def usable(self):
        """(n,) the grid ratios inside the cone (``<= c``) whose unit tap solved."""
        return (self.ratios <= self.c * (1.0 + 1e-12)) & jnp.isfinite(self.unit_speed)

    def narrowed(self, margin):
        """The same cone with its edge ``c`` moved in by the relative ``margin`` (a
        planner's safety margin against the interpolation of the edge)."""
        return self.replace(c=self.c * (1.0 - jnp.asarray(margin, self.c.dtype)))

    def interpolate(self, values, ratio):
        """``values`` ((n, ...) on :attr:`ratios`) interpolated linearly at ``|ratio|``
        (any shape ``s``: the result is ``s + values.shape[1:]``; clamped to the grid's
        ends).  Uses only the two grid points around ``|ratio|`` (a failed unit tap
        beyond the edge never leaks into values inside the cone)."""
        xp = self.ratios
        n = xp.shape[0]
        x = jnp.abs(ratio)
        k = jnp.clip(jnp.searchsorted(xp, x), 1, n - 1)
        w = jnp.clip((x - xp[k - 1]) / (xp[k] - xp[k - 1]), 0.0, 1.0)
        w = w.reshape(w.shape + (1,) * (values.ndim - 1))
        return values[k - 1] * (1.0 - w) + values[k] * w

    def translation_range(self, ratio):
        """``(x_min, x_max)`` [m]: the translations of one tap whose ``|theta / x|`` is
        ``ratio`` [rad/m] (NaN outside the cone).  Works on arrays."""
        r = jnp.abs(jnp.asarray(ratio, self.c.dtype))
        s1 = self.interpolate(self.unit_speed, r)
        inside = r <= self.c * (1.0 + 1e-12)
        lo = jnp.where(inside, (self.speed_min / s1) ** 2, jnp.nan)
        hi = jnp.where(inside, (self.speed_max / s1) ** 2, jnp.nan)
        return lo, hi

    def length_bounds(self):
        """``(max x_min, min x_max)`` [m]: the tap lengths that every ratio of the cone
        allows (the grid ratios inside it and its edge ``c``)."""
        lo, hi = self.translation_range(jnp.minimum(self.ratios, self.c))
        return jnp.nanmax(lo), jnp.nanmin(hi)

    def contains(self, displacement):
        """Whether one tap gives ``displacement = (dx, dy, dtheta)`` [m, m, rad] (any
        direction; ``dtheta`` as given, not wrapped; ``(..., 3)`` arrays)."""
        d = jnp.asarray(displacement, self.c.dtype)
        x = jnp.sqrt(jnp.sum(d[..., :2] ** 2, -1))
        r = jnp.abs(d[..., 2]) / jnp.where(x > 0, x, 1.0)
        lo, hi = self.translation_range(r)
        slack = 2.0 * _SPEED_SLACK
        return (x > 0) & (r <= self.c * (1.0 + 1e-12)) & (x >= lo * (1.0 - slack)) & (x <= hi * (1.0 + slack))

    def backprojects(self, start, goal):
        """Whether ``start`` lies in the backprojection of ``goal`` (world poses ``(x, y,
        theta)``): the goal is one tap away, the rotation taken the short way round."""
        start, goal = jnp.asarray(start, self.c.dtype), jnp.asarray(goal, self.c.dtype)
        d = goal - start
        return self.contains(jnp.concatenate([d[..., :2], wrap_angle(d[..., 2:])], -1))


#: The tap lengths [m] whose Jacobians give the affine law ``L jac_a + jac_b``.
_JAC_LENGTHS = (0.01, 0.03)


def reachable_cone(body, surface, device, contact_model, *, table=None, grid: int = 65,
                   rtol=DEFAULT_RTOL, jacobians: bool = False) -> ReachableCone:
    """The reachable displacement cone of the axisymmetric ``body`` on ``surface`` struck by
    ``device`` through ``contact_model`` (module docstring; thesis Figs. 4.1, 4.4-4.5).

    One vmapped :func:`tapjax.nominal_tap` of ``grid`` (static) 1 m taps with ratios in
    ``[0, c_cone)`` (on ``table`` when given: an :func:`tapjax.axisymmetric_table`); the
    cone's edge is where the incidence reaches ``device.max_incidence`` (linear
    interpolation on the grid) when that comes first, or the last ratio whose unit tap
    solved.  ``jacobians=True`` (static) adds the tap Jacobians (one vmapped
    :func:`tapjax.tap_sensitivity` at 10 mm and 30 mm per ratio, the edge ratio taken
    inside the cone).  ``jit``-able; values only.
    """
    check_axisymmetric_planning(body, surface, device, contact_model)
    if int(grid) < 3:
        raise ValueError(f"grid must be an integer >= 3, got {grid}")
    n = int(grid)
    c_cone = max_rotation_ratio(body, surface, contact_model, table=table, rtol=rtol)
    dtype = c_cone.dtype
    ratios = jnp.linspace(0.0, 1.0, n, dtype=dtype) * c_cone * (1.0 - 1e-9)
    units = _unit_taps(body, surface, device, contact_model, ratios, table, 1e-10, 40, rtol)
    ok = units.status == RESULTS.converged
    inc = jnp.abs(jnp.where(ok, units.incidence, jnp.inf))
    bad = inc > device.max_incidence
    k = jnp.where(jnp.any(bad), jnp.argmax(bad), n)
    k0, k1 = jnp.clip(k - 1, 0, n - 1), jnp.clip(k, 0, n - 1)
    lo, hi = inc[k0], inc[k1]
    w = jnp.clip((device.max_incidence - lo) / jnp.where(hi > lo, hi - lo, 1.0), 0.0, 1.0)
    w = jnp.where(jnp.isfinite(hi), w, 0.0)
    c = jnp.where(k >= n, ratios[-1], ratios[k0] + w * (ratios[k1] - ratios[k0]))
    status = jnp.where(jnp.all(ok), RESULTS.converged, RESULTS.not_converged).astype(jnp.int32)
    speed = jnp.where(ok, units.speed, jnp.nan)
    cone = ReachableCone(c, c_cone, ratios, speed, units.incidence, device.speed_min, device.speed_max, status)
    if not jacobians:
        return cone
    L1, L2 = _JAC_LENGTHS

    def sens(L, r):
        s = tap_sensitivity(body, surface, device.striker, contact_model, distance=L, rotation=r * L,
                            tip_radius=device.tip_radius, deceleration=device.deceleration, table=table,
                            physical=True, rtol=rtol)
        return s.striker[:, :3], s.physical[:, :3]

    # one vmapped jacfwd over both lengths (one compiled program); ratios beyond the
    # edge are taken at the edge
    r_in = jnp.minimum(ratios, c)
    js, ps = jax.vmap(sens)(jnp.concatenate([jnp.full(n, L1, dtype), jnp.full(n, L2, dtype)]),
                            jnp.concatenate([r_in, r_in]))
    j1, j2, p1 = js[:n], js[n:], ps[:n]
    jac_a = (j2 - j1) / (L2 - L1)
    jac_b = j1 - L1 * jac_a
    return cone.replace(jac_a=jac_a, jac_b=jac_b, jac_p=p1 / L1)


def two_tap_region(cone: ReachableCone, displacement, x1, theta1):
    """Fig. 4.1: which subgoals ``(x1, theta1)`` (signed position along the line from the
    start to the goal [m], rotation [rad]; 1-D grids) take the body to the world-frame
    ``displacement`` (start to goal; rotation wrapped) in two taps, each in ``cone``:
    a boolean ``(len(x1), len(theta1))`` raster of the cone at the start intersected with
    the backprojection of the goal."""
    d = _displacement(displacement)
    D = jnp.sqrt(jnp.sum(d[:2] ** 2))
    A = wrap_angle(d[2])
    x1 = jnp.asarray(x1, d.dtype)[:, None]
    t1 = jnp.asarray(theta1, d.dtype)[None, :]
    first = jnp.stack(jnp.broadcast_arrays(x1, jnp.zeros_like(x1), t1), -1)
    second = jnp.stack(jnp.broadcast_arrays(D - x1, jnp.zeros_like(x1), A - t1), -1)
    return cone.contains(first) & cone.contains(second)


def local_two_tap_set(cone: ReachableCone, eps, x, theta, *, eps_theta=jnp.inf, taps: int = 41):
    """Fig. 4.2 (small-time local controllability): which final configurations ``(x,
    theta)`` (1-D grids [m], [rad]; relative to the start, along one line) a tap in
    ``+x`` followed by one in ``-x`` -- or the reverse -- reaches without leaving the
    neighbourhood ``|x| <= eps`` [m], ``|theta| <= eps_theta`` [rad] (the intermediate
    configuration inside it too).

    Each tap has one of ``taps`` (static) lengths in ``(0, eps]``; a tap of length ``a``
    can turn by ``+-[r_lo a, r_hi a]``, ``[r_lo, r_hi]`` the ratios whose translation
    range (the device's speeds) holds ``a`` (an interval: both ends of the range fall
    with the ratio), so the final rotation of a pair is the union of four intervals
    (exact interval arithmetic; the intermediate rotation capped by ``eps_theta``).  A
    final ``x`` on the raster is reached when a pair's ``a - b`` lies within half a length
    step of it.  Returns a boolean ``(len(x), len(theta))`` raster; ``jit``-able."""
    dtype = cone.c.dtype
    eps = jnp.asarray(eps, dtype)
    eps_theta = jnp.asarray(eps_theta, dtype)
    x = jnp.asarray(x, dtype)[:, None]
    th = jnp.asarray(theta, dtype)[None, :]
    r = cone.ratios
    lo_r, hi_r = cone.translation_range(r)

    def rotations(length):
        """``(low, high)``: the magnitudes of the rotations one tap of ``length`` gives (NaN: none)."""
        ok = (length >= lo_r * (1.0 - 2 * _SPEED_SLACK)) & (length <= hi_r * (1.0 + 2 * _SPEED_SLACK)) & (
            r <= cone.c) & (length > 0)
        low = jnp.min(jnp.where(ok, r, jnp.inf)) * length
        high = jnp.max(jnp.where(ok, r, -jnp.inf)) * length
        has = jnp.any(ok)
        return jnp.where(has, low, jnp.nan), jnp.where(has, high, jnp.nan)

    a = jnp.linspace(0.0, 1.0, int(taps), dtype=dtype) * eps
    la, ha = jax.vmap(rotations)(a)  # (taps,)
    # the first tap's rotation stays in the neighbourhood
    la1, ha1 = la, jnp.minimum(ha, eps_theta)
    la1 = jnp.where(la1 <= ha1, la1, jnp.nan)
    # pairs (first of length a, second of length b): final x = +-(a - b); rotations s1 A + s2 B
    A_lo, A_hi = la1[:, None], ha1[:, None]
    B_lo, B_hi = la[None, :], ha[None, :]
    intervals = [(A_lo + B_lo, A_hi + B_hi), (A_lo - B_hi, A_hi - B_lo), (B_lo - A_hi, B_hi - A_lo),
                 (-(A_hi + B_hi), -(A_lo + B_lo))]
    final_x = (a[:, None] - a[None, :]).reshape(1, -1)
    step = eps / (int(taps) - 1)
    hit = jnp.zeros((x.shape[0], th.shape[1]), bool)
    for sign in (1.0, -1.0):  # +a then -b ends at a - b; -a then +b at b - a (the same rotations)
        near = jnp.abs(sign * final_x - x) <= 0.5 * step * (1.0 + 1e-9)  # (nx, pairs)
        for lo, hi in intervals:
            lo, hi = lo.reshape(1, -1), hi.reshape(1, -1)
            valid = near & jnp.isfinite(lo) & jnp.isfinite(hi)
            inside = valid[:, :, None] & (th[:, None, :] >= lo[..., None] - 1e-15) & (
                th[:, None, :] <= hi[..., None] + 1e-15)
            hit = hit | jnp.any(inside, axis=1)
    start = (jnp.abs(x) <= 0.5 * step) & (jnp.abs(th) <= 1e-15)
    box = (jnp.abs(x) <= eps) & (jnp.abs(th) <= eps_theta)
    return (hit | start) & box
