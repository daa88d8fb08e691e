r"""One-tap reachability of any convex body (layer 4; thesis section 4.2, Ch. 2-3).

For a body whose slides are not axisymmetric (a square, a polygon, an ellipse) the
reachable displacements have "no simple characterization" (Ch. 4), so each wanted
displacement is asked separately, as in section 4.2: is there a strike that gives the
initial twist of the slide to it?

1. :func:`tapjax.solve_slide` (the practical-Newton shooting of section 2.2.3 for
   non-axisymmetric bodies) finds the initial twist ``(v0, omega0)`` from orientation
   ``theta0``; when it does not converge the answer is ``not_converged`` -- never a
   guess about the cone from an unconverged twist.
2. The twist is producible by one strike iff ``omega0 / |v0|`` lies in the directed
   ratio set ``K(eta)`` of the outline for the velocity direction ``eta`` (body frame;
   Eqs. 3.4-3.5, :func:`tapjax.in_impact_cone`): otherwise ``outside_impact_cone``.
3. :func:`tapjax.contact_point_mapping` gives the contact for that ratio and
   :func:`tapjax.strike_for_twist` the striker speed and incidence there (Appendix A.2):
   no strike there is ``outside_impact_cone`` too (a ratio on the cone's edge whose mode
   cannot be produced); then the device's incidence and speed limits as for
   :func:`tapjax.one_tap_reachable`.

Steps 1-3 are :func:`tapjax.nominal_tap`; this module orders its outcome into the
reasons of :data:`tapjax.REACH_REASONS` with the solve's failure first.
"""

from __future__ import annotations

import jax.numpy as jnp

from .._core.pytree import pytree_dataclass
from .._core.safe_math import rotate
from .._core.status import RESULTS
from .._core.validation import as_float, check_finite
from .._geometry.body import check_body
from .._impact.cones import directed_ratio_set
from .._impact.contact_model import ContactModel
from .._sliding.integrator import DEFAULT_RTOL
from .._sliding.slide import check_surface
from .reachability import _REASON, _SPEED_SLACK, Reachability, _displacement
from .sensitivity import NominalTap, nominal_tap

__all__ = ["GeneralReachability", "one_tap_reachable_general"]


@pytree_dataclass
class GeneralReachability:
    """Outcome of :func:`one_tap_reachable_general` (world frame).

    reachable : bool; reason : index into :data:`tapjax.REACH_REASONS` (``not_converged``:
        the inverse slide failed, ``solve_status`` says how); solve_status : the
        :func:`tapjax.solve_slide` status (:data:`tapjax.RESULTS`); in_cone : the twist's
        ratio lies in ``K(eta)`` (False when the solve failed); ratio : ``omega0 / |v0|``
        [rad/m] of the solved twist; ratio_set : ``(lower, upper)`` of ``K(eta)`` [rad/m]
        (NaN: no admissible contact for that direction); speed : the striker speed the
        tap needs [m/s] (NaN: none); nominal : the :class:`NominalTap` (twist, contact,
        normal, incidence, speed; NaN where there is no strike).
    """

    reachable: jnp.ndarray
    reason: jnp.ndarray
    solve_status: jnp.ndarray
    in_cone: jnp.ndarray
    ratio: jnp.ndarray
    ratio_set: jnp.ndarray
    speed: jnp.ndarray
    nominal: NominalTap

    why = Reachability.why  # the reason's name (concrete results)


def one_tap_reachable_general(body, surface, device, contact_model, displacement, *, theta0=0.0, tol=1e-9,
                              max_iter=40, rtol=DEFAULT_RTOL, forward: bool = False) -> GeneralReachability:
    """Whether one tap of ``device`` takes ``body`` (any body with an outline: polygons,
    ellipses, disks; at rest at orientation ``theta0`` [rad]) through the world-frame
    ``displacement = (dx, dy, dtheta)`` [m, m, rad] (module docstring: solve, cone,
    strike, device limits; thesis section 4.2).

    ``tol``, ``max_iter``, ``rtol``: the inverse slide's (:func:`tapjax.solve_slide`,
    traced).  ``forward=True`` also runs the planned tap with :func:`tapjax.tap`
    (``nominal.final_pose``: the rest pose of the tap from ``(0, 0, theta0)``; a round
    trip).  ``jit``/``vmap`` over the displacement,
    ``theta0`` and the device's limits; values only (a yes/no answer).  Concrete bad
    input raises ``ValueError`` naming the parameter, traced non-finite input gives
    ``invalid_input``.  Non-axisymmetric solves cost about a second each on a small
    machine (several slides per Newton iteration).
    """
    check_body(body)
    check_surface(surface)
    body.require_boundary()
    for name in ("striker", "speed_min", "speed_max", "deceleration", "max_incidence"):
        if not hasattr(device, name):
            raise TypeError(f"device must be a tapjax.Device (it has no {name!r}), got {type(device).__name__}")
    if not isinstance(contact_model, ContactModel):
        raise TypeError(f"contact_model must be a tapjax.ContactModel, got {type(contact_model).__name__}")
    d = _displacement(displacement)
    theta0 = as_float(theta0).astype(d.dtype)
    check_finite(("theta0",), (theta0,))
    distance = jnp.sqrt(jnp.sum(d[:2] ** 2))
    valid = jnp.all(jnp.isfinite(d)) & jnp.isfinite(theta0) & jnp.isfinite(device.speed_min) & jnp.isfinite(
        device.speed_max)
    moves = distance > 0
    ok = valid & moves
    nom = nominal_tap(body, surface, device.striker, contact_model, distance=jnp.where(ok, distance, 1.0),
                      rotation=jnp.where(ok, d[2], 0.0), direction=jnp.where(ok, jnp.arctan2(d[1], d[0]), 0.0),
                      theta0=jnp.where(valid, theta0, 0.0), deceleration=device.deceleration, tol=tol,
                      max_iter=max_iter, rtol=rtol, forward=forward)
    # nominal_tap's status: the solve's failure first, then unreachable (no contact / strike)
    solved = (nom.status == RESULTS.converged) | (nom.status == RESULTS.unreachable)
    solve_status = jnp.where(solved, RESULTS.converged, nom.status)
    v_body = rotate(nom.twist0[:2], -jnp.where(valid, theta0, 0.0))
    speed0 = jnp.sqrt(jnp.sum(v_body**2))
    ratio = nom.twist0[2] / jnp.where(speed0 > 0, speed0, 1.0)
    kset = directed_ratio_set(body, jnp.arctan2(v_body[1], v_body[0]), contact_model.mu_r)
    tol_k = 1e-12 * (1.0 + jnp.abs(ratio))
    in_k = kset.feasible & (ratio >= kset.lower - tol_k) & (ratio <= kset.upper + tol_k) & (speed0 > 0)
    in_cone = ok & solved & in_k
    strike_ok = in_cone & (nom.status == RESULTS.converged)
    speed = jnp.where(strike_ok, nom.speed, jnp.nan)
    slack = _SPEED_SLACK * device.speed_max
    steep = jnp.abs(nom.incidence) > device.max_incidence * (1.0 + 1e-12)
    reason = jnp.select(
        [~valid, ~moves, ~solved, ~strike_ok, steep, speed < device.speed_min - slack,
         speed > device.speed_max + slack],
        [_REASON["invalid_input"], _REASON["outside_impact_cone"], _REASON["not_converged"],
         _REASON["outside_impact_cone"], _REASON["incidence_limit"], _REASON["below_speed_min"],
         _REASON["above_speed_max"]], _REASON["reachable"])
    return GeneralReachability(reason == 0, reason, solve_status.astype(jnp.int32), in_cone,
                               jnp.where(ok & solved, ratio, jnp.nan), jnp.stack([kset.lower, kset.upper]), speed,
                               nom)
