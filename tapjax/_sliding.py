r"""Sliding to rest under Coulomb friction (layer 3).

The time-independent reformulation
-----------------------------------
Coulomb friction does not depend on speed, so the accelerations depend only on the
*direction* of the twist.  Write the velocity state in energy-normalised form
``w = (vx, vy, k omega) = r n`` with ``k = sqrt(I/M)`` the radius of gyration, so that
the kinetic energy is ``M r^2 / 2`` and ``n`` is a unit vector.  With
``A(n, theta) = (Fx/M, Fy/M, k tau/I)`` and the dissipation rate ``p = -n.A > 0``:

.. math::  \dot r = -p, \qquad \dot n = (A + p n)/r .

Take as independent variable the remaining speed fraction ``u = r / r_0`` (from 1 at
the tap to 0 at rest; ``1 - u^2`` is the fraction of kinetic energy dissipated).  Then

.. math::
   \frac{dn}{du} = -\frac{A/p + n}{u}, \quad
   \frac{dx}{du} = -r_0^2 u \frac{n_{xy}}{p}, \quad
   \frac{d\theta}{du} = -r_0^2 u \frac{n_\omega}{k p}, \quad
   \frac{dt}{du} = -\frac{r_0}{p}.

The slide ends *exactly* at ``u = 0`` -- there is no event to locate, the integration
interval is fixed, and the displacement, the duration and their derivatives are smooth
functions of the inputs (no step-size jumps).  An adaptive Dormand-Prince 5(4)
integrator runs from ``u = 1`` to ``u = exp(-s_max)`` and the last ``exp(-2 s_max)``
of the energy is closed along the settled direction (the exact motion once the
direction has converged: constant deceleration).  Pure translation and pure spin keep
``n`` constant, the right-hand sides are then polynomials in ``u``, and the closed forms
(``x_f = v0^2/(2 mu g)``, ``t_f = v0/(mu g)``, Eqs. 2.26-2.27) come out to rounding.

The adaptive loop is a ``lax.while_loop`` (forward-mode differentiable); a custom JVP
rule that forms the Jacobian explicitly makes ``grad``/``jacrev`` work as well.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
from jax.custom_derivatives import SymbolicZero

from ._bodies import AXISYMMETRIC, Points, PressureMap, check_body, radius_of_gyration
from ._friction import friction_wrench
from ._math import check_twist, perp, rotate, safe_norm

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
    steps : number of accepted integration steps (0 for a table lookup).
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

    The independent variable is ``u = sqrt(1 - sigma) = r/r0`` running from 1 to
    ``u_end = exp(-s_max)``; the state is ``y = (n, x, y, theta, t)``.  In ``u`` the
    position, angle and time derivatives are polynomial for a settled direction
    (``dx/du = -r0^2 u n/p``, ``dt/du = -r0/p``), so Runge-Kutta steps reproduce the
    constant-deceleration closed forms exactly.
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
        self.u_end = jnp.asarray(math.exp(-s_max), dtype)
        self.y0 = jnp.concatenate([self.n0, jnp.zeros(2, dtype), theta0[None], jnp.zeros(1, dtype)])
        # error scales: direction (unit), distance r0^2/p0, time r0/p0
        length = jnp.where(moving, r0 * r0 * jnp.abs(self.inv_p0), 1.0)
        tscale = jnp.where(moving, r0 * jnp.abs(self.inv_p0), 1.0)
        self.scale = jnp.stack([1.0, 1.0, 1.0, length, length, length / k, tscale]).astype(dtype)

    def rhs(self, u, y):
        """``dy/du`` and the dissipation rate ``p``."""
        n, theta = y[:3], y[5]
        nn, a, p = _accel(self.body, self.surface, self.k, n, theta)
        r0 = self.r0
        dn = (a / p + nn) / u
        dx = r0 * r0 * u * nn[:2] / p
        dth = r0 * r0 * u * nn[2] / (self.k * p)
        dt = r0 / p
        return -jnp.concatenate([dn, dx, dth[None], dt[None]]), p

    def finish(self, y):
        """Close the remaining ``u_end`` of the energy along the settled direction."""
        nn, _, p_end = _accel(self.body, self.surface, self.k, y[:3], y[5])
        r0, tail = self.r0, self.u_end
        x = y[3:5] + 0.5 * r0 * r0 * tail * tail * nn[:2] / p_end
        theta = y[5] + 0.5 * r0 * r0 * tail * tail * nn[2] / (self.k * p_end)
        duration = y[6] + r0 * tail / p_end
        disp = jnp.concatenate([x, (theta - self.theta0)[None]])
        disp = jnp.where(self.moving, disp, 0.0)
        duration = jnp.where(self.moving, duration, 0.0)
        return disp, duration, p_end


def _rk_step(f, x, y, h):
    """One Dormand-Prince 5(4) step of ``dy/dx = f(x, y)[0]`` from ``x`` to ``x + h``
    (``h`` may be negative): new state, error estimate, and the ``f(...)[1]`` of every
    stage."""
    ks, aux = [], []
    for j in range(7):
        yj = y
        for aj, kk in zip(_A[j], ks):
            if aj != 0.0:
                yj = yj + h * aj * kk
        kj, a = f(x + _C[j] * h, yj)
        ks.append(kj)
        aux.append(a)
    y1, err = y, jnp.zeros_like(y)
    for bj, be, kk in zip(_B, _B_ERR, ks):
        if bj != 0.0:
            y1 = y1 + h * bj * kk
        if be != 0.0:
            err = err + h * be * kk
    return y1, err, aux


def _dopri_step(prob, u, y, h):
    """One step from ``u`` to ``u - h``: new state, error, min p."""
    y1, err, ps = _rk_step(prob.rhs, u, y, -h)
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
    r = prob.r0 * u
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
    return disp, y[6] + jnp.abs(omega) / alpha


def _solve(prob, rtol, max_steps, record=0):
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
        u, _, h, _, piv, _, _, n_tot = c[:8]
        return (u > u_end) & (n_tot < max_steps) & ~piv & (h > 1e-13 * u)

    def body_fn(c):
        u, y, h, pmin, piv, jpiv, n_acc, n_tot = c[:8]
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
        out = (u_new, y_new, h_new, pmin, piv_new, j_new, n_acc + accept, n_tot + 1)
        if record:
            bu, by = c[8], c[9]
            idx = jnp.minimum(n_acc + 1, record - 1)
            bu = jnp.where(accept, bu.at[idx].set(u_new), bu)
            by = jnp.where(accept, by.at[idx].set(y_new), by)
            out = out + (bu, by)
        return out

    u0 = jnp.asarray(1.0, dtype)
    piv0, j0 = pivot_of(u0, prob.y0)
    c0 = (u0, prob.y0, h0, jnp.asarray(jnp.inf, dtype), piv0, j0, jnp.asarray(0), jnp.asarray(0))
    if record:
        bu = jnp.full((record,), u0)
        by = jnp.broadcast_to(prob.y0, (record, prob.y0.shape[0]))
        c0 = c0 + (bu, by)
    c = jax.lax.while_loop(cond, body_fn, c0)
    u, y, _, pmin, piv, jpiv, n_acc, _ = c[:8]
    reached = (u <= u_end) | piv
    if record:
        return (u, y, pmin, reached, piv, jpiv, n_acc), (c[8], c[9])
    return u, y, pmin, reached, piv, jpiv, n_acc


def _rest(prob, u, y, piv, jpiv):
    """Displacement, duration and final dissipation rate once the loop has stopped:
    the settled-direction tail, or the closed-form pivot about support point ``jpiv``."""
    disp, duration, p_end = prob.finish(y)
    if prob.support is not None:
        disp_p, dur_p = _pivot_finish(prob, u, y, jpiv)
        pivoting = piv & prob.moving
        disp = jnp.where(pivoting, disp_p, disp)
        duration = jnp.where(pivoting, dur_p, duration)
        p_end = jnp.where(piv, jnp.abs(p_end), p_end)
    return disp, duration, p_end


def _slide_raw(body, surface, twist0, theta0, rtol, max_steps, s_max):
    prob = _Problem(body, surface, twist0, theta0, s_max)
    u, y, pmin, reached, piv, jpiv, n_acc = _solve(prob, rtol, max_steps)
    disp, duration, p_end = _rest(prob, u, y, piv, jpiv)
    ok = reached & (jnp.minimum(pmin, p_end) > 0) & jnp.all(jnp.isfinite(disp)) & jnp.isfinite(duration)
    ok = ok | ~prob.moving
    return disp, duration, ok, n_acc


@functools.lru_cache(maxsize=None)
def _differentiable_slide(rtol, max_steps, s_max):
    """``_slide_raw`` with a JVP rule that supports reverse mode.

    The adaptive loop is a ``lax.while_loop``: JAX can push tangents through it
    (forward mode) but cannot transpose it.  The rule below therefore builds the
    Jacobian of the float outputs with ``jacfwd`` -- only with respect to the leaves
    whose tangents are not symbolically zero -- and returns ``J @ t``, which is linear
    in the tangents and transposes to ``J^T ct`` for ``grad``/``vjp``/``jacrev``.
    """

    def raw(args):
        return _slide_raw(*args, rtol, max_steps, s_max)

    @jax.custom_jvp
    def core(args):
        return raw(args)

    def rule(primals, tangents):
        (args,), (targs,) = primals, tangents
        leaves, treedef = jax.tree_util.tree_flatten(args)
        tleaves = jax.tree_util.tree_leaves(targs, is_leaf=lambda x: isinstance(x, SymbolicZero))
        active = [i for i, t in enumerate(tleaves) if not isinstance(t, SymbolicZero)]
        body, surface, twist0 = args[0], args[1], args[2]
        i_tw = len(jax.tree_util.tree_leaves(body)) + len(jax.tree_util.tree_leaves(surface))
        others = [i for i in active if i != i_tw]
        out = None
        if active:
            # For axisymmetric bodies the twist Jacobian uses the symmetries of the slide:
            # displacements scale as |twist|^2 and durations as |twist| (trajectory
            # scaling, Euler: J w = (2 D, T)), and slides rotate with the twist; only the
            # remaining direction is pushed through the integration (1 tangent, not 3).
            # Orientation-dependent friction breaks scaling for other bodies (3 tangents).
            dirs = _twist_directions(twist0, isinstance(body, AXISYMMETRIC)) if i_tw in active else None

            def float_part(xs, s):
                full = list(leaves)
                for i, x in zip(others, xs):
                    full[i] = x
                if dirs is not None:
                    full[i_tw] = twist0 + s @ dirs
                d, t, ok, n = raw(jax.tree_util.tree_unflatten(treedef, full))
                return jnp.concatenate([d, t[None]]), (d, t, ok, n)

            s0 = jnp.zeros(0 if dirs is None else dirs.shape[0], twist0.dtype)
            (jac_o, jac_s), out = jax.jacfwd(float_part, argnums=(0, 1), has_aux=True)(
                [leaves[i] for i in others], s0)
            tout = jnp.zeros(4, out[0].dtype)
            for jc, i in zip(jac_o, others):
                tout = tout + jnp.tensordot(jc, tleaves[i], axes=jnp.ndim(tleaves[i]))
            if dirs is not None:
                j_tw = _assemble_twist_jacobian(twist0, out[0], out[1], dirs, jac_s, isinstance(body, AXISYMMETRIC))
                tout = tout + j_tw @ tleaves[i_tw]
        else:
            out = raw(args)
            tout = jnp.zeros(4, out[0].dtype)
        d, t, ok, n = out
        f0 = jax.dtypes.float0
        return out, (tout[:3], tout[3], np.zeros(np.shape(ok), f0), np.zeros(np.shape(n), f0))

    core.defjvp(rule, symbolic_zeros=True)
    return core


def _twist_directions(w, axisymmetric):
    """Directions to differentiate along: for axisymmetric bodies the one orthogonal to
    ``w`` and to its rotation about z; for other bodies the three axes."""
    speed = safe_norm(w[:2])
    r = safe_norm(w)
    w_hat = jnp.where(r > 0, w / jnp.where(r > 0, r, 1.0), jnp.array([0.0, 0.0, 1.0], w.dtype))
    if axisymmetric:
        rot = jnp.stack([-w[1], w[0], jnp.zeros_like(w[0])]) / jnp.where(speed > 0, speed, 1.0)
        e = jnp.cross(w_hat, rot)
        e = jnp.where(speed > 0, e, jnp.array([1.0, 0.0, 0.0], w.dtype))
        return e[None, :]
    # orientation-dependent friction breaks trajectory scaling: all three directions
    return jnp.eye(3, dtype=w.dtype)


def _assemble_twist_jacobian(w, disp, duration, dirs, cols, axisymmetric):
    """``d(disp, duration)/d twist`` (4 x 3) from the columns along ``dirs`` and the
    symmetry columns (see the JVP rule of ``_differentiable_slide``)."""
    r = safe_norm(w)
    moving = r > 0
    w_hat = jnp.where(moving, w / jnp.where(moving, r, 1.0), jnp.array([0.0, 0.0, 1.0], w.dtype))
    euler = jnp.concatenate([2.0 * disp, duration[None]]) / jnp.where(moving, r, 1.0)
    if axisymmetric:
        speed = safe_norm(w[:2])
        c_e = cols[:, 0]
        rot_dir = jnp.stack([-w[1], w[0], jnp.zeros_like(w[0])]) / jnp.where(speed > 0, speed, 1.0)
        c_rot = jnp.stack([-disp[1], disp[0], jnp.zeros_like(disp[0]), jnp.zeros_like(disp[0])]) / jnp.where(
            speed > 0, speed, 1.0)
        # at pure spin the slide is invariant under rotation: J e_y = R90 (J e_x)
        rot_dir = jnp.where(speed > 0, rot_dir, jnp.array([0.0, 1.0, 0.0], w.dtype))
        c_rot = jnp.where(speed > 0, c_rot, jnp.stack([-c_e[1], c_e[0], c_e[2], c_e[3]]))
        basis = jnp.stack([w_hat, rot_dir, dirs[0]])
        columns = jnp.stack([euler, c_rot, c_e], axis=1)
        jac = columns @ basis  # basis rows are orthonormal
        return jnp.where(moving, jac, 0.0)
    return cols


TABLE_MIN_BATCH = 512


def slide(body, surface, twist0, theta0=0.0, *, method: str = "auto", rtol: float = DEFAULT_RTOL,
          max_steps: int = DEFAULT_MAX_STEPS, s_max: float = DEFAULT_S_MAX) -> SlideResult:
    """Slide a body from ``twist0`` to rest.

    Parameters
    ----------
    body : any tapjax body.
    surface : :class:`Surface`.
    twist0 : ``(vx, vy, omega)`` initial world-frame velocity of the centre of mass
        [m/s] and spin [rad/s]; or a batch of shape ``(N, 3)``.
    theta0 : initial orientation [rad] (scalar, or ``(N,)`` for a batch).
    method : ``"direct"`` integrates every slide (about 1e-9 relative); ``"table"``
        (disks and annuli, batches only) builds the one-variable displacement table of the
        body on this surface once (:func:`tapjax.axisymmetric_table`, an integration in
        the direction angle that takes milliseconds) and looks every twist up in it
        (measured 2e-8 relative at torque_scale 1 to 1.3, up to 5e-7 near pure spin for
        torque scales without an eigendirection);
        ``"auto"`` (default) uses the table for batches of at least 512 twists of a disk
        or annulus and integrates otherwise.  Under a
        user's ``jax.vmap`` each call is a single slide and is integrated directly; pass
        the batch itself to get the table.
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
    if method not in ("auto", "direct", "table"):
        raise ValueError(f"method must be 'auto', 'direct' or 'table', got {method!r}")
    arr = jnp.asarray(twist0)
    if arr.ndim == 2:
        return _slide_batch(body, surface, arr, theta0, method, float(rtol), int(max_steps), float(s_max))
    if method == "table":
        raise ValueError("method='table' needs a batch of twists of shape (N, 3)")
    twist0 = check_twist(twist0, "twist0")
    theta0 = jnp.asarray(theta0, dtype=twist0.dtype)
    if theta0.shape != ():
        raise ValueError(f"theta0 must be a scalar, got shape {theta0.shape}")
    return _slide_jit(body, surface, twist0, theta0, float(rtol), int(max_steps), float(s_max))


def _slide_batch(body, surface, twists, theta0, method, rtol, max_steps, s_max):
    from ._axisymmetric import table_eligible

    if twists.shape[-1] != 3:
        raise ValueError(f"twist0 must have shape (N, 3) for a batch, got {twists.shape}")
    if not jnp.issubdtype(twists.dtype, jnp.floating):
        twists = twists.astype(jnp.result_type(float))
    n = twists.shape[0]
    theta0 = jnp.broadcast_to(jnp.asarray(theta0, twists.dtype), (n,))
    eligible = table_eligible(body)
    if method == "table" and not eligible:
        raise ValueError(f"method='table' is available for disks and annuli, not {type(body).__name__}")
    if method == "table" or (method == "auto" and eligible and n >= TABLE_MIN_BATCH):
        return _table_batch_jit(body, surface, twists)
    return _direct_batch_jit(body, surface, twists, theta0, rtol, max_steps, s_max)


@functools.partial(jax.jit, static_argnums=(4, 5, 6))
def _direct_batch_jit(body, surface, twists, theta0, rtol, max_steps, s_max):
    return jax.vmap(lambda t, th: _slide_jit(body, surface, t, th, rtol, max_steps, s_max))(twists, theta0)


@jax.jit
def _table_batch_jit(body, surface, twists):
    from ._axisymmetric import axisymmetric_table, table_slide

    table = axisymmetric_table(body, surface)
    disp, dur = jax.vmap(table_slide, in_axes=(None, 0))(table, twists)
    ok = table.converged & (surface.mu > 0) & jnp.all(jnp.isfinite(disp), axis=-1) & jnp.isfinite(dur)
    return SlideResult(disp, dur, ok, jnp.zeros(twists.shape[0], jnp.int32))


@functools.partial(jax.jit, static_argnums=(4, 5, 6))
def _slide_jit(body, surface, twist0, theta0, rtol, max_steps, s_max):
    core = _differentiable_slide(rtol, max_steps, s_max)
    disp, duration, ok, n = core((body, surface, twist0, theta0))
    converged = ok & (surface.mu > 0)
    return SlideResult(disp, duration, converged, n)


# ------------------------------------------------------------------------ trajectories


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Trajectory:
    """Samples of a slide at a fixed rate (see :func:`slide_trajectory`).

    times (K,) [s]; poses (K, 3) ``(x, y, theta)`` world frame, relative to the start
    position (theta absolute); twists (K, 3) ``(vx, vy, omega)``; samples after rest
    repeat the rest pose with zero twist.  ``duration`` and ``converged`` as in
    :class:`SlideResult`; ``complete`` is False when ``num_samples`` ended before rest.
    """

    times: jax.Array
    poses: jax.Array
    twists: jax.Array
    duration: jax.Array
    converged: jax.Array
    complete: jax.Array


def _hermite(t0, t1, y0, y1, d0, d1, t):
    h = t1 - t0
    hs = jnp.where(h > 0, h, 1.0)
    x = jnp.clip((t - t0) / hs, 0.0, 1.0)
    h00 = (1 + 2 * x) * (1 - x) ** 2
    h10 = x * (1 - x) ** 2
    h01 = x * x * (3 - 2 * x)
    h11 = x * x * (x - 1)
    return h00 * y0 + h10 * hs * d0 + h01 * y1 + h11 * hs * d1


@functools.partial(jax.jit, static_argnums=(4, 5, 6, 7, 8))
def _trajectory_jit(body, surface, twist0, theta0, rate, num, rtol, max_steps, s_max):
    prob = _Problem(body, surface, twist0, theta0, s_max)
    (u, y, pmin, reached, piv, jpiv, n_acc), (bu, by) = _solve(prob, rtol, max_steps, record=max_steps + 1)
    disp, duration, _ = _rest(prob, u, y, piv, jpiv)
    k, r0 = prob.k, prob.r0
    # node times, poses and twists; unused buffer rows repeat the last accepted node
    idx = jnp.arange(bu.shape[0])
    valid = idx <= n_acc
    bu = jnp.where(valid, bu, bu[n_acc])
    by = jnp.where(valid[:, None], by, by[n_acc])
    t_n = by[:, 6]
    nn = by[:, :3] / safe_norm(by[:, :3])[:, None]
    r = r0 * bu
    tw = jnp.stack([r * nn[:, 0], r * nn[:, 1], r * nn[:, 2] / k], axis=-1)
    pose = by[:, 3:6]
    acc = jax.vmap(lambda tw_, th: friction_wrench(body, surface, tw_, th))(tw, pose[:, 2])
    acc = acc / jnp.stack([body.mass, body.mass, body.inertia])
    # the rest node (or the start of a pivot, completed analytically)
    times = jnp.arange(num, dtype=twist0.dtype) / rate
    rest_pose = jnp.concatenate([disp[:2], (disp[2] + theta0)[None]])
    last_t = t_n[n_acc]
    j = jnp.clip(jnp.searchsorted(t_n[: bu.shape[0]], times, side="right") - 1, 0, bu.shape[0] - 2)
    j = jnp.minimum(j, jnp.maximum(n_acc - 1, 0))
    ta, tb = t_n[j], t_n[j + 1]
    pa, pb, va, vb, aa, ab = pose[j], pose[j + 1], tw[j], tw[j + 1], acc[j], acc[j + 1]
    tt = times[:, None]
    p_int = _hermite(ta[:, None], tb[:, None], pa, pb, va, vb, tt)
    v_int = _hermite(ta[:, None], tb[:, None], va, vb, aa, ab, tt)
    # beyond the last node: constant deceleration to rest (tail or pivot)
    last_pose, last_tw = pose[n_acc], tw[n_acc]
    tail_T = jnp.maximum(duration - last_t, 0.0)
    frac = jnp.clip((times - last_t) / jnp.where(tail_T > 0, tail_T, 1.0), 0.0, 1.0)[:, None]
    p_tail = last_pose + (rest_pose - last_pose) * (1.0 - (1.0 - frac) ** 2)
    v_tail = last_tw * (1.0 - frac)
    after = (times > last_t)[:, None]
    poses = jnp.where(after, p_tail, p_int)
    twists = jnp.where(after, v_tail, v_int)
    rest = (times >= duration)[:, None]
    poses = jnp.where(rest, rest_pose, poses)
    twists = jnp.where(rest, 0.0, twists)
    ok = reached & (pmin > 0) & jnp.all(jnp.isfinite(disp)) & (n_acc < max_steps)
    ok = (ok | ~prob.moving) & (surface.mu > 0)
    complete = times[-1] >= duration
    return Trajectory(times, poses, twists, duration, ok, complete)


def slide_trajectory(body, surface, twist0, theta0=0.0, *, rate: float = 500.0, num_samples: int | None = None,
                     rtol: float = DEFAULT_RTOL, max_steps: int = 1024, s_max: float = DEFAULT_S_MAX) -> Trajectory:
    """Sample a slide at ``rate`` [Hz] from the tap until rest (then padded with rest).

    ``num_samples`` (static) fixes the output length; ``None`` runs :func:`slide` first
    and uses ``ceil(duration * rate) + 2`` samples (not usable under ``jit``; pass a
    number there).  Between integration nodes the pose and twist are cubic Hermite
    interpolants (using twist and friction acceleration as derivatives); the last
    ``exp(-2 s_max)`` of the energy, and a pivot about a support point, follow the exact
    constant-deceleration motion in time.  These are the velocity profiles of Ch. 6.
    Forward-mode differentiable.

    Example
    -------
    >>> import tapjax
    >>> tr = tapjax.slide_trajectory(tapjax.disk(0.05, 0.1), tapjax.Surface(0.25), [1.0, 0.0, 5.0])
    >>> tr.poses.shape[1], bool(tr.complete)
    (3, True)
    """
    check_body(body)
    twist0 = check_twist(twist0, "twist0")
    theta0 = jnp.asarray(theta0, dtype=twist0.dtype)
    if not (isinstance(rate, (int, float)) and rate > 0):
        raise ValueError(f"rate must be a positive number of samples per second, got {rate!r}")
    if num_samples is None:
        res = slide(body, surface, twist0, theta0, rtol=rtol, s_max=s_max)
        dur = float(res.duration)
        if not np.isfinite(dur):
            raise ValueError("the slide did not come to rest (mu = 0?); pass num_samples explicitly")
        num_samples = int(math.ceil(dur * rate)) + 2
    if int(num_samples) < 2:
        raise ValueError(f"num_samples must be >= 2, got {num_samples}")
    return _trajectory_jit(body, surface, twist0, theta0, float(rate), int(num_samples), float(rtol),
                           int(max_steps), float(s_max))
