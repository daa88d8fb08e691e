"""The thesis's rectangle-elimination bisection for axisymmetric inverse slides
(Fig. 2.7, section 2.1.5; layer 2) -- kept for the historical comparison with the ratio
method of :mod:`.inverse` (``tapjax reproduce inverse-bisection-vs-ratio``)."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from .._core.pytree import pytree_dataclass
from .._core.status import RESULTS
from .._geometry.body import check_body
from .integrator import DEFAULT_RTOL
from .slide import slide
from .targets import check_target

__all__ = ["BisectionResult", "thesis_bisection"]


@pytree_dataclass(static=("converged", "iterations", "evaluations", "rectangles"))
class BisectionResult:
    """Outcome of :func:`thesis_bisection` (plain Python values); ``status`` is
    ``converged`` or ``max_steps`` (the rounds ran out or every rectangle was ruled out)."""

    twist0: np.ndarray
    converged: bool
    iterations: int  # subdivision rounds
    evaluations: int  # forward integrations
    rectangles: int  # live rectangles at the end

    @property
    def status(self):
        return RESULTS.converged if self.converged else RESULTS.max_steps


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
    check_body(body)
    if not body.is_axisymmetric:
        raise TypeError(f"thesis_bisection needs an axisymmetric body, got {type(body).__name__}")
    target = np.asarray(check_target(displacement), float)
    if target.ndim != 1:
        raise ValueError("thesis_bisection solves one target at a time")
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
