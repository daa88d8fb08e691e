"""Collision laws: one planar frictional collision in the contact frame (layer 2; thesis
Appendix A.1).

Routh's method as presented by Wang and Mason (1992), with Coulomb friction between the
striker and the object (coefficient ``mu_r``) and Poisson's (default) or Newton's
restitution law.  Everything here is re-derived, not copied from the text extraction
(which dropped ``mu_r`` from several formulas).

Contact frame and notation (Appendix A, Fig. A.1)
-------------------------------------------------
``y`` is the contact normal pointing into the object, ``x`` completes a right-handed
frame.  ``S`` (sliding) and ``C`` (compression) are the tangential and normal velocities
of the object's contact point minus the striker's.  Accumulated impulse ``(Px, Py)`` on
the object changes them linearly::

    S = S0 + B1 Px - B3 Py,        C = C0 - B3 Px + B2 Py,

with the symmetric positive-definite contact compliance ``W = [[B1, -B3], [-B3, B2]]``.
The bodies approach when ``C0 < 0``.

Derivation (what the code evaluates)
------------------------------------
Let ``s = sign(S0)`` (``+1`` when ``S0 = 0``, as in the thesis).  While sliding the path
follows the limiting-friction line ``Px = -s mu_r Py``, so::

    s S = |S0| - a Py,   a = mu_r B1 + s B3        (sliding stops at Py_s = |S0| / a)
    C   = C0 + b Py,     b = B2 + s mu_r B3        (maximum compression at -C0 / b)

Sliding stops before compression ends iff ``Py_s < -C0/b``, i.e. ``Pd < Pq`` with
``Pd = |S0| b = s S0 (B2 + s mu_r B3)`` and ``Pq = -C0 a = -C0 (mu_r B1 + s B3)``; it
lasts the whole collision iff ``Pd >= (1 + e) Pq`` (Table A.1).  After sliding stops the
path either sticks (slope ``dPx/dPy = B3/B1``, possible iff ``|B3| <= mu_r B1``) or
slides back along ``dPx = s mu_r dPy`` (reversed sliding; it needs ``s B3 > mu_r B1``,
hence ``S0 B3 > 0``).  Positive-definiteness of ``W`` guarantees that every collision
ends: when ``b <= 0`` (compression could not end while sliding) ``a > 0`` and sticking
is possible; when ``a <= 0`` (sliding can never stop) ``b > 0``.  In phase two::

    C = C0 - B3 Px_s + B3 k Py_s + (B2 - B3 k) Py,   Px_s = -s mu_r Py_s,

with ``k = B3/B1`` (sticking) or ``k = s mu_r`` (reversed); ``B2 - B3 k > 0``.

* Poisson: the collision ends when the normal impulse reaches ``(1 + e)`` times its
  value at maximum compression.  Energy never increases for ``e <= 1`` (tested over
  random cases of every mode; the energy change is ``(S0, C0).P + P.W.P / 2``).
* Newton: it ends when ``C = -e C0``.  Identical to Poisson while sliding lasts the
  whole collision and for ``B3 = 0``; in the sticking and reversed modes with
  ``B3 != 0`` it can *gain* kinetic energy (Kane's paradox; e.g. ``B1 = 1.2, B2 = 1,
  B3 = 1, C0 = -1, S0 = 0.1, mu_r = 1, e = 1`` sticks in compression and ends with an
  energy change of +0.475 in the units of ``1/B``), which is why the thesis adopts
  Poisson.  The tests check both over random cases of every mode (Poisson never gains;
  Newton sometimes does).

Modes (integer codes, names in :data:`IMPACT_MODES`): 0 sliding, 1 R-sticking,
2 C-sticking, 3 R-reversed sliding, 4 C-reversed sliding; "R"/"C" say whether sliding
stopped in the restitution or the compression phase.  ``S0 = 0`` starts are classified
with ``s = +1``: the object sticks from the start (C-sticking) when ``|B3| <= mu_r B1``
and otherwise slides throughout in the direction ``-sign(B3)``.  Code ``-1``
(:data:`INVALID_IMPACT`) marks invalid input under tracing (the impulse is then NaN).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .._core.pytree import pytree_dataclass
from .._core.safe_math import safe_div
from .._core.status import RESULTS
from .._core.validation import broadcast_float, check_finite, concrete

__all__ = [
    "IMPACT_MODES",
    "INVALID_IMPACT",
    "RESTITUTION_LAWS",
    "ImpactImpulse",
    "impact_impulse",
    "impact_energy_change",
    "tangential_restitution_impulse",
    "check_law",
    "check_contact_input",
    "check_impact_input",
    "valid_mask",
    "sanitized",
    "flagged",
    "impulse_core",
    "path_impulse",
    "SLIDING",
    "C_STICKING",
]

IMPACT_MODES = ("sliding", "R-sticking", "C-sticking", "R-reversed sliding", "C-reversed sliding")
INVALID_IMPACT = -1
RESTITUTION_LAWS = ("poisson", "newton")

SLIDING, R_STICKING, C_STICKING, R_REVERSED, C_REVERSED = range(5)


@pytree_dataclass(tuple_like=True)
class ImpactImpulse:
    """``Px`` (tangential) and ``Py`` (normal) impulse on the object [N s], contact frame,
    and the integer ``mode`` (index into :data:`IMPACT_MODES`, ``-1`` for invalid input).
    Unpacks as ``Px, Py, mode = ...``."""

    Px: jax.Array
    Py: jax.Array
    mode: jax.Array

    @property
    def status(self):
        """:data:`tapjax.RESULTS` code: ``invalid_input`` where ``mode == -1``."""
        return jnp.where(self.mode == INVALID_IMPACT, RESULTS.invalid_input, RESULTS.converged).astype(jnp.int32)


def check_law(law):
    if law not in RESTITUTION_LAWS:
        raise ValueError(f"law must be one of {RESTITUTION_LAWS}, got {law!r}")
    return law


def valid_mask(B1, B2, B3, C0, S0, mu_r, e):
    finite = (jnp.isfinite(B1) & jnp.isfinite(B2) & jnp.isfinite(B3) & jnp.isfinite(C0)
              & jnp.isfinite(S0) & jnp.isfinite(mu_r) & jnp.isfinite(e))
    pd = (B1 > 0) & (B2 > 0) & (B1 * B2 - B3 * B3 > 0)
    return finite & pd & (C0 < 0) & (mu_r >= 0) & (e >= 0) & (e <= 1)


def check_contact_input(B1, B2, B3, mu_r, e):
    """Raise ``ValueError`` naming the offending contact parameter (compliance, friction,
    restitution) when the input is concrete; traced input is flagged by the callers."""
    vals = [concrete(v) for v in (B1, B2, B3, mu_r, e)]
    if any(v is None for v in vals):
        return
    b1, b2, b3, mu, ee = vals
    check_finite(("B1", "B2", "B3", "mu_r", "e"), vals)
    if np.any(ee < 0) or np.any(ee > 1):
        raise ValueError(f"e (coefficient of restitution) must lie in [0, 1], got {ee}")
    if np.any(mu < 0):
        raise ValueError(f"mu_r (striker-object friction) must be >= 0, got {mu}")
    if np.any(b1 <= 0) or np.any(b2 <= 0) or np.any(b1 * b2 - b3 * b3 <= 0):
        raise ValueError(
            "the contact compliance [[B1, -B3], [-B3, B2]] must be positive definite "
            "(B1 > 0, B2 > 0, B1 B2 > B3^2)")


def check_impact_input(B1, B2, B3, C0, S0, mu_r, e):
    """:func:`check_contact_input` plus the initial velocities (finite, approaching)."""
    vals = [concrete(v) for v in (C0, S0)]
    if all(v is not None for v in vals):
        check_finite(("C0", "S0"), vals)
        if np.any(vals[0] >= 0):
            raise ValueError(
                "C0 must be < 0: the bodies must approach (C0 is the normal velocity of the "
                f"object's contact point minus the striker's, along the inward normal); got max C0 = {np.max(vals[0])}")
    check_contact_input(B1, B2, B3, mu_r, e)


# harmless stand-ins evaluated where the input is invalid (the result is then poisoned)
PLACEHOLDERS = (1.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.5)


def sanitized(valid, args, placeholders=PLACEHOLDERS):
    return [jnp.where(valid, a, d) for a, d in zip(args, placeholders)]


def flagged(valid, Px, Py, mode) -> "ImpactImpulse":
    return ImpactImpulse(jnp.where(valid, Px, jnp.nan), jnp.where(valid, Py, jnp.nan),
                         jnp.where(valid, mode, INVALID_IMPACT))


def _classify(B1, B2, B3, C0, S0, mu, e):
    """Sliding sign and the mode flags of Table A.1 (re-derived; see the module docstring)."""
    s = jnp.where(S0 >= 0, 1.0, -1.0)
    a = mu * B1 + s * B3
    b = B2 + s * mu * B3
    Pd = s * S0 * b
    Pq = -C0 * a
    sliding = Pd >= (1.0 + e) * Pq
    c_phase = (Pq > Pd) & ~sliding
    stick = jnp.abs(B3) <= mu * B1
    return s, sliding, c_phase, stick


def path_impulse(B1, B2, B3, C0, S0, mu, e, s, sliding, c_phase, stick, newton: bool):
    """Impulse along the path fixed by the flags.  For fixed flags it is linear in
    ``(C0, S0)`` -- the inverse problem (:mod:`.inverse`) relies on that."""
    absS = s * S0
    a = mu * B1 + s * B3
    b = B2 + s * mu * B3
    # phase 1 (sliding along the limiting-friction line)
    Py_c1 = safe_div(-C0, b)
    # phase 2 (after sliding stopped at Py_s)
    Py_s = safe_div(absS, a)
    Px_s = -s * mu * Py_s
    k = jnp.where(stick, safe_div(B3, B1), s * mu)
    c2_0 = C0 - B3 * Px_s + B3 * k * Py_s
    c2_slope = B2 - B3 * k
    if newton:
        Py_end = jnp.where(sliding, (1.0 + e) * Py_c1, safe_div(-e * C0 - c2_0, c2_slope))
    else:
        Py_c = jnp.where(c_phase, safe_div(-c2_0, c2_slope), Py_c1)
        Py_end = (1.0 + e) * Py_c
    Px = jnp.where(sliding, -s * mu * Py_end, Px_s + k * (Py_end - Py_s))
    return Px, Py_end


def _mode_code(sliding, c_phase, stick):
    return jnp.where(
        sliding, SLIDING,
        jnp.where(stick, jnp.where(c_phase, C_STICKING, R_STICKING),
                  jnp.where(c_phase, C_REVERSED, R_REVERSED))).astype(jnp.int32)


def impulse_core(B1, B2, B3, C0, S0, mu, e, newton: bool):
    """Closed-form impulse; every branch is computed and selected with ``jnp.where``."""
    s, sliding, c_phase, stick = _classify(B1, B2, B3, C0, S0, mu, e)
    Px, Py = path_impulse(B1, B2, B3, C0, S0, mu, e, s, sliding, c_phase, stick, newton)
    return Px, Py, _mode_code(sliding, c_phase, stick)


def impact_impulse(B1, B2, B3, C0, S0, mu_r, e, *, law: str = "poisson") -> ImpactImpulse:
    """Impulse of one frictional collision (thesis Appendix A.1, Routh / Wang-Mason).

    Parameters
    ----------
    B1, B2, B3 : contact compliance [1/kg] (Eqs. A.8-A.10; see
        :func:`tapjax.impact_parameters`), ``[[B1, -B3], [-B3, B2]]`` positive definite.
    C0 : initial compression velocity [m/s], object minus striker along the inward
        normal; ``< 0`` (approaching).
    S0 : initial sliding velocity [m/s] (any sign, 0 allowed).
    mu_r : striker-object friction coefficient, ``>= 0``.
    e : coefficient of restitution in ``[0, 1]``.
    law : ``"poisson"`` (default; never gains energy) or ``"newton"`` (may gain energy in
        the sticking and reversed modes when ``B3 != 0``).

    Returns
    -------
    :class:`ImpactImpulse` ``(Px, Py, mode)``: tangential and normal impulse on the
    object [N s] in the contact frame, and the mode code (:data:`IMPACT_MODES`).

    All arguments broadcast elementwise.  Closed form, exact to rounding; works under
    ``jit``, ``vmap``, ``jacfwd`` and ``grad`` (finite gradients; the derivative is
    one-sided at mode boundaries, where the impulse itself is continuous).  Concrete
    invalid input raises ``ValueError`` naming the parameter; under tracing the
    impulse is NaN and ``mode == -1``.

    Example
    -------
    >>> import tapjax
    >>> Px, Py, mode = tapjax.impact_impulse(3.0, 2.0, 0.5, -1.0, 0.3, 0.2, 0.6)
    >>> tapjax.IMPACT_MODES[int(mode)]
    'C-sticking'
    """
    law = check_law(law)
    args = broadcast_float(B1, B2, B3, C0, S0, mu_r, e)
    check_impact_input(*args)
    valid = valid_mask(*args)
    return flagged(valid, *impulse_core(*sanitized(valid, args), newton=(law == "newton")))


def impact_energy_change(B1, B2, B3, C0, S0, Px, Py):
    """Kinetic-energy change of object plus striker caused by impulse ``(Px, Py)`` [J]:
    ``(S0, C0).P + P.W.P / 2`` with ``W = [[B1, -B3], [-B3, B2]]`` (negative = dissipated)."""
    return S0 * Px + C0 * Py + 0.5 * (B1 * Px * Px - 2.0 * B3 * Px * Py + B2 * Py * Py)


def tangential_restitution_impulse(B1, B2, B3, C0, S0, mu_r, e, e_t) -> ImpactImpulse:
    """End-state impulse with Newton's normal and a tangential restitution law, capped by
    Coulomb friction (the three-parameter model of Walton, 1993, used in granular
    dynamics); *not* Routh's impulse-path model of :func:`impact_impulse`.

    Unless capped, the collision ends with ``C = -e C0`` and ``S = -e_t S0``
    (``e_t`` in ``[-1, 1]``: ``0`` stops the slip -- with the cap this is the
    velocity-level LCP model of Anitescu-Potra with Newton restitution; ``-1`` leaves the
    contact's slip velocity unchanged), i.e. ``P = W^-1 (-(1 + e_t) S0, -(1 + e) C0)``.
    If that impulse leaves the friction cone, the tangential impulse is held on the
    cone's edge in the same direction, ``Px = sign mu_r Py``, and ``Py`` restores
    ``C = -e C0``.  ``mode``: 0 when capped (sliding), 2 otherwise; ``-1`` (NaN impulse)
    also when the cap would need ``B2 - sign mu_r B3 <= 0`` (no solution).

    Offered because it fits measured impacts better (``tapjax reproduce impact-dataset``);
    unlike Poisson's law it can gain energy (when ``B3 S0`` is large against
    ``B1 (1 - e) |C0|``); check with :func:`impact_energy_change`.  Same conventions,
    validation and AD support as :func:`impact_impulse`; ``e_t`` outside ``[-1, 1]``
    raises ``ValueError`` when concrete.
    """
    args = broadcast_float(B1, B2, B3, C0, S0, mu_r, e, e_t)
    check_impact_input(*args[:7])
    ce = concrete(args[7])
    if ce is not None and (not np.all(np.isfinite(ce)) or np.any(np.abs(ce) > 1)):
        raise ValueError(f"e_t (tangential restitution) must lie in [-1, 1], got {ce}")
    valid = valid_mask(*args[:7]) & (jnp.abs(args[7]) <= 1)
    B1, B2, B3, C0, S0, mu, e, et = sanitized(valid, args, PLACEHOLDERS + (0.0,))
    det = B1 * B2 - B3 * B3
    rs, rc = -(1.0 + et) * S0, -(1.0 + e) * C0
    Pt = (B2 * rs + B3 * rc) / det
    Pn = (B3 * rs + B1 * rc) / det
    sgn = jnp.where(Pt >= 0, 1.0, -1.0)
    Pn_cap = safe_div(rc, B2 - sgn * mu * B3)
    inside = jnp.abs(Pt) <= mu * Pn
    valid = valid & (inside | (B2 - sgn * mu * B3 > 0))  # else the capped problem has no solution
    Px = jnp.where(inside, Pt, sgn * mu * Pn_cap)
    Py = jnp.where(inside, Pn, Pn_cap)
    mode = jnp.where(inside, C_STICKING, SLIDING).astype(jnp.int32)
    return flagged(valid, Px, Py, mode)
