r"""Reduced mechanics of axisymmetric slides (thesis section 2.1; layer 2).

For a disk, ring or annulus the friction force is parallel to ``v`` and both loads
depend only on ``q = |v| / (R |omega|)``:

.. math::  \dot v = -\mu g f(q), \qquad \dot\omega = -\mu g \tau_s M t(q) / I .

The ratio ``omega / v`` is preserved exactly when ``tau_s M R q t(q) = I f(q)``; the
root in ``(0, inf)`` is the *eigendirection* along which slides come to rest (the
thesis's observation that ``v`` and ``omega`` vanish together).  Trajectory scaling
(velocities times ``k`` give displacements times ``k^2``), the monotonicity
implications 2.16-2.19 and the monotone map ``omega0/v0 -> x_f/theta_f`` (section
2.1.6) follow from this structure; the functions here expose them and the tests check
them with :func:`tapjax.slide`.

The exact reduced slide
-----------------------
:func:`reduced_slide` integrates an axisymmetric slide in these reduced variables: the
direction ``n = (|v|, k |omega|) / r`` of the energy plane (``k`` the radius of
gyration), the distance travelled along the initial velocity, the rotation and the time,
with the remaining speed fraction ``u = r / r0`` as the independent variable -- the
equations of :mod:`.integrator` restricted to the plane the motion stays in.  What it
adds is the treatment of the *rims*.  Where the instantaneous centre crosses a rim of
radius ``R_i`` (``q_i = |v| / (R_i |omega|) = 1``, the direction ``tan psi_i = k / R_i``)
the loads are continuous but not smooth: for a ring, with ``m = q^2`` and
``K(m) ~ ln(4 / sqrt(1 - m))``,

.. math::  f(q) \approx \tfrac{2}{\pi}\bigl(1 + \tfrac{1}{2}(q - 1)\ln\tfrac{1}{|q - 1|}\bigr), \qquad
           t(q) \approx \tfrac{2}{\pi}\bigl(1 - \tfrac{1}{2}(q - 1)\ln\tfrac{1}{|q - 1|}\bigr)

to leading order on both sides, up to ``O(q - 1)`` (an infinite slope, no jump); a disk
or an annulus, an integral of rings over the radius, has the milder
``(q - 1)^2 ln|q - 1|``.  As ``d log q / dt = -mu g B(q)`` with ``B`` continuous, unless
``B(1) = 0`` the ratio passes the rim at a finite rate, in finite time: the direction is
``C^1`` there with a log-singular second derivative -- not a lock of the instantaneous
centre on the rim (a ring's material there has no mass to stick with), and not a fixed
point.  (``B(1) = 0`` -- a ring at ``torque_scale = 1``, a disk
at 1.5 -- makes the rim the eigendirection itself, approached without crossing.)  A
Runge-Kutta step that straddles such a point has a local error of order ``h^2 ln h``
(``h^3 ln h`` for disks and annuli), and its embedded error estimate, which assumes a
smooth solution, can be small by accident: such steps are accepted with errors hundreds
of times the tolerance (``tapjax.slide`` of a ring at rtol 1e-10 errs by up to about
1e-8 relative, and tightening rtol hardly helps).  :func:`reduced_slide` never steps over
a rim: a trial step that would cross one is rejected and retried with the length that
lands it just short of the rim (:func:`tapjax._core.roots.crossing_step`), and the next
step starts there, so every step sees a one-sided solution whose error estimate is
reliable.  Its error is then the integrator's tolerance everywhere.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .._core.autodiff import explicit_jacobian
from .._core.ode import rk_step
from .._core.roots import bisect, crossing_step, implicit_root
from .._core.safe_math import safe_norm, safe_unit
from .._geometry.body import check_body
from .derivatives import _reduction
from .integrator import inputs_valid, status_of
from .slide import slide

__all__ = ["eigendirection", "displacement_ratio", "balance", "check_axisymmetric", "reduced_slide",
           "differentiable_reduced_slide", "rim_directions", "RIM_LANDING"]

RIM_LANDING = 1e-11  # rad: steps end at most this far short of a rim direction
RIM_FIRST_STEP = 1e-8  # the first step from a rim, relative to u
RIM_NEAR = 0.05  # rad: a slide that starts this close to a rim direction starts with RIM_FIRST_STEP


def check_axisymmetric(body):
    check_body(body)
    if not body.is_axisymmetric:
        raise TypeError(f"body must be axisymmetric (disk, ring or annulus), got {type(body).__name__}")


def balance(body, surface, q):
    """Relative decay balance ``B(q) = f(q)/(q R) - tau_s M t(q)/I`` [1/m].

    ``d log(omega/v)/dt = mu g B``: where ``B > 0`` the spin outlives the translation
    (``q`` falls), where ``B < 0`` it dies first (``q`` rises).  ``R`` is the outer radius.
    """
    check_axisymmetric(body)
    return _balance(body, surface, jnp.asarray(q))


def _balance(body, surface, q):
    r = body.extent
    f, t_len = body.axisymmetric_profile(q * r, jnp.ones_like(q))
    return f / (q * r) - surface.torque_scale * body.mass * t_len / body.inertia


def eigendirection(body, surface):
    """The ratio ``omega / v`` [rad/m] at which an axisymmetric slide comes to rest.

    Returns ``(omega_over_v, exists)``.  The stable ratio is the root of
    :func:`balance` where it changes sign from negative to positive as ``q = v/(R omega)``
    grows, found by 80 bisection steps on ``atan(q)``.  It exists when ``B(0+) < 0 <
    B(inf)`` (for a uniform disk: ``3/4 < torque_scale < 2``); otherwise slides end
    tangent to pure translation or pure spin and ``exists`` is False (the value is NaN).
    Works under ``jit`` and ``vmap``; differentiable in forward and reverse mode with
    respect to the body and surface by the implicit function theorem on ``B(q) = 0``
    (the bisection itself is not differentiated).
    """
    check_axisymmetric(body)
    dtype = jnp.result_type(float)
    lo0, hi0 = jnp.asarray(1e-9, dtype), jnp.asarray(jnp.pi / 2 - 1e-9, dtype)
    b_lo = _balance(body, surface, jnp.tan(lo0))
    b_hi = _balance(body, surface, jnp.tan(hi0))
    exists = (b_lo < 0) & (b_hi > 0)
    lo, hi = bisect(lambda x: _balance(body, surface, jnp.tan(x)) < 0, lo0, hi0, 80)

    def residual(x, p):
        b, s = p
        return _balance(b, s, jnp.tan(x))

    x = implicit_root(residual, 0.5 * (lo + hi), (body, surface))
    ratio = 1.0 / (jnp.tan(x) * body.extent)
    return jnp.where(exists, ratio, jnp.nan), exists


def displacement_ratio(body, surface, omega_over_v, **slide_kwargs):
    """``x_f / theta_f`` [m/rad] of a slide started with ``omega0 / v0 = omega_over_v``.

    By trajectory scaling the ratio depends on ``omega0 / v0`` only (section 2.1.6),
    and it decreases monotonically in it.  Vectorise with ``jax.vmap``.
    """
    check_axisymmetric(body)
    w = jnp.asarray(omega_over_v)
    twist = jnp.stack([jnp.ones_like(w), jnp.zeros_like(w), w])
    d = slide(body, surface, twist, **slide_kwargs).displacement
    return d[0] / d[2]


# ----------------------------------------------------------------- the exact reduced slide


def rim_directions(body, k):
    """Directions ``psi_i = atan(k / R_i)`` of the energy plane ``(|v|, k |omega|)`` at
    which the instantaneous centre lies on a rim of ``body`` (``body.rim_radii``, in
    decreasing order, so the directions increase); shape ``(len(rim_radii),)``."""
    return jnp.stack([jnp.arctan(k / jnp.asarray(r, k.dtype)) for r in body.rim_radii])


def _rim_levels(n, rims):
    """``sin(psi - psi_i)`` for the direction ``n`` (any length; first quadrant by symmetry)."""
    nn = jnp.abs(n) / safe_norm(n)
    return nn[1] * jnp.cos(rims) - nn[0] * jnp.sin(rims)


def _unit_reduced(body, surface, n0, opts):
    """The reduced slide of unit energy radius (``r0 = 1``) from the energy-plane
    direction ``n0 = (|v|, k |omega|) / r`` (unit, first quadrant): the adaptive loop.
    Returns ``(X, Theta, T, result)`` -- translation along the initial velocity [m per
    (m/s)^2], rotation [rad per (m/s)^2], duration [s per m/s] -- and the loop's outcome
    for :func:`tapjax._sliding.integrator.status_of`."""
    dtype = n0.dtype
    k = body.radius_of_gyration.astype(dtype)
    mug = surface.mu * surface.g
    spin_gain = k * mug * surface.torque_scale * body.mass / body.inertia
    rims = rim_directions(body, k)
    rtol, max_steps = opts.rtol, opts.max_steps
    u_end = jnp.exp(-opts.s_max).astype(dtype)

    def rhs(u, y):
        # the energy-plane acceleration is -(a sign(n_v), b sign(n_w)) with a = mu g f and
        # b = k mu g tau_s M t / I; p = -n . A is the dissipation rate (unit r)
        nn = y[:2] / safe_norm(y[:2])
        speed, spin = jnp.abs(nn[0]), jnp.abs(nn[1])
        f, t_len = body.axisymmetric_profile(speed, spin / k)
        a, b = mug * f, spin_gain * t_len
        p = a * speed + b * spin
        dn = (nn - jnp.stack([a * jnp.sign(nn[0]), b * jnp.sign(nn[1])]) / p) / u
        return -jnp.concatenate([dn, jnp.stack([u * nn[0] / p, u * nn[1] / (k * p), 1.0 / p])]), p

    def on_rim(y):
        return jnp.any(jnp.abs(_rim_levels(y[:2], rims)) <= RIM_LANDING)

    def cond(c):
        u, _, h, n_acc, n_tot = c[:5]
        return (u > u_end) & (n_tot < max_steps) & (h > 1e-13 * u)

    def body_fn(c):
        u, y, h, n_acc, n_tot, pmin, scale, p_last, fresh = c
        # the first step away from a rim starts small (its error estimate, on a solution
        # with a log-singular second derivative at its start, is not to be trusted at the
        # usual length); the controller then grows it geometrically
        h = jnp.where(fresh, jnp.minimum(h, RIM_FIRST_STEP * u), h)
        h = jax.lax.stop_gradient(jnp.minimum(h, u - u_end))
        y1, err, ps = rk_step(rhs, u, y, -h)
        # error scales (set by the start, the first stage of the first step): direction
        # (unit), distance and k x rotation 1/p0, time 1/p0 -- those of the integrator
        inv_p0 = 1.0 / jnp.abs(ps[0])
        scale = jnp.where(n_tot == 0, jnp.stack([1.0, 1.0, inv_p0, inv_p0 / k, inv_p0]).astype(dtype), scale)
        en = jnp.max(jnp.abs(err) / scale) / rtol
        en = jax.lax.stop_gradient(jnp.where(jnp.isfinite(en), en, jnp.inf))
        # never step over a rim: reject and land just short of it
        over, h_land = crossing_step(_rim_levels(y[:2], rims), _rim_levels(y1[:2], rims), h, RIM_LANDING)
        accept = (en <= 1.0) & ~over
        fac = jnp.clip(0.9 * jnp.where(en > 0, en, 1e-10) ** -0.2, 0.2, 5.0)
        h_new = jax.lax.stop_gradient(jnp.where(over, jnp.minimum(h_land, jnp.where(en <= 1.0, h, h * fac)), h * fac))
        u_new = jnp.where(accept, u - h, u)
        u_new = jnp.where(accept & (u - h - u_end <= 1e-12 * u_end), u_end, u_new)
        y_new = jnp.where(accept, y1, y)
        pmin = jnp.where(accept, jnp.minimum(pmin, jnp.min(ps)), pmin)
        p_last = jnp.where(accept, ps[6], p_last)
        # fresh: the next step is the first to start on a rim (after a landing)
        fresh = jnp.where(accept, on_rim(y1) & ~on_rim(y), fresh)
        return u_new, y_new, h_new, n_acc + accept, n_tot + 1, pmin, scale, p_last, fresh

    one = jnp.ones((), dtype)
    y0 = jnp.concatenate([n0, jnp.zeros(3, dtype)])
    c0 = (one, y0, jnp.asarray(0.02, dtype), jnp.asarray(0), jnp.asarray(0), jnp.asarray(jnp.inf, dtype),
          jnp.ones(5, dtype), one, jnp.any(jnp.abs(_rim_levels(n0, rims)) < RIM_NEAR))
    u, y, _, n_acc, n_tot, pmin, _, p_end, _ = jax.lax.while_loop(cond, body_fn, c0)
    # the last exp(-2 s_max) of the energy along the settled direction (constant deceleration)
    nn = y[:2] / safe_norm(y[:2])
    tail = 0.5 * u_end * u_end / p_end
    x = y[2] + tail * nn[0]
    theta = y[3] + tail * nn[1] / k
    duration = y[4] + u_end / p_end
    reached = u <= u_end
    result = dict(pmin=pmin, reached=reached, out_of_steps=~reached & (n_tot >= max_steps), n_acc=n_acc)
    return x, theta, duration, result, p_end


def reduced_slide(body, surface, twist0, theta0, opts):
    """``(displacement, duration, status, accepted steps)`` of the slide of an
    axisymmetric body (disk, ring, annulus, radial support) from ``twist0``, integrated
    exactly across the rims (see the module docstring) -- the contract of
    :func:`tapjax._sliding.integrator.slide_raw`, with which it agrees to its tolerance
    wherever that one steps over no rim.

    ``twist0``: ``(vx, vy, omega)`` world frame [m/s, m/s, rad/s]; ``theta0`` [rad] (the
    slide of an axisymmetric body does not depend on it; kept for the common signature);
    ``opts``: :class:`~tapjax._sliding.integrator.SlideOptions` (``rtol`` against the
    distance ``r0^2 / p0`` and time ``r0 / p0`` scales, ``max_steps``, ``s_max``; traced).
    Returns the world-frame displacement ``(dx, dy, dtheta)`` [m, m, rad] relative to the
    start pose -- along the initial velocity, ``r0^2 X`` by exact trajectory scaling --
    the duration [s], a :data:`tapjax.RESULTS` code (``max_steps``, ``no_dissipation``
    for ``mu = 0``, ``nonfinite``, ``invalid_input`` with NaN values for traced
    non-finite inputs; the integration then runs from a zero twist) and the number of
    accepted steps.  Traceable; ``jit``/``vmap``; forward mode (``jvp``/``jacfwd``)
    through the adaptive loop with step lengths not differentiated (the derivative of
    the discretised slide); reverse mode through :data:`differentiable_reduced_slide`.
    """
    valid = inputs_valid(body, surface, twist0, theta0)
    twist = jnp.where(valid, twist0, 0.0)
    dtype = twist.dtype
    k = body.radius_of_gyration.astype(dtype)
    v = twist[:2]
    w0 = jnp.stack([safe_norm(v), k * jnp.abs(twist[2])])
    r0 = safe_norm(w0)
    moving = r0 > 0
    n0 = jnp.where(moving, w0 / jnp.where(moving, r0, 1.0), jnp.array([1.0, 0.0], dtype))
    x, theta, duration, res, p_end = _unit_reduced(body, surface, n0, opts)
    r2 = r0 * r0
    disp = jnp.concatenate([r2 * x * safe_unit(v), (r2 * theta * jnp.sign(twist[2]))[None]])
    disp = jnp.where(moving, disp, 0.0)
    duration = jnp.where(moving, r0 * duration, 0.0)
    res["moving"] = moving
    status = status_of(valid, surface, res, disp, duration, p_end)
    disp = jnp.where(valid, disp, jnp.nan)
    duration = jnp.where(valid, duration, jnp.nan)
    return disp, duration, status, res["n_acc"]


differentiable_reduced_slide = explicit_jacobian(lambda args: reduced_slide(*args), reduction=_reduction)
differentiable_reduced_slide.__doc__ = """``reduced_slide(body, surface, twist0, theta0,
opts)`` for ``args = (body, surface, twist0, theta0, opts)``, differentiable in forward
and reverse mode (explicit forward-mode Jacobian; the twist column by the symmetries of
axisymmetric slides, as for :func:`tapjax._sliding.derivatives.differentiable_slide`)."""
