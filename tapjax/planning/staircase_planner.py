r"""A closed-loop planner for nearly axisymmetric bodies -- a square, a polygon -- built on
the spiral staircase (layer 4; thesis section 4.2.1 and Ch. 6's equivalent disk; beyond
the thesis, which never positioned a square).

The planner's model of the body is its equivalent disk (:func:`tapjax.equivalent_disk`,
thesis Eq. 6.1 generalised: the same mass, the pure-spin torque and its decay of the
body), on which slides are one table lookup; the world the taps are executed in is the
body's exact mechanics (:func:`tapjax.simulate_positioning` with the body itself).

One plan (``plan(pose, goal, tolerance=None) -> Tap``):

1. For each tap direction ``eta`` of a fan inside the friction cone of a face normal,
   and each of the body's ``faces`` (the directions ``eta + 2 pi k / faces``), the
   :class:`~tapjax.planning.staircase.DirectionalCone` of the outline and the model
   (``K(eta)`` of the outline mapped through the model's slides, narrowed by
   ``cone_margin``: the outline's ratios give the model's rotation only approximately);
   :func:`tapjax.staircase_two_tap` gives the nearest two one-direction taps to the
   goal (or one, when the goal lies on the tap ray).  The plan with the least total
   translation wins.
2. Its first tap is solved for the initial twist -- on the body itself
   (:func:`tapjax.solve_slide`'s Newton shooting, ``exact=True``, the default) or on the
   model's table (``exact=False``: fast, and the model's error adds to the world's) --
   and that twist is struck on the *body's* outline
   (:func:`~tapjax.planning.sensitivity.strike_for_slide`: contact point mapping and
   :func:`tapjax.strike_for_twist` for the body's mass and inertia).  The closed loop
   replans from where the body came to rest.
3. The device's speed and incidence limits are checked; a goal no direction reaches, a
   failed solve or a strike the device cannot make gives a ``status`` (``unreachable``,
   ``not_converged``) and NaN fields, never a tap reported as planned.

``taps_left`` is 1 (the goal on the ray) or 2.  Frames: poses world ``(x, y, theta)``
[m, m, rad]; the :class:`Tap` as for the disk planners (contact and normal in the body
frame at the pose).  The planner is a pytree (one compiled program; a new tolerance or
other physical values of the same shapes do not recompile); forward values only.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from .._core.pytree import pytree_dataclass
from .._core.status import RESULTS
from .._geometry.body import check_body
from .._impact.contact_model import ContactModel
from .._sliding.inverse import equivalent_disk, solve_slide
from .._sliding.slide import check_surface
from .._sliding.table import axisymmetric_table
from ._tap_plan import goal_offset, masked_tap, plan_arguments
from .sensitivity import strike_for_slide
from .staircase import DirectionalCone, directional_cone, spanning_distance, staircase_two_tap

__all__ = ["StaircasePlanner", "staircase_planner"]


@pytree_dataclass(static=("candidates", "exact"))
class StaircasePlanner:
    """The staircase planner of a nearly axisymmetric body (module docstring; made by
    :func:`tapjax.staircase_planner`): ``plan(pose, goal, tolerance=None) -> Tap``.

    body, device, contact_model : what is struck and how; model_body, model_surface,
    model_table : the equivalent disk the slides are planned on; cones : the
    :class:`~tapjax.planning.staircase.DirectionalCone` of every tap direction (leading
    axis: directions x faces); tolerance : ``(position [m], angle [rad])``;
    max_distance : the longest first tap the staircase scan considers [m].
    """

    body: object
    surface: object
    device: object
    contact_model: object
    model_body: object
    model_surface: object
    model_table: object
    cones: DirectionalCone
    tolerance: jax.Array
    max_distance: jax.Array
    candidates: int = 1024
    exact: bool = True

    def __call__(self, pose, goal, tolerance=None):
        return _plan(self, *plan_arguments(self, pose, goal, tolerance))


@jax.jit
def _plan(P, pose, goal, tol):
    valid, disp, tol, done = goal_offset(pose, goal, tol)
    pose = jnp.where(valid, pose, 0.0)
    goal = jnp.where(valid, goal, 0.0)
    plans = jax.vmap(lambda c: staircase_two_tap(c, pose, goal, max_distance=P.max_distance,
                                                 candidates=P.candidates))(P.cones)
    length = lambda d: jnp.sqrt(jnp.sum(d[:, :2] ** 2, -1))  # noqa: E731
    total = jnp.where(plans.found, length(plans.first) + length(plans.second), jnp.inf)
    k = jnp.argmin(total)
    found = jnp.any(plans.found)
    first = jnp.where(found, plans.first[k], jnp.array([1e-3, 0.0, 0.0], pose.dtype))
    one_tap = length(plans.second[k][None])[0] == 0.0
    # the first tap's initial twist: solved on the body itself (exact) or on the model's
    # table; struck on the body's outline
    if P.exact:
        sol = solve_slide(P.body, P.surface, first, pose[2])
    else:
        sol = solve_slide(P.model_body, P.model_surface, first, pose[2], table=P.model_table)
    choice, setting, feasible = strike_for_slide(P.body, P.device.striker, P.contact_model, sol.twist0, pose[2])
    dev = P.device
    slack = 1e-9 * dev.speed_max
    in_device = ((jnp.abs(setting.incidence) <= dev.max_incidence * (1.0 + 1e-12))
                 & (setting.speed >= dev.speed_min - slack) & (setting.speed <= dev.speed_max + slack))
    solved = sol.status == RESULTS.converged
    ok = found & solved & feasible & in_device
    failed = jnp.where(found & ~solved, RESULTS.not_converged, RESULTS.unreachable)
    return masked_tap(valid, done, ok, failed, sol.twist0, choice.point, choice.normal, setting.incidence,
                      setting.speed, jnp.where(one_tap, 1, 2), first)


def staircase_planner(body, surface, device, contact_model, *, tolerance=(1e-3, math.radians(1.0)), faces: int = 4,
                      directions: int = 5, cone_margin=0.05, max_distance=None, candidates: int = 1024,
                      exact: bool = True) -> StaircasePlanner:
    """A :class:`StaircasePlanner` for ``body`` (a convex body with a boundary: a square,
    a polygon; module docstring) on ``surface``, struck by ``device`` (a
    :class:`tapjax.Device`) through ``contact_model``.

    ``faces`` (static): the body's rotational symmetry used for the tap directions (4 for
    a square: ``eta + k pi / 2``); ``directions`` (static): tap directions per face,
    spread over 80 % of the friction cone ``|eta| < atan(mu_r)`` about the body frame's
    ``+x`` (a push through the face or edge at ``-x``; the outline's ``K(eta)`` must be
    nonempty there: ``ValueError`` otherwise);
    ``cone_margin``: the relative narrowing of each direction's cone (the model's
    rotation per translation differs from the body's); ``max_distance`` [m]: the longest
    first tap of the staircase scan (default: twice the spanning distance of the
    central direction, at least 0.1 m); ``candidates`` (static): its scan points;
    ``exact`` (static, default True): each tap's initial twist is solved on the body
    itself (:func:`tapjax.solve_slide`, Newton shooting: the planned tap lands where it
    is planned to, up to the world's errors; slower), False: on the model's table (fast;
    the model's error then adds to the world's).
    Builds the model's table (seconds).  ``ValueError`` naming the option for bad
    concrete input.
    """
    check_body(body)
    check_surface(surface)
    body.require_boundary()
    if not isinstance(contact_model, ContactModel):
        raise TypeError(f"contact_model must be a tapjax.ContactModel, got {type(contact_model).__name__}")
    for name in ("striker", "speed_min", "speed_max", "max_incidence"):
        if not hasattr(device, name):
            raise TypeError(f"device must be a tapjax.Device (it has no {name!r}), got {type(device).__name__}")
    tol = np.asarray(tolerance, dtype=float)
    if tol.shape != (2,) or not np.all(np.isfinite(tol)) or np.any(tol <= 0):
        raise ValueError(f"tolerance must be (position [m], angle [rad]), both finite and > 0, got {tolerance!r}")
    faces, directions, candidates = int(faces), int(directions), int(candidates)
    if faces < 1:
        raise ValueError(f"faces must be an integer >= 1, got {faces}")
    if directions < 1:
        raise ValueError(f"directions must be an integer >= 1, got {directions}")
    if candidates < 16:
        raise ValueError(f"candidates must be an integer >= 16, got {candidates}")
    margin = float(cone_margin)
    if not 0.0 <= margin < 1.0:
        raise ValueError(f"cone_margin must be a relative margin in [0, 1), got {cone_margin!r}")
    model_body, model_surface = equivalent_disk(body, surface)
    table = axisymmetric_table(model_body, model_surface)
    mu_r = float(contact_model.mu_r)
    half = 0.8 * math.atan(mu_r)
    etas = np.linspace(-half, half, directions) if directions > 1 else np.zeros(1)
    # every direction of every face, each with its own K(eta) (one compiled program;
    # correct for any outline, not only a symmetric one)
    all_etas = np.concatenate([etas + 2.0 * math.pi * f / faces for f in range(faces)])
    cone_of = jax.jit(jax.vmap(lambda e: directional_cone(body, model_body, model_surface, contact_model.mu_r, e)))
    raw = cone_of(jnp.asarray(all_etas))
    empty = ~np.isfinite(np.asarray(raw.slope_lo)) | ~np.isfinite(np.asarray(raw.slope_hi))
    if np.any(empty):
        raise ValueError(f"no contact of the outline pushes it along eta = {all_etas[empty].round(4).tolist()} rad "
                         f"(mu_r = {mu_r}): lower directions or faces, or check the outline's symmetry")
    if max_distance is None:
        k0 = directions // 2
        span = float(spanning_distance(jax.tree_util.tree_map(lambda a: a[k0], raw)))
        max_distance = max(0.1, 2.0 * span) if math.isfinite(span) else 0.1
    md = float(max_distance)
    if not (math.isfinite(md) and md > 0):
        raise ValueError(f"max_distance must be finite and > 0 [m], got {max_distance!r}")
    mid, half_width = 0.5 * (raw.slope_lo + raw.slope_hi), 0.5 * (raw.slope_hi - raw.slope_lo) * (1.0 - margin)
    stacked = raw.replace(slope_lo=mid - half_width, slope_hi=mid + half_width)
    dtype = jnp.result_type(float)
    return StaircasePlanner(body, surface, device, contact_model, model_body, model_surface, table, stacked,
                            jnp.asarray(tol, dtype), jnp.asarray(md, dtype), candidates, bool(exact))
