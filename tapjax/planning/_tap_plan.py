"""The result of a tap planner (layer 4): :class:`Tap` (see
:mod:`tapjax.planning.planners`), and the thesis's default parameter spreads."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .._core.pytree import pytree_dataclass
from .._core.status import RESULTS
from .._core.validation import check_pose
from .reachability import wrap_angle

__all__ = ["Tap", "THESIS_PARAMETER_SD", "resolve_table", "masked_tap", "plan_arguments", "goal_offset"]

#: Default parameter spreads (standard deviations of ``mu``, ``torque_scale``, ``e``) of the
#: expected-distance planner for the thesis's set-up: 3 % and 10 % of mu 0.17 and torque
#: scale 3.64, 0.02 in e -- the run-to-run translation and rotation differences of the
#: aluminium-disk runs A-D of Table 6.8 (predicted from the measured v0: translation
#: difference sd 1-3 %, rotation difference sd 3-14 %).
THESIS_PARAMETER_SD = (0.03 * 0.17, 0.1 * 3.64, 0.02)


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
    taps_left : the taps the plan expects from here (0 done, 1 direct, 2 two-tap, ``k``
        the multi-tap cone, the rounded expected taps to go of the expected-distance
        planner; -1 unknown or failed; None: a Tap made by hand).
    target : the displacement ``(dx, dy, dtheta)`` the tap is planned to make, world frame
        [m, m, rad] (the goal's, or the subgoal's; NaN: no tap).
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
    taps_left: jax.Array = None
    target: jax.Array = None

    @property
    def converged(self):
        return self.status == RESULTS.converged


def resolve_table(table, body, surface, *, direct_ok: bool, hint: str):
    """A planner's ``table`` option: ``True`` builds :func:`tapjax.axisymmetric_table`
    (``ValueError`` with ``hint`` for a body it cannot tabulate), ``False``/``None`` is
    direct integration (``None`` returned; ``ValueError`` unless ``direct_ok``), a table
    is checked against the body and surface and returned."""
    from .._sliding.slide import check_table
    from .._sliding.table import axisymmetric_table, check_tabulable

    if table is True:
        try:
            check_tabulable(body)
        except TypeError as err:
            raise ValueError(f"{err}: {hint}") from None
        return axisymmetric_table(body, surface)
    if table is False or table is None:
        if not direct_ok:
            raise ValueError(f"table=False: {hint}")
        return None
    check_table(table, body, surface)
    return table


def masked_tap(valid, done, ok, failed, twist0, contact, normal, incidence, speed, taps_left, target) -> Tap:
    """The :class:`Tap` of a plan: the strike where one is planned (``ok``, not ``done``,
    ``valid`` input), zeros for ``done``, NaN otherwise; the status ``invalid_input``,
    ``converged`` or ``failed``."""
    status = jnp.select([~valid, done | ok], [RESULTS.invalid_input, RESULTS.converged], failed)
    planned = ok & ~done & valid
    done = done & valid
    nan = jnp.nan
    return Tap(jnp.where(planned, twist0, jnp.where(done, 0.0, nan)), jnp.where(planned, contact, nan),
               jnp.where(planned, normal, nan), jnp.where(planned, incidence, nan),
               jnp.where(planned, speed, jnp.where(done, 0.0, nan)), done, status.astype(jnp.int32),
               jnp.where(done, 0, jnp.where(planned, taps_left, -1)).astype(jnp.int32),
               jnp.where(planned, target, nan))


def plan_arguments(planner, pose, goal, tolerance):
    """A planner call's checked ``(pose, goal, tolerance)``: world poses of shape (3,),
    the tolerance ``(position [m], angle [rad])`` given or the planner's own (concrete
    bad shapes raise ``ValueError`` naming the argument)."""
    pose, goal = check_pose(pose, "pose"), check_pose(goal, "goal")
    tol = planner.tolerance if tolerance is None else jnp.asarray(tolerance, pose.dtype)
    if tol.shape != (2,):
        raise ValueError(f"tolerance must be (position [m], angle [rad]), got shape {tol.shape}")
    return pose, goal, tol


def goal_offset(pose, goal, tol):
    """``(valid, disp, tol, done)`` of a plan (traced): the inputs are finite with a
    positive tolerance; ``goal - pose`` with the rotation wrapped (zero where not valid);
    the tolerance (ones where not valid); the pose is within it of the goal."""
    disp = goal - pose
    disp = disp.at[2].set(wrap_angle(disp[2]))
    valid = jnp.all(jnp.isfinite(pose)) & jnp.all(jnp.isfinite(goal)) & jnp.all(jnp.isfinite(tol)) & jnp.all(tol > 0)
    disp = jnp.where(valid, disp, 0.0)
    tol = jnp.where(valid, tol, 1.0)
    done = (jnp.sqrt(jnp.sum(disp[:2] ** 2)) <= tol[0]) & (jnp.abs(disp[2]) <= tol[1])
    return valid, disp, tol, done
