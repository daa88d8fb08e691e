"""Strikers and collisions of bodies (layer 2; thesis Appendix A.1.1, A.3, Section 5.2).

A :class:`Striker` is a rigid body (mass, angular inertia, and where its centre of mass
sits relative to the contact point).  :func:`impact_parameters` turns a body, a striker
and a contact into the compliance ``B1, B2, B3`` of Eqs. A.8-A.10; :func:`collide`
resolves one collision of moving bodies and :func:`strike` the thesis's case: a body at
rest hit by a non-spinning striker at a given speed and angle of incidence.

Frames: everything is expressed in the object's body frame (origin at its centre of
mass).  The contact frame has ``y`` along the inward normal ``n`` and ``x = (n_y, -n_x)``
(right-handed).  The angle of incidence is measured counter-clockwise from the inward
normal (Appendix A.2), so the striker moves along ``rotate(n, incidence)`` and, with
the object at rest, ``S0 = speed sin(incidence)``, ``C0 = -speed cos(incidence)``
(Eqs. A.32-A.33).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ._bodies import _concrete, check_body
from ._impact import _broadcast_float, check_law, impact_impulse
from ._math import check_twist, cross2, perp, rotate, safe_unit

__all__ = ["Striker", "impact_parameters", "contact_frame", "collide", "strike", "Collision", "StrikeResult"]


def _leaf(name, value, allow_inf):
    arr = jnp.asarray(value)
    if not jnp.issubdtype(arr.dtype, jnp.floating):
        arr = arr.astype(jnp.result_type(float))
    if arr.ndim != 0:
        raise ValueError(f"{name} must be a scalar, got shape {arr.shape}")
    c = _concrete(arr)
    if c is not None:
        if np.isnan(c) or (np.isinf(c) and not allow_inf):
            raise ValueError(f"{name} must be {'> 0 (inf allowed)' if allow_inf else 'finite'}, got {float(c)}")
        if c <= 0:
            raise ValueError(f"{name} must be > 0, got {float(c)}")
    return arr


@dataclasses.dataclass(frozen=True)
class Striker:
    """A rigid striker.

    Attributes
    ----------
    mass : [kg], ``> 0``; ``inf`` for a fixed surface or a very heavy tool.
    inertia : angular inertia about its centre of mass [kg m^2], ``> 0``; ``inf`` for a
        striker that cannot rotate (a rod in linear bearings, Section 5.2.5).
    offset : ``(xs, ys)``, the striker's centre of mass relative to the contact point in
        the contact frame [m] (``ys < 0``: behind the contact).  Kept fixed in that frame,
        so the ``B`` of a contact do not depend on the angle of incidence (the second
        assumption of Appendix A.2: holds exactly for a sphere, for ``offset = (0, ys)``
        and for infinite mass or inertia).

    Use the constructors :meth:`sphere`, :meth:`rod`, :meth:`fixed`, :meth:`general`.
    A registered pytree: the numbers are differentiable leaves.
    """

    mass: jax.Array
    inertia: jax.Array
    offset: jax.Array

    @classmethod
    def general(cls, mass, inertia=float("inf"), offset=(0.0, 0.0)) -> "Striker":
        """Any striker: ``mass`` and ``inertia`` may be ``inf``; ``offset`` as above."""
        off = jnp.asarray(offset, dtype=jnp.result_type(float))
        if off.shape != (2,):
            raise ValueError(f"offset must have shape (2,) = (xs, ys), got {off.shape}")
        c = _concrete(off)
        if c is not None and not np.all(np.isfinite(c)):
            raise ValueError("offset must be finite")
        return cls(_leaf("mass", mass, True), _leaf("inertia", inertia, True), off)

    @classmethod
    def sphere(cls, mass, radius) -> "Striker":
        """A solid ball (``I = 2/5 m r^2``) whose centre lies on the contact normal at
        ``radius`` behind the contact: the thesis's wrecking ball (29.3 g)."""
        m = _leaf("mass", mass, False)
        r = _leaf("radius", radius, False)
        return cls(m, 0.4 * m * r**2, jnp.stack([jnp.zeros_like(r), -r]))

    @classmethod
    def rod(cls, mass) -> "Striker":
        """A striker of infinite angular inertia moving along the normal (the second
        spring-loaded tapper, 113.8 g, Section 5.2.5; Eqs. A.44-A.46)."""
        m = _leaf("mass", mass, False)
        return cls(m, jnp.asarray(jnp.inf, m.dtype), jnp.zeros(2, m.dtype))

    @classmethod
    def fixed(cls) -> "Striker":
        """Infinite mass and inertia: a body hitting the ground or a wall."""
        inf = jnp.asarray(jnp.inf, jnp.result_type(float))
        return cls(inf, inf, jnp.zeros(2, inf.dtype))


jax.tree_util.register_dataclass(Striker, data_fields=["mass", "inertia", "offset"], meta_fields=[])


def _check_striker(striker):
    if not isinstance(striker, Striker):
        raise TypeError(f"striker must be a tapjax.Striker (Striker.sphere/rod/fixed/general), got {type(striker).__name__}")


def _vec2(name, value):
    arr = jnp.asarray(value, dtype=jnp.result_type(float))
    if arr.shape[-1:] != (2,):
        raise ValueError(f"{name} must have a last axis of size 2, got shape {arr.shape}")
    c = _concrete(arr)
    if c is not None and not np.all(np.isfinite(c)):
        raise ValueError(f"{name} must be finite (found NaN or inf)")
    return arr


def _unit_normal(normal):
    n = _vec2("normal", normal)
    c = _concrete(n)
    if c is not None and np.any(np.hypot(c[..., 0], c[..., 1]) <= 0):
        raise ValueError("normal must be a nonzero vector (the inward contact normal)")
    return safe_unit(n)


def contact_frame(normal):
    """``(t, n)``: the contact frame's x axis ``(n_y, -n_x)`` and y axis (the unit inward normal)."""
    n = _unit_normal(normal)
    return jnp.stack([n[..., 1], -n[..., 0]], axis=-1), n


def _compliance(mass, inertia, contact, t, n, striker):
    x = -jnp.sum(contact * t, -1)
    y = -jnp.sum(contact * n, -1)
    xs, ys = striker.offset[0], striker.offset[1]
    inv_ms, inv_is = 1.0 / striker.mass, 1.0 / striker.inertia
    B1 = inv_ms + 1.0 / mass + y * y / inertia + ys * ys * inv_is
    B2 = inv_ms + 1.0 / mass + x * x / inertia + xs * xs * inv_is
    B3 = x * y / inertia + xs * ys * inv_is
    return B1, B2, B3


def impact_parameters(body, striker, *, contact, normal):
    """Contact compliance ``(B1, B2, B3)`` [1/kg] of a body struck at ``contact`` (body
    frame, [m]) with inward ``normal`` (Eqs. A.8-A.10; the special cases A.38-A.49 follow:
    a sphere gives ``7/(2 M_s)`` in ``B1``, a rod ``1/M_s``).

    ``(x, y)``, the object's centre of mass in the contact frame, is ``(-c.t, -c.n)``.
    """
    check_body(body)
    _check_striker(striker)
    contact = _vec2("contact", contact)
    t, n = contact_frame(normal)
    return _compliance(body.mass, body.inertia, contact, t, n, striker)


class Collision(NamedTuple):
    """Outcome of :func:`collide` (body frame).

    ``twist``/``striker_twist``: post-impact ``(vx, vy, omega)``; ``impulse``: the impulse
    on the object [N s] (2,); ``contact_impulse``: ``(Px, Py)`` in the contact frame;
    ``mode``: :data:`tapjax.IMPACT_MODES` index (``-1``: invalid, e.g. separating bodies);
    ``C0``, ``S0``: the initial compression and sliding velocities.
    """

    twist: jax.Array
    striker_twist: jax.Array
    impulse: jax.Array
    contact_impulse: jax.Array
    mode: jax.Array
    C0: jax.Array
    S0: jax.Array


class StrikeResult(NamedTuple):
    """Outcome of :func:`strike`: the object's post-impact ``twist`` ``(vx, vy, omega)``
    (body frame), the ``impulse`` on it (body frame, (2,)), ``contact_impulse``
    ``(Px, Py)`` and ``mode``."""

    twist: jax.Array
    impulse: jax.Array
    contact_impulse: jax.Array
    mode: jax.Array


def _twist(name, value):
    arr = check_twist(value, name)
    c = _concrete(arr)
    if c is not None and not np.all(np.isfinite(c)):
        raise ValueError(f"{name} must be finite (found NaN or inf)")
    return arr


def collide(body, striker, *, contact, normal, twist, striker_twist, mu_r, e, law="poisson") -> Collision:
    """One collision between a moving body and a moving striker (Appendix A.1).

    Parameters
    ----------
    body : a tapjax body (its ``mass`` and ``inertia``).
    striker : :class:`Striker`.
    contact : contact point [m], body frame (relative to the object's centre of mass).
    normal : inward normal of the object at ``contact`` (normalised here).
    twist, striker_twist : pre-impact ``(vx, vy, omega)`` of the object and of the
        striker's centre of mass, body-frame axes [m/s, rad/s].
    mu_r, e, law : as in :func:`tapjax.impact_impulse`.

    Returns a :class:`Collision`.  Separating or grazing bodies (``C0 >= 0``) raise
    ``ValueError`` when concrete and give ``mode == -1`` and NaN under tracing.
    ``jit``/``vmap``/``jacfwd``/``grad``.
    """
    check_body(body)
    _check_striker(striker)
    law = check_law(law)
    contact = _vec2("contact", contact)
    t, n = contact_frame(normal)
    w = _twist("twist", twist)
    ws = _twist("striker_twist", striker_twist)
    B1, B2, B3 = _compliance(body.mass, body.inertia, contact, t, n, striker)
    com_s = contact + striker.offset[0] * t + striker.offset[1] * n
    arm_s = contact - com_s
    u = (w[:2] + w[2] * perp(contact)) - (ws[:2] + ws[2] * perp(arm_s))
    S0, C0 = jnp.sum(u * t), jnp.sum(u * n)
    Px, Py, mode = impact_impulse(B1, B2, B3, C0, S0, mu_r, e, law=law)
    P = Px * t + Py * n
    new = jnp.concatenate([w[:2] + P / body.mass, (w[2] + cross2(contact, P) / body.inertia)[None]])
    new_s = jnp.concatenate([ws[:2] - P / striker.mass, (ws[2] - cross2(arm_s, P) / striker.inertia)[None]])
    return Collision(new, new_s, P, jnp.stack([Px, Py]), mode, C0, S0)


def _speed_incidence(speed, incidence):
    speed, incidence = _broadcast_float(speed, incidence)
    cs, ci = _concrete(speed), _concrete(incidence)
    if cs is not None and (not np.all(np.isfinite(cs)) or np.any(cs <= 0)):
        raise ValueError(f"speed must be finite and > 0 [m/s], got {cs}")
    if ci is not None and (not np.all(np.isfinite(ci)) or np.any(np.abs(ci) >= np.pi / 2)):
        raise ValueError(f"incidence must be an angle in (-pi/2, pi/2) [rad] from the inward normal, got {ci}")
    return speed, incidence


def strike(body, striker, *, contact, normal, speed, incidence, mu_r, e, law="poisson") -> StrikeResult:
    """A body at rest hit by a non-spinning striker (the thesis's tap, Appendix A.2).

    ``contact`` (body frame [m]) and inward ``normal`` locate the hit; the striker moves
    at ``speed`` [m/s] along the inward normal turned counter-clockwise by
    ``incidence`` [rad] (``|incidence| < pi/2``).  Returns a :class:`StrikeResult` with
    the object's post-impact twist (body frame) -- the initial twist of its slide.

    Example: the plexiglas disk of Table 6.4, run B (wrecking ball at 560 mm/s, 10 deg;
    the ball's radius does not enter its ``B``; see ``experiments/impact_tables.py``)::

        body = tapjax.disk(0.049, 0.0525)
        ball = tapjax.Striker.sphere(0.0293, 0.0127)
        r = tapjax.strike(body, ball, contact=(-0.049, 0.0), normal=(1.0, 0.0),
                          speed=0.560, incidence=jnp.deg2rad(10.0), mu_r=0.2, e=0.54)
    """
    _check_striker(striker)
    speed, incidence = _speed_incidence(speed, incidence)
    if speed.ndim:
        raise ValueError("speed and incidence must be scalars (use jax.vmap for batches)")
    _, n = contact_frame(normal)
    vs = speed * rotate(n, incidence)
    zero = jnp.zeros((), vs.dtype)
    c = collide(body, striker, contact=contact, normal=normal, twist=jnp.zeros(3, vs.dtype),
                striker_twist=jnp.stack([vs[0], vs[1], zero]), mu_r=mu_r, e=e, law=law)
    return StrikeResult(c.twist, c.impulse, c.contact_impulse, c.mode)
