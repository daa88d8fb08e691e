r"""Sticking at a support point (layer 2): discrete supports pivoting to rest.

With discrete supports (points, pressure maps) Coulomb friction is set-valued at a point
whose velocity vanishes, and the body can *pivot*: the instantaneous centre stays on
support point j, whose static friction f_j keeps it still.  With rho = R(theta) p_j the
constraint v = -omega z x rho gives a = -omega' z x rho + omega^2 rho, and
M a = F + f_j, I omega' = tau_s (tau + rho x f_j) yield

    omega' = -sign(omega) mu g tau_s D / (I + tau_s M |rho|^2),
    D = sum_{i != j} m_i |p_i - p_j|,

a constant deceleration, with f_j = M(-omega' z x rho + omega^2 rho) - F.  The pivot
holds while |f_j| <= mu g m_j; |f_j|^2 is a convex quadratic in omega^2, so if it holds
now and at omega = 0 it holds until rest: the pivot is then the rest of the slide and is
completed in closed form.
"""

from __future__ import annotations

import jax.numpy as jnp

from .._core.safe_math import perp, rotate, safe_norm

__all__ = ["pivot_state", "pivot_finish"]


def pivot_state(prob, u, y):
    """Per support point: ``(sticking, omega, alpha, rho)`` for the state ``(u, y)``."""
    pts, wts = prob.support
    body, surface, k = prob.body, prob.surface, prob.k
    nn = y[:3] / safe_norm(y[:3])
    r = prob.r0 * u
    v = r * nn[:2]
    omega = r * nn[2] / k
    theta = prob.theta0 + y[5]  # (y[5]: the rotation since the start)
    rho = rotate(pts, theta)  # (N, 2) world offsets of the points
    # relative speed of each point vs the rotation speed at the body's extent
    vel = v[None, :] + omega * perp(rho)
    near = safe_norm(vel) <= prob.pivot_eps * jnp.abs(omega) * body.extent
    mug = surface.mu * surface.g
    ts = surface.torque_scale
    sgn = jnp.sign(omega)
    diff = rho[None, :, :] - rho[:, None, :]  # diff[j, i] = rho_i - rho_j
    dist = safe_norm(diff)  # (N, N), zero on the diagonal
    d = jnp.sum(wts[None, :] * dist, axis=1)
    big_i = body.inertia + ts * body.mass * jnp.sum(rho * rho, axis=-1)
    alpha = mug * ts * d / big_i  # |omega'| in pivot j
    # friction of the other (sliding) points in pivot j: -mu g m_i sign z x (r_i - rho_j)/|.|
    unit = jnp.where(dist[..., None] > 0, diff / jnp.where(dist > 0, dist, 1.0)[..., None], 0.0)
    force = -mug * sgn * jnp.sum(wts[None, :, None] * perp(unit), axis=1)  # (N, 2)
    wdot = -sgn * alpha

    def reaction(w2):
        return body.mass * (-wdot[:, None] * perp(rho) + w2 * rho) - force

    limit = mug * wts
    ok_now = safe_norm(reaction(omega * omega)) <= limit
    ok_rest = safe_norm(reaction(0.0)) <= limit
    stick = near & ok_now & ok_rest & (omega != 0)
    return stick, omega, alpha, rho


def pivot_finish(prob, u, y, j):
    """Displacement and duration when the body pivots about support point ``j`` to rest."""
    _, omega, alpha, rho = pivot_state(prob, u, y)
    alpha, rho = alpha[j], rho[j]
    dth = 0.5 * omega * jnp.abs(omega) / alpha
    # com + rho - R(dth) rho, as com + (I - R(dth)) rho with 1 - cos = 2 sin^2(dth/2):
    # a tiny pivot keeps its translation's relative digits
    s, vers = jnp.sin(dth), 2.0 * jnp.sin(0.5 * dth) ** 2
    com_f = y[3:5] + jnp.stack([vers * rho[0] + s * rho[1], vers * rho[1] - s * rho[0]])
    disp = jnp.concatenate([com_f, (y[5] + dth)[None]])
    return disp, y[6] + jnp.abs(omega) / alpha
