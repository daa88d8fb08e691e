r"""The axisymmetric table (layer 2): one table of a disk or annulus on a surface serves
every slide, exactly where direct integration would be too slow for the batch.

By trajectory scaling (section 2.1.6) an axisymmetric slide from the twist
(v, omega) with r = sqrt(v^2 + k^2 omega^2) and psi = atan2(k |omega|, v) moves

    x_f = r^2 X(psi),   theta_f = sign(omega) r^2 Theta(psi),   t_f = r T(psi),

with X, Theta, T functions of one variable on [0, pi/2] for a given body and surface.
:func:`axisymmetric_table` tabulates them (values and psi-derivatives at graded nodes in
segments) and :func:`table_slide` is a cubic Hermite lookup.  The table is an object the
user builds once and passes around (``slide(..., table=t)``, ``solve_slide(...,
table=t)``) or asks for per call (``method="table"``); nothing switches to it by itself.
Its construction is differentiable in forward and reverse mode with respect to the body
and surface leaves (explicit Jacobian), and the lookup is plain ``jax.numpy``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .._core.autodiff import explicit_jacobian
from .._core.interpolation import hermite_basis
from .._core.ode import rk_step
from .._core.pytree import pytree_dataclass
from .._core.roots import bisect, implicit_root
from .._core.safe_math import safe_norm, safe_unit
from .._core.status import RESULTS, first_failure
from .._core.validation import check_twist
from .._geometry.body import check_body
from .surface import Surface

__all__ = ["AxisymmetricTable", "axisymmetric_table", "table_slide", "check_tabulable", "reduced_rates",
           "reduced_ph"]

TABLE_NODES = 97  # per segment
TABLE_RTOL = 1e-12
SLOW_ZONE = 1e-6  # |h| / p below which the table is the slow manifold (around the stable direction)


@pytree_dataclass
class AxisymmetricTable:
    """``X, Theta, T`` and their ``psi``-derivatives on segments of ``[0, pi/2]`` for one
    body on one surface (built by :func:`axisymmetric_table`).

    The segments end at the invariant directions, 0.05 rad from them (short uniform end
    segments resolve the non-integer power laws there) and at the directions where the
    instantaneous centre starts on a rim (``tan psi = k / R_rim``), where the loads'
    derivative is log-singular and the table functions are not smooth; inside each
    segment the nodes are graded quadratically towards rim ends.  ``body`` and
    ``surface`` are the ones it was built for; ``status`` is a :data:`tapjax.RESULTS`
    code (``converged`` when every integration pass converged).
    """

    breaks: jax.Array  # (S + 1,)
    values: jax.Array  # (S, nodes, 3)
    slopes: jax.Array  # (S, nodes, 3)
    k: jax.Array  # radius of gyration
    status: jax.Array
    body: object
    surface: object

    @property
    def converged(self):
        return self.status == RESULTS.converged

    def slide(self, twist):
        """``(displacement (3,), duration)`` of one slide by lookup (see :func:`table_slide`)."""
        return table_slide(self, twist)


_END_SEGMENT = 0.05  # rad: short uniform segments at pure translation and pure spin


def _segment_kinds(n_seg):
    """Node grading per segment: 0 towards its right end (a rim), 1 towards its left
    end, 2 towards both, 3 uniform.  Short uniform end segments resolve the power laws
    ``psi^beta`` (non-integer ``beta``) at the unstable invariant directions."""
    return np.array([3, 0] + [2] * (n_seg - 4) + [1, 3])


def _grade(kind, u):
    """``(g(u), g'(u))`` mapping equally spaced ``u`` to node fractions in a segment:
    quadratic grading towards a rim end (``(psi - psi_rim) ~ u^2``), linear elsewhere."""
    right = (1.0 - (1.0 - u) ** 2, 2.0 * (1.0 - u))
    left = (u * u, 2.0 * u)
    both = (0.5 * (1.0 - jnp.cos(jnp.pi * u)), 0.5 * jnp.pi * jnp.sin(jnp.pi * u))
    g = jnp.select([kind == 0, kind == 1, kind == 2], [right[0], left[0], both[0]], u)
    dg = jnp.select([kind == 0, kind == 1, kind == 2], [right[1], left[1], both[1]], jnp.ones_like(u))
    return g, dg


def _ungrade(kind, g):
    right = 1.0 - jnp.sqrt(jnp.clip(1.0 - g, 0.0, 1.0))
    left = jnp.sqrt(jnp.clip(g, 0.0, 1.0))
    both = jnp.arccos(jnp.clip(1.0 - 2.0 * g, -1.0, 1.0)) / jnp.pi
    return jnp.select([kind == 0, kind == 1, kind == 2], [right, left, both], g)


def check_tabulable(body):
    """``TypeError`` unless slides of ``body`` can be tabulated (disks and annuli)."""
    check_body(body)
    if not body.tabulable:
        why = (" (a ring's slides end with the instantaneous centre on the ring itself, where the table "
               "functions are not smooth; it is integrated directly)" if body.is_axisymmetric else "")
        raise TypeError(f"the axisymmetric table is built for disks and annuli, not a {type(body).__name__}{why}")


def axisymmetric_table(body, surface, nodes: int = TABLE_NODES, rtol=TABLE_RTOL) -> AxisymmetricTable:
    """Build the one-variable displacement table of a disk or annulus on a surface.

    The node values come from the linear ODEs the table functions obey in ``psi``
    (see ``_psi_integration``), integrated by adaptive Dormand-Prince passes outward
    from the stable invariant direction at relative tolerance ``rtol`` (traced); the
    slopes come from the same ODEs (closed forms at the invariant directions).
    ``nodes`` (static) per segment: four segments for a disk, five for an annulus (short
    ends at pure translation and pure spin, and a break at each rim).  Cost: a few
    thousand load evaluations (milliseconds).  The table is a pytree and serves any
    number of twists (:func:`table_slide`, ``slide(..., table=...)``).  Differentiable
    in forward and reverse mode with respect to the body and surface leaves.  ``status``
    is ``max_steps`` when an integration pass ran out of steps and ``not_converged`` when
    the sign structure of the reduced flow is not the one handled (more than one
    interior invariant direction).  Rings raise ``TypeError``: their slides end with the
    instantaneous centre on the ring itself, where the table functions are not smooth;
    :func:`tapjax.slide` integrates them directly.

    Measured accuracy against tight direct integration: about 2e-8 relative at torque
    scales 1 to 1.3, up to 5e-7 near pure spin for torque scales without an
    eigendirection (``tests/test_axisymmetric_table.py``).  Around the stable direction,
    where the ODEs are stiff (``|h| <= SLOW_ZONE p``: a thin zone, except near torque
    scale 2, where pure translation is a degenerate stable direction and the zone reaches
    a few hundredths of a radian), the table is their slow manifold (accurate to about
    1e-12); the construction then takes longer (about 0.1 s) but converges.
    """
    check_tabulable(body)
    if not isinstance(surface, Surface):
        raise TypeError(f"surface must be a tapjax.Surface, got {type(surface).__name__}")
    nodes = int(nodes)
    if nodes < 4:
        raise ValueError(f"nodes must be an integer >= 4, got {nodes}")
    rtol = jnp.asarray(rtol, jnp.result_type(float))
    breaks, values, slopes, k, status = _build(nodes)((body, surface, rtol))
    return AxisymmetricTable(breaks, values, slopes, k, status, body, surface)


_BUILDERS = {}


def _build(nodes):
    """The table construction for ``nodes`` per segment, with an explicit-Jacobian JVP
    rule (so ``grad`` reaches the body and surface through the table)."""
    if nodes not in _BUILDERS:
        _BUILDERS[nodes] = jax.jit(explicit_jacobian(lambda args: _build_raw(*args, nodes)))
    return _BUILDERS[nodes]


def _build_raw(body, surface, rtol, nodes):
    dtype = jnp.result_type(float)
    k = body.radius_of_gyration.astype(dtype)
    d = _END_SEGMENT
    # rim_radii lists radii in decreasing order, so these directions increase
    rims = [jnp.clip(jnp.arctan(k / r), 2 * d, jnp.pi / 2 - 2 * d) for r in body.rim_radii]
    breaks = jnp.stack([jnp.zeros((), dtype), jnp.asarray(d, dtype)] + rims
                       + [jnp.asarray(jnp.pi / 2 - d, dtype), jnp.asarray(jnp.pi / 2, dtype)])
    u = jnp.linspace(0.0, 1.0, nodes, dtype=dtype)
    lo, hi = breaks[:-1, None], breaks[1:, None]
    kinds = jnp.asarray(_segment_kinds(len(rims) + 3))
    psi = lo + (hi - lo) * jax.vmap(lambda kd: _grade(kd, u)[0])(kinds)
    # a slide started with the ICR exactly on a rim samples the log-singular derivative of
    # the loads at its first stage, which spoils the forward-mode slope there; the rim
    # nodes sit 1e-9 rad inside their segments instead (the functions are C^1 there)
    nudge = jnp.zeros_like(psi).at[1:, 0].set(1e-9).at[:-1, -1].set(-1e-9)
    psi = psi + nudge
    vals, slopes, status = _psi_integration(body, surface, k, psi.reshape(-1), rtol)
    shape = psi.shape + (3,)
    return breaks, vals.reshape(shape), slopes.reshape(shape), k, status


# The table functions obey linear ODEs in psi.  Along a slide the energy-plane state
# (v, k omega) = r (cos psi, sin psi) moves as dr/dt = -p(psi), dpsi/dt = h(psi)/r, and the
# remaining displacement from any intermediate state is r^2 X(psi) (translation),
# r^2 Theta(psi) (rotation) and r T(psi) (time).  Differentiating along the slide,
#
#     h X' = 2 p X - cos(psi),   h Theta' = 2 p Theta - sin(psi)/k,   h T' = p T - 1.
#
# Where h = 0 (pure translation, pure spin and the eigendirection psi*) the direction is
# invariant and the values are closed forms: X = cos/(2p), Theta = sin/(2kp), T = 1/p.
# Integrated *outward* from the stable invariant direction s (where the flow of psi
# ends) these ODEs are contracting (perturbations decay like |psi - s|^(-2p/|h'|)), so a
# single adaptive pass in each direction gives the whole table to the integrator's
# tolerance -- a few thousand load evaluations instead of hundreds of slides.
#
# Contraction is also stiffness: the relaxation length in psi is sigma = |h| / (2p).  Where
# h vanishes to first order at s, sigma grows linearly away from s and explicit steps cost
# little; at torque scale 2 exactly the stable end s = 0 (pure translation) is degenerate,
# h ~ -c psi^3 (the far-field loads of every axisymmetric body give B(inf) ~ 1 - tau_s/2),
# and near it (|tau_s - 2| below about 1e-3) explicit steps of length ~sigma ~ psi^3 would
# need millions of steps (the passes ran out of steps: status max_steps).  So around s,
# while |h| <= SLOW_ZONE p, the table is the slow manifold of the ODEs instead (values to
# O(sigma^2) ~ 1e-12, see _slow_manifold) and the passes start at the edges of that zone;
# at the invariant directions themselves the same formulas are the exact closed forms.


def _slow_manifold(k, q, p, h, dp, dh):
    """Values and slopes of ``(X, Theta, T)`` on the slow manifold of the table ODEs
    ``h y' = lambda p y - c`` (``c = cos, sin/k, 1``; ``lambda = 2, 2, 1``) at ``q``, from
    ``p, h`` and their ``psi``-derivatives there.  With ``y0 = c / (lambda p)`` the ODE
    reads ``y = y0 + h y' / (lambda p)``; differentiated, ``y' (1 - h' / (lambda p)) =
    y0' + O(h)``: ``y' = y0' / (1 - h'/(lambda p))``, then ``y``.  Exact at an invariant
    direction (``h = 0``: ``X = cos/(2p)``, ``X' (h' - 2p) = 2p'X + sin`` etc.); inside the
    slow zone (``|h| <= SLOW_ZONE p``) the values are accurate to ``O((h/p)^2)``, the
    slopes to ``O(h/p)``."""
    lam = jnp.asarray([2.0, 2.0, 1.0], p.dtype)
    c = jnp.stack([jnp.cos(q), jnp.sin(q) / k, jnp.ones_like(q)])
    dc = jnp.stack([-jnp.sin(q), jnp.cos(q) / k, jnp.zeros_like(q)])
    y0 = c / (lam * p)
    d0 = (dc - c * dp / p) / (lam * p)
    der = d0 / (1.0 - dh / (lam * p))
    return y0 + h * der / (lam * p), der


def _stable_direction(body, surface, k, grid=512):
    """The direction ``s`` where the reduced flow ``dpsi/dt = h/r`` ends, and whether the
    sign structure of ``h`` on ``(0, pi/2)`` is one this table handles (at most one
    interior sign change, from + to -).  An interior ``s`` is found by bisection, with
    derivatives by the implicit function theorem on ``h(s) = 0``.  Also returns the grid
    and ``(p, h)`` on it."""
    dtype = k.dtype
    g = (jnp.arange(grid, dtype=dtype) + 0.5) * (jnp.pi / 2 / grid)
    pg, h = jax.vmap(lambda q: reduced_ph(body, surface, k, q))(g)
    down = (h[:-1] > 0) & (h[1:] <= 0)
    up = (h[:-1] < 0) & (h[1:] >= 0)
    n_down = jnp.sum(down)
    ok = (n_down <= 1) & ~jnp.any(up) & jnp.all(jnp.isfinite(h))
    i = jnp.argmax(down)
    lo, hi = bisect(lambda q: reduced_ph(body, surface, k, q)[1] > 0, g[i], g[i + 1], 64)

    def residual(q, p):
        b, srf = p
        return reduced_ph(b, srf, b.radius_of_gyration.astype(q.dtype), q)[1]

    interior = implicit_root(residual, 0.5 * (lo + hi), (body, surface))
    end = jnp.where(h[grid // 2] > 0, jnp.pi / 2, 0.0).astype(dtype)
    return jnp.where(n_down == 1, interior, end), ok, (g, pg, h)


def _slow_zone(body, surface, k, s, grid_values):
    """``(lo, hi)`` around the stable direction ``s``: where ``|h| <= SLOW_ZONE p``
    (located on the grid of :func:`_stable_direction`, then by bisection of both edges at
    once; 0 or pi/2 where that side is stiff to its end).  Not differentiated (the zone
    only decides where the slow manifold is used)."""
    body, surface, s, (g, pg, hg) = jax.lax.stop_gradient((body, surface, s, grid_values))
    dtype, grid = g.dtype, g.shape[0]
    soft = jnp.abs(hg) > SLOW_ZONE * jnp.abs(pg)
    above, below = soft & (g > s), soft & (g < s)
    i_hi = jnp.argmax(above)  # first soft grid point above s
    i_lo = grid - 1 - jnp.argmax(below[::-1])  # last soft grid point below s
    # both edges as one bisection: on [a, b] the predicate is True at a (edge = b side)
    a = jnp.stack([jnp.maximum(s, jnp.where(i_hi > 0, g[jnp.maximum(i_hi - 1, 0)], 0.0)), g[i_lo]])
    b = jnp.stack([g[i_hi], jnp.minimum(s, jnp.where(i_lo < grid - 1, g[jnp.minimum(i_lo + 1, grid - 1)],
                                                     jnp.pi / 2))])
    want_stiff = jnp.array([True, False])

    def below_edge(q):
        p, h = jax.vmap(lambda x: reduced_ph(body, surface, k, x))(q)
        return (jnp.abs(h) <= SLOW_ZONE * jnp.abs(p)) == want_stiff

    lo_b, hi_b = bisect(below_edge, a, b, 64)
    hi = jnp.where(jnp.any(above), hi_b[0], jnp.pi / 2).astype(dtype)
    lo = jnp.where(jnp.any(below), lo_b[1], 0.0).astype(dtype)
    return jnp.minimum(lo, s), jnp.maximum(hi, s)


def _psi_integration(body, surface, k, nodes, rtol, max_steps=20000):
    """``(X, Theta, T)``, their slopes at the ascending ``nodes`` (first 0, last pi/2) and
    a status, by adaptive Dormand-Prince passes outward from the stable direction (from
    the edges of its slow zone, inside which the slow manifold gives them)."""
    dtype = k.dtype
    s, ok_struct, grid_values = _stable_direction(body, surface, k)
    zone_lo, zone_hi = _slow_zone(body, surface, k, s, grid_values)
    inner = nodes[1:-1]
    # p, h and their slopes -- at the invariant directions s, 0, pi/2, at the edges of the
    # slow zone and at the inner nodes -- in one evaluation; the slow manifold there
    pts = jnp.concatenate([jnp.stack([s, jnp.zeros((), dtype), jnp.asarray(jnp.pi / 2, dtype), zone_hi, zone_lo]),
                           inner])
    (p_all, h_all), (dp_all, dh_all) = jax.vmap(
        lambda q: jax.jvp(lambda x: reduced_ph(body, surface, k, x), (q,), (jnp.ones_like(q),)))(pts)
    y_sm, d_sm = jax.vmap(lambda *a: _slow_manifold(k, *a))(pts, p_all, jnp.where(jnp.arange(pts.shape[0]) < 3, 0.0,
                                                                                 h_all), dp_all, dh_all)
    (y_s, y_0, y_1), (d_s, d_0, d_1) = y_sm[:3], d_sm[:3]
    starts = y_sm[3:5]
    yref = jnp.stack([y_0[0], y_1[1], jnp.maximum(y_0[2], y_1[2])])

    def rhs(q, y):
        p, h = reduced_ph(body, surface, k, q)
        num = jnp.stack([2 * p * y[0] - jnp.cos(q), 2 * p * y[1] - jnp.sin(q) / k, p * y[2] - 1.0])
        near = jnp.abs(h) <= 1e-8 * jnp.abs(p)
        return jnp.where(near, d_s, num / jnp.where(near, 1.0, h))

    def step(q, y, hs):
        y1, err, _ = rk_step(lambda qq, yy: (rhs(qq, yy), jnp.zeros((), yy.dtype)), q, y, hs)
        return y1, err

    def advance(carry, target):
        q0, y0, hs0, n0 = carry

        def cond(c):
            q, _, _, n = c
            return (q != target) & (n < max_steps)

        def body_fn(c):
            q, y, hs, n = c
            sgn = jnp.sign(target - q)
            hmag = jnp.minimum(hs, jnp.abs(target - q))
            y1, err = step(q, y, sgn * hmag)
            en = jnp.max(jnp.abs(err) / (rtol * (jnp.abs(y) + 1e-8 * yref)))
            en = jnp.where(jnp.isfinite(en), en, jnp.inf)
            acc = en <= 1.0
            fac = jnp.clip(0.9 * jnp.where(en > 0, en, 1e-10) ** -0.2, 0.2, 5.0)
            last = hmag >= jnp.abs(target - q)
            q1 = jnp.where(acc, jnp.where(last, target, q + sgn * hmag), q)
            return q1, jnp.where(acc, y1, y), hmag * fac, n + 1

        q, y, hs, n = jax.lax.while_loop(cond, body_fn, (q0, y0, hs0, n0))
        return (q, y, jnp.maximum(hs, 1e-6), n), (y, q == target)

    def sweep(start, y_start, targets):
        c0 = (start, y_start, jnp.asarray(1e-3, dtype), jnp.asarray(0))
        return jax.lax.scan(advance, c0, targets)[1]

    # the passes up and down from the edges of the slow zone, as two lanes of one integration
    ys, oks = jax.vmap(sweep)(jnp.stack([zone_hi, zone_lo]), starts,
                              jnp.stack([jnp.maximum(inner, zone_hi), jnp.minimum(inner, zone_lo)[::-1]]))
    y_up, ok_up = ys[0], oks[0]
    y_dn, ok_dn = ys[1][::-1], oks[1][::-1]
    above = (inner >= s)[:, None]
    y_in = jnp.where(above, y_up, y_dn)
    ok_in = jnp.where(above[:, 0], ok_up, ok_dn)
    p_in, h_in = p_all[5:], h_all[5:]
    num = jnp.stack([2 * p_in * y_in[:, 0] - jnp.cos(inner), 2 * p_in * y_in[:, 1] - jnp.sin(inner) / k,
                     p_in * y_in[:, 2] - 1.0], axis=1)
    near = (jnp.abs(h_in) <= 1e-8 * jnp.abs(p_in))[:, None]
    d_in = jnp.where(near, d_s, num / jnp.where(near, 1.0, h_in[:, None]))
    # inside the slow zone: the slow manifold
    in_zone = (inner > zone_lo) & (inner < zone_hi)
    y_in = jnp.where(in_zone[:, None], y_sm[5:], y_in)
    d_in = jnp.where(in_zone[:, None], d_sm[5:], d_in)
    ok_in = ok_in | in_zone
    vals = jnp.concatenate([y_0[None], y_in, y_1[None]])
    slopes = jnp.concatenate([d_0[None], d_in, d_1[None]])
    finite = jnp.all(jnp.isfinite(vals)) & jnp.all(jnp.isfinite(slopes))
    status = first_failure((~surface.valid(), RESULTS.invalid_input), (surface.mu <= 0, RESULTS.no_dissipation),
                           (~finite, RESULTS.nonfinite), (~jnp.all(ok_in), RESULTS.max_steps),
                           (~ok_struct, RESULTS.not_converged))
    return vals, slopes, status


def reduced_ph(body, surface, k, q):
    """Dissipation rate ``p`` and direction rate ``h`` of the reduced flow at direction
    ``q`` of the energy plane ``(v, k omega) = r (cos q, sin q)`` (unit ``r``)."""
    f, t_len = body.axisymmetric_profile(jnp.cos(q), jnp.sin(q) / k)
    mug = surface.mu * surface.g
    a = mug * f
    b = k * mug * surface.torque_scale * body.mass * t_len / body.inertia
    return a * jnp.cos(q) + b * jnp.sin(q), a * jnp.sin(q) - b * jnp.cos(q)


def reduced_rates(body, surface, k, psi):
    """``p(psi)``, ``p'(psi)``, ``h'(psi)`` of the reduced flow ``d psi/ds = h/p`` in the
    energy plane ``(v, k omega) = r (cos psi, sin psi)``."""

    def ph(q):
        return jnp.stack(reduced_ph(body, surface, k, q))

    val, der = jax.jvp(ph, (psi,), (jnp.ones_like(psi),))
    return val[0], der[0], der[1]


def table_slide(table: AxisymmetricTable, twist):
    """``(displacement (3,), duration)`` of one slide by lookup in ``table``.

    Cubic Hermite interpolation in the node coordinate of the segment that holds
    ``psi = atan2(k |omega|, |v|)``; the grading is linear at the invariant directions
    (so ``Theta ~ C psi`` near pure translation keeps its relative accuracy) and
    quadratic towards the rims.  Plain ``jax.numpy``: ``jit``, ``vmap``, ``jacfwd`` and
    ``grad`` with respect to the twist and the table.  A concrete non-finite twist raises
    ``ValueError``; a traced one gives NaN values.
    """
    if not isinstance(table, AxisymmetricTable):
        raise TypeError(f"table must be a tapjax.AxisymmetricTable (tapjax.axisymmetric_table), got "
                        f"{type(table).__name__}")
    twist = check_twist(twist)
    valid = jnp.all(jnp.isfinite(twist))
    disp, duration = _table_lookup_one(table, jnp.where(valid, twist, 0.0))
    return jnp.where(valid, disp, jnp.nan), jnp.where(valid, duration, jnp.nan)


def _table_lookup_one(table, twist):
    n_seg, n = table.values.shape[:2]
    du = 1.0 / (n - 1)
    v = twist[:2]
    speed = safe_norm(v)
    spin = twist[2]
    kw = table.k * jnp.abs(spin)
    r = safe_norm(jnp.stack([speed, kw]))
    psi = jnp.arctan2(kw, speed)
    seg = jnp.clip(jnp.sum(psi >= table.breaks[1:-1]), 0, n_seg - 1)
    a, b = table.breaks[seg], table.breaks[seg + 1]
    width = b - a
    kind = jnp.asarray(_segment_kinds(n_seg))[seg]
    u = _ungrade(kind, jnp.clip((psi - a) / width, 0.0, 1.0))
    j = jnp.clip(jnp.floor(u / du).astype(jnp.int32), 0, n - 2)
    x = (u - j * du) / du
    h00, h10, h01, h11 = hermite_basis(x)
    d0 = width * _grade(kind, j * du)[1]
    d1 = width * _grade(kind, (j + 1) * du)[1]
    vals, slopes = table.values[seg], table.slopes[seg]
    val = h00 * vals[j] + h10 * du * d0 * slopes[j] + h01 * vals[j + 1] + h11 * du * d1 * slopes[j + 1]
    xy = r * r * val[0] * safe_unit(v)
    theta = jnp.sign(spin) * r * r * val[1]
    return jnp.concatenate([xy, theta[None]]), r * val[2]
