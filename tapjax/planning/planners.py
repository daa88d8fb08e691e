r"""Tap planners: feedback rules that give the next tap from the current pose (layer 4;
thesis section 7.2).

A planner is made once for a body, surface, device and contact model
(:func:`make_planner`; ``tapjax.planner`` fills in the thesis's aluminium-disk set-up)
and is a callable pytree ``plan(pose, goal, tolerance=None) -> Tap``: the world-frame
poses ``(x, y, theta)`` [m, m, rad] of the body now and of the goal; a tolerance given
replaces the planner's (traced: no recompilation).  As in the thesis the rule is
applied again after every tap (replanning), so a plan is only ever its first tap.

Implemented kinds
-----------------
``"exact-two-tap"`` (section 7.2.1, Fig. 7.3): no error model.  If the goal is reachable
in one tap (:func:`~tapjax.planning.reachability.one_tap_reachable`: inside the impact
cone and the device's speed range) that tap is planned; otherwise the first tap of the
two-tap plan through the closest feasible subgoal
(:func:`~tapjax.planning.reachability.two_tap_subgoal`).  Options: ``tolerance = (position
[m], angle [rad])`` (default 1 mm and 1 deg, the thesis's accuracy): a pose within it of
the goal is ``done``; ``away`` (first taps away from the goal too; default False, the
thesis's experiments tapped towards it), ``cone_margin``, ``candidates`` (see
:func:`two_tap_subgoal`); ``table`` (default True: the solves and slides on
:func:`tapjax.axisymmetric_table`, about 1e-8 relative, built once here; a table already
built for this body and surface is used as it is; False: direct integration, needed for
rings, much slower).

``"conservative-two-tap"`` (7.2.2, Eq. 7.2), ``"multi-tap"`` (7.2.3, Eq. 7.3, the cone
sequence of Figs. 7.9-7.12) and ``"expected-distance"`` (beyond the thesis: each tap
minimises the expected number of taps to go -- a value table over the goal-centred
distance and rotation, by value iteration -- under the linearised error propagation of
:func:`tapjax.tap_sensitivity`; ``lookahead="two-tap"``: the probability of missing the
tolerance within two taps, the first version) are in
:mod:`tapjax.planning.error_planners` (their derivations there).  Their options:
``tolerance``, ``away`` (default True: taps away from the goal allowed, as in the thesis's
third experiment), ``cone_margin``, ``table``; ``rotation_error`` (the error model's
constant: ``e_theta`` of Eq. 7.2, dimensionless, default 0.25; ``e_x`` of Eq. 7.3 [rad/m],
default 0.1 deg/mm -- about twice the rotation spread per translation of Table 6.8's
aluminium-disk runs), ``levels`` (multi-tap cones built, default 12), ``points`` (its u
grid, default 161), ``candidates`` (tap lengths per direction of the expected-distance
planner, default 24; x1 grid of the conservative one: 8 times that), ``parameter_sd``
(expected-distance: standard deviations of ``(mu, torque_scale, e)``, default the
spreads of :data:`THESIS_PARAMETER_SD`), ``lookahead`` (expected-distance: ``"value"``,
the default, or ``"two-tap"``), ``value_points`` (its value table's distance and
rotation nodes, default ``(49, 61)``), ``value_extent`` (the table's ``(distance [m],
rotation [rad])`` range, default twice the longest tap and four times the largest
rotation of one tap), ``horizon`` (the value's cap [taps], default 12), ``tap_cost``
(``lookahead="two-tap"``: the miss probability one extra tap is worth, default 0.01).  They are pytrees
(:class:`~tapjax.planning.error_planners.ErrorPlanner`) called as ``plan(pose, goal,
tolerance=None)``: a new tolerance is traced (no recompilation).  The expected-distance
value table is built for the planner's tolerance and its cone, device and
``parameter_sd``: called with another tolerance it plans that call by the two-tap rule
(``lookahead="two-tap"``) in the same compiled program, and ``plan.with_tolerance(tol)``
rebuilds the table for a new tolerance; a planner whose device, cone or parameter spread
is replaced (``plan.replace(...)``) keeps its old table -- make a new planner instead.

Every ``Tap`` carries ``taps_left``: the taps the plan expects to need from this pose
(0 done, 1 the goal directly, 2 a two-tap plan, ``k`` the multi-tap cone, the rounded
expected taps to go of the expected-distance value rule, ``-1`` unknown or failed);
:func:`tapjax.simulate_positioning` counts a *replan* where it does not fall by one per
tap.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from .._core.pytree import pytree_dataclass
from .._core.status import RESULTS
from .._sliding.integrator import DEFAULT_RTOL
from ..devices.device import thesis_setup
from ._tap_plan import THESIS_PARAMETER_SD, Tap, goal_offset, masked_tap, plan_arguments, resolve_table
from .error_planners import make_error_planner
from .reachability import _search, check_axisymmetric_planning, scale_unit_tap

__all__ = ["Tap", "ExactTwoTapPlanner", "make_planner", "planner", "PLANNER_KINDS", "PLANNED_KINDS", "THESIS_PARAMETER_SD"]

#: The planners that exist (``make_planner(kind)``).
PLANNER_KINDS = ("exact-two-tap", "conservative-two-tap", "multi-tap", "expected-distance")
#: Planners of thesis section 7.2 not implemented yet (none left).
PLANNED_KINDS = ()



def _tolerance(tolerance):
    tol = np.asarray(tolerance, dtype=float)
    if tol.shape != (2,) or not np.all(np.isfinite(tol)) or np.any(tol <= 0):
        raise ValueError(f"tolerance must be (position [m], angle [rad]), both finite and > 0, got {tolerance!r}")
    return tol


def make_planner(kind, body, surface, device, contact_model, *, tolerance=(1e-3, math.radians(1.0)), table=True,
                 away=None, cone_margin=1e-3, candidates=None, **options):
    """A planner of ``kind`` for ``body`` on ``surface`` struck by ``device`` (a
    :class:`tapjax.Device`) through ``contact_model``: a callable pytree ``plan(pose, goal,
    tolerance=None) -> Tap`` (module docstring for the kinds and options).

    ``pose``, ``goal``: world-frame ``(x, y, theta)`` [m, m, rad], shape (3,) (``jax.vmap``
    the plan for batches).  The plan is a forward computation (no derivatives: its
    choices are discrete).  It never raises on traced input; ``status`` says what
    failed.  Concrete bad arguments to this factory raise ``ValueError``/``TypeError``
    naming them.  The first call compiles (tens of seconds on a small machine); new
    poses and goals do not recompile.
    """
    if kind not in PLANNER_KINDS:
        raise ValueError(f"kind must be one of the planners {PLANNER_KINDS}, got {kind!r}")
    check_axisymmetric_planning(body, surface, device, contact_model)
    tol = _tolerance(tolerance)
    if not 0.0 <= float(cone_margin) < 1.0:
        raise ValueError(f"cone_margin must be a relative margin in [0, 1), got {cone_margin!r}")
    if kind != "exact-two-tap":
        return make_error_planner(kind, body, surface, device, contact_model, tolerance=tol, table=table,
                                  away=True if away is None else bool(away), cone_margin=cone_margin,
                                  candidates=24 if candidates is None else candidates, **options)
    if options:
        raise ValueError(f"unknown options for kind 'exact-two-tap': {sorted(options)}")
    away = False if away is None else bool(away)
    candidates = 48 if candidates is None else int(candidates)
    tab = resolve_table(table, body, surface, direct_ok=True, hint="make the planner with table=False")

    dtype = jnp.result_type(float)
    return ExactTwoTapPlanner(body, surface, device, contact_model, tab, jnp.asarray(tol, dtype),
                              jnp.asarray(float(cone_margin), dtype), away, candidates)


@pytree_dataclass(static=("away", "candidates"))
class ExactTwoTapPlanner:
    """The exact two-tap planner (section 7.2.1; made by :func:`make_planner`): ``plan(pose,
    goal, tolerance=None) -> Tap``.  A pytree like
    :class:`~tapjax.planning.error_planners.ErrorPlanner`: its numbers (the tolerance,
    the cone margin, the physics) are leaves of one compiled program, so a new
    tolerance, or a planner made for other physical values, does not recompile."""

    body: object
    surface: object
    device: object
    contact_model: object
    table: object
    tolerance: jax.Array
    cone_margin: jax.Array
    away: bool = False
    candidates: int = 48

    def __call__(self, pose, goal, tolerance=None):
        return _plan_exact(self, *plan_arguments(self, pose, goal, tolerance))


@jax.jit
def _plan_exact(P, pose, goal, tol):
    valid, disp, tol, done = goal_offset(pose, goal, tol)
    found = _search(P.body, P.surface, P.device, P.contact_model, disp, P.table, P.away, P.cone_margin,
                    P.candidates, 1e-10, 40, DEFAULT_RTOL)
    target = found.target
    length = jnp.sqrt(jnp.sum(target[:2] ** 2))
    twist0, contact, normal, incidence, speed = scale_unit_tap(found.unit, length, jnp.arctan2(target[1], target[0]),
                                                               pose[2])
    ok = (found.direct | found.subgoal.found) & (found.unit.status == RESULTS.converged)
    failed = jnp.where(found.failed_solve, RESULTS.not_converged, RESULTS.unreachable)
    return masked_tap(valid, done, ok, failed, twist0, contact, normal, incidence, speed,
                      jnp.where(found.direct, 1, 2), target)


def planner(kind, body=None, surface=None, device=None, contact_model=None, **options):
    """A tap planner: a callable pytree ``plan(pose, goal, tolerance=None) -> Tap`` (world-frame ``(x, y, theta)``
    poses [m, m, rad]; see :func:`tapjax.make_planner` for the kinds and ``options``).

    Each of ``body``, ``surface``, ``device``, ``contact_model`` left out is taken from the
    thesis's aluminium-disk positioning set-up (:func:`tapjax.thesis_setup`, section 7.1:
    the 48 mm / 245.5 g disk on formica, mu 0.17, torque scale 3.64, the 113.8 g rod
    tapper, e 0.86).

    Example::

        plan = tapjax.planner("exact-two-tap")
        t = plan(jnp.zeros(3), jnp.array([0.01, 0.0, jnp.deg2rad(10.0)]))
        t.speed, t.contact, t.normal, t.incidence, t.done, t.status
    """
    if None in (body, surface, device, contact_model):
        setup = thesis_setup()
        body = setup.body if body is None else body
        surface = setup.surface if surface is None else surface
        device = setup.device if device is None else device
        contact_model = setup.contact_model if contact_model is None else contact_model
    return make_planner(kind, body, surface, device, contact_model, **options)
