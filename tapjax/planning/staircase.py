r"""The spiral staircase: two-tap planning when the body can be tapped in one direction
only (layer 4; thesis section 4.2.1, Eq. 4.1, Figs. 4.3-4.9).

A *nearly axisymmetric* body slides with the axisymmetric mechanics but has a
non-circular outline (or any body struck at a restricted set of contacts).  Restrict
the taps to one translation direction ``eta`` in the body frame: one tap then moves the
body a distance ``d`` along the world angle ``theta + eta`` (``theta`` its orientation)
while it turns by ``rho`` with ``s_lo d <= rho <= s_hi d`` -- a planar cone, not
symmetric in general (:class:`DirectionalCone`): ``s_lo, s_hi`` are the displacement
ratios ``theta_f / x_f`` (trajectory scaling, section 2.1.6) of slides started at the
ends of the outline's directed ratio set ``K(eta)`` (Eq. 3.4, :func:`tapjax.directed_ratio_set`).

Re-derived
----------
* The goal at the origin with orientation 0.  A state at orientation ``theta`` reaches
  it in one tap iff the goal lies ahead along ``theta + eta``, i.e. the state is at ``-d
  (cos(theta + eta), sin(theta + eta))``, and a rotation ``rho = -theta + 2 pi n`` (any
  ``n``: orientations are angles) lies in ``[s_lo d, s_hi d]``.  For ``theta`` in ``[-2
  pi, 0]`` with ``rho = -theta`` and ``s = s_hi > 0`` this is Eq. 4.1: ``(x, y, theta) =
  (k cos theta, k sin theta, theta)`` for ``k <= theta / s`` (``eta = 0``) -- the *spiral
  staircase* (:func:`staircase_distance` gives the nearest ``d`` per orientation over
  all the lifts ``n``; :func:`staircase_points` the states).
* The cone from a start spans every orientation beyond the *spanning distance*
  ``2 pi / (s_hi - s_lo)`` (Fig. 4.7): there ``[s_lo d, s_hi d]`` is at least a turn wide.
* Two taps (Figs. 4.8-4.9): the first tap goes a distance ``t`` along the start's ray;
  at the point ``q`` reached, the orientation must point the tap direction at the
  goal, ``theta_q = atan2(goal - q) - eta``; the taps are feasible iff ``theta_q -
  theta_start`` (mod ``2 pi``) has a lift in ``[s_lo t, s_hi t]`` and ``theta_goal -
  theta_q`` one in ``[s_lo |goal - q|, s_hi |goal - q|]``.  :func:`staircase_two_tap`
  scans ``t`` and returns the nearest feasible ``t`` (every ``t`` beyond the spanning
  distance whose ``q`` lies on the projected staircase is feasible, as the thesis
  argues; nearer ones are found when they exist on the scan).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .._core.pytree import pytree_dataclass
from .._core.validation import check_pose
from .._geometry.body import check_body
from .._impact.cones import directed_ratio_set
from .._sliding.slide import check_surface, slide
from .reachability import wrap_angle

__all__ = ["DirectionalCone", "directional_cone", "staircase_distance", "staircase_points", "spanning_distance",
           "StaircasePlan", "staircase_two_tap"]

_TWO_PI = 2.0 * jnp.pi


@pytree_dataclass
class DirectionalCone:
    """One-direction taps of a nearly axisymmetric body (module docstring).

    eta : the translation direction in the body frame [rad]; slope_lo, slope_hi : the
    rotation per translation of the cone's edges [rad/m] (``slope_lo <= slope_hi``);
    ratio_lo, ratio_hi : the ``omega0 / |v0|`` [rad/m] of ``K(eta)`` they come from;
    max_translation : the longest tap [m] (``inf``: no limit, as in the thesis's
    construction).
    """

    eta: jax.Array
    slope_lo: jax.Array
    slope_hi: jax.Array
    ratio_lo: jax.Array
    ratio_hi: jax.Array
    max_translation: jax.Array = jnp.inf


def directional_cone(outline, slide_body, surface, mu_r, eta, *, max_translation=jnp.inf) -> DirectionalCone:
    """The cone of one-direction taps: ``K(eta)`` of ``outline`` (a body with a boundary,
    e.g. a square; friction ``mu_r`` between striker and body) mapped through the
    axisymmetric slides of ``slide_body`` on ``surface`` (e.g. the square's
    :func:`tapjax.equivalent_disk`, or the disk itself): ``slope = theta_f / x_f`` of the
    slide started with ``(1, 0, ratio)`` (trajectory scaling: independent of the speed).
    ``jit``/``vmap`` over ``eta`` and the leaves; values (and ``jacfwd``) through the
    slides.  ``ValueError`` when ``slide_body`` is not axisymmetric or ``K(eta)`` is
    empty (no contact can push the body along ``eta``)."""
    check_body(outline, "outline")
    check_body(slide_body, "slide_body")
    check_surface(surface)
    outline.require_boundary()
    if not slide_body.is_axisymmetric:
        raise ValueError(f"slide_body must slide with the axisymmetric mechanics (disk, ring, annulus), got "
                         f"{type(slide_body).__name__}")
    eta = jnp.asarray(eta, jnp.result_type(float))
    k = directed_ratio_set(outline, eta, mu_r)
    if not isinstance(k.feasible, jax.core.Tracer) and not bool(k.feasible):
        raise ValueError(f"no contact of the outline can push it along eta = {float(eta)} rad with mu_r = {mu_r}")
    # the slide body turns at the outline's rate: the ratio is the outline's omega0 / |v0|
    ratios = jnp.stack([k.lower, k.upper])
    one = jnp.ones_like(ratios)
    moved = jax.vmap(lambda w, r: slide(slide_body, surface, jnp.stack([w, 0.0 * w, r])).displacement)(one, ratios)
    slopes = moved[:, 2] / moved[:, 0]
    return DirectionalCone(eta, jnp.min(slopes), jnp.max(slopes), k.lower, k.upper,
                           jnp.asarray(max_translation, eta.dtype))


def _lift_interval(cone, base, d):
    """The rotation ``rho = base + 2 pi n`` in ``[s_lo d, s_hi d]`` nearest zero, and whether one exists."""
    lo, hi = cone.slope_lo * d, cone.slope_hi * d
    n_min = jnp.ceil((lo - base) / _TWO_PI - 1e-12)
    n_max = jnp.floor((hi - base) / _TWO_PI + 1e-12)
    n = jnp.clip(jnp.round(-base / _TWO_PI), n_min, n_max)
    ok = (n_min <= n_max) & (d > 0) & (d <= cone.max_translation)
    return base + _TWO_PI * n, ok


def staircase_distance(cone: DirectionalCone, theta):
    """The nearest distance [m] from which a state at orientation ``theta`` [rad, relative
    to the goal's] reaches the goal in one tap (the staircase's inner edge; ``inf``: from
    nowhere).  Over every lift of the needed rotation ``-theta + 2 pi n``: for ``rho > 0``
    ``d >= rho / s_hi`` (with ``s_hi > 0``) and ``d <= rho / s_lo`` when ``s_lo > 0``
    (mirrored for ``rho < 0``; ``rho = 0`` from any ``d`` when the cone holds 0).
    Works on arrays."""
    theta = jnp.asarray(theta, cone.slope_hi.dtype)
    base = -theta
    best = jnp.full(theta.shape, jnp.inf, theta.dtype)
    for n in range(-3, 4):
        rho = base + _TWO_PI * n
        pos = rho > 0
        d_lo = jnp.where(pos, rho / jnp.where(cone.slope_hi > 0, cone.slope_hi, jnp.nan),
                         rho / jnp.where(cone.slope_lo < 0, cone.slope_lo, jnp.nan))
        d_hi = jnp.where(pos, jnp.where(cone.slope_lo > 0, rho / cone.slope_lo, jnp.inf),
                         jnp.where(cone.slope_hi < 0, rho / cone.slope_hi, jnp.inf))
        zero = rho == 0
        d_lo = jnp.where(zero, jnp.where((cone.slope_lo <= 0) & (cone.slope_hi >= 0), 0.0, jnp.nan), d_lo)
        d_hi = jnp.where(zero, jnp.inf, d_hi)
        ok = jnp.isfinite(d_lo) & (d_lo <= d_hi) & (d_lo <= cone.max_translation)
        best = jnp.where(ok, jnp.minimum(best, d_lo), best)
    return best


def staircase_points(cone: DirectionalCone, goal, theta, distance):
    """World poses of the spiral staircase of ``goal`` (world ``(x, y, theta)``): the states
    at relative orientation ``theta`` [rad] a ``distance`` [m] behind the goal along their
    tap direction (Eq. 4.1 with ``k = -distance``; in the staircase when ``distance >=
    staircase_distance(cone, theta)``).  Broadcasts ``theta`` and ``distance``."""
    goal = check_pose(goal, "goal")
    theta, distance = jnp.broadcast_arrays(jnp.asarray(theta, goal.dtype), jnp.asarray(distance, goal.dtype))
    ang = goal[2] + theta + cone.eta
    return jnp.stack([goal[0] - distance * jnp.cos(ang), goal[1] - distance * jnp.sin(ang), goal[2] + theta], -1)


def spanning_distance(cone: DirectionalCone):
    """``2 pi / (s_hi - s_lo)`` [m]: beyond it one tap reaches every orientation (Fig. 4.7)."""
    width = cone.slope_hi - cone.slope_lo
    return jnp.where(width > 0, _TWO_PI / jnp.where(width > 0, width, 1.0), jnp.inf)


@pytree_dataclass
class StaircasePlan:
    """Outcome of :func:`staircase_two_tap` (world frame).

    found : a feasible pair of one-direction taps was found; first, second :
    displacements ``(dx, dy, drho)`` of the two taps [m, m, rad] (``drho`` the rotation
    actually turned, a lift of the orientation change); subgoal : the pose between them;
    distance : the first tap's length ``t`` [m].  NaN when not found.
    """

    found: jax.Array
    first: jax.Array
    second: jax.Array
    subgoal: jax.Array
    distance: jax.Array


def staircase_two_tap(cone: DirectionalCone, start, goal, *, max_distance, candidates: int = 2048,
                      ray_tolerance=1e-6) -> StaircasePlan:
    """Two one-direction taps from ``start`` to ``goal`` (world ``(x, y, theta)``): the
    first along the start's tap direction ``theta_start + eta`` to the nearest feasible
    ``t`` in ``(0, max_distance]`` on a grid of ``candidates`` (static) points, the second
    from there to the goal (module docstring, Figs. 4.8-4.9).  Also the one-tap case:
    when the goal lies within ``ray_tolerance`` [m] of the start's ray (ahead of it) and
    in its cone, one tap goes the distance along the ray and the second tap is empty
    (zero; the goal is then missed by at most ``ray_tolerance``: a replanned start that
    landed a solver's tolerance off its subgoal).  ``jit``/``vmap``; values only
    (``max_distance`` and ``ray_tolerance`` traced)."""
    start, goal = check_pose(start, "start"), check_pose(goal, "goal")
    dtype = start.dtype
    u = jnp.stack([jnp.cos(start[2] + cone.eta), jnp.sin(start[2] + cone.eta)])
    t = jnp.linspace(0.0, 1.0, int(candidates) + 1, dtype=dtype)[1:] * max_distance

    def at(t):
        q = start[:2] + t * u
        to_goal = goal[:2] - q
        d2 = jnp.sqrt(jnp.sum(to_goal**2))
        theta_q = jnp.arctan2(to_goal[1], to_goal[0]) - cone.eta
        rho1, ok1 = _lift_interval(cone, wrap_angle(theta_q - start[2]), t)
        rho2, ok2 = _lift_interval(cone, wrap_angle(goal[2] - theta_q), d2)
        return ok1 & ok2, rho1, rho2, q, theta_q

    ok, rho1, rho2, q, theta_q = jax.vmap(at)(t)
    # the goal itself on the ray, within one tap
    to_goal = goal[:2] - start[:2]
    along = jnp.sum(to_goal * u)
    across = jnp.abs(to_goal[0] * u[1] - to_goal[1] * u[0])
    on_ray = (across <= ray_tolerance) & (along > 0)
    rho_direct, ok_direct = _lift_interval(cone, wrap_angle(goal[2] - start[2]), along)
    direct = on_ray & ok_direct
    i = jnp.argmax(ok)
    found = direct | jnp.any(ok)
    nan = jnp.nan
    t_pick = jnp.where(direct, along, t[i])
    r1 = jnp.where(direct, rho_direct, rho1[i])
    r2 = jnp.where(direct, 0.0, rho2[i])
    qp = jnp.where(direct, start[:2] + along * u, q[i])
    sub = jnp.concatenate([qp, (start[2] + r1)[None]])
    first = jnp.concatenate([qp - start[:2], r1[None]])
    second = jnp.where(direct, 0.0, jnp.concatenate([goal[:2] - qp, r2[None]]))
    keep = lambda a: jnp.where(found, a, nan)  # noqa: E731
    return StaircasePlan(found, keep(first), keep(second), keep(sub), keep(t_pick))
