r"""Tap planners: feedback rules that give the next tap from the current pose (layer 4;
thesis section 7.2).

A planner is made once for a body, surface, device and contact model
(:func:`make_planner`; ``tapjax.planner`` fills in the thesis's aluminium-disk set-up)
and is a jitted callable ``plan(pose, goal) -> Tap``: the world-frame poses ``(x, y,
theta)`` [m, m, rad] of the body now and of the goal.  As in the thesis the rule is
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

Not implemented (they raise ``ValueError`` naming the implemented kinds):
``"conservative-two-tap"`` (7.2.2), ``"multi-tap"`` (7.2.3) and ``"expected-distance"``.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from .._core.pytree import pytree_dataclass
from .._core.status import RESULTS
from .._core.validation import check_pose
from .._sliding.integrator import DEFAULT_RTOL
from .._sliding.slide import check_table
from .._sliding.table import axisymmetric_table, check_tabulable
from ..devices.device import thesis_setup
from .reachability import _search, check_axisymmetric_planning, scale_unit_tap, wrap_angle

__all__ = ["Tap", "make_planner", "planner", "PLANNER_KINDS", "PLANNED_KINDS"]

#: The planners that exist (``make_planner(kind)``).
PLANNER_KINDS = ("exact-two-tap",)
#: Planners of thesis section 7.2 not implemented yet (asking for one raises ``ValueError``).
PLANNED_KINDS = ("conservative-two-tap", "multi-tap", "expected-distance")


@pytree_dataclass
class Tap:
    """The next tap of a plan (:func:`make_planner`).

    twist0 : the initial twist the tap should give, world frame [m/s, m/s, rad/s].
    contact, normal : where to strike, body frame at the current pose [m] (inward unit
        normal).
    incidence : angle of the striker from the inward normal [rad, CCW].
    speed : the striker command, its speed at the contact [m/s].
    done : the pose is already within the tolerance of the goal (then ``twist0 = 0``,
        ``speed = 0`` and the contact, normal and incidence are NaN: no tap).
    status : :data:`tapjax.RESULTS`: ``converged`` (a tap was planned, or done),
        ``unreachable`` (no one-tap or two-tap plan within the device's range: the fields
        are NaN), ``not_converged`` (an inverse solve failed), ``invalid_input``.

    Execute it with ``tapjax.tap(body, surface, device.striker, contact_model, pose=pose,
    contact=t.contact, normal=t.normal, speed=t.speed, incidence=t.incidence)``.
    """

    twist0: jax.Array
    contact: jax.Array
    normal: jax.Array
    incidence: jax.Array
    speed: jax.Array
    done: jax.Array
    status: jax.Array

    @property
    def converged(self):
        return self.status == RESULTS.converged


def _tolerance(tolerance):
    tol = np.asarray(tolerance, dtype=float)
    if tol.shape != (2,) or not np.all(np.isfinite(tol)) or np.any(tol <= 0):
        raise ValueError(f"tolerance must be (position [m], angle [rad]), both finite and > 0, got {tolerance!r}")
    return tol


def make_planner(kind, body, surface, device, contact_model, *, tolerance=(1e-3, math.radians(1.0)), table=True,
                 away: bool = False, cone_margin=1e-3, candidates: int = 48):
    """A planner of ``kind`` for ``body`` on ``surface`` struck by ``device`` (a
    :class:`tapjax.Device`) through ``contact_model``: a jitted ``plan(pose, goal) -> Tap``
    (module docstring for the kinds and options).

    ``pose``, ``goal``: world-frame ``(x, y, theta)`` [m, m, rad], shape (3,) (``jax.vmap``
    the plan for batches).  The plan is a forward computation (no derivatives: its
    choices are discrete).  It never raises on traced input; ``status`` says what
    failed.  Concrete bad arguments to this factory raise ``ValueError``/``TypeError``
    naming them.  The first call compiles (tens of seconds on a small machine); new
    poses and goals do not recompile.
    """
    if kind not in PLANNER_KINDS:
        extra = f" ({kind!r} is not implemented yet)" if kind in PLANNED_KINDS else ""
        raise ValueError(f"kind must be one of the implemented planners {PLANNER_KINDS}, got {kind!r}{extra}; "
                         f"not implemented yet: {PLANNED_KINDS}")
    check_axisymmetric_planning(body, surface, device, contact_model)
    tol = _tolerance(tolerance)
    if table is True:
        try:
            check_tabulable(body)
        except TypeError as err:
            raise ValueError(f"{err}: make the planner with table=False") from None
        tab = axisymmetric_table(body, surface)
    elif table is False or table is None:
        tab = None
    else:
        check_table(table, body, surface)
        tab = table

    def plan(pose, goal):
        pose, goal = check_pose(pose, "pose"), check_pose(goal, "goal")
        disp = goal - pose
        disp = disp.at[2].set(wrap_angle(disp[2]))
        valid = jnp.all(jnp.isfinite(pose)) & jnp.all(jnp.isfinite(goal))
        disp = jnp.where(valid, disp, 0.0)
        done = (jnp.sqrt(jnp.sum(disp[:2] ** 2)) <= tol[0]) & (jnp.abs(disp[2]) <= tol[1])
        found = _search(body, surface, device, contact_model, disp, tab, away, cone_margin, candidates, 1e-10, 40,
                        DEFAULT_RTOL)
        target = found.target
        length = jnp.sqrt(jnp.sum(target[:2] ** 2))
        twist0, contact, normal, incidence, speed = scale_unit_tap(found.unit, length,
                                                                   jnp.arctan2(target[1], target[0]), pose[2])
        ok = (found.direct | found.subgoal.found) & (found.unit.status == RESULTS.converged)
        failed = jnp.where(found.failed_solve, RESULTS.not_converged, RESULTS.unreachable)
        status = jnp.select([~valid, done | ok], [RESULTS.invalid_input, RESULTS.converged], failed)
        planned = ok & ~done & valid
        nan = jnp.nan
        return Tap(jnp.where(planned, twist0, jnp.where(done, 0.0, nan)), jnp.where(planned, contact, nan),
                   jnp.where(planned, normal, nan), jnp.where(planned, incidence, nan),
                   jnp.where(planned, speed, jnp.where(done, 0.0, nan)), done & valid, status.astype(jnp.int32))

    return jax.jit(plan)


def planner(kind, body=None, surface=None, device=None, contact_model=None, **options):
    """A tap planner: a jitted ``plan(pose, goal) -> Tap`` (world-frame ``(x, y, theta)``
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
