r"""Limiting cases of vibratory tapping (thesis sections 8.1.1-8.1.2, 8.2-8.4; layer 4).

One dimension (Eqs. 8.1-8.4): ``n`` taps that each let the object come to rest move it
``d/n`` each with ``v0 = sqrt(2 mu g d / n)`` in ``sqrt(2 d / (mu g n))``; ``n`` of them
take ``sqrt(2 d n / (mu g))`` at the average velocity ``sqrt(mu g d / (2 n))`` -> 0
(:func:`intermittent_tapping`).  (The extraction dropped ``mu`` from the printed
equations: the deceleration is ``mu g``.)

Two dimensions, axisymmetric bodies, positive rotations (:func:`limiting_cases`):

* **intermittent tapping** -- identical taps, each slide to rest; as the tap shrinks
  (trajectory scaling, Eqs. 8.13-8.14) the net centre of rotation lies at ``x_f /
  theta_f`` from the centre, a function of ``omega0 / v0`` only and decreasing in it; the
  closest one comes from the largest ratio an impact gives, the impact-cone bound
  ``mu_r R M / (I sqrt(1 + mu_r^2))`` (Eqs. 8.15, 8.19, 8.26);
* **continuous tapping** -- a tap again before the object stops: the COR tends to the
  instantaneous one ``v0 / omega0`` (Eq. 8.18), and the limit exists while the path in
  state space stays in the negative impact cone, i.e. up to the ratio where the friction
  torque-to-force ratio reaches ``T / F = R mu_r / sqrt(1 + mu_r^2)`` (Eq. 8.20);
* **pushing** -- the quasi-static pusher's force inside the friction cone at the rim
  gives the same condition (Eqs. 8.23-8.24);
* the **eigendirection** -- the ratio along which slides end (:func:`tapjax.eigendirection`).

The torque-to-force ratio ``T/F = tau_s t(q) / f(q)`` (``q = v / (R omega)``) increases
with ``omega / v``; the continuous-tapping ratio is found by bisection on ``atan q`` and
carries implicit-function derivatives.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

from .._core.pytree import pytree_dataclass
from .._core.roots import bisect, implicit_root
from .._core.validation import scalar
from .._impact.cones import directed_ratio_set
from .._sliding.reduced import check_axisymmetric, displacement_ratio, eigendirection

__all__ = ["LimitingCases", "limiting_cases", "IntermittentTapping", "intermittent_tapping", "net_cor_distance"]


@pytree_dataclass
class IntermittentTapping:
    """Eqs. 8.1-8.4 for ``n`` taps over a distance ``d``: ``v0`` [m/s] per tap,
    ``tap_time`` [s] per tap, ``total_time`` [s], ``average_velocity`` [m/s]."""

    v0: jax.Array
    tap_time: jax.Array
    total_time: jax.Array
    average_velocity: jax.Array


def intermittent_tapping(distance, n, mu, g=9.81):
    """Moving an object ``distance`` [m] by ``n`` identical taps, each slide to rest
    (1-D, deceleration ``mu g``); Eqs. 8.1-8.4.  Pure ``jax.numpy`` (every AD mode;
    ``n`` may be a float for limits)."""
    a = mu * g
    step = distance / n
    v0 = jnp.sqrt(2.0 * a * step)
    t_tap = jnp.sqrt(2.0 * step / a)
    return IntermittentTapping(v0, t_tap, n * t_tap, distance / (n * t_tap))


def net_cor_distance(dx, dy, dtheta):
    """Distance [m] from the start position of the centre to the net centre of rotation
    of a planar displacement (Fig. 8.6, Eq. 8.12): ``|x_f| / (2 sin(theta_f / 2))``
    (``inf`` for a pure translation).  Tends to ``|x_f| / theta_f`` as the displacement
    shrinks (Eq. 8.14)."""
    d = jnp.hypot(dx, dy)
    s = 2.0 * jnp.sin(0.5 * jnp.abs(dtheta))
    return jnp.where(s > 0, d / jnp.where(s > 0, s, 1.0), jnp.inf)


@pytree_dataclass
class LimitingCases:
    """The motion constraints of Table 8.1 for an axisymmetric body (positive rotations;
    negative ones are symmetric).  Ratios ``omega / v`` in rad/m, distances in m.

    intermittent_cor : closest net COR of intermittent tapping, ``x_f / theta_f`` of the
        slide started at the impact-cone bound (Eq. 8.14, 8.16).
    continuous_ratio, continuous_cor : the largest ``omega / v`` of continuous tapping
        and pushing (Eqs. 8.20, 8.24) and the closest COR ``1 / continuous_ratio``.
    cone_ratio, cone_cor : the impact-cone bound (Eq. 8.26) and its COR.
    eigen_ratio, eigen_cor : the stable eigendirection and its COR (NaN if none).
    closed : whether the continuous-tapping alignment lies above the eigendirection
        (the locus includes ``c_min``, Eq. 8.21) rather than below (Eq. 8.22).
    """

    intermittent_cor: jax.Array
    continuous_ratio: jax.Array
    continuous_cor: jax.Array
    cone_ratio: jax.Array
    cone_cor: jax.Array
    eigen_ratio: jax.Array
    eigen_cor: jax.Array
    closed: jax.Array


def _torque_force(body, surface, x):
    """``T / F`` [m] of the friction on the body sliding with ``q = tan x = v / (R omega)``."""
    r = body.extent
    q = jnp.tan(x)
    f, t_len = body.axisymmetric_profile(q * r, jnp.ones_like(q))
    return surface.torque_scale * t_len / f


def limiting_cases(body, surface, mu_r, *, rtol=1e-12) -> LimitingCases:
    """The four Table 8.1 quantities for an axisymmetric ``body`` on ``surface``, struck
    (or pushed) on its outer rim with striker friction ``mu_r``.

    body : disk, ring, annulus or radial support.  surface : :class:`tapjax.Surface`
    (``mu``, ``torque_scale``; ``mu`` cancels from every ratio except through the
    slide).  mu_r : friction between striker/pusher and body, >= 0.
    rtol : tolerance of the slide that gives ``intermittent_cor``.

    ``jit``/``vmap``; forward mode for every field, with respect to the body, surface
    and ``mu_r`` (the continuous ratio by the implicit function theorem).  Raises
    ``TypeError`` for a body that is not axisymmetric, ``ValueError`` for ``mu_r < 0``.
    """
    check_axisymmetric(body)
    mu_r = scalar("mu_r", mu_r, low=0.0, strict=False)
    cone = directed_ratio_set(body, 0.0, mu_r).upper
    eig, exists = eigendirection(body, surface)
    inter = displacement_ratio(body, surface, cone, rtol=rtol)
    r = body.extent
    target = r * mu_r / jnp.sqrt(1.0 + mu_r * mu_r)
    dtype = jnp.result_type(float)
    lo0, hi0 = jnp.asarray(1e-9, dtype), jnp.asarray(math.pi / 2 - 1e-9, dtype)
    # T/F falls as q = v/(R omega) grows: "below" = T/F above the target (x too small)
    lo, hi = bisect(lambda x: _torque_force(body, surface, x) > target, lo0, hi0, 80)

    def residual(x, p):
        b, s, tgt = p
        return _torque_force(b, s, x) - tgt

    x = implicit_root(residual, 0.5 * (lo + hi), (body, surface, target))
    cont = 1.0 / (jnp.tan(x) * r)
    return LimitingCases(intermittent_cor=inter, continuous_ratio=cont, continuous_cor=1.0 / cont, cone_ratio=cone,
                         cone_cor=1.0 / cone, eigen_ratio=eig, eigen_cor=1.0 / eig,
                         closed=exists & (cont > eig))
