r"""Sensitivity of a tap to the striker and to the physical parameters (layer 4; thesis
section 7.3.2, Eqs. 7.4-7.24, Fig. 7.16-7.18).

A *tap* is given, as in the thesis, by the displacement it should produce: a distance
along a world direction and a rotation.  :func:`nominal_tap` finds the strike that
produces it -- :func:`tapjax.solve_slide` for the initial twist,
:func:`tapjax.contact_point_mapping` for the boundary point whose impulse gives that
twist's spin-to-speed ratio, :func:`tapjax.strike_for_twist` for the striker's speed and
angle of incidence there.  :func:`offset_tap` is the tap of a striker *displaced* from
that nominal setting, and :func:`tap_sensitivity` its Jacobian by ``jax.jacfwd`` through
the whole tap (geometry of the displaced striker, impact, slide).

The striker (Fig. 7.16, re-derived)
-----------------------------------
The striker's tip is a ball of radius ``r`` (``tip_radius``); at the nominal contact its
centre sits at ``c0 = p0 - r n0`` (``p0`` the contact point, ``n0`` the inward normal,
body frame) and it moves along ``d = rotate(n0, beta)``.  The striker parameters are

* ``i`` [m]: offset of the striker along the *outward* nominal normal ``-n0`` (``i > 0``:
  further from the object, a longer travel);
* ``j`` [m]: offset along ``rotate(n0, +90 deg)``, the side a positive angle of incidence
  tilts the striker's velocity to;
* ``beta`` [rad]: the striker's angle, counter-clockwise from the nominal inward normal
  (the device turns about the tip centre ``c0``);
* ``v_s0`` [m/s]: the striker's speed where it would nominally touch the object.

The offset tip centre ``c0 + i (-n0) + j rot90(n0)`` moves along ``d`` until it touches the
body (for a circle of radius ``R`` this is where ``|c| = R + r``): the contact point and
its normal move, the normal turns by ``upsilon`` and the angle of incidence relative to
the actual normal is ``beta - upsilon``.  To first order, for a circle,
``upsilon = -(j + i tan beta) / (R + r)`` (Eq. 7.4 up to the orientation of ``j``) and the
extra travel is ``i / cos beta``.  Friction in the striker's bearings decelerates it at
the constant ``k`` (``deceleration`` [m/s^2]): it arrives with ``sqrt(v_s0^2 - 2 k
travel)``, whose linearisation is Eqs. 7.17-7.18's ``v_s0 - k x / v_s0``.

Units
-----
``striker`` is the SI Jacobian, world frame: ``d(x, y, theta)`` [m, m, rad] per ``d(i, j,
beta, v_s0)`` [m, m, rad, m/s].  ``striker_thesis`` is the thesis's convention (section
7.3.3): millimetres, degrees and millimetres per second "taken to be equivalent", with
``(x, y)`` in the *tap frame* (``x`` along the nominal translation, Eqs. 7.6-7.8); its
spectral norm is ``norm`` (the thesis's "norm": the largest singular value reproduces
its printed 0.468 and 0.246 from its printed matrices).  ``physical`` is the SI world-frame
Jacobian with respect to ``(mu, torque_scale, e, mu_r)`` at the nominal striker setting.
"""

from __future__ import annotations

import math

import jax
import numpy as np
import jax.numpy as jnp

from .._core.pytree import pytree_dataclass
from .._core.safe_math import cross2, perp, rotate, safe_norm
from .._core.status import RESULTS, check_status, first_failure
from .._core.validation import as_float, concrete, scalar
from .._geometry.body import check_body
from .._impact.cones import contact_point_mapping
from .._impact.contact_model import ContactModel
from .._impact.inverse import strike_for_twist
from .._impact.strike import strike
from .._impact.striker import check_striker
from .._sliding.integrator import DEFAULT_RTOL
from .._sliding.inverse import solve_slide
from .._sliding.slide import check_surface, slide
from .._sliding.table import axisymmetric_table
from .._tap.tap import tap
from ._striker_geometry import tip_contact

__all__ = ["NominalTap", "OffsetTap", "TapSensitivity", "PoseUncertainty", "ChainSensitivity", "central_impact_sensitivity", "nominal_tap", "offset_tap",
           "tap_sensitivity", "pose_uncertainty", "thesis_units", "STRIKER_PARAMETERS", "PHYSICAL_PARAMETERS"]

#: Columns of the striker Jacobian and of the physical-parameter Jacobian.
STRIKER_PARAMETERS = ("i", "j", "beta", "v_s0")
PHYSICAL_PARAMETERS = ("mu", "torque_scale", "e", "mu_r")

_DEG = 180.0 / math.pi


@pytree_dataclass
class NominalTap:
    """The strike that produces a wanted displacement (:func:`nominal_tap`).

    twist0 : initial twist of the slide, world frame [m/s, m/s, rad/s].
    s, contact, normal : boundary parameter, contact point [m] and inward unit normal of
        the nominal contact, body frame.
    speed, incidence : the striker's speed [m/s] and angle of incidence [rad, CCW from the
        inward normal] (``v_s0`` and ``beta_0``).
    mode : the impact mode (:data:`tapjax.IMPACT_MODES`).
    pose : the body's world pose before the tap ``(0, 0, theta0)``; ``direction`` the world
        angle of the wanted translation [rad]; ``target`` the wanted displacement.
    tip_radius [m], deceleration [m/s^2] : the striker device (Fig. 7.16, Eq. 7.17).
    final_pose : the pose the nominal tap reaches (forward :func:`tapjax.tap`).
    status : :data:`tapjax.RESULTS` (the inverse slide's, ``unreachable`` when no contact
        or strike produces the twist, then the forward tap's).
    """

    twist0: jax.Array
    s: jax.Array
    contact: jax.Array
    normal: jax.Array
    speed: jax.Array
    incidence: jax.Array
    mode: jax.Array
    pose: jax.Array
    direction: jax.Array
    target: jax.Array
    tip_radius: jax.Array
    deceleration: jax.Array
    final_pose: jax.Array
    status: jax.Array

    @property
    def converged(self):
        return self.status == RESULTS.converged


@pytree_dataclass
class OffsetTap:
    """A tap by a striker displaced from its nominal setting (:func:`offset_tap`).

    final_pose : world pose at rest [m, m, rad]; contact, normal : where the displaced
    striker touched (body frame); speed, incidence : its speed at the contact [m/s] and
    its angle from the actual normal [rad]; travel : extra distance it moved before the
    contact [m]; status : :data:`tapjax.RESULTS` (``unreachable``: the tip left the struck
    edge of a polygon or stopped before reaching the body).
    """

    final_pose: jax.Array
    contact: jax.Array
    normal: jax.Array
    speed: jax.Array
    incidence: jax.Array
    travel: jax.Array
    status: jax.Array

    @property
    def converged(self):
        return self.status == RESULTS.converged


@pytree_dataclass
class TapSensitivity:
    """Outcome of :func:`tap_sensitivity` (see the module docstring for frames and units).

    striker : (3, 4) ``d(x, y, theta) / d(i, j, beta, v_s0)``, SI, world frame.
    striker_thesis : (3, 4) the same in mm, mm, deg per mm, mm, deg, mm/s, tap frame.
    norm : spectral norm of ``striker_thesis`` (the thesis's ``||J||``, Fig. 7.18).
    physical : (3, 4) ``d(x, y, theta) / d(mu, torque_scale, e, mu_r)``, SI, world frame
        (NaN when not asked for).
    nominal : the :class:`NominalTap`.
    status : :data:`tapjax.RESULTS`: the nominal tap's, then ``nonfinite`` for a
        non-finite Jacobian.
    """

    striker: jax.Array
    striker_thesis: jax.Array
    norm: jax.Array
    physical: jax.Array
    nominal: NominalTap
    status: jax.Array

    @property
    def converged(self):
        return self.status == RESULTS.converged


@pytree_dataclass
class PoseUncertainty:
    """Linearised uncertainty of the final pose (:func:`pose_uncertainty`).

    covariance : (3, 3) of ``(x, y, theta)`` [m^2, m^2 rad, rad^2] (or the units of the
        Jacobian given).
    axes : (2,) standard deviations along the principal axes of the ``(x, y)`` block,
        largest first (the 1-sigma error ellipse); angle : the world angle of the first
        axis [rad]; sigma_theta : standard deviation of the rotation.
    """

    covariance: jax.Array
    axes: jax.Array
    angle: jax.Array
    sigma_theta: jax.Array


def _check_model(contact_model):
    if not isinstance(contact_model, ContactModel):
        raise TypeError(f"contact_model must be a tapjax.ContactModel, got {type(contact_model).__name__}")


def _checked_scalar(name, value, low=None, strict=True, unit=""):
    return scalar(name, value, low=low, strict=strict, unit=unit)


def nominal_tap(body, surface, striker, contact_model, *, distance, rotation, direction=0.0, theta0=0.0,
                tip_radius=0.0, deceleration=0.0, table=None, tol=1e-10, max_iter=40, rtol=DEFAULT_RTOL,
                forward: bool = True, throw: bool = False) -> NominalTap:
    """The strike that slides ``body`` (at rest at ``(0, 0, theta0)``) ``distance`` [m]
    along the world direction ``direction`` [rad] while it turns by ``rotation`` [rad].

    Chain: :func:`tapjax.solve_slide` (on ``table`` when given: disks and annuli) for
    the initial twist; :func:`tapjax.contact_point_mapping` for the boundary point whose
    impulse gives its ratio ``omega0 / |v0|`` inside the friction cone of
    ``contact_model.mu_r``; :func:`tapjax.strike_for_twist` for the striker's speed and
    angle there.  ``tip_radius`` [m] and ``deceleration`` [m/s^2] describe the striker
    device (they matter only for :func:`offset_tap`).  ``forward=False`` skips the forward
    tap (``final_pose`` NaN; for callers that need only the strike: the planners).

    Returns a :class:`NominalTap`; ``status`` says which step failed (``unreachable``: no
    contact or strike gives the twist), ``throw=True`` raises instead.  ``jit``/``vmap``
    (concrete bad input raises ``ValueError`` naming the parameter); no derivatives are
    taken through it by :func:`tap_sensitivity` (the Jacobian is that of the forward tap
    at this setting).
    """
    check_body(body)
    check_surface(surface)
    check_striker(striker)
    _check_model(contact_model)
    body.require_boundary()
    distance = _checked_scalar("distance", distance, low=0.0, unit=" m")
    rotation = _checked_scalar("rotation", rotation)
    direction = _checked_scalar("direction", direction)
    theta0 = _checked_scalar("theta0", theta0)
    tip_radius = _checked_scalar("tip_radius", tip_radius, low=0.0, strict=False, unit=" m")
    deceleration = _checked_scalar("deceleration", deceleration, low=0.0, strict=False, unit=" m/s^2")
    dtype = jnp.result_type(distance, rotation, direction, theta0)
    target = jnp.stack([distance * jnp.cos(direction), distance * jnp.sin(direction), rotation]).astype(dtype)
    sol = solve_slide(body, surface, target, theta0, table=table, tol=tol, max_iter=max_iter, rtol=rtol)
    tw = sol.twist0
    pose = jnp.stack([jnp.zeros_like(theta0), jnp.zeros_like(theta0), theta0]).astype(dtype)
    choice, setting, feasible = strike_for_slide(body, striker, contact_model, tw, theta0)
    # NaN settings (no strike) are replaced by a harmless one so that concrete checks
    # downstream do not fire; the result is flagged and NaN below
    safe_point = jnp.where(feasible, choice.point, jnp.stack([-body.extent, jnp.zeros_like(body.extent)]))
    safe_normal = jnp.where(feasible, choice.normal, jnp.array([1.0, 0.0], dtype))
    safe_speed = jnp.where(feasible, setting.speed, 1.0)
    safe_inc = jnp.where(feasible, setting.incidence, 0.0)
    if forward:
        moved = _tap_pose(body, surface, striker, contact_model, pose, safe_point, safe_normal, safe_speed, safe_inc,
                          table, rtol)
    else:
        moved = _Moved(jnp.full(3, jnp.nan, dtype), jnp.asarray(RESULTS.converged, jnp.int32))
    status = first_failure((sol.status != RESULTS.converged, sol.status),
                           (~feasible, RESULTS.unreachable),
                           (moved.status != RESULTS.converged, moved.status))
    nan = jnp.nan
    out = NominalTap(tw, jnp.where(feasible, choice.s, nan), jnp.where(feasible, choice.point, nan),
                     jnp.where(feasible, choice.normal, nan), setting.speed, setting.incidence, setting.mode, pose,
                     direction, target, tip_radius, deceleration, jnp.where(feasible, moved.final_pose, nan), status)
    check_status(out.status, throw, "nominal_tap: no strike produces the wanted displacement")
    return out


def strike_for_slide(body, striker, contact_model, twist0, theta0):
    """The strike on ``body``'s outline that starts a slide with the world-frame twist
    ``twist0`` from orientation ``theta0`` [rad]: :func:`tapjax.contact_point_mapping`
    for the contact whose impulse gives the twist's ratio ``omega0 / |v0|`` in the
    friction cone of ``contact_model.mu_r``, then :func:`tapjax.strike_for_twist` there.
    Returns ``(choice, setting, feasible)`` (the contact choice, body frame; the striker
    setting; whether both exist -- where not, the setting is that of a harmless central
    strike and must not be used).  Shared by :func:`nominal_tap` and the planners that
    solve the slide on a model of the body (:class:`tapjax.StaircasePlanner`)."""
    dtype = twist0.dtype
    pose = jnp.stack([jnp.zeros_like(theta0), jnp.zeros_like(theta0), theta0]).astype(dtype)
    v_body = rotate(twist0[:2], -theta0)
    eta = jnp.arctan2(v_body[1], v_body[0])
    ratio = twist0[2] / safe_norm(twist0[:2])
    choice = contact_point_mapping(body, ratio, eta, contact_model.mu_r)
    default_point = jnp.stack([-body.extent, jnp.zeros_like(body.extent)]).astype(dtype)
    found = choice.found & jnp.all(jnp.isfinite(choice.point))
    setting = strike_for_twist(body, striker, contact=jnp.where(found, choice.point, default_point),
                               normal=jnp.where(found, choice.normal, jnp.array([1.0, 0.0], dtype)), twist=twist0,
                               pose=pose, contact_model=contact_model, rtol=1e-7)
    return choice, setting, found & setting.feasible


@pytree_dataclass
class _Moved:
    final_pose: jax.Array
    status: jax.Array


def _tap_pose(body, surface, striker, contact_model, pose, contact, normal, speed, incidence, table, rtol):
    """The final pose of a tap: :func:`tapjax.tap`, or the strike and a table lookup."""
    if table is None:
        t = tap(body, surface, striker, contact_model, pose=pose, contact=contact, normal=normal, speed=speed,
                incidence=incidence, rtol=rtol)
        return _Moved(t.final_pose, t.status)
    hit = strike(body, striker, contact=contact, normal=normal, speed=speed, incidence=incidence,
                 contact_model=contact_model, pose=pose)
    moved = slide(body, surface, hit.twist, pose[2], table=table)
    status = first_failure((hit.status != RESULTS.converged, hit.status),
                           (moved.status != RESULTS.converged, moved.status))
    return _Moved(pose + moved.displacement, status)


def offset_tap(body, surface, striker, contact_model, nominal: NominalTap, deviation, *, table=None,
               rtol=DEFAULT_RTOL) -> OffsetTap:
    """The tap of the striker of ``nominal`` displaced by ``deviation = (i, j, dbeta,
    dv)`` [m, m, rad, m/s] (offsets along the outward normal and along ``rotate(n0, 90
    deg)``, the change of its angle and of its speed; module docstring, Fig. 7.16).

    The tip's first contact with the body is found on the body's boundary (Newton on the
    boundary parameter and the travel, implicit derivatives); the striker arrives with
    ``sqrt(v^2 - 2 k travel)`` at the angle ``beta - upsilon`` from the actual normal; then
    :func:`tapjax.tap` (or the strike and a lookup in ``table``).  ``jit``, ``vmap``,
    ``jacfwd`` (with respect to ``deviation``, and the body, surface and contact model
    leaves).  Never raises on traced input: ``status`` is ``unreachable`` where the tip
    leaves the struck edge of a polygon or stops before it reaches the body.
    """
    dev = as_float(deviation)
    if dev.shape != (4,):
        raise ValueError(f"deviation must have shape (4,) = (i, j, dbeta, dv) [m, m, rad, m/s], got {dev.shape}")
    n0, p0 = nominal.normal, nominal.contact
    r, k = nominal.tip_radius, nominal.deceleration
    beta = nominal.incidence + dev[2]
    v = nominal.speed + dev[3]
    c_start = p0 - r * n0 - dev[0] * n0 + dev[1] * perp(n0)
    d = rotate(n0, beta)
    point, normal, travel, _, ok = tip_contact(body, nominal.s, c_start, d, r)
    v2 = v * v - 2.0 * k * travel
    arrives = v2 > 0
    speed = jnp.sqrt(jnp.where(arrives, v2, 1.0))
    incidence = jnp.arctan2(cross2(normal, d), jnp.sum(normal * d))
    valid = ok & arrives & (v > 0) & (jnp.abs(incidence) < jnp.pi / 2)
    safe_speed = jnp.where(valid, speed, nominal.speed)
    safe_inc = jnp.where(valid, incidence, nominal.incidence)
    safe_point = jnp.where(valid, point, jnp.stack([-body.extent, jnp.zeros_like(body.extent)]))
    safe_normal = jnp.where(valid, normal, jnp.array([1.0, 0.0], safe_point.dtype))
    moved = _tap_pose(body, surface, striker, contact_model, nominal.pose, safe_point, safe_normal, safe_speed,
                      safe_inc, table, rtol)
    status = first_failure((~valid, RESULTS.unreachable), (moved.status != RESULTS.converged, moved.status))
    nan = jnp.nan
    return OffsetTap(jnp.where(valid, moved.final_pose, nan), point, normal, jnp.where(valid, speed, nan),
                     jnp.where(valid, incidence, nan), travel, status)


def thesis_units(jacobian, direction=0.0):
    """A striker Jacobian (3, 4) from SI world frame to the thesis's units and tap frame:
    mm, mm, deg per mm, mm, deg, mm/s, ``x`` along the world direction ``direction``."""
    J = as_float(jacobian)
    c, s = jnp.cos(direction), jnp.sin(direction)
    rot = jnp.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]], dtype=J.dtype)
    out = jnp.array([1e3, 1e3, _DEG], dtype=J.dtype)
    inp = jnp.array([1e3, 1e3, _DEG, 1e3], dtype=J.dtype)
    return out[:, None] * (rot @ J) / inp[None, :]


def tap_sensitivity(body, surface, striker, contact_model, *, distance, rotation, direction=0.0, theta0=0.0,
                    tip_radius=0.0, deceleration=0.0, table=None, physical: bool = True, tol=1e-10, max_iter=40,
                    rtol=DEFAULT_RTOL, throw: bool = False) -> TapSensitivity:
    """Jacobian of a tap's final pose with respect to the striker parameters ``(i, j,
    beta, v_s0)`` and the physical parameters ``(mu, torque_scale, e, mu_r)`` (thesis
    Eq. 7.9), at the strike that produces ``distance`` [m] along ``direction`` [rad] with
    ``rotation`` [rad] from the pose ``(0, 0, theta0)`` (:func:`nominal_tap`).

    All of it is ``jax.jacfwd`` through :func:`offset_tap` (striker geometry, impact,
    slide) at zero deviation -- the thesis assembled it by hand (Eqs. 7.10-7.22) with the
    displacement part estimated numerically.  ``table`` (an
    :func:`tapjax.axisymmetric_table` of this body and surface) runs the inverse and the
    slides on the table (disks and annuli; about 1e-8 relative), the fast path for grids;
    with ``physical=True`` the table is then rebuilt inside the derivative so that the
    ``mu`` and torque-scale columns see it change.  ``physical=False`` skips those
    columns (NaN).

    Frames and units: see :class:`TapSensitivity` and the module docstring.  ``jit`` and
    ``vmap`` over ``distance``, ``rotation``, ``direction``, ``theta0`` and the physical
    values (all traced: new values do not recompile).  Failure: ``status``
    (``unreachable`` when no strike produces the tap, the nominal tap's statuses,
    ``nonfinite``); ``throw=True`` raises.  Concrete bad input raises ``ValueError``
    naming the parameter.

    Example (the aluminium disk of section 7.3.2, rod striker)::

        body, surf = tapjax.disk(0.048, 0.2455), tapjax.Surface(0.17, torque_scale=3.64)
        sens = tapjax.tap_sensitivity(body, surf, tapjax.Striker.rod(0.1138),
                                      tapjax.ContactModel(0.5, 0.86), distance=0.02,
                                      rotation=jnp.deg2rad(6.0), tip_radius=0.0055,
                                      deceleration=0.6)
        sens.striker_thesis, sens.norm
    """
    nom = nominal_tap(body, surface, striker, contact_model, distance=distance, rotation=rotation,
                      direction=direction, theta0=theta0, tip_radius=tip_radius, deceleration=deceleration,
                      table=table, tol=tol, max_iter=max_iter, rtol=rtol)
    zero = jnp.zeros(4, nom.target.dtype)

    def pose_of(dev):
        return offset_tap(body, surface, striker, contact_model, nom, dev, table=table, rtol=rtol).final_pose

    J = jax.jacfwd(pose_of)(zero)
    if physical:
        p0 = jnp.stack([surface.mu, surface.torque_scale, contact_model.e, contact_model.mu_r]).astype(zero.dtype)

        def pose_of_params(p):
            surf = surface.replace(mu=p[0], torque_scale=p[1])
            model = contact_model.replace(e=p[2], mu_r=p[3])
            tab = None if table is None else axisymmetric_table(body, surf)
            return offset_tap(body, surf, striker, model, nom, zero, table=tab, rtol=rtol).final_pose

        Jp = jax.jacfwd(pose_of_params)(p0)
    else:
        Jp = jnp.full((3, 4), jnp.nan, zero.dtype)
    finite = jnp.all(jnp.isfinite(J)) & (jnp.all(jnp.isfinite(Jp)) | (not physical))
    status = first_failure((nom.status != RESULTS.converged, nom.status), (~finite, RESULTS.nonfinite))
    good = status == RESULTS.converged
    J = jnp.where(good, J, jnp.nan)
    Jp = jnp.where(good, Jp, jnp.nan)
    Jt = thesis_units(J, nom.direction)
    norm = jnp.where(good, jnp.linalg.norm(jnp.where(good, Jt, 0.0), 2), jnp.nan)
    out = TapSensitivity(J, Jt, norm, Jp, nom, status)
    check_status(out.status, throw, "tap_sensitivity: the nominal tap or its Jacobian failed")
    return out


def pose_uncertainty(jacobian, covariance) -> PoseUncertainty:
    """Linearised covariance of the final pose, ``J C J^T``, and its error ellipse.

    ``jacobian`` (3, p) -- e.g. ``TapSensitivity.physical`` (for ``covariance`` of
    ``(mu, torque_scale, e, mu_r)``, e.g. from a fit) or ``.striker`` (for striker errors)
    -- and ``covariance`` (p, p) or a vector of p variances.  Returns
    :class:`PoseUncertainty`.  Plain ``jax.numpy``: ``jit``/``vmap``/``grad``.
    """
    J = as_float(jacobian)
    C = as_float(covariance)
    if J.ndim != 2 or J.shape[0] != 3:
        raise ValueError(f"jacobian must have shape (3, p), got {J.shape}")
    if C.ndim == 1:
        C = jnp.diag(C)
    if C.shape != (J.shape[1], J.shape[1]):
        raise ValueError(f"covariance must have shape ({J.shape[1]}, {J.shape[1]}) or ({J.shape[1]},) to match the "
                         f"jacobian, got {C.shape}")
    cc = concrete(C)
    if cc is not None:
        if not np.all(np.isfinite(cc)) or np.any(np.linalg.eigvalsh(0.5 * (cc + cc.T)) < -1e-12 * np.abs(cc).max()):
            raise ValueError("covariance must be finite, symmetric and positive semi-definite")
    S = J @ C @ J.T
    S = 0.5 * (S + S.T)
    a, b, c = S[0, 0], S[1, 1], S[0, 1]
    mean, half = 0.5 * (a + b), jnp.sqrt(0.25 * (a - b) ** 2 + c * c)
    axes = jnp.sqrt(jnp.maximum(jnp.stack([mean + half, mean - half]), 0.0))
    angle = 0.5 * jnp.arctan2(2 * c, a - b)
    return PoseUncertainty(S, axes, angle, jnp.sqrt(jnp.maximum(S[2, 2], 0.0)))


@pytree_dataclass
class ChainSensitivity:
    """Outcome of :func:`central_impact_sensitivity`: ``striker`` (3, 4) SI in the tap
    frame, ``striker_thesis`` (mm, deg, mm/s), ``norm`` (spectral, thesis units), the
    nominal ``speed`` [m/s] and ``incidence`` [rad] of the striker, the impulse angle
    ``impulse_angle`` [rad] from the normal, ``twist0`` (tap frame), the two factors of
    Eqs. 7.10-7.12 -- ``displacement_jacobian`` (2, 2) ``d(x_f, theta_f) / d(v0, omega0)``
    and ``impact_jacobian`` (3, 4) ``d(v0, omega0, a) / d(i, j, beta, v_s0)`` (SI; ``a`` the
    direction of the impulse relative to the nominal one, Eq. 7.5) -- and ``status``.
    ``striker`` is ``[D[0] C[:2]; x_f C[2]; D[1] C[:2]]`` (Eqs. 7.10-7.11)."""

    striker: jax.Array
    striker_thesis: jax.Array
    norm: jax.Array
    speed: jax.Array
    incidence: jax.Array
    impulse_angle: jax.Array
    twist0: jax.Array
    displacement_jacobian: jax.Array
    impact_jacobian: jax.Array
    status: jax.Array


def central_impact_sensitivity(body, surface, *, B1, B2, e, distance, rotation, tip_radius=0.0, deceleration=0.0,
                               table=None, tol=1e-10, max_iter=40, rtol=DEFAULT_RTOL,
                               throw: bool = False) -> ChainSensitivity:
    """The thesis's hand-assembled Jacobian (Eqs. 7.10-7.22, re-derived) of a disk tap
    under a generalised central, sticking impact of compliance ``B1``, ``B2`` [1/kg]
    (given as numbers: the thesis fitted them to data, section 6.4.2) and restitution
    ``e``; the displacement part by ``jacfwd`` of the slide (the thesis estimated it
    numerically).

    The chain, in the tap frame (``x`` along the nominal translation): the offset turns
    the normal by ``upsilon = -(j + i tan beta)/(R + r)`` (Eq. 7.4 to first order) and
    lengthens the travel by ``i / cos beta``; the striker arrives with ``v_s0 - k
    travel / v_s0`` (Eqs. 7.17-7.18); ``Px = S0 / B1``, ``Py = (1 + e) |C0| / B2``
    (Eqs. 7.15-7.16) at the angle ``beta - upsilon``; ``v0 = |P| / M``, ``|omega0| = R |Px|
    / I`` (Eqs. 7.13-7.14) along the impulse turned with the normal (Eq. 7.5).  With the
    rigid-body ``B`` of :func:`tapjax.impact_parameters` and a sticking impact this must
    equal :func:`tap_sensitivity` (tested); with the thesis's fitted ``B`` it gives its
    Eqs. 7.23-7.24.  Disks, rings and annuli (the outer rim is struck).  ``jit``/``vmap``.
    """
    check_body(body)
    check_surface(surface)
    if not body.is_axisymmetric:
        raise ValueError("central_impact_sensitivity is the thesis's disk chain: body must be a disk, ring or annulus")
    distance = _checked_scalar("distance", distance, low=0.0, unit=" m")
    rotation = _checked_scalar("rotation", rotation)
    B1 = _checked_scalar("B1", B1, low=0.0, unit=" 1/kg")
    B2 = _checked_scalar("B2", B2, low=0.0, unit=" 1/kg")
    e = _checked_scalar("e", e, low=0.0, strict=False)
    r = _checked_scalar("tip_radius", tip_radius, low=0.0, strict=False, unit=" m")
    k = _checked_scalar("deceleration", deceleration, low=0.0, strict=False, unit=" m/s^2")
    R, M, inertia = body.boundary_radius, body.mass, body.inertia
    target = jnp.stack([distance, jnp.zeros_like(distance), rotation])
    sol = solve_slide(body, surface, target, table=table, tol=tol, max_iter=max_iter, rtol=rtol)
    v0, w0 = sol.twist0[0], sol.twist0[2]
    sin_phi = -inertia * w0 / (R * M * v0)
    phi0 = jnp.arcsin(jnp.clip(sin_phi, -1.0, 1.0))
    q = B2 / ((1.0 + e) * B1)
    beta0 = jnp.arctan(jnp.tan(phi0) / q)
    vs0 = M * v0 / jnp.sqrt((jnp.sin(beta0) / B1) ** 2 + ((1.0 + e) * jnp.cos(beta0) / B2) ** 2)

    def impact_of(dev):
        i, j, dbeta, dv = dev[0], dev[1], dev[2], dev[3]
        beta = beta0 + dbeta
        v = vs0 + dv
        upsilon = -(j + i * jnp.tan(beta)) / (R + r)
        b = beta - upsilon
        vc = v - k * (i / jnp.cos(beta)) / v
        Px, Py = vc * jnp.sin(b) / B1, (1.0 + e) * vc * jnp.cos(b) / B2
        phi = jnp.arctan2(Px, Py)
        P = jnp.sqrt(Px * Px + Py * Py)
        return jnp.stack([P / M, -R * P * jnp.sin(phi) / inertia, upsilon + phi - phi0])

    def displacement_of(vw):
        d = slide(body, surface, jnp.stack([vw[0], jnp.zeros_like(vw[0]), vw[1]]), table=table, rtol=rtol).displacement
        return d[jnp.array([0, 2])]

    zero = jnp.zeros(4, target.dtype)
    C = jax.jacfwd(impact_of)(zero)
    D = jax.jacfwd(displacement_of)(jnp.stack([v0, w0]))
    J = jnp.stack([D[0] @ C[:2], distance * C[2], D[1] @ C[:2]])
    Jt = thesis_units(J)
    status = first_failure((sol.status != RESULTS.converged, sol.status),
                           (jnp.abs(sin_phi) >= 1, RESULTS.unreachable),
                           (~jnp.all(jnp.isfinite(J)), RESULTS.nonfinite))
    out = ChainSensitivity(J, Jt, jnp.linalg.norm(Jt, 2), vs0, beta0, phi0, sol.twist0, D, C, status)
    check_status(out.status, throw, "central_impact_sensitivity failed")
    return out
