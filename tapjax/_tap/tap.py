"""A tap: the strike and the slide it starts, in one call (layer 3).

The body rests at ``pose = (x, y, theta)`` in the world frame; the striker hits it at a
body-frame ``contact`` with inward ``normal`` at ``speed`` and ``incidence``; the
contact model gives the impulse and the world-frame initial twist
(:func:`tapjax.strike` with ``pose``), and :func:`tapjax.slide` from orientation
``theta`` takes the body to rest.  Everything is traced, so ``jit``, ``vmap`` over taps
and ``jacfwd`` of the final pose with respect to the striker setting, the contact, the
pose, the contact model, the surface or the body (the sensitivity of a tap, Ch. 7) work
as for the parts.
"""

from __future__ import annotations

import jax

from .._core.pytree import pytree_dataclass
from .._core.status import RESULTS, check_status, first_failure
from .._core.validation import check_pose
from .._impact.strike import strike
from .._sliding.integrator import DEFAULT_MAX_STEPS, DEFAULT_RTOL, DEFAULT_S_MAX
from .._sliding.slide import slide

__all__ = ["TapResult", "tap"]


@pytree_dataclass
class TapResult:
    """Outcome of :func:`tap`.

    final_pose : ``(x, y, theta)`` of the body at rest, world frame [m, m, rad].
    twist0 : the initial twist of the slide, world frame (``twist0_body``: body frame).
    impulse : the impulse on the body [N s], world frame (``contact_impulse``: contact
        frame ``(Px, Py)``).
    mode : the impact mode (:data:`tapjax.IMPACT_MODES`, ``-1`` invalid).
    status : :data:`tapjax.RESULTS` code of the tap (the strike's, then the slide's).
    displacement, duration : of the slide (world frame).
    """

    final_pose: jax.Array
    twist0: jax.Array
    impulse: jax.Array
    mode: jax.Array
    status: jax.Array
    twist0_body: jax.Array
    contact_impulse: jax.Array
    displacement: jax.Array
    duration: jax.Array

    @property
    def converged(self):
        return self.status == RESULTS.converged


def tap(body, surface, striker, contact_model, *, pose=None, contact, normal, speed, incidence,
        rtol=DEFAULT_RTOL, max_steps=DEFAULT_MAX_STEPS, s_max=DEFAULT_S_MAX, throw: bool = False) -> TapResult:
    """Strike ``body`` resting at ``pose`` and slide it to rest on ``surface``.

    Parameters
    ----------
    body, surface : a tapjax body and :class:`Surface`.
    striker, contact_model : a :class:`Striker` and a :class:`ContactModel`.
    pose : the body's world-frame pose ``(x, y, theta)`` before the tap (default: the
        identity).
    contact, normal : the contact point and inward normal, body frame.
    speed, incidence : the striker's speed [m/s] and angle of incidence [rad, CCW from
        the inward normal].
    rtol, max_steps, s_max, throw : as for :func:`tapjax.slide`.

    Returns
    -------
    :class:`TapResult` with ``final_pose`` (world frame) = ``pose`` plus the slide's
    displacement.  Equal to ``strike(..., pose=pose)`` followed by ``slide(..., twist0=
    strike.twist, theta0=pose[2])`` (tested to 1e-12 at random poses).  ``jit``,
    ``vmap``, ``jacfwd`` and ``grad``.
    """
    pose = check_pose(pose, "pose")
    hit = strike(body, striker, contact=contact, normal=normal, speed=speed, incidence=incidence,
                 contact_model=contact_model, pose=pose)
    moved = slide(body, surface, hit.twist, pose[2], rtol=rtol, max_steps=max_steps, s_max=s_max)
    status = first_failure((hit.status != RESULTS.converged, hit.status),
                           (moved.status != RESULTS.converged, moved.status))
    out = TapResult(pose + moved.displacement, hit.twist, hit.impulse, hit.mode, status, hit.twist_body,
                    hit.contact_impulse, moved.displacement, moved.duration)
    check_status(out.status, throw, "tap: the strike or the slide failed")
    return out
