"""Strikes and collisions of bodies (layer 2; thesis Appendix A.1.1, A.3, Section 5.2).

:func:`impact_parameters` turns a body, a :class:`Striker` and a contact into the
compliance ``B1, B2, B3`` of Eqs. A.8-A.10; :func:`collide` resolves one collision of
moving bodies and :func:`strike` the thesis's case: a body at rest hit by a
non-spinning striker at a given speed and angle of incidence.  The collision law is a
:class:`ContactModel` (or ``mu_r``, ``e`` and ``law`` given separately).

Frames.  ``contact`` and ``normal`` are **body-frame** features of the body's outline
(origin at its centre of mass).  The body's **world-frame** pose ``(x, y, theta)`` is
``pose`` (default: the identity, where the two frames coincide); twists and impulses
are returned in the world frame (``twist``, ``impulse``) and in the body frame
(``twist_body``, ``impulse_body``).  The contact frame has ``y`` along the inward normal
``n`` and ``x = (n_y, -n_x)`` (right-handed).  The angle of incidence is measured
counter-clockwise from the inward normal (Appendix A.2), so the striker moves along
``rotate(n, incidence)`` and, with the object at rest, ``S0 = speed sin(incidence)``,
``C0 = -speed cos(incidence)`` (Eqs. A.32-A.33).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .._core.pytree import pytree_dataclass
from .._core.safe_math import cross2, perp, rotate, safe_unit
from .._core.status import RESULTS
from .._core.validation import broadcast_float, check_pose, check_twist, concrete, poison, vector
from .._geometry.body import check_body
from .collision_law import INVALID_IMPACT, check_law
from .contact_model import ContactModel
from .striker import check_striker

__all__ = ["impact_parameters", "contact_frame", "collide", "strike", "Collision", "StrikeResult", "compliance",
           "resolve_contact_model", "unit_normal"]


def unit_normal(normal):
    n = vector("normal", normal, 2)
    c = concrete(n)
    if c is not None and np.any(np.hypot(c[..., 0], c[..., 1]) <= 0):
        raise ValueError("normal must be a nonzero vector (the inward contact normal)")
    return safe_unit(n)


def resolve_contact_model(mu_r, e, law, contact_model):
    """The :class:`ContactModel` of a call that takes either ``contact_model`` or
    ``mu_r``, ``e`` (and ``law``)."""
    if contact_model is not None:
        if not isinstance(contact_model, ContactModel):
            raise TypeError(f"contact_model must be a tapjax.ContactModel, got {type(contact_model).__name__}")
        if mu_r is not None or e is not None:
            raise ValueError("give either contact_model or mu_r and e, not both")
        return contact_model
    if mu_r is None or e is None:
        raise ValueError("give the contact model: contact_model=tapjax.ContactModel(mu_r, e), or mu_r= and e=")
    return ContactModel(mu_r, e, check_law(law))


def contact_frame(normal):
    """``(t, n)``: the contact frame's x axis ``(n_y, -n_x)`` and y axis (the unit inward normal)."""
    n = unit_normal(normal)
    return jnp.stack([n[..., 1], -n[..., 0]], axis=-1), n


def compliance(mass, inertia, contact, t, n, striker):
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
    check_striker(striker)
    contact = vector("contact", contact, 2)
    t, n = contact_frame(normal)
    return compliance(body.mass, body.inertia, contact, t, n, striker)


@pytree_dataclass
class Collision:
    """Outcome of :func:`collide`.

    ``twist``/``striker_twist``: post-impact ``(vx, vy, omega)`` in the world frame
    (``twist_body``/``striker_twist_body``: body-frame axes); ``impulse``: the impulse on
    the object [N s] (2,), world frame (``impulse_body``); ``contact_impulse``:
    ``(Px, Py)`` in the contact frame; ``mode``: :data:`tapjax.IMPACT_MODES` index (``-1``:
    invalid, e.g. separating bodies); ``C0``, ``S0``: the initial compression and sliding
    velocities; ``status``: :data:`tapjax.RESULTS` code.
    """

    twist: jax.Array
    striker_twist: jax.Array
    impulse: jax.Array
    contact_impulse: jax.Array
    mode: jax.Array
    C0: jax.Array
    S0: jax.Array
    twist_body: jax.Array
    striker_twist_body: jax.Array
    impulse_body: jax.Array

    @property
    def status(self):
        return jnp.where(self.mode == INVALID_IMPACT, RESULTS.invalid_input, RESULTS.converged).astype(jnp.int32)


@pytree_dataclass
class StrikeResult:
    """Outcome of :func:`strike`: the object's post-impact ``twist`` ``(vx, vy, omega)``
    -- the initial twist of its slide -- in the **world frame** (``twist_body``: body
    frame), the ``impulse`` on it (world frame (2,); ``impulse_body``),
    ``contact_impulse`` ``(Px, Py)`` in the contact frame, the impact ``mode`` and the
    ``status`` (``invalid_input`` where ``mode == -1``)."""

    twist: jax.Array
    impulse: jax.Array
    contact_impulse: jax.Array
    mode: jax.Array
    twist_body: jax.Array
    impulse_body: jax.Array

    @property
    def status(self):
        return jnp.where(self.mode == INVALID_IMPACT, RESULTS.invalid_input, RESULTS.converged).astype(jnp.int32)

    @property
    def converged(self):
        return self.status == RESULTS.converged


def _to_world(twist_body, theta):
    return jnp.concatenate([rotate(twist_body[:2], theta), twist_body[2:]])


def collide(body, striker, *, contact, normal, twist, striker_twist, mu_r=None, e=None, law="poisson",
            contact_model=None, pose=None) -> Collision:
    """One collision between a moving body and a moving striker (Appendix A.1).

    Parameters
    ----------
    body : a tapjax body (its ``mass`` and ``inertia``).
    striker : :class:`Striker`.
    contact : contact point [m], body frame (relative to the object's centre of mass).
    normal : inward normal of the object at ``contact``, body frame (normalised here).
    twist, striker_twist : pre-impact ``(vx, vy, omega)`` of the object and of the
        striker's centre of mass, world frame [m/s, rad/s].
    contact_model : a :class:`ContactModel`; or ``mu_r``, ``e``, ``law`` as in
        :func:`tapjax.impact_impulse`.
    pose : the body's world-frame pose ``(x, y, theta)`` (default: the identity).

    Returns a :class:`Collision`.  Separating or grazing bodies (``C0 >= 0``) raise
    ``ValueError`` when concrete and give ``mode == -1`` and NaN under tracing.
    ``jit``/``vmap``/``jacfwd``/``grad``.
    """
    check_body(body)
    check_striker(striker)
    model = resolve_contact_model(mu_r, e, law, contact_model)
    contact = vector("contact", contact, 2)
    t, n = contact_frame(normal)
    theta = check_pose(pose, "pose")[2]
    w_world = check_twist(twist, "twist")
    ws_world = check_twist(striker_twist, "striker_twist")
    w = jnp.concatenate([rotate(w_world[:2], -theta), w_world[2:]])
    ws = jnp.concatenate([rotate(ws_world[:2], -theta), ws_world[2:]])
    B1, B2, B3 = compliance(body.mass, body.inertia, contact, t, n, striker)
    com_s = contact + striker.offset[0] * t + striker.offset[1] * n
    arm_s = contact - com_s
    u = (w[:2] + w[2] * perp(contact)) - (ws[:2] + ws[2] * perp(arm_s))
    S0, C0 = jnp.sum(u * t), jnp.sum(u * n)
    Px, Py, mode = model.impulse(B1, B2, B3, C0, S0)
    P = Px * t + Py * n
    new = jnp.concatenate([w[:2] + P / body.mass, (w[2] + cross2(contact, P) / body.inertia)[None]])
    new_s = jnp.concatenate([ws[:2] - P / striker.mass, (ws[2] - cross2(arm_s, P) / striker.inertia)[None]])
    return Collision(_to_world(new, theta), _to_world(new_s, theta), rotate(P, theta), jnp.stack([Px, Py]), mode,
                     C0, S0, new, new_s, P)


def _speed_incidence(speed, incidence):
    speed, incidence = broadcast_float(speed, incidence)
    cs, ci = concrete(speed), concrete(incidence)
    if cs is not None and (not np.all(np.isfinite(cs)) or np.any(cs <= 0)):
        raise ValueError(f"speed must be finite and > 0 [m/s], got {cs}")
    if ci is not None and (not np.all(np.isfinite(ci)) or np.any(np.abs(ci) >= np.pi / 2)):
        raise ValueError(f"incidence must be an angle in (-pi/2, pi/2) [rad] from the inward normal, got {ci}")
    # traced: the same ranges (incidence = pi/2 in floating point still approaches by 6e-17)
    return poison(speed, jnp.isfinite(speed) & (speed > 0)), poison(incidence, jnp.abs(incidence) < jnp.pi / 2)


def strike(body, striker, *, contact, normal, speed, incidence, mu_r=None, e=None, law="poisson",
           contact_model=None, pose=None) -> StrikeResult:
    """A body at rest hit by a non-spinning striker (the thesis's tap, Appendix A.2).

    ``contact`` (body frame [m]) and inward ``normal`` (body frame) locate the hit; the
    striker moves at ``speed`` [m/s] along the inward normal turned counter-clockwise by
    ``incidence`` [rad] (``|incidence| < pi/2``).  ``contact_model`` (or ``mu_r``, ``e``,
    ``law``) is the collision law; ``pose`` the body's world-frame pose ``(x, y, theta)``
    (default: the identity).  Returns a :class:`StrikeResult` whose ``twist`` is the
    object's post-impact twist in the **world frame** -- the ``twist0`` of
    :func:`tapjax.slide` from orientation ``theta`` -- and ``twist_body`` the same in
    the body frame.  ``jit``/``vmap``/``jacfwd``/``grad``.

    Example: the plexiglas disk of Table 6.4, run B (wrecking ball at 560 mm/s, 10 deg;
    the ball's radius does not enter its ``B``; see ``experiments/impact_tables.py``)::

        body = tapjax.disk(0.049, 0.0525)
        ball = tapjax.Striker.sphere(0.0293, 0.0127)
        r = tapjax.strike(body, ball, contact=(-0.049, 0.0), normal=(1.0, 0.0),
                          speed=0.560, incidence=jnp.deg2rad(10.0),
                          contact_model=tapjax.ContactModel(mu_r=0.2, e=0.54))
    """
    check_body(body)
    check_striker(striker)
    model = resolve_contact_model(mu_r, e, law, contact_model)
    contact = vector("contact", contact, 2)  # (checked before any arithmetic)
    speed, incidence = _speed_incidence(speed, incidence)
    if speed.ndim:
        raise ValueError("speed and incidence must be scalars (use jax.vmap for batches)")
    pose = check_pose(pose, "pose")
    _, n = contact_frame(normal)
    vs = rotate(speed * rotate(n, incidence), pose[2])  # the striker's velocity, world frame
    zero = jnp.zeros((), vs.dtype)
    c = collide(body, striker, contact=contact, normal=normal, twist=jnp.zeros(3, vs.dtype),
                striker_twist=jnp.stack([vs[0], vs[1], zero]), contact_model=model, pose=pose)
    return StrikeResult(c.twist, c.impulse, c.contact_impulse, c.mode, c.twist_body, c.impulse_body)
