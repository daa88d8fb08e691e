r"""Integration of a slide to rest (layer 2).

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
integrator runs from ``u = 1`` towards ``u = exp(-s_max)`` (its step proposals scale with
``u``: towards rest the direction approaches its limit like ``u^lambda``, a scale-free
behaviour whose error depends on ``h/u``; proposing absolute steps there rejected every
other step; the direction's local error is weighted by ``u``, since an error ``dn`` at
``u`` changes what is left of the duration by about ``u dn`` and of the displacement by
about ``u^2 dn`` of their scales: about half the steps at the same accuracy; not for
discrete supports, whose pivot detection needs the direction resolved) and what is
left is
closed along the settled direction (the exact motion once the direction has converged:
constant deceleration).  It stops earlier, at the first accepted step where the
closure's errors are below their tolerances, and the slow last approach of the direction
to its limit is not integrated.  The bounds: with ``s = -log u`` and ``q = n/p``, closing
at ``s`` errs in the displacement by ``r0^2 int_s^inf e^{-2s'} (q(s') - q(s)) ds'`` and
in the duration by ``r0 int_s^inf e^{-s'} (1/p(s') - 1/p(s)) ds'``; for an approach
``q(s') = q* + g e^{-lambda (s' - s)}`` (``lambda >= 0``) these are ``r0^2 u^2 q'(s) /
(2 (2 + lambda))`` and ``r0 u (1/p)'(s) / (1 + lambda)`` -- at most ``u^2 |q'| / 4`` and
``u |(1/p)'|``, however slow the approach.  Relative to the displacement and time scales
``r0^2 / p0`` and ``r0 / p0`` both derivatives are of the order of ``|dn/ds| p0 / p``
(``|dn/ds|`` taken as the largest over the step's stages, at its start ``u``), so the
slide stops once ``u^2 |dn/ds| p0/p <= rtol`` (the displacement) and ``u |dn/ds| p0/p <=
duration_rtol`` (the duration; by default ``rtol``).  (For ``torque_scale = 1`` the loads
are the gradient of a convex power, so the linearised direction dynamics has real
eigenvalues ``<= 1``: a direction passing near an unstable limit, such as a nearly pure
translation, departs at most like ``e^s`` and the weight ``e^{-2s}`` still wins.)  The
slide also runs until the energy left ``u^2`` is below ``duration_rtol`` clipped to
``[rtol, sqrt(rtol)]``: the tail the *tangents* of a nearly settled direction need (they
are not error-controlled; limitation: ``jacfwd`` of a slide started exactly on its
limiting direction errs by about 1e-6 relative at the default rtol).  A loose
``duration_rtol`` (e.g. ``inf``: final-pose mode) ends the slide as soon as its
displacement is settled: about a quarter fewer steps, for users who need the final pose
only; the duration is then good to about ``rtol / u`` at the stop (measured up to
``1e-5`` relative at ``rtol = 1e-8``, an estimate, not a bound).  Pure translation and pure spin keep
``n`` constant, the right-hand sides are then polynomials in ``u``, and the closed forms
(``x_f = v0^2/(2 mu g)``, ``t_f = v0/(mu g)``, Eqs. 2.26-2.27) come out to rounding.

Rims.  Where the instantaneous centre of an axisymmetric body crosses a rim of radius
``R_i`` (``|v| = R_i |omega|``, the energy-plane direction ``tan psi_i = k / R_i``) the
loads are continuous but not smooth: for a ring, with ``q = |v| / (R |omega|)``,

.. math::  f(q) \approx \tfrac{2}{\pi}\bigl(1 + \tfrac{1}{2}(q - 1)\ln\tfrac{1}{|q - 1|}\bigr), \qquad
           t(q) \approx \tfrac{2}{\pi}\bigl(1 - \tfrac{1}{2}(q - 1)\ln\tfrac{1}{|q - 1|}\bigr)

to leading order on both sides (an infinite slope, no jump); a disk or an annulus, an
integral of rings over the radius, has the milder ``(q - 1)^2 ln|q - 1|``.  The direction
passes the rim at a finite rate (it is ``C^1`` there, with a log-singular second
derivative), unless the rim is the eigendirection itself.  A Runge-Kutta step straddling
such a point errs by ``O(h^2 ln h)`` (``h^3 ln h``) while its embedded estimate, which
assumes a smooth solution, can be small by accident: such steps were accepted with
errors hundreds of times the tolerance (rings at rtol 1e-10: up to ~1e-8 relative).  So
the integration never steps over a rim: a trial step that would cross one is rejected
and retried with the length that lands it just short of it
(:func:`tapjax._core.roots.crossing_step`, within ``RIM_LANDING`` rad), the next step
starts there with a short first step (``RIM_FIRST_STEP``), and every step sees a
one-sided smooth solution whose error estimate is reliable.  Other bodies have no rims
(their programs are unchanged).

Discrete supports can pivot about a support point; :mod:`.pivot` detects and completes
that in closed form.  The orientation is carried relative to the start
(``y[5] = theta - theta0``), so a small rotation keeps its relative digits at any
``theta0``.  The adaptive loop is a ``lax.while_loop`` (forward-mode
differentiable); :mod:`.derivatives` adds reverse mode.  The options (tolerance, step
bound, ``s_max``, ``duration_rtol``) are traced values: changing them does not recompile.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .._core.ode import rk_step_fsal
from .._core.roots import crossing_step
from .._core.pytree import pytree_dataclass, set_fields
from .._core.safe_math import safe_hypot, safe_norm
from .._core.status import RESULTS, first_failure
from .._core.validation import as_float, concrete
from .friction import world_wrench
from .pivot import pivot_finish, pivot_state

__all__ = ["SlideOptions", "slide_raw", "Problem", "Stepper", "integrate", "rest", "lane_problem", "lane_result",
           "DEFAULT_RTOL", "DEFAULT_MAX_STEPS", "DEFAULT_S_MAX", "FINAL_POSE",
           "inputs_valid", "status_of", "rim_directions",
           "RIM_LANDING"]

DEFAULT_RTOL = 1e-10
DEFAULT_MAX_STEPS = 4096
DEFAULT_S_MAX = 18.0
FINAL_POSE = float("inf")  # duration_rtol of slides whose duration is not wanted (the inverse solvers)
RIM_LANDING = 1e-11  # rad: steps end at most this far short of a rim direction
RIM_FIRST_STEP = 1e-8  # the first step from a rim, relative to u
RIM_NEAR = 0.05  # rad: a slide that starts this close to a rim direction starts with RIM_FIRST_STEP


@pytree_dataclass
class SlideOptions:
    """Integration settings of a slide, all traced (new values do not recompile).

    rtol : local error tolerance of the adaptive Dormand-Prince 5(4) integrator,
        relative to the distance ``r0^2 / p0`` and time ``r0 / p0`` scales of the slide
        (the default 1e-10 gives about 1e-9 relative displacement accuracy).
    max_steps : bound on integration steps (accepted and rejected).
    s_max : the integration stops at the latest when the kinetic energy has fallen by
        ``exp(-2 s_max)`` (earlier once the direction has settled to ``rtol``, see the
        module docstring); the remainder is closed along the settled direction.
    duration_rtol : tolerance of the duration's tail closure (``None``: ``rtol``, resolved
        at construction -- ``replace(rtol=...)`` keeps it; ``inf``: final-pose mode, stop
        as soon as the displacement is settled, the duration then good to about ``rtol /
        u`` at the stop -- see the module docstring).  Positive; a traced NaN or
        non-positive value only keeps the slide from stopping early.
    """

    rtol: jax.Array = DEFAULT_RTOL
    max_steps: jax.Array = DEFAULT_MAX_STEPS
    s_max: jax.Array = DEFAULT_S_MAX
    duration_rtol: jax.Array = None

    def __post_init__(self):
        rtol, s_max = as_float(self.rtol), as_float(self.s_max)
        duration_rtol = rtol if self.duration_rtol is None else as_float(self.duration_rtol)
        c = concrete(duration_rtol)
        if c is not None and not (jnp.ndim(duration_rtol) == 0 and float(c) > 0):
            raise ValueError(f"duration_rtol must be a positive scalar (inf allowed) or None, got {c}")
        max_steps = jnp.asarray(self.max_steps)
        if not jnp.issubdtype(max_steps.dtype, jnp.integer):
            c = concrete(max_steps)
            if c is not None and float(c) != int(c):
                raise ValueError(f"max_steps must be an integer, got {float(c)}")
            max_steps = max_steps.astype(jnp.int32)
        for name, val, ok in (("rtol", rtol, lambda c: 0 < c < 1), ("max_steps", max_steps, lambda c: c >= 1),
                              ("s_max", s_max, lambda c: 0 < c <= 300)):
            c = concrete(val)
            if c is not None and not (jnp.ndim(val) == 0 and bool(ok(float(c)))):
                allowed = {"rtol": "in (0, 1)", "max_steps": ">= 1", "s_max": "in (0, 300]"}[name]
                raise ValueError(f"{name} must be a scalar {allowed}, got {c}")
        set_fields(self, rtol=rtol, max_steps=max_steps, s_max=s_max, duration_rtol=duration_rtol)


def _accel(body, surface, k, n, cos_t, sin_t):
    """``(n_hat, A, p)`` for the energy direction ``n`` (normalised here) at the
    orientation with ``cos_t``/``sin_t``, as 3-tuples of scalars (per-element arithmetic:
    the form XLA fuses best inside the vmapped loop)."""
    r = safe_hypot(n[0], n[1], n[2])
    n0, n1, n2 = n[0] / r, n[1] / r, n[2] / r
    fx, fy, tau = world_wrench(body, surface, n0, n1, n2 / k, cos_t, sin_t)
    a0, a1, a2 = fx / body.mass, fy / body.mass, k * tau / body.inertia
    p = -(n0 * a0 + n1 * a1 + n2 * a2)
    return (n0, n1, n2), (a0, a1, a2), p


class Problem:
    """The u-reformulated slide of one body from one twist (see module docstring).

    The independent variable is ``u = r/r0`` running from 1 to ``u_end = exp(-s_max)``;
    the state is ``y = (n, x, y, theta, t)``.  The friction loads appear once in the
    compiled program (inside the Runge-Kutta stage loop): the start's dissipation rate is
    the first stage of the first step, the end's the last stage of the last step.  In ``u`` the position, angle and time
    derivatives are polynomial for a settled direction (``dx/du = -r0^2 u n/p``,
    ``dt/du = -r0/p``), so Runge-Kutta steps reproduce the constant-deceleration closed
    forms exactly.
    """

    def __init__(self, body, surface, twist0, theta0, opts):
        dtype = twist0.dtype
        body = body.prepared()  # the load constants, computed once outside the loop
        self.body, self.surface, self.dtype = body, surface, dtype
        self.k = k = body.radius_of_gyration.astype(dtype)
        w0 = jnp.stack([twist0[0], twist0[1], k * twist0[2]])
        r0 = safe_norm(w0)
        self.moving = moving = r0 > 0
        self.r0 = r0
        self.n0 = jnp.where(moving, w0 / jnp.where(moving, r0, 1.0), jnp.array([1.0, 0.0, 0.0], dtype))
        self.theta0 = theta0
        self.support = body.support_points()
        # energy-plane directions of the rims (axisymmetric bodies), None otherwise
        self.rims = rim_directions(body, k) if body.is_axisymmetric else None
        self.u_end = jnp.exp(-opts.s_max).astype(dtype)
        self.pivot_eps = jnp.maximum(1e3 * opts.rtol, 1e-12).astype(dtype)
        # the orientation relative to theta0 (small rotations keep their digits)
        self.y0 = jnp.zeros(7, dtype).at[:3].set(self.n0)

    def error_scale(self, p0):
        """Error scales: direction (unit), distance ``r0^2/p0``, time ``r0/p0`` (``p0``:
        the dissipation rate at the start, the first stage of the first step)."""
        inv_p0 = 1.0 / p0
        length = jnp.where(self.moving, self.r0 * self.r0 * jnp.abs(inv_p0), 1.0)
        tscale = jnp.where(self.moving, self.r0 * jnp.abs(inv_p0), 1.0)
        return jnp.stack([1.0, 1.0, 1.0, length, length, length / self.k, tscale]).astype(self.dtype)

    def rim_levels(self, y):
        """``sin(psi - psi_i)`` per rim ``i`` for the direction ``y[:3]`` (``psi`` the
        angle of ``(|v|, k |omega|)``): zero where the instantaneous centre is on rim ``i``."""
        n = y[:3] / safe_norm(y[:3])
        speed, spin = safe_hypot(n[0], n[1]), jnp.abs(n[2])
        return spin * jnp.cos(self.rims) - speed * jnp.sin(self.rims)

    def on_rim(self, y):
        return jnp.any(jnp.abs(self.rim_levels(y)) <= RIM_LANDING)

    def orientation(self, u, y):
        """``(cos, sin)`` of the orientation at ``y``: the right-hand side's part that
        the Runge-Kutta stage loop computes at its stage boundaries (computed once per
        stage: fused into the loads' consumers they were computed five times, and a step
        cost about a quarter more)."""
        theta = self.theta0 + y[5]
        return jnp.cos(theta), jnp.sin(theta)

    def rhs(self, u, y, orientation):
        """``dy/du`` and the dissipation rate ``p`` (``orientation``: :meth:`orientation`
        at ``(u, y)``, which the stage loop computes at its boundaries)."""
        cos_t, sin_t = orientation
        nn, a, p = jax.lax.optimization_barrier(_accel(self.body, self.surface, self.k, y[:3], cos_t, sin_t))
        r0, k = self.r0, self.k
        scale = r0 * r0 * u / p
        return jax.lax.optimization_barrier(
            (-jnp.stack([(a[0] / p + nn[0]) / u, (a[1] / p + nn[1]) / u, (a[2] / p + nn[2]) / u,
                         scale * nn[0], scale * nn[1], scale * nn[2] / k, r0 / p]), p))

    def finish(self, y, p_end, tail):
        """Close the remaining speed fraction ``tail`` (the ``u`` where the integration
        stopped) along the settled direction (``p_end``: the dissipation rate at ``y``,
        from the last stage of the last step)."""
        nn = y[:3] / safe_norm(y[:3])
        r0 = self.r0
        x = y[3:5] + 0.5 * r0 * r0 * tail * tail * nn[:2] / p_end
        theta = y[5] + 0.5 * r0 * r0 * tail * tail * nn[2] / (self.k * p_end)
        duration = y[6] + r0 * tail / p_end
        disp = jnp.concatenate([x, theta[None]])
        disp = jnp.where(self.moving, disp, 0.0)
        duration = jnp.where(self.moving, duration, 0.0)
        return disp, duration


class Stepper:
    """The adaptive loop of one slide as its pieces: :meth:`init` (the carry),
    :meth:`running` (the loop condition), :meth:`step` (one attempted step) and
    :meth:`outcome` -- used by :func:`integrate` (one ``lax.while_loop``) and by the
    lane-refilling batch loop of :mod:`.batch_loop` (same steps, so the same numbers).

    Stops early when a discrete support starts to pivot (detected once the moving
    point's speed is below ``1e3 rtol`` of the rotation speed at the body's extent,
    which the error control reaches in a few steps), when ``max_steps`` steps were
    tried, or when the step size collapses.  ``record`` (static) keeps the accepted
    nodes in a buffer of that length (for trajectories).
    """

    def __init__(self, prob, opts, record=0):
        self.prob, self.opts, self.record = prob, opts, record
        self.h0 = jnp.asarray(0.02, prob.dtype)  # the first step

    def pivot_of(self, u, y):
        if self.prob.support is None:
            return jnp.asarray(False), jnp.asarray(0)
        stick = pivot_state(self.prob, u, y)[0]
        return jnp.any(stick), jnp.argmax(stick)

    def near_rim(self, y):
        """Whether the next step starts on (or, at the start, near) a rim: it is then
        short (``RIM_FIRST_STEP``; see the module docstring)."""
        if self.prob.rims is None:
            return jnp.asarray(False)
        return jnp.any(jnp.abs(self.prob.rim_levels(y)) < RIM_NEAR)

    def init(self):
        prob, dtype = self.prob, self.prob.dtype
        u0 = jnp.asarray(1.0, dtype)
        piv0, j0 = self.pivot_of(u0, prob.y0)
        c0 = (u0, prob.y0, self.h0, jnp.asarray(jnp.inf, dtype), piv0, j0, jnp.asarray(0), jnp.asarray(0),
              jnp.ones(7, dtype), jnp.ones((), dtype), jnp.zeros_like(prob.y0), jnp.asarray(False),
              self.near_rim(prob.y0))
        if self.record:
            bu = jnp.full((self.record,), u0)
            by = jnp.broadcast_to(prob.y0, (self.record, prob.y0.shape[0]))
            c0 = c0 + (bu, by)
        return c0

    def running(self, c):
        u, _, h, _, piv, _, _, n_tot = c[:8]
        settled = c[11]
        # (n_tot counts the priming pass: max_steps real steps)
        return (u > self.prob.u_end) & (n_tot <= self.opts.max_steps) & ~piv & (h > 1e-13 * u) & ~settled

    def step(self, c):
        prob, rtol, u_end, record = self.prob, self.opts.rtol, self.prob.u_end, self.record
        u, y, h, pmin, piv, jpiv, n_acc, n_tot, scale, p_last, k0, _, fresh = c[:13]
        # FSAL: the first stage at (u, y) is the previous step's last (or, after a
        # rejected step, this point's first).  The loop's first pass is a step of size
        # 0, which evaluates every stage at the start: its last stage primes k0 (and
        # the start's dissipation rate sets the error scales); it is not counted.
        prime = n_tot == 0
        rims = prob.rims is not None
        if rims:  # the first step away from a rim starts small (a log-singular start)
            h = jnp.where(fresh, jnp.minimum(h, RIM_FIRST_STEP * u), h)
        h = jax.lax.stop_gradient(jnp.where(prime, 0.0, jnp.minimum(h, u - u_end)))
        y1, err, p_new, p_low, k_new, k_abs = rk_step_fsal(prob.rhs, u, y, -h, k0, p_last, pre=prob.orientation)
        scale = jnp.where(prime, prob.error_scale(p_new), scale)
        # the direction's error weighted by u: an error dn at u changes what is left of the
        # duration by about u dn and of the displacement by about u^2 dn (of their scales);
        # not for discrete supports, whose pivot detection needs the direction resolved
        rel = jnp.abs(err) / scale
        en = jnp.maximum(jnp.max(rel[:3]) * (u if prob.support is None else 1.0), jnp.max(rel[3:])) / rtol
        en = jax.lax.stop_gradient(jnp.where(jnp.isfinite(en), en, jnp.inf))
        accept = (en <= 1.0) & ~prime
        fac = jnp.clip(0.9 * jnp.where(en > 0, en, 1e-10) ** -0.2, 0.2, 5.0)
        h_new = h * fac
        if rims:  # never step over a rim: reject and land just short of it
            over, h_land = crossing_step(prob.rim_levels(y), prob.rim_levels(y1), h, RIM_LANDING)
            accept = accept & ~over
            h_new = jnp.where(over, jnp.minimum(h_land, jnp.where(en <= 1.0, h, h_new)), h_new)
            fresh = jnp.where(accept, prob.on_rim(y1) & ~prob.on_rim(y), fresh)
        u_new = jnp.where(accept, u - h, u)
        u_new = jnp.where(accept & (u - h - u_end <= 1e-12 * u_end), u_end, u_new)
        # the step is controlled relative to u: after an accepted step the next starts at
        # a smaller u, and towards rest (the direction's approach ~ u^lambda, scale-free
        # in u) the error depends on h/u, so the proposal shrinks with u (without this
        # every other step was rejected in the tail)
        h_new = jnp.where(accept, h_new * (u_new / u), h_new)
        h_new = jax.lax.stop_gradient(jnp.where(prime, self.h0, h_new))
        y_new = jnp.where(accept, y1, y)
        p_step = jnp.where(prime, p_new, p_low)  # (the prime's stages all sit at the start)
        pmin = jnp.where(accept | prime, jnp.minimum(pmin, p_step), pmin)
        p_last = jnp.where(accept | prime, p_new, p_last)  # the last stage is at the new state
        k0 = jnp.where(accept | prime, k_new, k0)
        piv_new, j_new = self.pivot_of(u_new, y_new)
        # the settled-direction closure of what is left is good to its tolerances (module
        # docstring): in the tail, u^2 |dn/ds| (displacement) and u |dn/ds| (duration),
        # |dn/ds| = u |dn/du| bounded over the step's stages by its start u
        u2 = u_new * u_new
        p0 = prob.r0 * prob.r0 / scale[3]  # (|p| at the start: the length scale is r0^2 / |p0|)
        dn_ds = u * jnp.max(k_abs[:3]) * jnp.where(prob.moving, p0 / jnp.abs(p_new), 1.0)
        guard = jnp.clip(self.opts.duration_rtol, rtol, jnp.sqrt(rtol))  # the energy left (module docstring)
        settled = jax.lax.stop_gradient(accept & (u2 <= guard) & (u2 * dn_ds <= rtol)
                                        & (u_new * dn_ds <= self.opts.duration_rtol))
        out = (u_new, y_new, h_new, pmin, piv_new, j_new, n_acc + accept, n_tot + 1, scale, p_last, k0, settled,
               fresh)
        if record:
            bu, by = c[13], c[14]
            idx = jnp.minimum(n_acc + 1, record - 1)
            bu = jnp.where(accept, bu.at[idx].set(u_new), bu)
            by = jnp.where(accept, by.at[idx].set(y_new), by)
            out = out + (bu, by)
        return out

    def outcome(self, c):
        u, y, _, pmin, piv, jpiv, n_acc, n_tot, _, p_last, _, settled = c[:12]
        reached = (u <= self.prob.u_end) | piv | settled
        return dict(u=u, y=y, pmin=pmin, reached=reached, piv=piv, jpiv=jpiv, n_acc=n_acc, p_end=p_last,
                    out_of_steps=~reached & (n_tot > self.opts.max_steps))


def integrate(prob, opts, record=0):
    """Adaptive integration from u = 1 towards u_end (one ``lax.while_loop`` of
    :class:`Stepper`); returns its outcome dict (and the node buffers with ``record``)."""
    st = Stepper(prob, opts, record)
    c = jax.lax.while_loop(st.running, st.step, st.init())
    out = st.outcome(c)
    if record:
        return out, (c[13], c[14])
    return out


def rest(prob, u, y, piv, jpiv, p_end):
    """Displacement, duration and final dissipation rate once the loop has stopped:
    the settled-direction tail, or the closed-form pivot about support point ``jpiv``."""
    disp, duration = prob.finish(y, p_end, u)
    if prob.support is not None:
        disp_p, dur_p = pivot_finish(prob, u, y, jpiv)
        pivoting = piv & prob.moving
        disp = jnp.where(pivoting, disp_p, disp)
        duration = jnp.where(pivoting, dur_p, duration)
        p_end = jnp.where(piv, jnp.abs(p_end), p_end)
    return disp, duration, p_end


def rim_directions(body, k):
    """Directions ``psi_i = atan(k / R_i)`` of the energy plane ``(|v|, k |omega|)`` at
    which the instantaneous centre lies on a rim of the axisymmetric ``body``
    (``body.rim_radii``, in decreasing order, so the directions increase)."""
    return jnp.stack([jnp.arctan(k / jnp.asarray(r, k.dtype)) for r in body.rim_radii])


def inputs_valid(body, surface, twist0, theta0):
    """Traced validity of a slide's inputs (finite twist, orientation and body, valid surface)."""
    finite_body = jnp.all(jnp.stack([jnp.all(jnp.isfinite(x)) for x in jax.tree_util.tree_leaves(body)]))
    return jnp.all(jnp.isfinite(twist0)) & jnp.isfinite(theta0) & surface.valid() & finite_body


def status_of(valid, surface, result, disp, duration, p_end):
    """The slide's status code from the loop's outcome (see :data:`tapjax.RESULTS`)."""
    dissipates = (surface.mu > 0) & ((jnp.minimum(result["pmin"], p_end) > 0) | ~result["moving"])
    finite = jnp.all(jnp.isfinite(disp)) & jnp.isfinite(duration)
    return first_failure(
        (~valid, RESULTS.invalid_input),
        (~dissipates, RESULTS.no_dissipation),
        (~finite, RESULTS.nonfinite),
        (result["out_of_steps"] & result["moving"], RESULTS.max_steps),
        (~result["reached"] & result["moving"], RESULTS.not_converged),
    )


def lane_problem(body, surface, twist0, theta0, opts):
    """``(valid, Problem)`` of one slide; invalid inputs (traced) integrate from a zero
    twist, which ends at once, and get NaN results from :func:`lane_result`."""
    valid = inputs_valid(body, surface, twist0, theta0)
    twist = jnp.where(valid, twist0, 0.0)
    theta = jnp.where(valid, theta0, 0.0)
    return valid, Problem(body, surface, twist, theta, opts)


def lane_result(valid, surface, prob, res):
    """``(displacement, duration, status, accepted steps)`` from the loop's outcome."""
    disp, duration, p_end = rest(prob, res["u"], res["y"], res["piv"], res["jpiv"], res["p_end"])
    res = dict(res, moving=prob.moving)
    status = status_of(valid, surface, res, disp, duration, p_end)
    disp = jnp.where(valid, disp, jnp.nan)
    duration = jnp.where(valid, duration, jnp.nan)
    return disp, duration, status, res["n_acc"]


def slide_raw(body, surface, twist0, theta0, opts):
    """``(displacement, duration, status, accepted steps)`` of one slide (traceable).

    Invalid inputs (traced) give NaN values and the ``invalid_input`` status; the
    integration then runs from a zero twist, which ends at once.
    """
    valid, prob = lane_problem(body, surface, twist0, theta0, opts)
    return lane_result(valid, surface, prob, integrate(prob, opts))
