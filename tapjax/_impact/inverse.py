"""Inverse impact: the striker speed and angle of incidence for a wanted impulse
(layer 2; thesis Appendix A.2, Tables A.2-A.4).

Under A.2's assumptions (no striker spin; ``B`` independent of the angle) the initial
velocities are ``C0 = -v cos(beta)``, ``S0 = v sin(beta)``.  Rather than transcribing
the ranges of Tables A.2-A.4 (garbled in the text extraction), the solver uses the
structure behind them: once the sliding sign and the mode are fixed, the impulse is a
*linear* function of ``(C0, S0)`` (see :func:`.collision_law.path_impulse`).  For each
sticking / reversed mode and each sign the 2x2 system is solved, and the candidate is
kept only if the forward model, classifying it afresh, reproduces the wanted impulse and
``C0 < 0``; the sliding mode (impulse ratio exactly ``+-mu_r``) is solved at the smallest
angle that keeps sliding throughout.  Impulses with ``|Px/Py| > mu_r`` (outside the
friction cone) or ``Py <= 0`` are reported as not producible (``feasible = False``,
NaN speed and angle).  Tables A.2-A.4 follow as a by-product and are reproduced by the
tests (mode of each impulse ratio).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .._core.pytree import pytree_dataclass
from .._core.safe_math import cross2, rotate, safe_div
from .._core.status import RESULTS, check_status
from .._core.validation import broadcast_float, check_finite, check_pose, check_twist, concrete, vector
from .._geometry.body import check_body
from .collision_law import check_contact_input, check_law, impulse_core, path_impulse, valid_mask
from .strike import compliance, contact_frame, resolve_contact_model
from .striker import check_striker

__all__ = ["StrikerSetting", "TwistSetting", "ModeRanges", "impact_mode_ranges", "strike_for_impulse",
           "strike_for_twist"]

_CONSISTENT = 1e-10  # relative impulse mismatch accepted as "the same impulse"


def _setting_status(feasible, valid):
    return jnp.where(valid, jnp.where(feasible, RESULTS.converged, RESULTS.unreachable),
                     RESULTS.invalid_input).astype(jnp.int32)


@pytree_dataclass(tuple_like=4)
class StrikerSetting:
    """``(speed, incidence, mode, feasible)``: the striker's speed [m/s] and angle of
    incidence [rad, CCW from the inward normal], the impact mode it produces, and
    ``feasible`` (False: the impulse lies outside the friction cone or is not
    compressive; speed and incidence are then NaN).  ``C0``/``S0`` give the initial
    compression and sliding velocities (Eqs. A.32-A.33); ``status`` is
    ``unreachable`` where not feasible and ``invalid_input`` for invalid traced input
    (``valid`` False; unpacking gives the first four fields only)."""

    speed: jax.Array
    incidence: jax.Array
    mode: jax.Array
    feasible: jax.Array
    valid: jax.Array = True

    @property
    def status(self):
        return _setting_status(self.feasible, self.valid)

    @property
    def C0(self):
        return -self.speed * jnp.cos(self.incidence)

    @property
    def S0(self):
        return self.speed * jnp.sin(self.incidence)


def _linear_candidate(B1, B2, B3, Px, Py, mu, e, s, sliding, c_phase, stick, newton):
    flags = (s, sliding, c_phase, stick)
    one, zero = jnp.ones_like(Px), jnp.zeros_like(Px)
    a11, a21 = path_impulse(B1, B2, B3, one, zero, mu, e, *flags, newton)  # d(Px, Py)/dC0
    a12, a22 = path_impulse(B1, B2, B3, zero, one, mu, e, *flags, newton)  # d(Px, Py)/dS0
    det = a11 * a22 - a12 * a21
    C0 = safe_div(a22 * Px - a12 * Py, det)
    S0 = safe_div(a11 * Py - a21 * Px, det)
    return C0, S0


def _sliding_candidate(B1, B2, B3, Px, Py, mu, e):
    s = jnp.where(Px > 0, -1.0, 1.0)
    a = mu * B1 + s * B3
    b = B2 + s * mu * B3
    C0 = -safe_div(b * Py, 1.0 + e)
    S_min = safe_div((1.0 + e) * (-C0) * a, b)
    return C0, s * jnp.maximum(S_min, 0.0)


def _solve(B1, B2, B3, Px, Py, mu, e, newton):
    candidates = [_sliding_candidate(B1, B2, B3, Px, Py, mu, e)]
    t, f = jnp.ones_like(Px, dtype=bool), jnp.zeros_like(Px, dtype=bool)
    for s in (1.0, -1.0):
        sv = jnp.full_like(Px, s)
        for c_phase in (t, f):
            for stick in (t, f):
                candidates.append(_linear_candidate(B1, B2, B3, Px, Py, mu, e, sv, f, c_phase, stick, newton))
    scale = jnp.sqrt(Px * Px + Py * Py)
    best = None
    for C0, S0 in candidates:
        C0s = jnp.where(C0 < 0, C0, -1.0)
        qx, qy, mode = impulse_core(B1, B2, B3, C0s, S0, mu, e, newton)
        res = jnp.sqrt((qx - Px) ** 2 + (qy - Py) ** 2) / jnp.where(scale > 0, scale, 1.0)
        ok = (C0 < 0) & jnp.isfinite(res) & (res <= _CONSISTENT)
        speed = jnp.sqrt(C0 * C0 + S0 * S0)
        cand = (ok, speed, C0, S0, mode, res)
        if best is None:
            best = cand
        else:
            take = cand[0] & (~best[0] | (cand[1] < best[1]))
            best = tuple(jnp.where(take, c, b_) for c, b_ in zip(cand, best))
    return best


def strike_for_impulse(B1, B2, B3, Px, Py, mu_r, e, *, law="poisson", throw=False) -> StrikerSetting:
    """Striker speed and angle of incidence that produce impulse ``(Px, Py)`` (contact
    frame, on the object) at a contact of compliance ``B1, B2, B3``.

    Any impulse with ``Py > 0`` and ``|Px| <= mu_r Py`` is producible (Appendix A.2);
    others give ``feasible = False`` and NaN speed/incidence (never an error, so it can
    be used inside planners under ``vmap``; ``throw=True`` raises instead).  Where several settings produce the
    impulse (a sliding-mode impulse on the cone's edge, reached from every steeper
    angle) the slowest is returned.  Invalid ``B``, ``mu_r`` or ``e`` and a non-finite
    ``Px``/``Py`` raise ``ValueError`` naming the parameter when concrete; traced, they
    give NaN values and the ``invalid_input`` status.  Elementwise over broadcast arrays; ``jit``/``vmap``;
    the result is piecewise smooth in the impulse (``jacfwd`` works inside a mode).
    """
    law = check_law(law)
    B1, B2, B3, Px, Py, mu, e = broadcast_float(B1, B2, B3, Px, Py, mu_r, e)
    check_finite(("Px", "Py"), (Px, Py))
    check_contact_input(B1, B2, B3, mu, e)
    valid = valid_mask(B1, B2, B3, -1.0, 0.0, mu, e) & jnp.isfinite(Px) & jnp.isfinite(Py)
    in_cone = valid & (Py > 0) & (jnp.abs(Px) <= mu * Py * (1.0 + 1e-12))
    safe_Py = jnp.where(in_cone, Py, 1.0)
    safe_Px = jnp.where(in_cone, jnp.clip(Px, -mu * safe_Py, mu * safe_Py), 0.0)
    ok, speed, C0, S0, mode, res = _solve(B1, B2, B3, safe_Px, safe_Py, mu, e, law == "newton")
    feasible = in_cone & ok
    nan = jnp.nan
    incidence = jnp.arctan2(S0, -C0)
    out = StrikerSetting(jnp.where(feasible, speed, nan), jnp.where(feasible, incidence, nan),
                         jnp.where(feasible, mode, -1), feasible, valid)
    check_status(out.status, throw, "strike_for_impulse: no strike produces the impulse")
    return out


@pytree_dataclass
class TwistSetting:
    """:func:`strike_for_twist` result: the :class:`StrikerSetting` fields plus the
    ``impulse`` (world frame; ``impulse_body`` in the body frame) and ``omega_residual``
    = wanted omega minus the omega the impulse at this contact gives [rad/s] (nonzero:
    the twist is not producible here)."""

    speed: jax.Array
    incidence: jax.Array
    mode: jax.Array
    feasible: jax.Array
    impulse: jax.Array
    omega_residual: jax.Array
    impulse_body: jax.Array
    valid: jax.Array = True

    @property
    def status(self):
        """``converged``, ``unreachable`` (not feasible) or ``invalid_input`` (traced
        invalid input: every number NaN)."""
        return _setting_status(self.feasible, self.valid)


def strike_for_twist(body, striker, *, contact, normal, twist, mu_r=None, e=None, law="poisson", rtol=1e-9,
                     contact_model=None, pose=None, throw=False) -> TwistSetting:
    """How to strike a body at rest at ``contact`` (body frame, inward ``normal``) so that
    it leaves with ``twist`` ``(vx, vy, omega)`` in the **world frame**, the body at
    ``pose = (x, y, theta)`` (default: the identity, where world and body frames coincide;
    ``SolveResult.twist0`` with ``pose=(0, 0, theta0)`` is the usual input).

    The impulse is ``P = M v``; the contact fixes ``omega = (c x P)_z / I`` (Eq. 3.2), so
    ``feasible`` also requires the wanted spin to match within ``rtol`` (relative to
    ``|v| M |c| / I``).  Use :func:`tapjax.contact_point_mapping` to find the contact
    for a wanted spin.  The contact model is ``contact_model`` (Routh's laws with a
    constant restitution) or ``mu_r``, ``e``, ``law``.  ``jit``/``vmap``; ``throw=True``
    raises when infeasible.
    """
    check_body(body)
    check_striker(striker)
    model = resolve_contact_model(mu_r, e, law, contact_model)
    if model.law == "tangential":
        raise ValueError("strike_for_twist inverts Routh's laws (poisson, newton), not the tangential law")
    ck = concrete(model.k)
    if ck is not None and float(ck) != 0.0:
        raise ValueError("strike_for_twist needs a constant restitution (contact_model.k = 0): with e(v) the "
                         "approach speed is part of the answer")
    contact = vector("contact", contact, 2)
    theta = check_pose(pose, "pose")[2]
    tw_world = check_twist(twist, "twist")
    tw = jnp.concatenate([rotate(tw_world[:2], -theta), tw_world[2:]])
    t, n = contact_frame(normal)
    P = body.mass * tw[:2]
    omega = cross2(contact, P) / body.inertia
    scale = jnp.sqrt(jnp.sum(P * P)) * jnp.sqrt(jnp.sum(contact * contact)) / body.inertia
    resid = tw[2] - omega
    B1, B2, B3 = compliance(body.mass, body.inertia, contact, t, n, striker)
    st = strike_for_impulse(B1, B2, B3, jnp.sum(P * t), jnp.sum(P * n), model.mu_r, model.e, law=model.law)
    # (a traced power-law exponent other than 0 is reported infeasible, not guessed)
    ok = st.feasible & (jnp.abs(resid) <= rtol * (scale + jnp.abs(tw[2])) + 1e-300) & (model.k == 0)
    valid = st.valid & jnp.all(jnp.isfinite(tw_world)) & jnp.isfinite(theta) & jnp.isfinite(resid)
    ok = ok & valid
    nan = jnp.nan
    out = TwistSetting(jnp.where(ok, st.speed, nan), jnp.where(ok, st.incidence, nan), jnp.where(ok, st.mode, -1), ok,
                       jnp.where(valid, rotate(P, theta), nan), jnp.where(valid, resid, nan), jnp.where(valid, P, nan),
                       valid)
    check_status(out.status, throw, "strike_for_twist: the twist cannot be produced at this contact")
    return out


@pytree_dataclass
class ModeRanges:
    """Angles of incidence [rad] at which the mode changes, for ``S0 > 0`` (positive
    angles; the ``S0 < 0`` side is ``minus``), Tables A.2-A.4:

    ``0 < beta < c_to_r``: the slip stops in compression (C-sticking / C-reversed);
    ``c_to_r < beta < r_to_sliding``: it stops in restitution (R-modes);
    ``beta > r_to_sliding``: sliding throughout.  ``pi/2`` where a boundary does not
    exist (``mu_r B1 + s B3 <= 0``: sliding from any angle).  ``sticks``: whether the
    stopped modes stick (``|B3| <= mu_r B1``) or reverse.  ``ratio_*``: the impulse ratios
    ``Px/Py`` at the boundaries (the ranges of the tables' last column).
    """

    c_to_r: jax.Array
    r_to_sliding: jax.Array
    c_to_r_minus: jax.Array
    r_to_sliding_minus: jax.Array
    sticks: jax.Array
    ratio_c_to_r: jax.Array
    ratio_r_to_sliding: jax.Array
    ratio_c_to_r_minus: jax.Array
    ratio_r_to_sliding_minus: jax.Array


def impact_mode_ranges(B1, B2, B3, mu_r, e, *, law="poisson") -> ModeRanges:
    """Mode boundaries in the angle of incidence for a contact (Tables A.2-A.4, derived).

    With ``C0 = -v cos(beta)``, ``S0 = v sin(beta)`` the classification quantities are
    ``Pd = v |sin beta| b`` and ``Pq = v cos(beta) a`` (``a = mu_r B1 + s B3``,
    ``b = B2 + s mu_r B3``), so the boundaries are ``tan(beta) = a/b`` (``Pd = Pq``) and
    ``tan(beta) = (1 + e) a / b`` (``Pd = (1 + e) Pq``), e.g. Table A.2's
    ``atan[(1 + e)(mu_r B1 - B3)/(B2 - mu_r B3)]`` for ``s = -1``.
    """
    law = check_law(law)
    B1, B2, B3, mu, e = broadcast_float(B1, B2, B3, mu_r, e)
    check_contact_input(B1, B2, B3, mu, e)
    half_pi = jnp.pi / 2
    out = []
    for s in (1.0, -1.0):
        a = mu * B1 + s * B3
        b = B2 + s * mu * B3
        exists = a > 0
        bb = jnp.where(b > 0, b, 1.0)
        c_to_r = jnp.where(exists, jnp.where(b > 0, jnp.arctan(a / bb), half_pi), 0.0)
        r_to_s = jnp.where(exists, jnp.where(b > 0, jnp.arctan((1 + e) * a / bb), half_pi), 0.0)
        out.append((c_to_r, r_to_s))
    ratios = []
    for (c_to_r, r_to_s), s in zip(out, (1.0, -1.0)):
        for beta in (c_to_r, r_to_s):
            bq = jnp.clip(beta, 0.0, half_pi * (1 - 1e-9))
            px, py, _ = impulse_core(B1, B2, B3, -jnp.cos(bq), s * jnp.sin(bq), mu, e, law == "newton")
            ratios.append(px / py)
    return ModeRanges(out[0][0], out[0][1], -out[1][0], -out[1][1], jnp.abs(B3) <= mu * B1, *ratios)
