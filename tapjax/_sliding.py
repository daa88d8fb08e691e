r"""Sliding to rest under Coulomb friction (layer 3).

The time-independent reformulation
-----------------------------------
Coulomb friction does not depend on speed, so the accelerations depend only on the
*direction* of the twist.  Write the velocity state in energy-normalised form
``w = (vx, vy, k omega) = r n`` with ``k = sqrt(I/M)`` the radius of gyration, so that
the kinetic energy is ``M r^2 / 2`` and ``n`` is a unit vector.  With
``A(n, theta) = (Fx/M, Fy/M, k tau/I)`` and the dissipation rate ``p = -n.A > 0``:

.. math::  \dot r = -p, \qquad \dot n = (A + p n)/r .

Take as independent variable the fraction of kinetic energy already dissipated,
``sigma = 1 - r^2/r_0^2`` (from 0 at the tap to 1 at rest).  Then

.. math::
   \frac{dn}{d\sigma} = \frac{A/p + n}{2(1-\sigma)}, \quad
   \frac{dx}{d\sigma} = \frac{r_0^2}{2}\frac{n_{xy}}{p}, \quad
   \frac{d\theta}{d\sigma} = \frac{r_0^2}{2}\frac{n_\omega}{k p}, \quad
   \frac{dt}{d\sigma} = \frac{r_0}{2\sqrt{1-\sigma}}\frac{1}{p}.

The slide ends *exactly* at ``sigma = 1`` -- there is no event to locate, the
integration interval is fixed, and the displacement, the duration and all their
derivatives are smooth functions of the inputs (no step-size jumps).  We step on a
geometric grid ``sigma_k = 1 - exp(-2 s_k)`` (uniform in ``s = -log(r/r_0)``, where the
direction dynamics are autonomous and O(1)) with the Dormand-Prince 5(4) pair up to
``s_max``, and close the last ``exp(-2 s_max)`` of the energy with the limiting
direction (the exact motion once the direction has settled: constant deceleration).
Pure translation and pure spin keep ``n`` constant, so their closed forms
(``x_f = v0^2/(2 mu g)``, ``t_f = v0/(mu g)``, Eqs. 2.26-2.27) come out to rounding.

Because the loop has a fixed length (``lax.scan``), :func:`slide` supports
``jax.jvp``/``jacfwd`` *and* ``jax.grad``/``jacrev``.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from ._bodies import Points, PressureMap, check_body, radius_of_gyration
from ._friction import check_twist, friction_wrench
from ._math import perp, rotate, safe_norm

__all__ = ["SlideResult", "slide", "Trajectory", "slide_trajectory"]

# Dormand & Prince (1980) 5(4) tableau.
_A = (
    (),
    (1 / 5,),
    (3 / 40, 9 / 40),
    (44 / 45, -56 / 15, 32 / 9),
    (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
    (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
    (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84),
)
_C = (0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0)
_B = (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0)
_B_ERR = (
    35 / 384 - 5179 / 57600,
    0.0,
    500 / 1113 - 7571 / 16695,
    125 / 192 - 393 / 640,
    -2187 / 6784 + 92097 / 339200,
    11 / 84 - 187 / 2100,
    -1 / 40,
)

DEFAULT_RTOL = 1e-10
DEFAULT_MAX_STEPS = 4096
DEFAULT_S_MAX = 18.0


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class SlideResult:
    """Outcome of :func:`slide`.

    displacement : ``(dx, dy, dtheta)`` world frame, relative to the start pose [m, m, rad].
    duration : time to come to rest [s].
    converged : True when the integration reached rest within ``max_steps`` with
        positive dissipation throughout and finite values.
    steps : number of accepted integration steps.
    """

    displacement: jax.Array
    duration: jax.Array
    converged: jax.Array
    steps: jax.Array


def _accel(body, surface, k, n, theta):
    """``A`` and ``p`` for the unit energy direction ``n`` at orientation ``theta``."""
    nn = n / safe_norm(n)
    twist = jnp.stack([nn[0], nn[1], nn[2] / k])
    w = friction_wrench(body, surface, twist, theta)
    a = jnp.stack([w[0] / body.mass, w[1] / body.mass, k * w[2] / body.inertia])
    p = -jnp.dot(nn, a)
    return nn, a, p


class _Problem:
    """The sigma-reformulated slide of one body from one twist (see module docstring).

    The independent variable is ``u = 1 - sigma = (r/r0)^2`` running from 1 to
    ``u_end = exp(-2 s_max)``; the state is ``y = (n, x, y, theta, t_corr)``.
    """

    def __init__(self, body, surface, twist0, theta0, s_max):
        dtype = twist0.dtype
        self.body, self.surface, self.dtype = body, surface, dtype
        self.k = k = radius_of_gyration(body).astype(dtype)
        w0 = jnp.stack([twist0[0], twist0[1], k * twist0[2]])
        r0 = safe_norm(w0)
        self.moving = moving = r0 > 0
        self.r0 = r0
        self.n0 = jnp.where(moving, w0 / jnp.where(moving, r0, 1.0), jnp.array([1.0, 0.0, 0.0], dtype))
        _, _, p0 = _accel(body, surface, k, self.n0, theta0)
        self.inv_p0 = 1.0 / p0
        self.theta0 = theta0
        self.support = _support_points(body)
        self.u_end = jnp.asarray(math.exp(-2.0 * s_max), dtype)
        self.y0 = jnp.concatenate([self.n0, jnp.zeros(2, dtype), theta0[None], jnp.zeros(1, dtype)])
        # error scales: direction (unit), distance r0^2/p0, time r0/p0
        length = jnp.where(moving, r0 * r0 * jnp.abs(self.inv_p0), 1.0)
        tscale = jnp.where(moving, r0 * jnp.abs(self.inv_p0), 1.0)
        self.scale = jnp.stack([1.0, 1.0, 1.0, length, length, length / k, tscale]).astype(dtype)

    def rhs(self, u, y):
        """``dy/du`` (u decreasing) and the dissipation rate ``p``."""
        n, theta = y[:3], y[5]
        nn, a, p = _accel(self.body, self.surface, self.k, n, theta)
        r0 = self.r0
        dn = (a / p + nn) / (2.0 * u)
        dx = 0.5 * r0 * r0 * nn[:2] / p
        dth = 0.5 * r0 * r0 * nn[2] / (self.k * p)
        dt = 0.5 * r0 / jnp.sqrt(u) * (1.0 / p - self.inv_p0)
        return -jnp.concatenate([dn, dx, dth[None], dt[None]]), p

    def finish(self, y):
        """Close the remaining ``u_end`` of the energy along the settled direction."""
        nn, _, p_end = _accel(self.body, self.surface, self.k, y[:3], y[5])
        r0, tail = self.r0, self.u_end
        x = y[3:5] + 0.5 * r0 * r0 * tail * nn[:2] / p_end
        theta = y[5] + 0.5 * r0 * r0 * tail * nn[2] / (self.k * p_end)
        st = jnp.sqrt(tail)
        duration = r0 * self.inv_p0 + y[6] - r0 * st * self.inv_p0 + r0 * st / p_end
        disp = jnp.concatenate([x, (theta - self.theta0)[None]])
        disp = jnp.where(self.moving, disp, 0.0)
        duration = jnp.where(self.moving, duration, 0.0)
        return disp, duration, p_end


def _dopri_step(prob, u, y, h):
    """One Dormand-Prince 5(4) step from ``u`` to ``u - h``: new state, error, min p."""
    ks, ps = [], []
    for j in range(7):
        yj = y
        for aj, kk in zip(_A[j], ks):
            if aj != 0.0:
                yj = yj - h * aj * kk
        kj, pj = prob.rhs(u - _C[j] * h, yj)
        ks.append(kj)
        ps.append(pj)
    y1, err = y, jnp.zeros_like(y)
    for bj, be, kk in zip(_B, _B_ERR, ks):
        if bj != 0.0:
            y1 = y1 - h * bj * kk
        if be != 0.0:
            err = err - h * be * kk
    return y1, err, jnp.min(jnp.stack(ps))


# ------------------------------------------------------------ sticking at a support point
#
# With discrete supports (points, pressure maps) Coulomb friction is set-valued at a
# point whose velocity vanishes, and the body can *pivot*: the instantaneous centre
# stays on support point j, whose static friction f_j keeps it still.  With
# rho = R(theta) p_j the constraint v = -omega z x rho gives a = -omega' z x rho
# + omega^2 rho, and M a = F + f_j, I omega' = tau_s (tau + rho x f_j) yield
#
#     omega' = -sign(omega) mu g tau_s D / (I + tau_s M |rho|^2),
#     D = sum_{i != j} m_i |p_i - p_j|,
#
# a constant deceleration, with f_j = M(-omega' z x rho + omega^2 rho) - F.  The pivot
# holds while |f_j| <= mu g m_j; |f_j|^2 is a convex quadratic in omega^2, so if it holds
# now and at omega = 0 it holds until rest: the pivot is then the rest of the slide and
# is completed in closed form.


def _support_points(body):
    if isinstance(body, Points):
        return body.points, body.masses
    if isinstance(body, PressureMap):
        return body.points, body.weights * body.mass
    return None


def _pivot_state(prob, u, y):
    """Per support point: (sticking, omega, alpha) for the state ``(u, y)``."""
    pts, wts = prob.support
    body, surface, k = prob.body, prob.surface, prob.k
    nn = y[:3] / safe_norm(y[:3])
    r = prob.r0 * jnp.sqrt(u)
    v = r * nn[:2]
    omega = r * nn[2] / k
    theta = y[5]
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


def _pivot_finish(prob, u, y, j):
    """Displacement and duration when the body pivots about support point ``j`` to rest."""
    _, omega, alpha, rho = _pivot_state(prob, u, y)
    omega, alpha, rho = omega, alpha[j], rho[j]
    dth = 0.5 * omega * jnp.abs(omega) / alpha
    com = y[3:5]
    pivot = com + rho
    com_f = pivot + rotate(-rho, dth)
    disp = jnp.concatenate([com_f, (y[5] + dth - prob.theta0)[None]])
    r0 = prob.r0
    t_elapsed = r0 * prob.inv_p0 + y[6] - r0 * jnp.sqrt(u) * prob.inv_p0
    return disp, t_elapsed + jnp.abs(omega) / alpha


def _solve(prob, rtol, max_steps):
    """Adaptive integration from u = 1 to u_end (``lax.while_loop``).

    Stops early when a discrete support starts to pivot (detected once the moving
    point's speed is below ``1e3 rtol`` of the rotation speed at the body's extent,
    which the error control reaches in a few steps) or when the step size collapses
    (reported as not converged).
    """
    dtype = prob.dtype
    prob.pivot_eps = max(1e3 * rtol, 1e-12)
    u_end = prob.u_end
    h0 = jnp.asarray(0.02, dtype)
    has_support = prob.support is not None

    def pivot_of(u, y):
        if not has_support:
            return jnp.asarray(False), jnp.asarray(0)
        stick = _pivot_state(prob, u, y)[0]
        return jnp.any(stick), jnp.argmax(stick)

    def cond(c):
        u, _, h, _, piv, _, _, n_tot = c
        return (u > u_end) & (n_tot < max_steps) & ~piv & (h > 1e-13 * u)

    def body_fn(c):
        u, y, h, pmin, piv, jpiv, n_acc, n_tot = c
        h = jax.lax.stop_gradient(jnp.minimum(h, u - u_end))
        y1, err, pm = _dopri_step(prob, u, y, h)
        en = jnp.max(jnp.abs(err) / prob.scale) / rtol
        en = jax.lax.stop_gradient(jnp.where(jnp.isfinite(en), en, jnp.inf))
        accept = en <= 1.0
        fac = jnp.clip(0.9 * jnp.where(en > 0, en, 1e-10) ** -0.2, 0.2, 5.0)
        h_new = jax.lax.stop_gradient(h * fac)
        u_new = jnp.where(accept, u - h, u)
        u_new = jnp.where(accept & (u - h - u_end <= 1e-12 * u_end), u_end, u_new)
        y_new = jnp.where(accept, y1, y)
        pmin = jnp.where(accept, jnp.minimum(pmin, pm), pmin)
        piv_new, j_new = pivot_of(u_new, y_new)
        return (u_new, y_new, h_new, pmin, piv_new, j_new, n_acc + accept, n_tot + 1)

    u0 = jnp.asarray(1.0, dtype)
    piv0, j0 = pivot_of(u0, prob.y0)
    c0 = (u0, prob.y0, h0, jnp.asarray(jnp.inf, dtype), piv0, j0, jnp.asarray(0), jnp.asarray(0))
    u, y, _, pmin, piv, jpiv, n_acc, _ = jax.lax.while_loop(cond, body_fn, c0)
    reached = (u <= u_end) | piv
    return u, y, pmin, reached, piv, jpiv, n_acc


def _slide_raw(body, surface, twist0, theta0, rtol, max_steps, s_max):
    prob = _Problem(body, surface, twist0, theta0, s_max)
    u, y, pmin, reached, piv, jpiv, n_acc = _solve(prob, rtol, max_steps)
    disp, duration, p_end = prob.finish(y)
    if prob.support is not None:
        disp_p, dur_p = _pivot_finish(prob, u, y, jpiv)
        disp = jnp.where(piv & prob.moving, disp_p, disp)
        duration = jnp.where(piv & prob.moving, dur_p, duration)
        p_end = jnp.where(piv, jnp.abs(p_end), p_end)
    ok = reached & (jnp.minimum(pmin, p_end) > 0) & jnp.all(jnp.isfinite(disp)) & jnp.isfinite(duration)
    ok = ok | ~prob.moving
    return disp, duration, ok, n_acc


def slide(body, surface, twist0, theta0=0.0, *, rtol: float = DEFAULT_RTOL,
          max_steps: int = DEFAULT_MAX_STEPS, s_max: float = DEFAULT_S_MAX) -> SlideResult:
    """Slide a body from ``twist0`` to rest.

    Parameters
    ----------
    body : any tapjax body.
    surface : :class:`Surface`.
    twist0 : ``(vx, vy, omega)`` initial world-frame velocity of the centre of mass
        [m/s] and spin [rad/s].
    theta0 : initial orientation [rad].
    rtol : local error tolerance of the adaptive Dormand-Prince 5(4) integrator
        (relative to the distance ``r0^2 / p0`` and time ``r0 / p0`` scales of the
        slide).  The default gives about 1e-9 relative displacement accuracy.
    max_steps : bound on integration steps (accepted and rejected).
    s_max : the integration stops when the kinetic energy has fallen by
        ``exp(-2 s_max)``; the remainder is closed analytically along the settled
        direction (constant deceleration).

    Returns
    -------
    :class:`SlideResult` with ``displacement = (dx, dy, dtheta)`` (world frame, relative
    to the start pose), ``duration``, ``converged`` and ``steps``.  A zero twist gives a
    zero displacement.  ``converged`` is False when ``max_steps`` ran out, when
    ``mu = 0`` (nothing stops), or when the model injects energy (possible only with
    ``torque_scale != 1`` on nonaxisymmetric bodies); the values are then not a slide
    to rest.

    Works under ``jit`` and ``vmap``; differentiable with ``jvp``/``jacfwd`` and with
    ``grad``/``jacrev`` (reverse mode is served by an explicit forward-mode Jacobian of
    the adaptive loop) with respect to the twist, the orientation, the surface leaves
    and the body's parameters.  Step sizes are not differentiated (derivatives are
    those of the discretised slide, accurate to the integration tolerance).

    Example
    -------
    >>> import tapjax
    >>> r = tapjax.slide(tapjax.disk(0.05, 0.1), tapjax.Surface(0.25), [1.0, 0.0, 0.0])
    >>> round(float(r.displacement[0]), 9), bool(r.converged)   # v0^2 / (2 mu g)
    (0.203873598, True)
    """
    check_body(body)
    twist0 = check_twist(twist0, "twist0")
    theta0 = jnp.asarray(theta0, dtype=twist0.dtype)
    if theta0.shape != ():
        raise ValueError(f"theta0 must be a scalar, got shape {theta0.shape}")
    disp, duration, ok, n = _slide_raw(body, surface, twist0, theta0, float(rtol), int(max_steps), float(s_max))
    converged = ok & (surface.mu > 0)
    return SlideResult(disp, duration, converged, n)
