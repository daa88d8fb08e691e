r"""Simulated 2-D vibratory tapping: repeated identical taps (thesis section 8.2; layer 4).

Intermittent tapping in the plane: the striker hits the object, the object slides to rest,
and the striker hits it again *in the same way relative to the object* -- the same body-
frame contact point and inward normal, the same speed and angle of incidence (the tap the
thesis composes in Fig. 8.6).  Each tap is :func:`tapjax.tap` from the current pose, so
every tap gives the same body-frame displacement ``(x_f, theta_f)`` and ``N`` of them
compose to a rotation by ``N theta_f`` about one fixed point, the net centre of rotation,
at ``|x_f| / (2 sin(theta_f / 2))`` from the centre (Eq. 8.12).

As the tap shrinks the slide's path in the ``omega / v`` state space does not change
(Coulomb friction is rate independent; trajectory scaling, Eqs. 8.13-8.14), so ``x_f /
theta_f`` is fixed by the impact's ratio and the net COR tends to it as ``theta_f -> 0``
(relative excess ``~ theta_f^2 / 24``).  A sliding rim impact on an axisymmetric body puts
the impulse on the edge of the friction cone -- the impact-cone bound -- whose limit is
:attr:`tapjax.LimitingCases.intermittent_cor`; :func:`repeated_taps` shows it
numerically (tests/test_vibratory.py, experiments/vibratory_limiting_cases.py).

Why body-relative and not a striker fixed in the world: for an axisymmetric body a tap
along one fixed world line is the same in world orientation whatever the body's angle,
so every tap would give the same *world* displacement and the centre would move on a
straight line (no finite net COR); the thesis's identical taps are relative to the object.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .._core.pytree import pytree_dataclass
from .._core.status import RESULTS, check_status
from .._core.validation import check_pose
from .._sliding.integrator import DEFAULT_MAX_STEPS, DEFAULT_RTOL, DEFAULT_S_MAX
from .._tap.tap import tap
from .limiting import net_cor_distance

__all__ = ["RepeatedTaps", "repeated_taps"]


@pytree_dataclass
class RepeatedTaps:
    """Outcome of :func:`repeated_taps`.

    poses : ``(taps + 1, 3)`` world-frame poses ``(x, y, theta)`` [m, m, rad], the start
        then the rest pose after each tap.
    tap_status : ``(taps,)`` :data:`tapjax.RESULTS` code of each tap.
    status : the first failed tap's code, else ``converged``.  A failed tap's pose (and
        every later one) is NaN.
    """

    poses: jax.Array
    tap_status: jax.Array
    status: jax.Array

    @property
    def converged(self):
        return self.status == RESULTS.converged

    @property
    def net_cor(self):
        """Distance [m] from the start position of the centre to the net centre of
        rotation of the whole sequence (Eq. 8.12; valid while the total rotation is
        below ``2 pi``)."""
        d = self.poses[..., -1, :] - self.poses[..., 0, :]
        return net_cor_distance(d[..., 0], d[..., 1], d[..., 2])

    @property
    def per_tap_cor(self):
        """``(taps,)`` distance [m] from each tap's start to the net COR of that tap."""
        d = jnp.diff(self.poses, axis=-2)
        return net_cor_distance(d[..., 0], d[..., 1], d[..., 2])


def repeated_taps(body, surface, striker, contact_model, *, contact, normal, speed, incidence, taps: int, pose=None,
                  rtol=DEFAULT_RTOL, max_steps=DEFAULT_MAX_STEPS, s_max=DEFAULT_S_MAX,
                  throw: bool = False) -> RepeatedTaps:
    """``taps`` identical taps, each from the rest pose the previous one left (module
    docstring): :func:`tapjax.tap` in one ``lax.scan``.

    Parameters
    ----------
    body, surface, striker, contact_model : as for :func:`tapjax.tap`.
    contact, normal : the contact point and inward normal, **body frame** (the same for
        every tap: the striker hits the object at the same place, in the same way).
    speed, incidence : the striker's speed [m/s] and angle of incidence [rad, CCW from
        the inward normal], every tap.
    taps : number of taps (static int >= 1).
    pose : world-frame start pose ``(x, y, theta)`` (default the identity).
    rtol, max_steps, s_max : of each slide (:func:`tapjax.slide`).
    throw : raise (or fail the compiled computation) unless every tap converged.

    Returns :class:`RepeatedTaps` (world frame).  ``jit``/``vmap`` (over speeds,
    incidences, bodies ...), ``jacfwd``.  Failure: a tap's strike or slide failure is its
    ``tap_status``; later poses are NaN and ``status`` is the first failure.  Raises
    ``ValueError`` naming ``taps`` for a non-positive or non-int count (and whatever
    :func:`tapjax.tap` raises for its arguments).
    """
    if not isinstance(taps, (int, np.integer)) or isinstance(taps, bool) or taps < 1:
        raise ValueError(f"taps must be a positive int (static: the record size), got {taps!r}")
    pose0 = check_pose(pose, "pose")

    def step(p, _):
        r = tap(body, surface, striker, contact_model, pose=p, contact=contact, normal=normal, speed=speed,
                incidence=incidence, rtol=rtol, max_steps=max_steps, s_max=s_max)
        ok = (r.status == RESULTS.converged) & jnp.all(jnp.isfinite(p))
        status = jnp.where(jnp.all(jnp.isfinite(p)), r.status, RESULTS.nonfinite).astype(jnp.int32)
        nxt = jnp.where(ok, r.final_pose, jnp.nan)
        return nxt, (nxt, status)

    _, (poses, status) = jax.lax.scan(step, pose0, None, length=int(taps))
    poses = jnp.concatenate([pose0[None], poses], axis=0)
    bad = status != RESULTS.converged
    first = jnp.where(jnp.any(bad), status[jnp.argmax(bad)], RESULTS.converged).astype(jnp.int32)
    out = RepeatedTaps(poses, status, first)
    check_status(out.status, throw, "repeated_taps: a tap failed")
    return out
