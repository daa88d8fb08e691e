r"""Inverse sliding: the initial twist that slides a body to a wanted displacement
(thesis sections 2.1.5 and 2.2; layer 2).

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
rotations (mirror symmetry) included.  The slides are those of :func:`tapjax.slide`,
whose integration lands its steps on the directions where the instantaneous centre
crosses a rim instead of stepping over them (:mod:`.integrator`): there the loads have an
infinite slope, a straddling Runge-Kutta step errs by far more than its error estimate
says, and ``G`` -- and the final slide, in another frame -- carried errors of up to ~1e-7
rad that no Newton iteration could remove (rings and annuli at torque scales above 1
failed on 5-15 % of random targets that way before).  ``method="table"`` (or ``table=``) runs the same
solve on the one-variable table (:func:`tapjax.axisymmetric_table`).  The thesis's own
rectangle-elimination bisection (Fig. 2.7) is :func:`thesis_bisection`.

Other bodies
------------
Newton shooting on ``(vx, vy, omega)`` with the Jacobian of the slide from
``jax.jacfwd`` (section 2.2.1) and a backtracking line search, started from the
*practical method* of section 2.2.3: for a direction ``phi`` of the initial velocity,
solve the along-``phi`` translation and the rotation (two monotone level curves) and
root-find on ``phi`` for the normal translation.  Its inner solves start from the
equivalent disk (same pure-spin torque, Eq. 6.1, and same spin decay).

Derivatives of a solution with respect to the target, the surface, the orientation and
the body come from the implicit function theorem (:func:`tapjax._core.roots.
implicit_root`), whatever method found it -- the table included -- never from the
iterations.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .._core.pytree import pytree_dataclass, set_fields
from .._core.roots import damped_newton, illinois, implicit_root, safeguarded_newton
from .._core.safe_math import rotate, safe_norm
from .._core.status import RESULTS, check_status, first_failure
from .._core.validation import as_float, check_finite, concrete
from .._geometry.axisymmetric import Disk
from .._geometry.body import check_body
from .derivatives import differentiable_slide
from .friction import friction_wrench
from .integrator import DEFAULT_MAX_STEPS, DEFAULT_RTOL, DEFAULT_S_MAX, FINAL_POSE, SlideOptions, slide_raw
from .slide import check_surface, check_table
from .table import axisymmetric_table, check_tabulable, table_slide
from .bisection import thesis_bisection
from .targets import check_target, tolerance_met

__all__ = ["SolveResult", "solve_slide", "equivalent_disk", "SolveOptions", "AXISYMMETRIC_METHODS",
           "GENERAL_METHODS"]

AXISYMMETRIC_METHODS = ("auto", "ratio", "table", "bisection")
GENERAL_METHODS = ("auto", "newton", "practical", "practical-newton")
GUESS_RTOL = 1e-7


@pytree_dataclass
class SolveResult:
    """Outcome of :func:`solve_slide`.

    twist0 : ``(vx, vy, omega)`` **world-frame** initial twist [m/s, m/s, rad/s]
        (``twist0_body`` gives it in the body frame at ``theta0``).
    status : :data:`tapjax.RESULTS` code; ``converged`` (``status == 0``) only when the
        slide from ``twist0`` reaches the target within the tolerance and converged
        itself.  That final slide is integrated again at the end, or is the solver's own
        last evaluation at ``twist0`` (the same integration): Newton's last point, or for
        disks, rings and annuli the last unit slide of the ratio method scaled to
        ``twist0`` by the exact symmetries (trajectory scaling, rotation, mirror).
    residual : ``slide(twist0).displacement - target`` [m, m, rad] of that final slide
        (integrated in final-pose mode, ``duration_rtol=inf``: the solver needs
        displacements only; it agrees with the default ``slide`` to ``rtol``).
    iterations : iterations of the solver (outer iterations for the practical method).
    evaluations : forward integrations spent (a Jacobian evaluation counts as one).
    theta0 : the initial orientation the twist is for [rad].
    """

    twist0: jax.Array
    status: jax.Array
    residual: jax.Array
    iterations: jax.Array
    evaluations: jax.Array
    theta0: jax.Array

    @property
    def converged(self):
        return self.status == RESULTS.converged

    @property
    def twist0_body(self):
        """``twist0`` in the body frame at ``theta0`` (what :func:`tapjax.strike_for_twist`
        takes with no pose)."""
        v = rotate(self.twist0[..., :2], -self.theta0)
        return jnp.concatenate([v, self.twist0[..., 2:]], axis=-1)


@pytree_dataclass
class SolveOptions:
    """Acceptance and iteration bound of an inverse solve (traced: new values do not
    recompile).  ``tol``: translation error at most ``tol (1 + |d|)`` metres and rotation
    error at most ``tol (1 + |dtheta|)`` radians; ``max_iter``: iteration bound."""

    tol: jax.Array = 1e-9
    max_iter: jax.Array = 40

    def __post_init__(self):
        tol = as_float(self.tol)
        max_iter = jnp.asarray(self.max_iter)
        ct, cm = concrete(tol), concrete(max_iter)
        if ct is not None and not (tol.ndim == 0 and 0 < float(ct) < 1):
            raise ValueError(f"tol must be a scalar in (0, 1), got {ct}")
        if cm is not None and not (max_iter.ndim == 0 and float(cm) >= 1 and float(cm) == int(cm)):
            raise ValueError(f"max_iter must be an integer >= 1, got {cm}")
        set_fields(self, tol=tol, max_iter=max_iter.astype(jnp.int32))


# ------------------------------------------------------------------ axisymmetric: ratio


def _ratio_solve(unit_fn, k, target, max_iter, rough=False):
    """Twist of the ratio method given ``unit_fn(psi) -> (X, Theta, status)`` (a slide of
    unit ``r`` from ``(cos psi, 0, sin psi / k)``).  Returns ``(twist, iterations, done,
    (displacement, status))``: the last pair is the slide from ``twist`` -- the last unit
    slide evaluated (at the returned ``psi``), scaled by ``r^2`` and turned to the
    target's direction by the exact symmetries of axisymmetric slides -- and its status.
    ``rough=True`` (starting guesses) solves to 1e-6 rad by derivative-free false
    position instead of Newton to rounding: no forward derivative of the slide, a third
    of the compiled size."""
    dtype = target.dtype
    dist = safe_norm(target[:2])
    alpha = jnp.abs(target[2])
    # (a zero target is met at psi = 0 with r = 0)
    rho_t = jnp.where((dist == 0) & (alpha == 0), jnp.pi / 2, jnp.arctan2(dist, k * alpha))

    def angle(psi):
        x, th, st = unit_fn(psi)
        return jnp.arctan2(x, k * th), (x, th, st)

    def g_and_dg(psi):
        a, da, aux = jax.jvp(angle, (psi,), (jnp.ones_like(psi),), has_aux=True)
        return a - rho_t, da, aux

    half_pi = jnp.asarray(jnp.pi / 2, dtype)
    zero = jnp.zeros((), dtype)
    aux0 = (zero, zero, jnp.asarray(RESULTS.converged, jnp.int32))
    if rough:
        # G(0) = pi/2 - rho_t and G(pi/2) = -rho_t exactly (no rotation at psi = 0, no
        # translation at psi = pi/2)
        def g_aux(p):
            a, aux = angle(p)
            return a - rho_t, aux

        psi, (x1, th1, st1) = illinois(g_aux, zero, half_pi, half_pi - rho_t, -rho_t, max_iter, 1e-6, aux0)
        it, done = jnp.asarray(max_iter), jnp.asarray(True)
    else:
        # pure translation and pure rotation start (and end) exactly at psi = 0 and pi/2
        psi0 = jnp.where(alpha == 0, 0.0, jnp.where(dist == 0, half_pi, jnp.clip(half_pi - rho_t, 0.0, half_pi)))
        psi, (x1, th1, st1), it, done = safeguarded_newton(g_and_dg, psi0, zero, half_pi, max_iter, aux0)
    r2 = (dist * x1 + k * k * alpha * th1) / (x1 * x1 + k * k * th1 * th1)
    r = jnp.sqrt(jnp.maximum(r2, 0.0))
    unit_d = jnp.where(dist > 0, target[:2] / jnp.where(dist > 0, dist, 1.0), jnp.array([1.0, 0.0], dtype))
    cos_psi = jnp.where(psi == half_pi, 0.0, jnp.cos(psi))  # exactly zero for pure spin
    twist = jnp.concatenate([r * cos_psi * unit_d, (jnp.sign(target[2]) * r * jnp.sin(psi) / k)[None]])
    moving = (dist > 0) | (alpha > 0)
    disp = jnp.concatenate([r2 * x1 * unit_d, (jnp.sign(target[2]) * r2 * th1)[None]])
    return jnp.where(moving, twist, 0.0), it, done | ~moving, (jnp.where(moving, disp, 0.0), st1)


def _direct_unit(body, surface, k, opts):
    """``psi -> (X, Theta, status)`` by the slide of :mod:`.integrator` (the rims are never
    stepped over, so ``G`` is as accurate and as smooth in ``psi`` as the integration
    tolerance makes it, with the instantaneous centre crossing a rim or not)."""

    def unit(psi):
        tw = jnp.stack([jnp.cos(psi), jnp.zeros_like(psi), jnp.sin(psi) / k])
        d, _, st, _ = slide_raw(body, surface, tw, jnp.zeros_like(psi), opts)
        return d[0], d[2], st

    return unit


def _table_unit(table):
    def unit(psi):
        tw = jnp.stack([jnp.cos(psi), jnp.zeros_like(psi), jnp.sin(psi) / table.k])
        d = table_slide(table, tw)[0]
        return d[0], d[2], jnp.asarray(RESULTS.converged, jnp.int32)

    return unit


# --------------------------------------------------------------------- general: Newton


def _weights(body):
    """Residual weights: metres for translation, rotation times the body's extent."""
    return jnp.stack([jnp.ones(()), jnp.ones(()), body.extent]).astype(jnp.result_type(float))


def equivalent_disk(body, surface):
    """The disk model of a body used for starting guesses (thesis Eq. 6.1, generalised).

    Same mass; radius ``R = (3/2) tau_0 / (mu M g tau_s)`` so that its pure-spin friction
    torque ``tau_0`` equals the body's; surface torque scale multiplied by
    ``I_disk / I_body`` so that pure spin also decays at the body's rate.  Returns
    ``(disk, surface)``.
    """
    check_body(body)
    tw = jnp.array([0.0, 0.0, 1.0], jnp.result_type(float))
    tau0 = -friction_wrench(body, surface, tw)[2]
    radius = 1.5 * tau0 / (surface.mu * surface.g * surface.torque_scale * body.mass)
    dk = Disk(radius=radius, mass=body.mass)
    return dk, surface.replace(torque_scale=surface.torque_scale * dk.inertia / body.inertia)


def _disk_guess(body, surface, target, opts):
    """Ratio-method solution of the equivalent disk (loose integration)."""
    dk, ds = equivalent_disk(body, surface)
    k = dk.radius_of_gyration.astype(target.dtype)
    loose = SlideOptions(GUESS_RTOL, opts.max_steps, opts.s_max, FINAL_POSE)
    return _ratio_solve(_direct_unit(dk, ds, k, loose), k, target, 40, rough=True)[0]


def _practical(body, surface, target, theta0, tol, max_outer, max_inner, opts):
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
        g = _disk_guess(body, surface, sub, opts)
        z0 = jnp.stack([jnp.where(d_par > 0, g[0], 0.0), g[2]])

        def fun(z):
            tw = jnp.stack([z[0] * e[0], z[0] * e[1], z[1]])
            d, _, st, _ = slide_raw(body, surface, tw, theta0, opts)
            return jnp.stack([jnp.dot(d[:2], e) - d_par, d[2] - target[2]]), dict(ok=st == RESULTS.converged, d=d)

        def accept(f, aux):
            return aux["ok"] & (jnp.abs(f[0]) <= 0.1 * tol * (1 + dist)) & (
                jnp.abs(f[1]) <= 0.1 * tol * (1 + jnp.abs(target[2])))

        aux0 = dict(ok=jnp.asarray(False), d=jnp.zeros(3, dtype))
        z, _, aux, _, ev, _ = damped_newton(fun, z0, scale2, accept, max_inner, aux0)
        tw = jnp.stack([z[0] * e[0], z[0] * e[1], z[1]])
        d = aux["d"]  # the slide from tw, evaluated by the last accepted Newton pass
        # signed angle from the target direction to the achieved one
        miss = jnp.arctan2(target[0] * d[1] - target[1] * d[0], jnp.dot(target[:2], d[:2]))
        return tw, miss, ev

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


def _solve_core(body, surface, target, theta0, method, sopts, opts):
    """``(twist, iterations, evaluations, final)`` for one target (traceable, not
    differentiated); ``final`` is ``(residual, slide status)`` of the slide from ``twist``
    when the solver evaluated it there (Newton), else ``None``."""
    tol, max_iter = sopts.tol, sopts.max_iter
    if body.is_axisymmetric:
        k = body.radius_of_gyration.astype(target.dtype)
        # the final slide is the last one Newton evaluated (at the returned direction)
        twist, it, _, (disp, st) = _ratio_solve(_direct_unit(body, surface, k, opts), k, target, max_iter)
        return twist, it, it, (disp - target, st)
    if method == "practical":
        return _practical(body, surface, target, theta0, tol, max_iter, 20, opts) + (None,)
    ev = jnp.asarray(0)
    if method == "newton":
        z0 = _disk_guess(body, surface, target, opts)
        it0 = jnp.asarray(0)
    else:  # practical-newton
        z0, it0, ev = _practical(body, surface, target, theta0, tol * 1e3, 2, 3, opts)

    def fun(w):
        d, _, st, _ = slide_raw(body, surface, w, theta0, opts)
        return d - target, dict(ok=st == RESULTS.converged, status=st)

    def accept(f, aux):
        return aux["ok"] & tolerance_met(f, target, tol)

    aux0 = dict(ok=jnp.asarray(False), status=jnp.asarray(0, jnp.int32))
    w, f, aux, it, ev2, _ = damped_newton(fun, z0, _weights(body), accept, max_iter, aux0)
    return w, it0 + it, ev + ev2, (f, aux["status"])


# ------------------------------------------------------------- implicit derivatives


def _slide_residual(twist, params):
    body, surface, theta0, target, opts = params
    return differentiable_slide((body, surface, twist, theta0, opts))[0] - target


def _table_residual(twist, params):
    table, target = params
    return table_slide(table, twist)[0] - target


def _final_status(valid, slide_status, resid, target, sopts, it):
    met = tolerance_met(resid, target, sopts.tol)
    return first_failure(
        (~valid, RESULTS.invalid_input),
        (slide_status != RESULTS.converged, slide_status),
        (~met & (it >= sopts.max_iter), RESULTS.max_steps),
        (~met, RESULTS.not_converged),
    )


def _finish(body, surface, target, theta0, twist, it, ev, sopts, opts, final=None):
    """The result: derivatives by the implicit function theorem, convergence decided on
    the slide from the returned twist (``final`` when the solver already evaluated it
    there -- the same integration, so the same numbers -- else integrated here)."""
    sg = jax.lax.stop_gradient
    # the derivatives from slides that run until the energy left is below rtol: a
    # final-pose slide may stop before the tangents of a nearly settled direction have
    # (their values are exact to rtol either way; see tapjax._sliding.integrator)
    exact = opts.replace(duration_rtol=opts.rtol)
    twist = implicit_root(_slide_residual, twist, (body, surface, theta0, target, exact))
    if final is None:
        d, _, st, _ = slide_raw(sg(body), sg(surface), sg(twist), sg(theta0), opts)
        resid, ev = sg(d - target), ev + 1
    else:
        resid, st = sg(final[0]), final[1]
    valid = jnp.all(jnp.isfinite(target)) & jnp.isfinite(theta0)
    status = _final_status(valid, st, resid, sg(target), sopts, it)
    twist = jnp.where(valid, twist, jnp.nan)
    return SolveResult(twist, status, resid, it, ev, theta0)


def _solve_traced(body, surface, target, theta0, method, sopts, opts):
    sg = jax.lax.stop_gradient
    valid = jnp.all(jnp.isfinite(target)) & jnp.isfinite(theta0)
    t_safe = jnp.where(valid, sg(target), jnp.zeros_like(target))
    twist, it, ev, final = _solve_core(sg(body), sg(surface), t_safe, sg(jnp.where(valid, theta0, 0.0)), method,
                                       sopts, opts)
    return _finish(body, surface, target, theta0, twist, it, ev, sopts, opts, final)


def _solve_table_traced(table, target, theta0, sopts):
    sg = jax.lax.stop_gradient
    valid = jnp.all(jnp.isfinite(target))
    t_safe = jnp.where(valid, sg(target), jnp.zeros_like(target))
    twist, it = _ratio_solve(_table_unit(sg(table)), sg(table.k), t_safe, sopts.max_iter)[:2]
    twist = implicit_root(_table_residual, twist, (table, target))
    d = table_slide(sg(table), sg(twist))[0]
    resid = sg(d - target)
    slide_status = first_failure((table.status != RESULTS.converged, table.status),
                                 (~table.surface.valid(), RESULTS.invalid_input))
    status = _final_status(valid, slide_status, resid, sg(target), sopts, it)
    return SolveResult(jnp.where(valid, twist, jnp.nan), status, resid, it, it + 1, theta0)


_solve_one_jit = jax.jit(_solve_traced, static_argnums=(4,))


def _solve_many(body, surface, targets, theta0, method, sopts, opts):
    return jax.vmap(lambda t, th: _solve_traced(body, surface, t, th, method, sopts, opts))(targets, theta0)


_solve_many_jit = jax.jit(_solve_many, static_argnums=(4,))


@jax.jit
def _solve_table_jit(body, surface, targets, theta0, sopts, table):
    if table is None:
        table = axisymmetric_table(body, surface)
    if targets.ndim == 2:
        return jax.vmap(lambda t, th: _solve_table_traced(table, t, th, sopts))(targets, theta0)
    return _solve_table_traced(table, targets, theta0, sopts)


_finish_jit = jax.jit(_finish)


# ------------------------------------------------------------------------- public API


def solve_slide(body, surface, displacement, theta0=0.0, *, method: str = "auto", table=None, tol=1e-9,
                max_iter=40, rtol=DEFAULT_RTOL, max_steps=DEFAULT_MAX_STEPS, s_max=DEFAULT_S_MAX,
                throw: bool = False) -> SolveResult:
    """The initial twist that slides ``body`` from orientation ``theta0`` to rest at
    ``displacement = (dx, dy, dtheta)`` (world frame, relative to the start pose).

    Parameters
    ----------
    body, surface : as for :func:`tapjax.slide`.
    displacement : ``(3,)`` target [m, m, rad], or ``(N, 3)`` for a batch (then
        ``theta0`` may be ``(N,)``).
    method : for disks, rings and annuli ``"ratio"`` (the monotone 1-D solve with direct
        integration; what ``"auto"`` runs), ``"table"`` (the same solve on
        :func:`tapjax.axisymmetric_table`, built per call; disks and annuli) or
        ``"bisection"`` (the thesis's rectangle elimination, :func:`thesis_bisection`;
        Python loop, not jittable).  For other bodies ``"newton"`` (Newton shooting from
        the equivalent-disk guess along the target direction), ``"practical"`` (section
        2.2.3 solved to tolerance) or ``"practical-newton"`` (two practical iterations,
        then Newton; what ``"auto"`` runs).  The method never depends on the batch size.
    table : an :class:`AxisymmetricTable` to solve on (implies ``method="table"``).
    tol : acceptance: translation error at most ``tol (1 + |d|)`` metres and rotation
        error at most ``tol (1 + |dtheta|)`` radians, checked on a final slide from the
        returned twist (on the table for the table method, whose accuracy against direct
        integration is about 1e-8 relative).
    max_iter : iteration bound of the solver.
    rtol, max_steps, s_max : integration settings of every slide (:func:`tapjax.slide`);
        the solver's slides run in final-pose mode (``duration_rtol=inf``: they stop once
        the displacement has settled), its implicit derivatives on default-mode slides.
        ``tol``, ``max_iter`` and these are traced: new values do not recompile.
    throw : raise ``RuntimeError`` (saying what failed) instead of returning a result
        whose ``status`` is not ``converged``; under ``jit``/``vmap`` the compiled
        computation fails with the message.

    Returns
    -------
    :class:`SolveResult`.  ``converged`` only when the final slide meets the tolerance;
    ``status`` says why not (``max_steps``: ``max_iter`` ran out; ``not_converged``: the
    solver stalled -- for example a rotation a point set cannot make before it pivots to
    rest; the statuses of the final slide; ``invalid_input`` for traced non-finite
    targets).  The best twist found is returned in every case.

    Works under ``jit`` and ``vmap`` (except ``"bisection"``); ``jacfwd``/``grad`` of
    ``twist0`` with respect to the target, the surface leaves, ``theta0`` and the body
    parameters come from the implicit function theorem (the Jacobian of the slide -- or
    of the table lookup -- at the solution), whatever method found it.
    """
    check_body(body)
    check_surface(surface)
    if table is not None:
        if method not in ("auto", "table"):
            raise ValueError(f"a table was passed with method={method!r}; drop one of them")
        check_table(table, body, surface)
        method = "table"
    allowed = AXISYMMETRIC_METHODS if body.is_axisymmetric else GENERAL_METHODS
    if method not in allowed:
        kind = "axisymmetric" if body.is_axisymmetric else type(body).__name__
        raise ValueError(f"method for this {kind} body must be one of {allowed}, got {method!r}")
    target = check_target(displacement)
    theta0 = jnp.asarray(theta0, target.dtype)
    check_finite(("theta0",), (theta0,))
    if target.ndim == 2:
        if theta0.shape not in ((), target.shape[:1]):
            raise ValueError(f"theta0 must be a scalar or of shape ({target.shape[0]},), got {theta0.shape}")
        theta0 = jnp.broadcast_to(theta0, target.shape[:1])
    elif theta0.shape != ():
        raise ValueError(f"theta0 must be a scalar for one target, got shape {theta0.shape}")
    # the solver needs displacements only: its slides stop once those have settled
    sopts, opts = SolveOptions(tol, max_iter), SlideOptions(rtol, max_steps, s_max, FINAL_POSE)
    if method == "auto" and body.is_axisymmetric:
        method = "ratio"
    if method == "auto":
        method = "practical-newton"
    if method == "bisection":
        res = _solve_by_bisection(body, surface, target, theta0, sopts, opts)
    elif method == "table":
        check_tabulable(body)
        res = _solve_table_jit(body, surface, target, theta0, sopts, table)
    elif target.ndim == 2:
        res = _solve_many_jit(body, surface, target, theta0, method, sopts, opts)
    else:
        res = _solve_one_jit(body, surface, target, theta0, method, sopts, opts)
    check_status(res.status, throw, f"solve_slide ({method}) did not reach its target")
    return res


def _solve_by_bisection(body, surface, target, theta0, sopts, opts):
    if target.ndim != 1:
        raise ValueError("method='bisection' solves one target at a time")
    tol, max_iter = float(sopts.tol), int(sopts.max_iter)
    b = thesis_bisection(body, surface, target, xtol=tol * (1 + float(safe_norm(target[:2]))),
                         thtol=tol * (1 + abs(float(target[2]))), max_iter=max_iter, rtol=float(opts.rtol))
    return _finish_jit(body, surface, target, theta0, jnp.asarray(b.twist0), jnp.asarray(b.iterations),
                       jnp.asarray(b.evaluations), sopts, opts)
