"""Root finders and implicit differentiation (layer 0).

* :func:`bisect` -- a sign-change bisection with a fixed number of halvings;
* :func:`safeguarded_newton` -- Newton on a monotone scalar function inside a bracket;
* :func:`illinois` -- derivative-free false position (Illinois variant) on a bracket,
  for starting guesses where a forward derivative would cost more to compile than it
  saves;
* :func:`damped_newton` -- Newton with a backtracking line search for square systems,
  the Jacobian by forward-mode autodiff;
* :func:`crossing_step` -- the step length that lands an adaptive integration on a level
  crossing (where its right-hand side is not smooth) instead of stepping over it;
* :func:`implicit_root` -- attaches derivatives from the implicit function theorem to a
  root found by any of them (or by anything else): the iterations are never
  differentiated.

Iteration bounds and tolerances are traced values (changing them does not recompile).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax.custom_derivatives import SymbolicZero

from .safe_math import safe_norm

__all__ = ["bisect", "safeguarded_newton", "illinois", "damped_newton", "crossing_step", "implicit_root",
           "LINE_SEARCH_HALVINGS", "ARMIJO"]

LINE_SEARCH_HALVINGS = 8  # damped Newton: trial steps per iteration (1, 1/2, ... 1/128)
ARMIJO = 1e-4  # damped Newton: sufficient decrease |F(z + lam s)| < (1 - ARMIJO lam) |F(z)|


def bisect(below, lo, hi, steps):
    """Bracket ``[lo, hi]`` shrunk ``steps`` (static) times around the point where the
    predicate ``below(x)`` switches from True (left) to False (right)."""

    def step(_, c):
        lo, hi = c
        mid = 0.5 * (lo + hi)
        left = below(mid)
        return jnp.where(left, mid, lo), jnp.where(left, hi, mid)

    return jax.lax.fori_loop(0, steps, step, (lo, hi))


def safeguarded_newton(g_and_dg, x0, lo, hi, max_iter, aux0, xtol=1e-15, gtol=1e-15):
    """Root of a decreasing scalar function on ``[lo, hi]`` (``g(lo) >= 0 >= g(hi)``):
    Newton steps, bisection whenever a step leaves the bracket.  ``g_and_dg(x)`` returns
    ``(g, dg, aux)``; returns ``(x, aux, iterations, done)`` at the last point evaluated
    (``done``: a tolerance was met before ``max_iter`` ran out).  ``aux0``: a pytree of
    the shape and dtype of ``aux``."""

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

    aux0 = jax.tree_util.tree_map(jnp.zeros_like, aux0)
    c0 = (x0, x0, aux0, lo, hi, jnp.asarray(0), jnp.asarray(False))
    _, x_eval, aux, _, _, it, done = jax.lax.while_loop(cond, body, c0)
    return x_eval, aux, it, done


def illinois(g_aux, lo, hi, g_lo, g_hi, max_iter, xtol, aux0):
    """Root of a decreasing scalar function on ``[lo, hi]`` with the known end values
    ``g_lo >= 0 >= g_hi``, by the Illinois false-position method: superlinear, never
    leaves the bracket, needs no derivative and evaluates the function in one place of
    the compiled program.  ``g_aux(x)`` returns ``(g, aux)``; returns ``(x, aux)`` at the
    last point evaluated, after at most ``max_iter`` (>= 1) evaluations or once the
    bracket is below ``xtol`` or ``g`` vanishes (a root at an end is found at once).
    ``aux0``: a pytree of the shape and dtype of ``aux`` (the loop's initial value)."""

    def cond(c):
        a, b, ga, gb, x, gx, aux, side, it = c
        return (it == 0) | ((it < max_iter) & (jnp.abs(b - a) > xtol) & (gx != 0))

    def body(c):
        a, b, ga, gb, _, _, _, side, it = c
        den = ga - gb
        x = jnp.where(den != 0, (a * (-gb) + b * ga) / jnp.where(den != 0, den, 1.0), 0.5 * (a + b))
        x = jnp.where((x >= jnp.minimum(a, b)) & (x <= jnp.maximum(a, b)), x, 0.5 * (a + b))
        gx, aux = g_aux(x)
        right = gx >= 0  # the root lies in [x, b]
        # Illinois: halve the value kept at an end that survives twice in a row
        ga_new = jnp.where(right, gx, jnp.where(side == -1, 0.5 * ga, ga))
        gb_new = jnp.where(right, jnp.where(side == 1, 0.5 * gb, gb), gx)
        return (jnp.where(right, x, a), jnp.where(right, b, x), ga_new, gb_new, x, gx, aux,
                jnp.where(right, 1, -1), it + 1)

    one = jnp.ones_like(g_lo)
    c0 = (lo, hi, g_lo, g_hi, lo, one, aux0, jnp.asarray(0), jnp.asarray(0))
    c = jax.lax.while_loop(cond, body, c0)
    return c[4], c[6]


def damped_newton(fun, z0, scale, accept, max_iter, aux0, max_halvings=LINE_SEARCH_HALVINGS):
    """Damped Newton on ``fun(z) -> (F, aux)`` (``F`` of the size of ``z``; ``aux`` a
    pytree whose ``aux["ok"]`` says whether ``F`` can be trusted) with the Jacobian by
    ``jax.jacfwd`` and a backtracking line search on ``|F * scale|``.

    Returns ``(z, F, aux, iterations, evaluations, stalled)`` -- ``F`` and ``aux`` at the
    returned ``z``; stops when ``accept(F, aux)``, when no step along the Newton
    direction decreases the residual (``stalled``) or after ``max_iter`` (traced)
    iterations.  The function (with its Jacobian) appears once in the compiled program:
    the starting point is evaluated by the first pass of the line search.  ``aux0``: a
    pytree of the shape and dtype of ``aux`` (the loop's initial value).
    """

    def value_and_jac(z):
        def g(zz):
            f, aux = fun(zz)
            return f, (f, aux)

        jac, (f, aux) = jax.jacfwd(g, has_aux=True)(z)
        return f, jac, aux

    def norm(f, aux):
        v = safe_norm(f * scale)
        return jnp.where(aux["ok"] & jnp.isfinite(v), v, jnp.inf)

    n = z0.shape[0]

    def cond(c):
        z, f, jac, aux, it, ev, stuck = c
        return (it == 0) | (~accept(f, aux) & ~stuck & (it <= max_iter))

    def body(c):
        z, f, jac, aux, it, ev, _ = c
        first = it == 0  # the first pass evaluates the starting point
        step = jnp.linalg.solve(jac, -f)
        step = jnp.where(jnp.all(jnp.isfinite(step)) & ~first, step, jnp.zeros_like(step))
        n0 = jnp.where(first, jnp.inf, norm(f, aux))

        def ls_cond(s):
            return ~s[-1] & (s[-2] < max_halvings)

        def ls_body(s):
            lam, _, _, _, _, tries, _ = s
            zt = z + lam * step
            ft, jt, auxt = value_and_jac(zt)
            good = first | (norm(ft, auxt) < (1.0 - ARMIJO * lam) * n0)
            return lam * 0.5, zt, ft, jt, auxt, tries + 1, good

        s0 = (jnp.ones((), z.dtype), z, f, jac, aux, jnp.asarray(0), jnp.asarray(False))
        _, zt, ft, jt, auxt, tries, good = jax.lax.while_loop(ls_cond, ls_body, s0)
        pick = lambda new, old: jax.tree_util.tree_map(lambda a, b: jnp.where(good, a, b), new, old)  # noqa: E731
        return pick(zt, z), pick(ft, f), pick(jt, jac), pick(auxt, aux), it + 1, ev + tries, ~good

    dtype = z0.dtype
    c0 = (z0, jnp.full((n,), jnp.inf, dtype), jnp.eye(n, dtype=dtype), aux0, jnp.asarray(0), jnp.asarray(0),
          jnp.asarray(False))
    z, f, _, aux, it, ev, stalled = jax.lax.while_loop(cond, body, c0)
    return z, f, aux, it - 1, ev, stalled


def crossing_step(c0, c1, h, eps):
    """Landing an adaptive step on the first of several level crossings.

    ``c0`` and ``c1`` (shape ``(K,)``, or scalars) are level functions at the start and
    at the end of a trial step of length ``h > 0``; level ``i`` lies where ``c_i = 0``.
    A level is *stepped over* when the step starts more than ``eps`` from it
    (``|c0_i| > eps``) and ends on its far side (``sign(c0_i) c1_i < 0``).  Returns
    ``(over, h_land)``: ``over`` (bool) says some level was stepped over -- the caller
    rejects the trial step -- and ``h_land`` (``0 < h_land < h`` when ``over``, else
    ``h``) is the step length to the nearest such crossing by linear interpolation, aimed
    ``eps / 2`` short of it.  Retrying with ``h_land`` is false position on the step
    length: each overshoot shortens the step, and a step that ends short of the level
    (within ``eps`` or not) is accepted, so the integration arrives within ``eps`` of the
    level in a few tries, never beyond it, and then crosses it from there (a step that
    starts within ``eps`` of a level is not stopped by it).  Plain ``jax.numpy``; callers
    stop gradients through step lengths.
    """
    c0, c1 = jnp.atleast_1d(c0), jnp.atleast_1d(c1)
    side = jnp.sign(c0)
    crossed = (jnp.abs(c0) > eps) & (side * c1 < 0)
    a0, a1 = jnp.abs(c0), jnp.abs(c1)
    frac = (a0 - 0.5 * eps) / jnp.where(crossed, a0 + a1, 1.0)
    frac = jnp.where(crossed, jnp.clip(frac, 0.0, 1.0), 1.0)
    return jnp.any(crossed), h * jnp.min(frac)


def implicit_root(residual, x, params, *, elementwise=False):
    """``x`` (a root of ``residual(x, params) = 0`` found by any means) with the
    derivatives the implicit function theorem gives it:
    ``dx = -(d residual/dx)^-1 (d residual/d params) d params``.

    ``residual`` must be a pure function of ``(x, params)``: everything differentiable
    goes through ``params`` (a pytree), nothing through a closure.  ``x`` is a scalar or
    a vector with ``residual`` of the same shape.  The tangent is linear in the
    parameter tangents, so ``grad`` works wherever ``residual``'s forward derivative
    transposes (plain ``jax.numpy``, or a slide with its explicit-Jacobian rule).
    ``elementwise=True``: ``x`` is an array of independent scalar roots (each residual
    entry depends on its own entry of ``x`` only).
    """

    @jax.custom_jvp
    def attach(params, x):
        return x

    def rule(primals, tangents):
        params, x = primals
        tparams, _ = tangents
        x = jax.lax.stop_gradient(x)
        leaves, treedef = jax.tree_util.tree_flatten(params)
        tleaves = jax.tree_util.tree_leaves(tparams, is_leaf=lambda t: isinstance(t, SymbolicZero))
        active = [i for i, t in enumerate(tleaves) if not isinstance(t, SymbolicZero)]
        if not active:
            return x, jnp.zeros_like(x)

        def of_active(*vals):
            full = list(leaves)
            for i, v in zip(active, vals):
                full[i] = v
            return residual(x, jax.tree_util.tree_unflatten(treedef, full))

        _, dr = jax.jvp(of_active, tuple(leaves[i] for i in active), tuple(tleaves[i] for i in active))
        if elementwise:
            _, jx = jax.jvp(lambda xx: residual(xx, params), (x,), (jnp.ones_like(x),))
            return x, -dr / jx
        jx = jax.jacfwd(residual, argnums=0)(x, params)
        if jnp.ndim(x) == 0:
            return x, -dr / jx
        return x, -jnp.linalg.solve(jx, dr)

    attach.defjvp(rule, symbolic_zeros=True)
    return attach(params, jax.lax.stop_gradient(x))
