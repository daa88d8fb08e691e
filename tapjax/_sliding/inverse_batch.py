r"""Batches of inverse slides that keep every lane busy (layer 2).

Newton shooting (section 2.2.1) on a batch of targets under ``jax.vmap`` runs until its
*slowest* target has stopped, and inside every Newton iteration each slide waits for the
longest slide of the batch: a target whose line search keeps failing stalls all the
others.  :func:`solve_slide_batch` instead runs ``lanes`` solves at a time in one loop
whose every pass makes **one integration step** (with its three forward tangents) in
each lane.  A lane whose slide has come to rest pauses; once an eighth of the lanes
have paused, each makes its Newton bookkeeping -- accept or halve the step, test the
tolerance, solve for the next step -- and starts its next slide, and a lane whose solve
has finished writes its result and takes the next target of the batch
(:func:`tapjax._core.lanes.refill_lanes` with ``attend``; the bookkeeping, costly beside
one step, is paid once per collection, not in every pass).  The batch then costs about
``N x mean steps per solve / lanes`` passes, and a hard target occupies only its own
lane, for at most ``max_evaluations`` slides.

Each solve makes exactly the iterations of :func:`tapjax.solve_slide` with
``method="newton"`` (the equivalent-disk start, the same damped Newton with its
backtracking line search, the same slides with their Jacobians by forward mode, step by
step), so the results agree with it to rounding whatever the number of lanes or the
order of the batch; ``converged`` is decided on the slide from the returned twist, as
there.  Derivatives of the solutions with respect to the targets, the surface, the
orientations and the body come from the implicit function theorem, as for
:func:`tapjax.solve_slide`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .._core.lanes import refill_lanes
from .._core.roots import ARMIJO, LINE_SEARCH_HALVINGS
from .._core.safe_math import safe_norm
from .._core.status import RESULTS, check_status
from .._core.validation import check_finite, concrete
from .._geometry.body import check_body
from .integrator import (DEFAULT_MAX_STEPS, DEFAULT_RTOL, DEFAULT_S_MAX, FINAL_POSE, SlideOptions, Stepper,
                         lane_problem, lane_result)
from .inverse import SolveOptions, _disk_guess, _finish, _weights, solve_slide
from .slide import check_surface
from .targets import check_target, tolerance_met

__all__ = ["solve_slide_batch", "MAX_HALVINGS"]

MAX_HALVINGS = LINE_SEARCH_HALVINGS  # trial steps per Newton iteration (those of damped_newton)
# the Newton bookkeeping is made once an eighth of the lanes have ended their slides (an
# ended lane waits unchanged until then: the results do not depend on it)
COLLECT_FRACTION = 8


def _split(tree):
    """Float leaves, the other leaves, and how to put them back together."""
    leaves, treedef = jax.tree_util.tree_flatten(tree)
    is_f = [jnp.issubdtype(jnp.asarray(x).dtype, jnp.inexact) for x in leaves]
    fl = [x for x, f in zip(leaves, is_f) if f]
    other = [x for x, f in zip(leaves, is_f) if not f]

    def join(fl_, other_):
        it_f, it_o = iter(fl_), iter(other_)
        return jax.tree_util.tree_unflatten(treedef, [next(it_f) if f else next(it_o) for f in is_f])

    return fl, other, join


class _Lane:
    """One target's Newton solve as a sequence of integration steps."""

    def __init__(self, body, surface, target, theta0, opts, sopts):
        self.body, self.surface, self.target, self.theta0 = body, surface, target, theta0
        self.opts, self.sopts = opts, sopts
        self.scale = _weights(body).astype(target.dtype)

    def stepper(self, twist):
        valid, prob = lane_problem(self.body, self.surface, twist, self.theta0, self.opts)
        return valid, prob, Stepper(prob, self.opts)

    def slide_start(self, twist):
        """The slide carry at ``twist`` and the tangents of its float state along the three
        twist axes (the start depends on the twist through its unit direction ``n0``)."""
        c = self.stepper(twist)[2].init()
        dfl = jax.vmap(lambda e: jax.jvp(lambda w: _split(self.stepper(w)[2].init())[0], (twist,), (e,))[1])(
            jnp.eye(3, dtype=twist.dtype))
        return c, dfl

    def slide_step(self, twist, c, dfl):
        """One attempted step of the slide from ``twist`` (where it is running) with the
        forward tangents of its float state along the three twist axes."""
        fl, other, join = _split(c)

        def f(w, fl_):
            ofl, oother, _ = _split(self.stepper(w)[2].step(join(fl_, other)))
            return ofl, oother

        def jvp_one(e, d):
            ofl, dofl, oother = jax.jvp(f, (twist, fl), (e, d), has_aux=True)
            return ofl, oother, dofl

        ofl, oother, dofl = jax.vmap(jvp_one, out_axes=(None, None, 0))(jnp.eye(3, dtype=twist.dtype), dfl)
        return join(ofl, oother), dofl

    def slide_value(self, twist, c, dfl):
        """``(F = displacement - target, dF/dtwist, ok, status)`` of a finished slide."""
        fl, other, join = _split(c)

        def g(w, fl_):
            valid, prob, st = self.stepper(w)
            disp, _, status, _ = lane_result(valid, self.surface, prob, st.outcome(join(fl_, other)))
            return disp, status

        def jvp_one(e, d):
            disp, ddisp, status = jax.jvp(g, (twist, fl), (e, d), has_aux=True)
            return disp, status, ddisp

        disp, status, ddisp = jax.vmap(jvp_one, out_axes=(None, None, 0))(jnp.eye(3, dtype=twist.dtype), dfl)
        return disp - self.target, ddisp.T, status == RESULTS.converged, status

    def norm(self, f, ok):
        v = safe_norm(f * self.scale)
        return jnp.where(ok & jnp.isfinite(v), v, jnp.inf)

    def accept(self, f, ok):
        return ok & tolerance_met(f, self.target, self.sopts.tol)


def _solve_lanes(body, surface, targets, thetas, sopts, opts, lanes, max_evaluations):
    n = targets.shape[0]
    lanes = max(1, min(int(lanes), n))
    body = body.prepared()
    dtype = targets.dtype
    sg = jax.lax.stop_gradient
    valid_all = jnp.all(jnp.isfinite(targets), axis=1) & jnp.isfinite(thetas)
    t_safe = jnp.where(valid_all[:, None], targets, 0.0)
    th_safe = jnp.where(valid_all, thetas, 0.0)
    guesses = jax.vmap(lambda t: _disk_guess(body, surface, t, opts))(t_safe)

    def lane(i):
        return _Lane(body, surface, t_safe[i], th_safe[i], opts, sopts)

    def init(i):
        ln = lane(i)
        z0 = guesses[i]
        c, dfl = ln.slide_start(z0)
        return dict(z=z0, f=jnp.full((3,), jnp.inf, dtype), jac=jnp.eye(3, dtype=dtype), ok=jnp.asarray(False),
                    status=jnp.asarray(0, jnp.int32), it=jnp.asarray(0), ev=jnp.asarray(0), tries=jnp.asarray(0),
                    lam=jnp.ones((), dtype), step=jnp.zeros(3, dtype), n0=jnp.asarray(jnp.inf, dtype),
                    zt=z0, c=c, dfl=dfl, cut=jnp.asarray(False))

    def advance(i, s):
        """One integration step (with its tangents) where the lane's slide is running;
        ``done``: the slide has come to rest (the lane pauses for :func:`attend`)."""
        ln = lane(i)
        st = ln.stepper(s["zt"])[2]
        run = st.running(s["c"])
        c1, dfl1 = ln.slide_step(s["zt"], s["c"], s["dfl"])
        keep = lambda a, b: jax.tree_util.tree_map(lambda x, y: jnp.where(run, x, y), a, b)  # noqa: E731
        s = dict(s, c=keep(c1, s["c"]), dfl=keep(dfl1, s["dfl"]))
        return s, ~st.running(s["c"])

    def attend(i, s):
        """Newton bookkeeping once the lane's slide has ended (a pass of damped_newton's
        line search: accept the trial point or halve the step; at the end of an
        iteration test the tolerance and solve for the next step), then the next slide
        -- or ``finished``."""
        ln = lane(i)
        ft, jt, okt, stt = ln.slide_value(s["zt"], s["c"], s["dfl"])
        first = s["it"] == 0
        tries = s["tries"] + 1
        ev = s["ev"] + 1
        good = first | (ln.norm(ft, okt) < (1.0 - ARMIJO * s["lam"]) * s["n0"])
        over = good | (tries >= MAX_HALVINGS)  # this Newton iteration is over
        pick = lambda new, old: jnp.where(good, new, old)  # noqa: E731
        z, f, jac = pick(s["zt"], s["z"]), pick(ft, s["f"]), pick(jt, s["jac"])
        ok, status = pick(okt, s["ok"]), pick(stt, s["status"])
        it = s["it"] + 1
        budget = ev < max_evaluations
        more = ~ln.accept(f, ok) & good & (it <= sopts.max_iter) & budget
        new_iter = over & more
        halving = ~over & budget
        finished = ~new_iter & ~halving
        # stopped by the budget, not by the solve's own end (tolerance, stall, max_iter)
        cut = finished & ~budget & (~over | (good & ~ln.accept(f, ok) & (it <= sopts.max_iter)))
        step = jnp.linalg.solve(jac, -f)
        step = jnp.where(jnp.all(jnp.isfinite(step)), step, jnp.zeros_like(step))
        lam_next = jnp.where(new_iter, 1.0, s["lam"] * 0.5)
        step_next = jnp.where(new_iter, step, s["step"])
        zt_next = jnp.where(new_iter, z, s["z"]) + lam_next * step_next
        c_new, dfl_new = ln.slide_start(zt_next)

        def upd_over(old, new):
            return jnp.where(over, new, old)

        s_new = dict(
            z=upd_over(s["z"], z), f=upd_over(s["f"], f), jac=upd_over(s["jac"], jac), ok=upd_over(s["ok"], ok),
            status=upd_over(s["status"], status), it=upd_over(s["it"], it), ev=ev,
            tries=jnp.where(over, 0, tries), lam=lam_next, step=step_next,
            n0=jnp.where(new_iter, ln.norm(f, ok), s["n0"]), zt=zt_next,
            cut=cut,
            c=jax.tree_util.tree_map(lambda a, b: jnp.where(finished, b, a), c_new, s["c"]),
            dfl=jax.tree_util.tree_map(lambda a, b: jnp.where(finished, b, a), dfl_new, s["dfl"]),
        )
        return s_new, finished

    def result(i, s):
        return (s["z"], s["f"], s["status"], s["it"] - 1, s["ev"], s["cut"])

    out0 = (jnp.full((n, 3), jnp.nan, dtype), jnp.full((n, 3), jnp.nan, dtype), jnp.zeros((n,), jnp.int32),
            jnp.zeros((n,), jnp.int32), jnp.zeros((n,), jnp.int32), jnp.zeros((n,), bool))
    twist, resid, status, it, ev, cut = refill_lanes(n, lanes, init, advance, result, out0,
                                                collect_at=max(1, lanes // COLLECT_FRACTION), attend=attend)
    return sg(twist), sg(resid), status, it, ev, cut


def _solve_batch(body, surface, targets, thetas, sopts, opts, lanes, max_evaluations):
    sg = jax.lax.stop_gradient
    twist, resid, status, it, ev, cut = _solve_lanes(sg(body), sg(surface), sg(targets), sg(thetas), sopts, opts,
                                                     lanes, max_evaluations)
    res = jax.vmap(lambda t, th, w, r, s, i, e: _finish(body, surface, t, th, w, i, e, sopts, opts, (r, s)))(
        targets, thetas, twist, resid, status, it, ev)
    # a target whose solve the budget stopped (not its own end) ran out of work
    spent = (res.status == RESULTS.not_converged) & cut
    return res.replace(status=jnp.where(spent, RESULTS.max_steps, res.status).astype(res.status.dtype))


_solve_batch_jit = jax.jit(_solve_batch, static_argnums=(6,))


def solve_slide_batch(body, surface, displacements, theta0=0.0, *, lanes: int = 256, tol=1e-9, max_iter=40,
                      max_evaluations=40, rtol=DEFAULT_RTOL, max_steps=DEFAULT_MAX_STEPS, s_max=DEFAULT_S_MAX,
                      throw: bool = False):
    """Many inverse slides, fast: the batch of :func:`tapjax.solve_slide`.

    Parameters
    ----------
    body, surface : as for :func:`tapjax.solve_slide` (one body and surface for the batch).
    displacements : ``(N, 3)`` targets ``(dx, dy, dtheta)`` [m, m, rad], world frame,
        relative to each start pose.
    theta0 : initial orientations [rad], scalar or ``(N,)``.
    lanes : solves run at once (static).  Every pass of the loop makes one integration
        step, with its forward tangents, in each lane; a lane whose solve has finished
        takes the next target (module docstring).  Results do not depend on it (nor on
        the order of the batch).
    tol, max_iter, rtol, max_steps, s_max : as for :func:`tapjax.solve_slide` (traced).
    max_evaluations : the most slides (each with its Jacobian) one target may spend,
        line-search tries included (traced scalar integer >= 1): it bounds the work of a
        hard target, which then ends with status ``max_steps`` instead of holding its
        lane while the rest of the batch has finished.  (``solve_slide`` may spend up to
        ``1 + 8 max_iter``; a target that needs more than ``max_evaluations`` is the one
        case where the two differ.)
    throw : raise ``RuntimeError`` when a target was not reached.

    For disks, rings and annuli this is :func:`tapjax.solve_slide` (the ratio method,
    already one monotone solve per target; ``lanes`` and ``max_evaluations`` are then
    checked but unused); other bodies run the lane-refilling Newton of the module
    docstring -- the iterations of ``solve_slide(..., method="newton")`` wherever those
    need at most ``max_evaluations`` slides.

    Returns
    -------
    :class:`tapjax.SolveResult` with leading dimension ``N``; ``converged`` only where the
    slide from ``twist0`` meets the tolerance (``not_converged``: the line search
    stalled; ``max_steps``: ``max_iter`` or ``max_evaluations`` ran out; traced
    non-finite targets: ``invalid_input`` and NaN twists).  Works under ``jit``;
    derivatives of ``twist0`` (``jvp``/``jacfwd``/``grad``) by the implicit function
    theorem.
    """
    check_body(body)
    check_surface(surface)
    targets = check_target(displacements, "displacements")
    if targets.ndim != 2 or targets.shape[0] == 0:
        raise ValueError(f"displacements must have shape (N, 3) with N >= 1, got {targets.shape}")
    theta0 = jnp.asarray(theta0, targets.dtype)
    if theta0.shape not in ((), targets.shape[:1]):
        raise ValueError(f"theta0 must be a scalar or of shape ({targets.shape[0]},), got {theta0.shape}")
    check_finite(("theta0",), (theta0,))
    theta0 = jnp.broadcast_to(theta0, targets.shape[:1])
    if isinstance(lanes, bool) or not isinstance(lanes, (int, np.integer)) or lanes < 1:
        raise ValueError(f"lanes must be an integer >= 1, got {lanes!r}")
    max_ev = _check_budget(max_evaluations)
    if body.is_axisymmetric:
        return solve_slide(body, surface, targets, theta0, tol=tol, max_iter=max_iter, rtol=rtol,
                           max_steps=max_steps, s_max=s_max, throw=throw)
    sopts, opts = SolveOptions(tol, max_iter), SlideOptions(rtol, max_steps, s_max, FINAL_POSE)  # (as solve_slide)
    res = _solve_batch_jit(body, surface, targets, theta0, sopts, opts, int(lanes), max_ev)
    check_status(res.status, throw, "solve_slide_batch did not reach its target")
    return res


def _check_budget(max_evaluations):
    """``max_evaluations`` as an int32 scalar (traced values: clipped to ``>= 1``)."""
    if isinstance(max_evaluations, (bool, np.bool_)):
        raise ValueError(f"max_evaluations must be an integer >= 1, got {max_evaluations!r}")
    c = concrete(max_evaluations) if not isinstance(max_evaluations, (int, float)) else np.asarray(max_evaluations)
    if c is not None:
        c = np.asarray(c)
        if c.ndim != 0 or not np.isfinite(c) or c < 1 or c != np.floor(c) or c.dtype == bool:
            raise ValueError(f"max_evaluations must be a scalar integer >= 1, got {max_evaluations!r}")
        return jnp.asarray(min(int(c), 2**31 - 1), jnp.int32)
    if jnp.ndim(max_evaluations) != 0:
        raise ValueError(f"max_evaluations must be a scalar, got shape {jnp.shape(max_evaluations)}")
    return jnp.maximum(jnp.asarray(max_evaluations).astype(jnp.int32), 1)
