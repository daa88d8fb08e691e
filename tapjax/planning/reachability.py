r"""What one tap and two taps can reach, for axisymmetric bodies (layer 4; thesis Ch. 4,
Fig. 4.1, section 7.2.1, Fig. 7.3).

One tap
-------
A disk slides along the direction of its initial velocity (the friction force is
parallel to it), so a displacement ``(dx, dy, dtheta)`` is one translation ``x = |d|``
along ``atan2(dy, dx)`` and a rotation.  :func:`tapjax.solve_slide` gives the initial
twist; it is producible by one strike when its spin-to-speed ratio lies in the impact
cone (:func:`tapjax.in_impact_cone`, Eq. 3.5: for a circle ``|omega0 / v0| <= (M R / I)
mu_r / sqrt(1 + mu_r^2)``), and :func:`tapjax.strike_for_twist` gives the striker speed
and incidence (both by :func:`tapjax.nominal_tap`); the device must deliver that speed.
By trajectory scaling (section 2.1.6) the cone of initial twists maps to the *reachable
displacement cone* ``|theta| <= c x`` with ``c`` = :func:`max_rotation_ratio` (the
displacement ratio at the cone's edge), the same in every direction.  A device whose
striker cannot hit at more than ``max_incidence`` from the normal (the thesis's rod
tapper: 15 to 20 degrees, section 5.2.5) narrows it further: the incidence is constant
along a ray (it depends on the ratio only), so the usable cone is ``|theta| <= c' x``
with ``c'`` where the incidence reaches the limit.  At a fixed ratio
``theta / x`` the twist -- hence the striker speed -- scales with ``sqrt(x)``, so the
speed range ``[v_min, v_max]`` is a translation range ``[(v_min / s1)^2, (v_max / s1)^2]``
for each ratio, ``s1`` the striker speed of a 1 m tap of that ratio.

Two taps (the exact two-tap plan of section 7.2.1)
--------------------------------------------------
Write the goal as ``(D, A)``: the distance ``D`` along the line from start to goal and
the rotation ``A`` (wrapped to ``[-pi, pi)``).  A subgoal at signed position ``x1`` on that
line with rotation ``theta1`` is *feasible* when the first tap ``(x1, theta1)`` and the
second ``(D - x1, A - theta1)`` are both one-tap reachable.  Both cone conditions hold
for some ``theta1`` iff ``c (|x1| + |D - x1|) >= |A|`` (the intersection of the
reachable cone at the start with the backprojection of the goal, Fig. 4.1); the choice
``theta1 = A |x1| / (|x1| + |D - x1|)`` gives both taps the same ratio ``r = |A| / (|x1|
+ |D - x1|)``, the smallest possible largest one.  The *closest feasible subgoal*
(Fig. 7.3) is the feasible subgoal of least total translation ``|x1| + |D - x1|``, and
among those the one nearest the start.  Candidates: the first tap towards the goal
that stops short of it (``0 < x1 < D``: when the goal is within the cone but beyond the
device's reach), one that overshoots it (``x1 > D``: the goal needs more rotation than
one tap gives, or is too close), and with ``away=True`` a first tap away from the goal
(``x1 < 0``).  Overshoots are searched on a grid refined towards the cone's vertex
``x* = (|A| / c + D) / 2`` (the first feasible grid point is returned: closest to
within the grid spacing near ``x*``, about ``(x_max - x*) / candidates^2``).  Only
the equal-ratio subgoals are candidates: with the speed limits binding, a subgoal of
unequal ratios can be feasible where these are not (a goal just beyond them is then
reported unreachable).

Cost: the ratios of every candidate tap are solved as 1 m taps along x from
orientation 0 (one vmapped :func:`tapjax.nominal_tap`, on the table when given); each
real tap follows by trajectory scaling (twist and striker speed times ``sqrt(x)``) and
by rotating the contact with the tap's direction (:func:`scale_unit_tap`), which is exact
for axisymmetric bodies.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .._core.pytree import pytree_dataclass
from .._core.safe_math import rotate
from .._core.status import RESULTS
from .._core.validation import as_float, check_finite
from .._geometry.body import check_body
from .._impact.cones import in_impact_cone
from .._impact.contact_model import ContactModel
from .._sliding.integrator import DEFAULT_RTOL
from .._sliding.slide import check_surface, slide
from .sensitivity import NominalTap, nominal_tap

__all__ = ["Reachability", "Subgoal", "REACH_REASONS", "one_tap_reachable", "max_rotation_ratio",
           "two_tap_subgoal", "check_axisymmetric_planning", "wrap_angle"]

#: Why a displacement is (not) reachable in one tap (``Reachability.reason`` indexes it).
REACH_REASONS = ("reachable", "outside_impact_cone", "incidence_limit", "below_speed_min", "above_speed_max",
                 "not_converged", "invalid_input")
_REASON = {name: i for i, name in enumerate(REACH_REASONS)}
_SPEED_SLACK = 1e-9  # relative slack of the device's speed limits (the solver's rounding)


@pytree_dataclass
class Reachability:
    """Outcome of :func:`one_tap_reachable`.

    reachable : bool; reason : index into :data:`REACH_REASONS` (``0`` when reachable;
    otherwise the first failure among: invalid input, the inverse solve, the impact
    cone, the speed limits); in_cone : whether the initial twist is in the impact cone;
    speed : the striker speed the tap needs [m/s] (NaN outside the cone);
    nominal : the :class:`NominalTap` (the strike; NaN where there is none).
    """

    reachable: jax.Array
    reason: jax.Array
    in_cone: jax.Array
    speed: jax.Array
    nominal: NominalTap

    def why(self) -> str:
        """The reason's name (concrete results)."""
        return REACH_REASONS[int(self.reason)]


def wrap_angle(a):
    """``a`` wrapped to ``[-pi, pi)`` [rad]."""
    return jnp.mod(a + jnp.pi, 2.0 * jnp.pi) - jnp.pi


def check_axisymmetric_planning(body, surface, device, contact_model):
    """Type checks shared by the planners (device: anything with a ``striker`` and the
    speed limits, e.g. :class:`tapjax.Device`)."""
    check_body(body)
    check_surface(surface)
    if not body.is_axisymmetric:
        raise ValueError("tap planning is implemented for axisymmetric bodies (disk, ring, annulus: thesis Ch. 4), "
                         f"got {type(body).__name__}")
    for name in ("striker", "speed_min", "speed_max", "deceleration", "max_incidence", "tip_radius"):
        if not hasattr(device, name):
            raise TypeError(f"device must be a tapjax.Device (it has no {name!r}), got {type(device).__name__}")
    if not isinstance(contact_model, ContactModel):
        raise TypeError(f"contact_model must be a tapjax.ContactModel, got {type(contact_model).__name__}")


def _displacement(displacement):
    d = as_float(displacement)
    if d.shape != (3,):
        raise ValueError(f"displacement must have shape (3,) = (dx, dy, dtheta) [m, m, rad] in the world frame, got "
                         f"{d.shape} (use jax.vmap for batches)")
    check_finite(("displacement",), (d,))
    return d


def one_tap_reachable(body, surface, device, contact_model, displacement, *, theta0=0.0, table=None, tol=1e-10,
                      max_iter=40, rtol=DEFAULT_RTOL, forward: bool = False) -> Reachability:
    """Whether one tap of ``device`` takes the axisymmetric ``body`` (at rest at
    orientation ``theta0`` [rad]) through the world-frame ``displacement = (dx, dy,
    dtheta)`` [m, m, rad].

    The strike is :func:`tapjax.nominal_tap` (:func:`tapjax.solve_slide`, then the
    contact and :func:`tapjax.strike_for_twist`); the twist must lie in the impact cone
    of ``contact_model.mu_r`` (:func:`tapjax.in_impact_cone`), the striker's angle of
    incidence within ``device.max_incidence`` and its speed in ``[device.speed_min,
    device.speed_max]`` (relative slack 1e-9).  ``dtheta`` is taken
    as given (not wrapped).  A zero translation is outside every impact cone.  ``table``
    (an :func:`tapjax.axisymmetric_table` of this body and surface) runs the solve and
    the slide on the table.  ``forward=True`` also runs the planned tap forward
    (``nominal.final_pose``, world frame).

    Returns a :class:`Reachability` (``reason`` says why not).  ``jit``/``vmap`` over the
    displacement, ``theta0`` and the device's limits; no derivatives (a yes/no answer).
    Concrete bad input raises ``ValueError`` naming the parameter; traced non-finite input
    gives ``reason = invalid_input``.
    """
    check_axisymmetric_planning(body, surface, device, contact_model)
    d = _displacement(displacement)
    theta0 = as_float(theta0).astype(d.dtype)
    check_finite(("theta0",), (theta0,))
    distance = jnp.sqrt(jnp.sum(d[:2] ** 2))
    moves = distance > 0
    valid = jnp.all(jnp.isfinite(d)) & jnp.isfinite(theta0) & jnp.isfinite(device.speed_min) & jnp.isfinite(
        device.speed_max)
    ok = moves & valid
    nom = nominal_tap(body, surface, device.striker, contact_model, distance=jnp.where(ok, distance, 1.0),
                      rotation=jnp.where(ok, d[2], 0.0), direction=jnp.where(ok, jnp.arctan2(d[1], d[0]), 0.0),
                      theta0=jnp.where(valid, theta0, 0.0), deceleration=device.deceleration, table=table, tol=tol,
                      max_iter=max_iter, rtol=rtol, forward=forward)
    twist_body = jnp.concatenate([rotate(nom.twist0[:2], -nom.pose[2]), nom.twist0[2:]])
    in_cone = ok & in_impact_cone(body, twist_body, contact_model.mu_r) & (nom.status != RESULTS.unreachable)
    solved = nom.status == RESULTS.converged
    speed = jnp.where(in_cone, nom.speed, jnp.nan)
    slack = _SPEED_SLACK * device.speed_max
    steep = jnp.abs(nom.incidence) > device.max_incidence * (1.0 + 1e-12)
    reason = jnp.select(
        [~valid, ~in_cone, ~solved, steep, speed < device.speed_min - slack, speed > device.speed_max + slack],
        [_REASON["invalid_input"], _REASON["outside_impact_cone"], _REASON["not_converged"],
         _REASON["incidence_limit"], _REASON["below_speed_min"], _REASON["above_speed_max"]], _REASON["reachable"])
    return Reachability(reason == 0, reason, in_cone, speed, nom)


def max_rotation_ratio(body, surface, contact_model, *, table=None, rtol=DEFAULT_RTOL):
    """``c`` [rad/m]: the largest ``|theta_f / x_f|`` of one tap of the axisymmetric
    ``body`` -- the displacement ratio (trajectory scaling, section 2.1.6) of a slide
    started at the edge of the impact cone, ``omega0 / v0 = (M R / I) mu_r / sqrt(1 +
    mu_r^2)`` (Eq. 3.7).  ``jit``/``vmap``/``jacfwd``."""
    check_body(body)
    if not body.is_axisymmetric:
        raise ValueError(f"max_rotation_ratio is the reachable cone of an axisymmetric body, got {type(body).__name__}")
    R = body.boundary_radius
    mu_r = contact_model.mu_r
    k = body.mass * R / body.inertia * mu_r / jnp.sqrt(1.0 + mu_r * mu_r)
    one = jnp.ones_like(k)
    moved = slide(body, surface, jnp.stack([one, jnp.zeros_like(k), k]), table=table, rtol=rtol).displacement
    return jnp.abs(moved[2] / moved[0])


@pytree_dataclass
class Subgoal:
    """Outcome of :func:`two_tap_subgoal` (module docstring).  World frame, relative to
    the start pose.

    first, second : the two taps' displacements ``(dx, dy, dtheta)`` [m, m, rad]
        (``first`` is the subgoal); found : whether a feasible subgoal was found;
    line : ``(x1, theta1)``, the subgoal's signed position along the start-goal line [m]
        and its rotation [rad]; ratio : ``|theta / x|`` of both taps [rad/m];
    total : the total translation ``|x1| + |D - x1|`` [m]; speeds : (2,) striker speeds
        the taps need [m/s] (by the scaling law from one unit-tap solve).
    """

    first: jax.Array
    second: jax.Array
    found: jax.Array
    line: jax.Array
    ratio: jax.Array
    total: jax.Array
    speeds: jax.Array


def _unit_taps(body, surface, device, contact_model, ratios, table, tol, max_iter, rtol):
    """The strikes of 1 m taps along the world x axis from ``theta0 = 0`` with rotations
    ``ratios`` [rad] (one vmapped :func:`tapjax.nominal_tap`): by trajectory scaling and
    the body's rotational symmetry every tap of ratio ``theta / x`` follows from them
    (:func:`scale_unit_tap`)."""
    return jax.vmap(lambda r: nominal_tap(body, surface, device.striker, contact_model, distance=jnp.ones_like(r),
                                          rotation=r, deceleration=device.deceleration, table=table, tol=tol,
                                          max_iter=max_iter, rtol=rtol, forward=False))(ratios)


def scale_unit_tap(unit, distance, direction, theta0):
    """The strike of the tap ``distance`` [m] along the world angle ``direction`` from
    orientation ``theta0`` with the ratio of ``unit`` (a :class:`NominalTap` of a 1 m
    tap along x from ``theta0 = 0``) for an axisymmetric body: the twist and the speed
    scale with ``sqrt(distance)`` (trajectory scaling, section 2.1.6; the impulse is
    linear in the striker speed), the contact and the normal turn with ``direction -
    theta0`` in the body frame, the incidence is unchanged.  Returns ``(twist0 (world),
    contact, normal, incidence, speed)``."""
    k = jnp.sqrt(distance)
    turn = direction - theta0
    twist0 = jnp.concatenate([rotate(unit.twist0[:2], direction), unit.twist0[2:]]) * k
    return twist0, rotate(unit.contact, turn), rotate(unit.normal, turn), unit.incidence, unit.speed * k


@pytree_dataclass
class _Search:
    subgoal: Subgoal
    direct: jax.Array       # the goal is one-tap reachable
    target: jax.Array       # the next tap's displacement (the goal's, or the subgoal's)
    unit: NominalTap        # the unit tap of the next tap's ratio (signed)
    failed_solve: jax.Array  # an inverse solve of a candidate failed for another reason than the cone


def _search(body, surface, device, contact_model, d, table, away, cone_margin, candidates, tol, max_iter, rtol):
    """The staged search of :func:`two_tap_subgoal` (module docstring): three stages of
    one vmapped unit solve, traced once -- a grid of ratios over the reachable cone (the
    pure translation's speed gives the longest tap, the incidences the device's limit),
    the candidates' ratios, the next tap's ratio."""
    D = jnp.sqrt(jnp.sum(d[:2] ** 2))
    A = wrap_angle(d[2])
    phi = jnp.arctan2(d[1], d[0])
    c_cone = max_rotation_ratio(body, surface, contact_model, table=table, rtol=rtol)
    vmin, vmax, max_inc = device.speed_min, device.speed_max, device.max_incidence
    n = int(candidates)
    u = jnp.linspace(0.0, 1.0, n, dtype=d.dtype) ** 2
    r_split = jnp.abs(A) / jnp.where(D > 0, D, 1.0)
    slack = _SPEED_SLACK * vmax
    size = n * (2 if away else 1) + 2
    grid = jnp.linspace(0.0, 1.0, size, dtype=d.dtype) * c_cone

    def in_range(speed):
        return (speed >= vmin - slack) & (speed <= vmax + slack)

    def usable(units):
        return (units.status == RESULTS.converged) & (jnp.abs(units.incidence) <= max_inc * (1.0 + 1e-12))

    def limits(units0):
        """``(s0, c)``: the pure translation's unit speed and the largest usable ratio (the
        cone's, or where the grid's incidences pass the device's limit, linearly
        interpolated), less the margin."""
        inc = jnp.abs(jnp.where(units0.status == RESULTS.converged, units0.incidence, jnp.inf))
        bad = inc > max_inc
        k = jnp.where(jnp.any(bad), jnp.argmax(bad), size)  # the first grid ratio past the limit
        k0, k1 = jnp.clip(k - 1, 0, size - 1), jnp.clip(k, 0, size - 1)
        lo, hi = inc[k0], inc[k1]  # (hi = inf past the cone's edge: then w = 0)
        w = jnp.clip((max_inc - lo) / jnp.where(hi > lo, hi - lo, 1.0), 0.0, 1.0)
        c = jnp.where(k >= size, c_cone, grid[k0] + w * (grid[k1] - grid[k0]))
        return units0.speed[0], c * (1.0 - cone_margin)

    def positions(s0, c):
        # overshoots from the cone's vertex to the longest tap (a pure translation, s0 per sqrt(m))
        reach = (vmax / s0) ** 2
        x_over = jnp.maximum(D, 0.5 * (jnp.abs(A) / c + D))
        cand = [x_over + jnp.maximum(reach - x_over, 0.0) * u]
        if away:
            x_back = jnp.maximum(0.0, 0.5 * (jnp.abs(A) / c - D))
            cand.append(-(x_back + jnp.maximum(reach - D - x_back, 0.0) * u))
        x1 = jnp.concatenate(cand)
        total = jnp.abs(x1) + jnp.abs(D - x1)
        ratio = jnp.concatenate([jnp.zeros((1,), d.dtype), jnp.abs(A) / jnp.where(total > 0, total, 1.0),
                                 r_split[None]])
        return x1, total, ratio

    def choose(units0, units):
        s0, c = limits(units0)
        ok = usable(units)[1:]
        s1 = jnp.where(ok, units.speed[1:], jnp.nan)
        x1, total, ratio = positions(s0, c)
        ratio = ratio[1:]
        # the split first tap 0 < x1 < D (the goal inside the cone but beyond one tap): the
        # shortest first tap that leaves a second within the device's range
        s_split = s1[-1]
        x_split = jnp.maximum((vmin / s_split) ** 2, D - (vmax / s_split) ** 2) * (1.0 + 1e-12)
        x_split = jnp.where(x_split < D, x_split, jnp.nan)  # (NaN: no split, infeasible below)
        x1 = jnp.concatenate([x1, x_split[None]])
        total = jnp.concatenate([total, D[None]])
        lengths = jnp.stack([jnp.abs(x1), jnp.abs(D - x1)], -1)
        speeds = s1[:, None] * jnp.sqrt(lengths)
        feasible = ((ratio <= c * (1.0 + 1e-12)) & jnp.all(in_range(speeds), -1) & jnp.all(lengths > 0, -1)
                    & jnp.isfinite(s1))
        big = jnp.asarray(jnp.inf, d.dtype)
        best_total = jnp.min(jnp.where(feasible, total, big))
        near = feasible & (total <= best_total * (1.0 + 1e-12) + 1e-15)
        pick = jnp.argmin(jnp.where(near, jnp.abs(x1), big))
        found = jnp.any(feasible) & jnp.all(jnp.isfinite(d))
        xs = x1[pick]
        theta1 = jnp.sign(A) * ratio[pick] * jnp.abs(xs)
        direction = jnp.stack([jnp.cos(phi), jnp.sin(phi)])
        first = jnp.concatenate([xs * direction, theta1[None]])
        second = jnp.concatenate([(D - xs) * direction, (A - theta1)[None]])
        nan = jnp.nan
        sub = Subgoal(jnp.where(found, first, nan), jnp.where(found, second, nan), found,
                      jnp.where(found, jnp.stack([xs, theta1]), nan), jnp.where(found, ratio[pick], nan),
                      jnp.where(found, total[pick], nan), jnp.where(found, speeds[pick], nan))
        # one tap: the split ratio's unit tap inside the impact cone (no margin) and the
        # incidence limit, its speed in range
        direct = (D > 0) & ok[-1] & in_range(s_split * jnp.sqrt(D))
        target = jnp.where(direct, jnp.concatenate([d[:2], A[None]]), jnp.where(found, first, d))
        unsolved = (units.status != RESULTS.converged) & (units.status != RESULTS.unreachable)
        return sub, direct, target, jnp.any(unsolved[1:-1] & (ratio[:-1] <= c)) | (unsolved[-1] & (r_split <= c))

    def stage(i, carry):
        units0, cand, nxt = carry
        target = choose(units0, cand)[2]
        signed = target[2] / jnp.maximum(jnp.sqrt(jnp.sum(target[:2] ** 2)), jnp.finfo(d.dtype).tiny)
        ratio = jnp.select([i == 0, i == 1], [grid, positions(*limits(units0))[2]], jnp.full(size, signed))
        new = _unit_taps(body, surface, device, contact_model, ratio, table, tol, max_iter, rtol)
        keep = jax.tree_util.tree_map
        return (keep(lambda a, b: jnp.where(i == 0, a, b), new, units0),
                keep(lambda a, b: jnp.where(i == 1, a, b), new, cand),
                keep(lambda a, b: jnp.where(i == 2, a, b), new, nxt))

    shapes = jax.eval_shape(lambda: _unit_taps(body, surface, device, contact_model, jnp.zeros(size, d.dtype), table,
                                               tol, max_iter, rtol))
    zeros = jax.tree_util.tree_map(lambda x: jnp.zeros(x.shape, x.dtype), shapes)
    units0, cand, nxt = jax.lax.fori_loop(0, 3, stage, (zeros, zeros, zeros))
    sub, direct, target, unsolved = choose(units0, cand)
    return _Search(sub, direct, target, jax.tree_util.tree_map(lambda a: a[0], nxt), unsolved)


def two_tap_subgoal(body, surface, device, contact_model, displacement, *, table=None, away: bool = False,
                    cone_margin=1e-3, candidates: int = 48, tol=1e-10, max_iter=40,
                    rtol=DEFAULT_RTOL) -> Subgoal:
    """The closest feasible subgoal of a two-tap plan (thesis Fig. 4.1, Fig. 7.3; module
    docstring) for the world-frame ``displacement = (dx, dy, dtheta)`` from the start to
    the goal (``dtheta`` wrapped to ``[-pi, pi)``).

    ``cone_margin``: the taps' ratio is kept below ``(1 - cone_margin) c`` so that their
    strikes lie strictly inside the friction cone.  ``away``: also consider a first tap
    away from the goal.  ``candidates`` (static): grid points per overshoot direction.
    ``table``: as for :func:`one_tap_reachable`.  ``found`` is False when no candidate is
    feasible (e.g. a goal beyond two maximal taps).  ``jit``/``vmap`` over the
    displacement; no derivatives.
    """
    check_axisymmetric_planning(body, surface, device, contact_model)
    d = _displacement(displacement)
    if int(candidates) < 2:
        raise ValueError(f"candidates must be an integer >= 2, got {candidates}")
    return _search(body, surface, device, contact_model, d, table, away, cone_margin, candidates, tol, max_iter,
                   rtol).subgoal
