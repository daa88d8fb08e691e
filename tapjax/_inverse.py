r"""Inverse sliding: the initial twist that slides a body to a wanted displacement
(thesis sections 2.1.5 and 2.2; layer 4).

Axisymmetric bodies (disk, ring, annulus)
-----------------------------------------
The friction force is parallel to the velocity, so the body translates along the
direction of its initial velocity: that direction is the direction of the wanted
translation ``d``, and what remains is two equations ``x_f(v0, omega0) = |d|``,
``theta_f(v0, omega0) = alpha``.  By trajectory scaling (section 2.1.6) a slide from
``r (cos psi, 0, sin psi / k)`` moves ``r^2 (X(psi), Theta(psi))`` and the ratio
``X / Theta`` decreases monotonically from infinity (pure translation) to 0 (pure
spin).  The *ratio method* therefore solves the one monotone equation

.. math::  G(\psi) = \operatorname{atan2}(X(\psi), k\Theta(\psi))
           - \operatorname{atan2}(|d|, k|\alpha|) = 0

by safeguarded Newton (bisection bracket, derivative by forward mode through the
integration) and sets ``r`` by the scaling law.  Every target has exactly one
solution; pure translation (``psi = 0``), pure rotation (``psi = pi/2``) and negative
rotations (mirror symmetry) included.  ``method="table"`` runs the same solve on the
one-variable table (:func:`tapjax.axisymmetric_table`), for batches.  The thesis's own
rectangle-elimination bisection (Fig. 2.7) is :func:`thesis_bisection`.

Other bodies
------------
Newton shooting on ``(vx, vy, omega)`` with the Jacobian of the slide from
``jax.jacfwd`` (section 2.2.1) and a backtracking line search, started from the
*practical method* of section 2.2.3: for a direction ``phi`` of the initial velocity,
solve the along-``phi`` translation and the rotation (two monotone level curves) and
root-find on ``phi`` for the normal translation.  Its inner solves start from the
equivalent disk (same pure-spin torque, Eq. 6.1, and same spin decay).

Derivatives of a solution with respect to the target, the surface and the body come
from the implicit function theorem, ``d twist0 / d target = J^{-1}``, not from the
iterations.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

from ._axisymmetric import axisymmetric_table, table_eligible, table_slide
from ._bodies import AXISYMMETRIC, Disk, check_body, is_axisymmetric, radius_of_gyration
from ._friction import friction_wrench
from ._math import safe_norm
from ._sliding import DEFAULT_MAX_STEPS, DEFAULT_RTOL, DEFAULT_S_MAX, _differentiable_slide, _slide_raw, slide

__all__ = ["SolveResult", "solve_slide", "thesis_bisection", "equivalent_disk", "BisectionResult"]

AXISYMMETRIC_METHODS = ("auto", "ratio", "table", "bisection")
GENERAL_METHODS = ("auto", "newton", "practical", "practical-newton")


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class SolveResult:
    """Outcome of :func:`solve_slide`.

    twist0 : ``(vx, vy, omega)`` world-frame initial twist [m/s, m/s, rad/s].
    converged : True only when the slide from ``twist0`` (integrated again at the end)
        reaches the target within the tolerance and converged itself.
    residual : ``slide(twist0).displacement - target`` [m, m, rad] of that final slide.
    iterations : iterations of the solver (outer iterations for the practical method).
    evaluations : forward integrations spent (a Jacobian evaluation counts as one).
    """

    twist0: jax.Array
    converged: jax.Array
    residual: jax.Array
    iterations: jax.Array
    evaluations: jax.Array


def _check_target(target, name="displacement"):
    target = jnp.asarray(target)
    if not jnp.issubdtype(target.dtype, jnp.floating):
        target = target.astype(jnp.result_type(float))
    if target.shape[-1:] != (3,) or target.ndim not in (1, 2):
        raise ValueError(f"{name} must have shape (3,) = (dx, dy, dtheta) or (N, 3); got {target.shape}")
    if not isinstance(target, jax.core.Tracer) and not bool(jnp.all(jnp.isfinite(target))):
        raise ValueError(f"{name} must be finite, got {np.asarray(target)}")
    return target


def _met(residual, target, tol):
    """Mixed absolute/relative acceptance: translation and rotation errors at most
    ``tol (1 + |target part|)`` (metres and radians)."""
    pos = safe_norm(residual[:2]) <= tol * (1.0 + safe_norm(target[:2]))
    rot = jnp.abs(residual[2]) <= tol * (1.0 + jnp.abs(target[2]))
    return pos & rot & jnp.all(jnp.isfinite(residual))


# ------------------------------------------------------------------ axisymmetric: ratio


def _safeguarded_newton(g_and_dg, x0, lo, hi, max_iter, xtol=1e-15, gtol=1e-15):
    """Root of a decreasing scalar function on ``[lo, hi]`` (``g(lo) >= 0 >= g(hi)``):
    Newton steps, bisection whenever a step leaves the bracket.  ``g_and_dg(x)`` returns
    ``(g, dg, aux)``; returns ``(x, aux, iterations)`` at the last point evaluated."""

    def cond(c):
        return ~c[-1] & (c[-2] < max_iter)

    def body(c):
        x, _, _, lo, hi, it, _ = c
        g, dg, aux = g_and_dg(x)
        lo = jnp.where(g >= 0, x, lo)
        hi = jnp.where(g <= 0, x, hi)
        xn = x - g / dg
        bad = ~jnp.isfinite(xn) | (xn <= lo) | (xn >= hi)
        xn = jnp.where(bad, 0.5 * (lo + hi), xn)
        done = (jnp.abs(g) <= gtol) | (jnp.abs(xn - x) <= xtol) | (hi - lo <= xtol)
        return jnp.where(done, x, xn), x, aux, lo, hi, it + 1, done

    aux0 = jax.eval_shape(lambda: g_and_dg(x0)[2])
    aux0 = jax.tree_util.tree_map(lambda a: jnp.zeros(a.shape, a.dtype), aux0)
    c0 = (x0, x0, aux0, lo, hi, jnp.asarray(0), jnp.asarray(False))
    _, x_eval, aux, _, _, it, _ = jax.lax.while_loop(cond, body, c0)
    return x_eval, aux, it


def _ratio_solve(unit_fn, k, target, max_iter):
    """Twist of the ratio method given ``unit_fn(psi) -> (X, Theta)`` (a slide of unit
    ``r``).  Returns ``(twist, iterations)``."""
    dtype = target.dtype
    dist = safe_norm(target[:2])
    alpha = jnp.abs(target[2])
    # (a zero target is met at psi = 0 with r = 0)
    rho_t = jnp.where((dist == 0) & (alpha == 0), jnp.pi / 2, jnp.arctan2(dist, k * alpha))

    def angle(psi):
        x, th = unit_fn(psi)
        return jnp.arctan2(x, k * th), (x, th)

    def g_and_dg(psi):
        a, da, aux = jax.jvp(angle, (psi,), (jnp.ones_like(psi),), has_aux=True)
        return a - rho_t, da, aux

    half_pi = jnp.asarray(jnp.pi / 2, dtype)
    # pure translation and pure rotation start (and end) exactly at psi = 0 and pi/2
    psi0 = jnp.where(alpha == 0, 0.0, jnp.where(dist == 0, half_pi, jnp.clip(half_pi - rho_t, 0.0, half_pi)))
    psi, (x1, th1), it = _safeguarded_newton(g_and_dg, psi0, jnp.zeros((), dtype), half_pi, max_iter)
    r2 = (dist * x1 + k * k * alpha * th1) / (x1 * x1 + k * k * th1 * th1)
    r = jnp.sqrt(jnp.maximum(r2, 0.0))
    unit_d = jnp.where(dist > 0, target[:2] / jnp.where(dist > 0, dist, 1.0), jnp.array([1.0, 0.0], dtype))
    cos_psi = jnp.where(psi == half_pi, 0.0, jnp.cos(psi))  # exactly zero for pure spin
    twist = jnp.concatenate([r * cos_psi * unit_d, (jnp.sign(target[2]) * r * jnp.sin(psi) / k)[None]])
    moving = (dist > 0) | (alpha > 0)
    return jnp.where(moving, twist, 0.0), it


def _direct_unit(body, surface, k, rtol, max_steps, s_max):
    def unit(psi):
        tw = jnp.stack([jnp.cos(psi), jnp.zeros_like(psi), jnp.sin(psi) / k])
        d = _slide_raw(body, surface, tw, jnp.zeros_like(psi), rtol, max_steps, s_max)[0]
        return d[0], d[2]

    return unit


def _table_unit(table):
    def unit(psi):
        tw = jnp.stack([jnp.cos(psi), jnp.zeros_like(psi), jnp.sin(psi) / table.k])
        d = table_slide(table, tw)[0]
        return d[0], d[2]

    return unit


# --------------------------------------------------------------------- general: Newton


def _weights(body):
    """Residual weights: metres for translation, rotation times the body's extent."""
    return jnp.stack([jnp.ones(()), jnp.ones(()), body.extent]).astype(jnp.result_type(float))


def _newton(fun, z0, scale, accept, max_iter, max_halvings=8):
    """Damped Newton on ``fun(z) -> (F, ok)`` (``F`` of the size of ``z``) with the
    Jacobian by ``jax.jacfwd`` and a backtracking line search on ``|F * scale|``.

    Returns ``(z, F, iterations, evaluations)``; stops when ``accept(F)`` or when no
    step along the Newton direction decreases the residual.
    """

    def value_and_jac(z):
        def g(zz):
            f, ok = fun(zz)
            return f, (f, ok)

        jac, (f, ok) = jax.jacfwd(g, has_aux=True)(z)
        return f, jac, ok

    def norm(f, ok):
        v = safe_norm(f * scale)
        return jnp.where(ok & jnp.isfinite(v), v, jnp.inf)

    n = z0.shape[0]

    def cond(c):
        z, f, jac, ok, it, ev, stuck = c
        return (it == 0) | (~accept(f, ok) & ~stuck & (it <= max_iter))

    def body(c):
        z, f, jac, ok, it, ev, _ = c
        first = it == 0  # the first pass evaluates the starting point
        step = jnp.linalg.solve(jac, -f)
        step = jnp.where(jnp.all(jnp.isfinite(step)) & ~first, step, jnp.zeros_like(step))
        n0 = jnp.where(first, jnp.inf, norm(f, ok))

        def ls_cond(s):
            return ~s[-1] & (s[-2] < max_halvings)

        def ls_body(s):
            lam, _, _, _, _, tries, _ = s
            zt = z + lam * step
            ft, jt, okt = value_and_jac(zt)
            good = first | (norm(ft, okt) < (1.0 - 1e-4 * lam) * n0)
            return lam * 0.5, zt, ft, jt, okt, tries + 1, good

        s0 = (jnp.ones((), z.dtype), z, f, jac, ok, jnp.asarray(0), jnp.asarray(False))
        _, zt, ft, jt, okt, tries, good = jax.lax.while_loop(ls_cond, ls_body, s0)
        z = jnp.where(good, zt, z)
        f = jnp.where(good, ft, f)
        jac = jnp.where(good, jt, jac)
        ok = jnp.where(good, okt, ok)
        return z, f, jac, ok, it + 1, ev + tries, ~good

    dtype = z0.dtype
    c0 = (z0, jnp.full((n,), jnp.inf, dtype), jnp.eye(n, dtype=dtype), jnp.asarray(False), jnp.asarray(0),
          jnp.asarray(0), jnp.asarray(False))
    z, f, _, ok, it, ev, _ = jax.lax.while_loop(cond, body, c0)
    return z, f, ok, it - 1, ev


def equivalent_disk(body, surface):
    """The disk model of a body used for starting guesses (thesis Eq. 6.1, generalised).

    Same mass; radius ``R = (3/2) tau_0 / (mu M g tau_s)`` so that its pure-spin friction
    torque ``tau_0`` equals the body's; surface torque scale multiplied by
    ``I_disk / I_body`` so that pure spin also decays at the body's rate.  Returns
    ``(disk, surface)``.
    """
    tw = jnp.array([0.0, 0.0, 1.0], jnp.result_type(float))
    tau0 = -friction_wrench(body, surface, tw)[2]
    radius = 1.5 * tau0 / (surface.mu * surface.g * surface.torque_scale * body.mass)
    dk = Disk(radius=radius, mass=body.mass)
    scale = surface.torque_scale * dk.inertia / body.inertia
    surf = jax.tree_util.tree_unflatten(jax.tree_util.tree_structure(surface), [surface.mu, surface.g, scale])
    return dk, surf


GUESS_RTOL = 1e-7


def _disk_guess(body, surface, target, max_steps, s_max):
    """Ratio-method solution of the equivalent disk (loose integration)."""
    dk, ds = equivalent_disk(body, surface)
    k = radius_of_gyration(dk).astype(target.dtype)
    twist, _ = _ratio_solve(_direct_unit(dk, ds, k, GUESS_RTOL, max_steps, s_max), k, target, 40)
    return twist


def _practical(body, surface, target, theta0, tol, max_outer, max_inner, rtol, max_steps, s_max):
    """Thesis section 2.2.3: 1-D root find on the direction ``phi`` of the initial
    velocity; for each ``phi`` a 2-D Newton solve of the along-``phi`` translation and the
    rotation, started from the equivalent disk.  Returns ``(twist, outer_iterations,
    evaluations)``."""
    dtype = target.dtype
    dist = safe_norm(target[:2])
    phi_t = jnp.arctan2(target[1], target[0])
    scale2 = jnp.stack([jnp.ones((), dtype), body.extent.astype(dtype)])

    def inner(phi):
        e = jnp.stack([jnp.cos(phi), jnp.sin(phi)])
        d_par = jnp.dot(target[:2], e)
        sub = jnp.stack([d_par, jnp.zeros_like(d_par), target[2]])
        g = _disk_guess(body, surface, sub, max_steps, s_max)
        z0 = jnp.stack([jnp.where(d_par > 0, g[0], 0.0), g[2]])

        def fun(z):
            tw = jnp.stack([z[0] * e[0], z[0] * e[1], z[1]])
            d, _, ok, _ = _slide_raw(body, surface, tw, theta0, rtol, max_steps, s_max)
            return jnp.stack([jnp.dot(d[:2], e) - d_par, d[2] - target[2]]), ok

        def accept(f, ok):
            return ok & (jnp.abs(f[0]) <= 0.1 * tol * (1 + dist)) & (jnp.abs(f[1]) <= 0.1 * tol * (1 + jnp.abs(target[2])))

        z, _, _, _, ev = _newton(fun, z0, scale2, accept, max_inner)
        tw = jnp.stack([z[0] * e[0], z[0] * e[1], z[1]])
        d = _slide_raw(body, surface, tw, theta0, rtol, max_steps, s_max)[0]
        # signed angle from the target direction to the achieved one
        miss = jnp.arctan2(target[0] * d[1] - target[1] * d[0], jnp.dot(target[:2], d[:2]))
        return tw, miss, ev + 1

    def cond(c):
        p0, m0, p1, m1, tw, it, ev = c
        return (it == 0) | ((jnp.abs(m1) * dist > 0.1 * tol * (1 + dist)) & (it < max_outer) & jnp.isfinite(m1))

    def body_fn(c):
        p0, m0, p1, m1, tw, it, ev = c
        den = m1 - m0
        secant = p1 - m1 * (p1 - p0) / jnp.where(den != 0, den, 1.0)
        fixed = p1 - m1  # rotate the velocity by the angle it missed by
        p2 = jnp.where((it >= 2) & (den != 0), secant, fixed)
        p2 = jnp.where(it == 0, phi_t, jnp.where(jnp.isfinite(p2) & (jnp.abs(p2 - p1) < 1.0), p2, fixed))
        tw2, m2, ev2 = inner(p2)
        return p1, m1, p2, m2, tw2, it + 1, ev + ev2

    zero = jnp.zeros((), dtype)
    c0 = (zero, zero, phi_t, zero, jnp.zeros(3, dtype), jnp.asarray(0), jnp.asarray(0))
    c = jax.lax.while_loop(cond, body_fn, c0)
    return c[4], c[5], c[6]


# ------------------------------------------------------------- implicit derivatives


@functools.lru_cache(maxsize=None)
def _implicit(rtol, max_steps, s_max):
    """``twist0`` with tangents from the implicit function theorem applied to
    ``slide(body, surface, twist0, theta0) - target = 0``."""
    core = _differentiable_slide(rtol, max_steps, s_max)

    @jax.custom_jvp
    def attach(args, twist):
        return twist

    @attach.defjvp
    def rule(primals, tangents):
        (args, twist), (targs, _) = primals, tangents
        body, surface, theta0, target = args
        tb, ts, tth, ttarget = targs
        twist = jax.lax.stop_gradient(twist)
        jac = jax.jacfwd(lambda w: _slide_raw(body, surface, w, theta0, rtol, max_steps, s_max)[0])(twist)
        _, dd = jax.jvp(lambda b, s, th: core((b, s, twist, th))[0], (body, surface, theta0), (tb, ts, tth))
        return twist, jnp.linalg.solve(jac, ttarget - dd)

    return attach


# ------------------------------------------------------------------------- public API


def solve_slide(body, surface, displacement, theta0=0.0, *, method: str = "auto", tol: float = 1e-9,
                max_iter: int = 40, rtol: float = DEFAULT_RTOL, max_steps: int = DEFAULT_MAX_STEPS,
                s_max: float = DEFAULT_S_MAX, throw: bool = False) -> SolveResult:
    """The initial twist that slides ``body`` from orientation ``theta0`` to rest at
    ``displacement = (dx, dy, dtheta)`` (world frame, relative to the start pose).

    Parameters
    ----------
    body, surface : as for :func:`tapjax.slide`.
    displacement : ``(3,)`` target [m, m, rad], or ``(N, 3)`` for a batch (then
        ``theta0`` may be ``(N,)``).
    method : for disks, rings and annuli ``"ratio"`` (the monotone 1-D solve with direct
        integration), ``"table"`` (the same solve on :func:`tapjax.axisymmetric_table`;
        disks and annuli, batches) or ``"bisection"`` (the thesis's rectangle
        elimination, :func:`thesis_bisection`; Python loop, not jittable); ``"auto"``
        takes the table for batches of at least 512 disk/annulus targets and the ratio
        method otherwise.  For other bodies ``"newton"`` (Newton shooting from the
        equivalent-disk guess along the target direction), ``"practical"`` (section
        2.2.3 solved to tolerance) or ``"practical-newton"`` (two practical iterations,
        then Newton; what ``"auto"`` runs).
    tol : acceptance: translation error at most ``tol (1 + |d|)`` metres and rotation
        error at most ``tol (1 + |dtheta|)`` radians, checked on a final slide from the
        returned twist (with the table for ``"table"``, whose accuracy against direct
        integration is about 1e-8 relative).
    max_iter : iteration bound of the solver.
    rtol, max_steps, s_max : integration settings of every slide (:func:`tapjax.slide`).
    throw : raise ``RuntimeError`` (saying what failed) instead of returning a result
        with ``converged=False``.  Not available under ``jit``/``vmap``.

    Returns
    -------
    :class:`SolveResult`.  ``converged`` is True only when the final slide meets the
    tolerance: unreachable targets (for example a rotation a point set cannot make
    before it pivots to rest) come back with ``converged=False`` and the best twist found.

    Works under ``jit`` and ``vmap`` (except ``"bisection"``); ``jacfwd``/``grad`` of
    ``twist0`` with respect to the target, the surface leaves, ``theta0`` and the body
    parameters come from the implicit function theorem (the Jacobian of the slide at the
    solution), whatever method found it.
    """
    check_body(body)
    allowed = AXISYMMETRIC_METHODS if is_axisymmetric(body) else GENERAL_METHODS
    if method not in allowed:
        kind = "axisymmetric" if is_axisymmetric(body) else type(body).__name__
        raise ValueError(f"method for this {kind} body must be one of {allowed}, got {method!r}")
    target = _check_target(displacement)
    theta0 = jnp.asarray(theta0, target.dtype)
    args = (float(tol), int(max_iter), float(rtol), int(max_steps), float(s_max))
    if method == "bisection":
        if target.ndim != 1:
            raise ValueError("method='bisection' solves one target at a time")
        b = thesis_bisection(body, surface, target, xtol=tol * (1 + float(safe_norm(target[:2]))),
                             thtol=tol * (1 + abs(float(target[2]))), max_iter=max_iter, rtol=rtol)
        res = _finish_jit(body, surface, target, theta0, jnp.asarray(b.twist0), jnp.asarray(b.iterations),
                      jnp.asarray(b.evaluations), *args)
    elif target.ndim == 2:
        n = target.shape[0]
        theta0 = jnp.broadcast_to(theta0, (n,))
        use_table = method == "table" or (method == "auto" and table_eligible(body) and n >= 512)
        if method == "table" and not table_eligible(body):
            raise ValueError(f"method='table' is available for disks and annuli, not {type(body).__name__}")
        if use_table:
            res = _solve_table_batch(body, surface, target, *args)
        else:
            res = _solve_batch(body, surface, target, theta0, method, *args)
    else:
        if theta0.shape != ():
            raise ValueError(f"theta0 must be a scalar for one target, got shape {theta0.shape}")
        if method == "table":
            raise ValueError("method='table' needs a batch of targets of shape (N, 3)")
        res = _solve_one(body, surface, target, theta0, method, *args)
    if throw:
        if isinstance(res.converged, jax.core.Tracer):
            raise ValueError("throw=True needs concrete values (not under jit/vmap)")
        bad = ~np.asarray(res.converged)
        if np.any(bad):
            worst = np.max(np.abs(np.asarray(res.residual)[bad] if np.ndim(bad) else np.asarray(res.residual)))
            raise RuntimeError(
                f"solve_slide ({method}) did not reach {int(np.sum(bad))} target(s) within tol={tol}: "
                f"largest residual component {worst:.3g} after {int(np.max(np.asarray(res.iterations)))} "
                f"iterations (unreachable target, slide not converged, or max_iter too small)")
    return res


def _solve_core(body, surface, target, theta0, method, tol, max_iter, rtol, max_steps, s_max):
    """Twist, iterations and evaluations for one target (traceable)."""
    if isinstance(body, AXISYMMETRIC):
        k = radius_of_gyration(body).astype(target.dtype)
        twist, it = _ratio_solve(_direct_unit(body, surface, k, rtol, max_steps, s_max), k, target, max_iter)
        return twist, it, it + 1
    if method == "practical":
        return _practical(body, surface, target, theta0, tol, max_iter, 20, rtol, max_steps, s_max)
    ev = jnp.asarray(0)
    if method == "newton":
        z0 = _disk_guess(body, surface, target, max_steps, s_max)
        it0 = jnp.asarray(0)
    else:  # practical-newton
        z0, it0, ev = _practical(body, surface, target, theta0, tol * 1e3, 2, 3, rtol, max_steps, s_max)

    def fun(w):
        d, _, ok, _ = _slide_raw(body, surface, w, theta0, rtol, max_steps, s_max)
        return d - target, ok

    def accept(f, ok):
        return ok & _met(f, target, tol)

    w, _, _, it, ev2 = _newton(fun, z0, _weights(body), accept, max_iter)
    return w, it0 + it, ev + ev2


def _finish(body, surface, target, theta0, twist, it, ev, tol, max_iter, rtol, max_steps, s_max):
    twist = _implicit(rtol, max_steps, s_max)((body, surface, theta0, target), jax.lax.stop_gradient(twist))
    d, _, ok, _ = _slide_raw(body, surface, jax.lax.stop_gradient(twist), jax.lax.stop_gradient(theta0),
                             rtol, max_steps, s_max)
    resid = jax.lax.stop_gradient(d - target)
    conv = ok & _met(resid, jax.lax.stop_gradient(target), tol) & (surface.mu > 0)
    return SolveResult(twist, jax.lax.stop_gradient(conv), resid, it, ev + 1)


_finish_jit = jax.jit(_finish, static_argnums=(7, 8, 9, 10, 11))


def _solve_traced(body, surface, target, theta0, method, tol, max_iter, rtol, max_steps, s_max):
    sg = jax.lax.stop_gradient
    twist, it, ev = _solve_core(sg(body), sg(surface), sg(target), sg(theta0), method, tol, max_iter, rtol,
                                max_steps, s_max)
    return _finish(body, surface, target, theta0, twist, it, ev, tol, max_iter, rtol, max_steps, s_max)


@functools.partial(jax.jit, static_argnums=(4, 5, 6, 7, 8, 9))
def _solve_one(body, surface, target, theta0, method, tol, max_iter, rtol, max_steps, s_max):
    return _solve_traced(body, surface, target, theta0, method, tol, max_iter, rtol, max_steps, s_max)


@functools.partial(jax.jit, static_argnums=(4, 5, 6, 7, 8, 9))
def _solve_batch(body, surface, targets, theta0, method, tol, max_iter, rtol, max_steps, s_max):
    return jax.vmap(lambda t, th: _solve_traced(body, surface, t, th, method, tol, max_iter, rtol, max_steps,
                                                s_max))(targets, theta0)


@functools.partial(jax.jit, static_argnums=(3, 4, 5, 6, 7))
def _solve_table_batch(body, surface, targets, tol, max_iter, rtol, max_steps, s_max):
    table = axisymmetric_table(body, surface)
    unit = _table_unit(table)

    def one(target):
        twist, it = _ratio_solve(unit, table.k, target, max_iter)
        d = table_slide(table, twist)[0]
        resid = d - target
        conv = table.converged & _met(resid, target, tol) & (surface.mu > 0)
        return SolveResult(twist, conv, resid, it, it + 1)

    return jax.vmap(one)(targets)


# ------------------------------------------------------------- the thesis's bisection


@dataclasses.dataclass(frozen=True)
class BisectionResult:
    """Outcome of :func:`thesis_bisection` (plain Python values)."""

    twist0: np.ndarray
    converged: bool
    iterations: int  # subdivision rounds
    evaluations: int  # forward integrations
    rectangles: int  # live rectangles at the end


def thesis_bisection(body, surface, displacement, *, xtol: float = 0.05e-3, thtol: float = float(np.deg2rad(0.057)),
                     max_iter: int = 60, rtol: float = DEFAULT_RTOL, bound_scale: float = 1.25) -> BisectionResult:
    """The thesis's rectangle-elimination bisection for axisymmetric bodies (Fig. 2.7).

    Works in the quadrant ``v0 >= 0`` (along the wanted translation), ``omega0 >= 0``
    (mirrored for negative rotations).  Both ``x_f`` and ``theta_f`` increase in ``v0``
    and ``omega0`` (Eqs. 2.16-2.19) and their level curves meet once, the ``x_f`` curve
    the steeper, so every integrated point ``P`` rules out part of the plane: above both
    curves, the quadrant up-right of ``P``; below both, the quadrant down-left; above
    the ``x_f`` curve and below the ``theta_f`` curve, everything but up-left (and the
    mirror case).  Each round integrates the centre of every live rectangle, splits it
    in four and drops the quadrants some integrated point rules out.  The starting
    rectangle is ``[0, v_T] x [0, w_S]`` with ``v_T`` the pure translation to ``|d|``
    and ``w_S`` the pure spin to ``|alpha|``, both times ``bound_scale`` (default 1.25;
    the thesis does not state its rectangle.  The solution
    lies inside for any scale >= 1; with scale 1 it sits close to the edge ``v = v_T``
    when the spin is small, where few integrated points fall on the thin side of the
    ``x_f`` curve and rectangles are eliminated slowly).  Stops at the first centre within ``xtol``
    and ``thtol`` (defaults: the thesis's 0.05 mm and 0.057 degrees).  Python loop
    over jitted slides; for the historical comparison (the thesis: 8.6 rounds and 26
    integrations on average).
    """
    if not isinstance(body, AXISYMMETRIC):
        raise TypeError(f"thesis_bisection needs an axisymmetric body, got {type(body).__name__}")
    target = np.asarray(_check_target(displacement), float)
    dist, alpha = float(np.hypot(target[0], target[1])), float(target[2])
    unit_d = target[:2] / dist if dist > 0 else np.array([1.0, 0.0])
    sgn = 1.0 if alpha >= 0 else -1.0
    a = abs(alpha)
    evals = 0

    def run(v, w):
        nonlocal evals
        evals += 1
        tw = jnp.asarray([v * unit_d[0], v * unit_d[1], sgn * w])
        r = slide(body, surface, tw, rtol=rtol)
        d = np.asarray(r.displacement)
        return float(np.dot(d[:2], unit_d)), sgn * float(d[2])

    if dist == 0 and a == 0:
        return BisectionResult(np.zeros(3), True, 0, 0, 0)
    x_unit, _ = run(1.0, 0.0)
    _, th_unit = run(0.0, 1.0)
    v_t, w_s = np.sqrt(dist / x_unit), np.sqrt(a / th_unit)
    if not bound_scale >= 1.0:
        raise ValueError(f"bound_scale must be >= 1 (the rectangle must bound the solution), got {bound_scale}")
    rects = [(0.0, bound_scale * v_t, 0.0, bound_scale * w_s)]
    points = []  # (v, w, above_x, above_theta)

    def ruled_out(r):
        v0, v1, w0, w1 = r
        for v, w, ax, at in points:
            if ax and at and v0 >= v and w0 >= w:
                return True
            if not ax and not at and v1 <= v and w1 <= w:
                return True
            if ax and not at and (v0 >= v or w1 <= w):
                return True
            if not ax and at and (v1 <= v or w0 >= w):
                return True
        return False

    best = None
    for it in range(1, max_iter + 1):
        new = []
        for r in rects:
            v0, v1, w0, w1 = r
            vc, wc = 0.5 * (v0 + v1), 0.5 * (w0 + w1)
            x, th = run(vc, wc)
            err = (abs(x - dist), abs(th - a))
            if best is None or max(err[0] / xtol, err[1] / thtol) < best[0]:
                best = (max(err[0] / xtol, err[1] / thtol), vc, wc)
            if err[0] <= xtol and err[1] <= thtol:
                tw = np.array([vc * unit_d[0], vc * unit_d[1], sgn * wc])
                return BisectionResult(tw, True, it, evals, len(rects))
            points.append((vc, wc, x > dist, th > a))
            new += [(v0, vc, w0, wc), (vc, v1, w0, wc), (v0, vc, wc, w1), (vc, v1, wc, w1)]
        rects = [r for r in new if not ruled_out(r)]
        if not rects:
            break
    _, vc, wc = best
    return BisectionResult(np.array([vc * unit_d[0], vc * unit_d[1], sgn * wc]), False, max_iter, evals, len(rects))
