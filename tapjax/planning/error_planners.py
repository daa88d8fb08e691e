r"""The planners of thesis sections 7.2.2-7.2.3 with their error models, and an
uncertainty-aware planner built on the linearised tap (layer 4; used through
:func:`tapjax.make_planner` / ``tapjax.planner``).

Configuration space (section 7.1.3, re-derived)
-----------------------------------------------
The disk is always tapped along the line from its pose to the goal (towards or away
from it): the state is the distance ``D`` [m] to the goal along that line and the
rotation ``A`` [rad] still to make (``goal - pose``, wrapped).  A tap is a signed
translation ``s`` along the line (``s > 0`` towards the goal) and a rotation ``t``; in
the goal-centred coordinates ``(u, a) = (-D, -A)`` it moves the state to ``(u + s, a +
t)``.  One tap can make ``|t| <= c |s|`` (the reachable displacement cone, ``c`` from the
impact cone and the device's incidence limit, less a margin) with ``|s|`` between
``(v_min / s1(r))^2`` and ``(v_max / s1(r))^2``, ``s1(r)`` the striker speed of a 1 m tap
of ratio ``r = t / s`` (trajectory scaling, section 2.1.6).  ``s1``, the incidence and,
for ``"expected-distance"``, the tap Jacobians are tabulated once per planner on a grid
of ratios (a :class:`~tapjax.ReachableCone`, the same type the Ch. 4 tools use, its edge
moved in by ``cone_margin``); the strike of the chosen tap is then solved exactly
(:func:`tapjax.nominal_tap` of its ratio, scaled) and checked against the device.

Error models (section 7.1.2, Eqs. 7.1-7.3)
------------------------------------------
The thesis's error matrix maps a tap ``(x_f, theta_f)`` to the radii ``(r_x, r_theta)``
of an error ellipse.  Eq. 7.2 (conservative two-tap): ``r_x = 0``, ``r_theta = e_theta
|theta_f|`` (``rotation_error``, dimensionless).  Eq. 7.3 (multi-tap): ``r_x = 0``,
``r_theta = e_x |x_f|`` (``rotation_error`` in rad per metre of translation): the radius
is constant for a given translation whatever the rotation.  The ellipse is the segment
``theta_f +- r_theta`` at the planned ``x_f``.

``"conservative-two-tap"`` (7.2.2, Fig. 7.6)
    If the goal is one-tap reachable that tap is made.  Otherwise the subgoal ``(x1,
    theta1)`` on the line is chosen so that the whole error segment ``theta1 (1 +- e)``
    lies in the feasible subgoals -- the reachable cone from the start ``|theta| <= c
    |x1|`` and the goal's backprojection ``|A - theta| <= c |D - x1|``.  For ``A >= 0`` and
    ``0 <= theta1``: ``max(0, (A - c L2) / (1 - e)) <= theta1 <= min(c L1, A + c L2) / (1
    + e)`` with ``L1 = |x1|``, ``L2 = |D - x1|``; both taps must also lie in the device's
    speed range at every ratio of the segment.  Among the feasible candidates (a fixed
    grid of ``x1``) the least total translation ``L1 + L2`` wins (then the shortest first
    tap); ``theta1`` is the middle of its interval.

``"multi-tap"`` (7.2.3, Figs. 7.9-7.12)
    The cones are the level sets of a backprojection recursion on a grid of ``u`` (the
    ``r_theta`` dimension of Fig. 7.11 is eliminated in closed form).  Cone 0 is the
    goal's tolerance box ``|u| <= tol_x, |a| <= tol_theta``; the union of cones ``0..k``
    is ``|a| <= H_k(u)``.  A state reaches it in one tap ``(s, t)`` with its whole error
    segment inside when, for the landing ``u' = u + s``, ``|a + t| <= H_k(u') - e_x |s|``
    for some ``|t| <= c |s|``, i.e. ``|a| <= (c - e_x) |s| + H_k(u')`` with ``H_k(u') >= e_x
    |s|`` and ``|s|`` in the device's range; hence ``H_{k+1}(u) = max(H_k(u), max_{u'} [(c
    - e_x) |u' - u| + H_k(u')])``.  Cone 1 is the thesis's symmetric trapezoid ``|a| <=
    (c - e_x) |u| + tol_theta`` for ``|u| <= tol_theta / e_x``; Cone ``k`` is the part of
    ``H_k`` outside ``H_{k-1}``.  The next tap lands on a grid point ``u'`` with the
    rotation closest to the goal's (``a + t`` nearest 0) and whose segment lies in the
    lowest cone; ties (section 7.2.3's choices): entering the sequence from outside it,
    the landing closest to the start; moving from one cone to the next, the one closest
    to the middle of the cone.  States outside every cone (``levels`` cones are built) tap
    towards the largest cone (the landing deepest inside it; ``taps_left = -1``).

``"expected-distance"`` (beyond the thesis)
    The linearised error model.  Each candidate tap (a fixed set: signed translations
    ``s`` on a grid in the device's range times rotations across the cone, plus the
    direct tap to the goal) gets the linearised covariance of its landing pose, ``Sigma =
    J_s C_s J_s^T + J_p C_p J_p^T``: ``J_s`` the Jacobian of the tap with respect to the
    striker's ``(i, j, beta)`` (jacfwd through :func:`tapjax.offset_tap`,
    :func:`tapjax.tap_sensitivity`, tabulated per ratio), the speed column ``2 F
    sigma_v`` (the displacement ``F`` scales with the striker speed squared), ``J_p``
    with respect to ``(mu, torque_scale, e)``; ``C_s`` from the device's
    ``placement_sd``, ``angle_sd``, ``speed_sd`` and its ``resolution`` (a uniform
    rounding of step ``h`` has variance ``h^2 / 12``), ``C_p`` the ``parameter_sd`` given
    (e.g. from a fit).  By trajectory scaling the striker Jacobian of a tap of length
    ``L`` at a fixed ratio is affine in ``L`` (``L J_a(r) + J_b(r)``: the geometric part
    scales with the speed squared, the deceleration part ``-2 k Psi d travel`` does not)
    and the parameter Jacobian linear in ``L``.

    ``lookahead="value"`` (the default): each tap minimises the *expected number of
    taps to go* under that model.  The state after a tap, re-expressed along the new
    line to the goal, is again a distance and a rotation (``D' = |(u' + e_x, e_y)|``,
    ``A'``: a lateral error only turns the line), so the expected taps to go are a
    function ``V(D, |A|)`` (mirror symmetry in ``A``), tabulated once per planner on a
    grid of ``value_points = (49, 61)`` nodes over ``value_extent`` (default twice the
    longest tap and four times the largest rotation of one tap, at most pi; the nodes
    three times denser at 0 than at the far end, :func:`value_grid`) by value iteration
    (:func:`value_table`, Jacobi sweeps from ``V = horizon`` until no node changes by
    more than 1e-7, at most 100 sweeps; 9 to 10 for the thesis set-up):

    ``V = 0`` inside the tolerance; elsewhere ``V = min(horizon, min_taps Q)``, ``Q = 1 +
    (1 - P_in) E[max(V(D', A'), 1) | miss]``,

    ``P_in`` the Gaussian probability of landing inside the tolerance
    (:func:`box_probability`: the disk's chord averaged over the lateral error, position
    and rotation taken as independent) and the expectation over the Gaussian landing by the
    27-node Gauss-Hermite rule (3 per dimension, nodes ``mean + chol(Sigma) z``) of the
    bilinearly interpolated table with its nodes inside the tolerance *filled* by the
    values just outside it (the mean of the first nodes beyond the tolerance in distance
    and in rotation: what a landing that misses near there needs), so that the miss's
    expected value is the plain expectation of a table continuous across the tolerance's
    edge (``max(V, 1)``: a landing outside the tolerance needs at least one more tap).
    The hit is counted once, by ``P_in``; 27 nodes could not resolve the jump of ``V`` at
    the edge, so neither an expectation over all nodes with the hits at 1 (which counts
    the hit twice) nor one over the nodes that miss (which jumps as nodes cross the edge)
    is used -- checked against sampled landings in the tests.  Beyond the grid the value is
    that at its edge plus the taps the excess needs at least (excess distance over the
    longest tap, excess rotation over the largest rotation of one tap): far states still
    approach.  The candidate taps: ``candidates`` lengths (geometric, from the shortest
    tap every ratio allows to the longest at any ratio) each way, 9 rotations across the
    largest that the cone and the speed range allow at that length, the rotation that
    leaves the least to turn, and the direct tap.  ``plan(pose, goal)`` evaluates ``Q``
    of the same candidates from the pose's ``(D, A)`` with the table and makes the tap
    of least ``Q`` (ties: the landing nearest the goal, 1e-7 of its normalised squared
    distance); ``taps_left`` is ``Q`` rounded (at least 1; ``-1`` where ``Q`` reaches
    ``horizon``, default 12: not expected within it).  The table depends on the
    tolerance: it is built for the planner's (``value_tolerance``); a call with another
    tolerance (traced: ``plan(pose, goal, tolerance)``, or the field replaced) falls back
    to the two-tap rule below for that call (same compiled program), and
    :meth:`ErrorPlanner.with_tolerance` rebuilds the table for a new tolerance.  Cost:
    the table is 20-30 s of value iteration (compilation included) on one core of a
    small shared machine, once per planner; a plan evaluates 481 candidates at 27 nodes
    each.

    *Finishing within k taps.*  :func:`within_table` solves, on the same grid, candidates
    and model, the budget-``k`` programme ``W_k = max_taps P_in + (1 - P_in) E[W_{k-1} |
    miss]`` (``W_0 = 0`` outside the tolerance, 1 inside; the miss's expectation as for
    ``Q``, the table clamped at its edge): ``W_k(D, A)`` the largest probability that any
    choice of the planner's candidate taps, knowing how many taps are left, finishes within
    ``k`` taps (:meth:`ErrorPlanner.finish_within` evaluates the first tap at the state
    itself; sampled runs of the policy it describes agree within 0.03 in the tests, on
    uncorrelated landings).  It is the best over *these candidates*, not over every
    possible tap: a finer candidate set can do better (``finish_within(...,
    candidates=n)`` recomputes it for another set, to check how far it has converged).

    ``lookahead="two-tap"`` (the first version): the score of a candidate is the
    probability of missing the tolerance after it (the direct tap) or after it and the
    direct tap from its landing (a two-tap plan): ``1 - P_reach P_hit`` with ``P_hit``
    the Gaussian probability of the tolerance box (:func:`hit_probability`: position
    ``1 - exp(-tol_x^2 / (S_xx + S_yy))``, exact for an isotropic spread; rotation
    ``erf(tol_theta / sqrt(2 S_tt))``) of the last tap's covariance and ``P_reach`` that
    of the landing lying inside the reachable cone and the speed range (the linearised
    margins under the first tap's covariance); plus ``tap_cost`` per tap (default 0.01)
    and a small pull towards the goal (expected squared normalised distance, 1e-4), so
    that far states still approach.  ``taps_left`` is 1 or 2.  Its lookahead of two taps
    replans every tap where the goal needs more (the harder task of the Monte Carlo).

Frames and units: poses world ``(x, y, theta)`` [m, m, rad]; the returned :class:`Tap`
as in :mod:`tapjax.planning.planners`.  Failure: no feasible candidate or a strike the
device cannot make gives ``status = unreachable`` with NaN fields; nothing raises on
traced input.  The tolerance is an argument of the compiled program: ``plan(pose, goal,
tolerance)`` with a new tolerance does not recompile, nor does a planner made for other
physical values of the same shapes.
"""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
from jax.scipy.special import erf

from .._core.pytree import pytree_dataclass
from .._core.status import RESULTS
from .._core.validation import concrete
from ._tap_plan import THESIS_PARAMETER_SD, goal_offset, masked_tap, plan_arguments, resolve_table
from .backprojection import ReachableCone, reachable_cone
from .reachability import scale_unit_tap, wrap_angle
from .sensitivity import nominal_tap

__all__ = ["ErrorPlanner", "FinishWithin", "within_table", "tap_covariance", "hit_probability", "multi_tap_cones",
           "conservative_interval", "value_table", "value_grid", "value_at", "box_probability"]

_SLACK = 1e-9
_NEG = -1.0e3  # "no cone here" (a finite stand-in for -inf that interpolates safely) [rad]
_MIRROR_OUT = jnp.array([1.0, -1.0, -1.0])  # (x, y, theta) of a mirrored tap (y -> -y, r -> -r)
_MIRROR_IN = jnp.array([1.0, -1.0, -1.0])   # (i, j, beta) of a mirrored striker


def _in_range(cone, L, r):
    """The tap length ``L`` [m] at the ratio ``r`` is in the cone and the device's speed range."""
    lo, hi = cone.translation_range(r)
    return (L >= lo * (1.0 - 1e-9)) & (L <= hi * (1.0 + 1e-9)) & (L > 0)


def striker_variances(device):
    """Variances of the striker's ``(i, j, beta)`` [m^2, m^2, rad^2] and relative speed:
    the device's standard deviations plus uniform rounding to its ``resolution``."""
    hp, ha = device.resolution[0], device.resolution[1]
    return (jnp.stack([device.placement_sd**2 + hp**2 / 12.0, device.placement_sd**2 + hp**2 / 12.0,
                       device.angle_sd**2 + ha**2 / 12.0]), device.speed_sd**2)


def tap_covariance(cone, device, parameter_sd, L, r):
    """Linearised covariance (3, 3) of the rest pose of a tap of length ``L`` [m] and ratio
    ``r`` [rad/m], tap frame (``x`` along the tap) [m^2, m^2 rad, rad^2] (module
    docstring; ``cone`` a :class:`ReachableCone` made with ``jacobians=True``;
    ``device`` gives the striker's spreads; ``parameter_sd`` the standard
    deviations of ``(mu, torque_scale, e)``)."""
    sign = jnp.where(r < 0, -1.0, 1.0)
    mo = jnp.where(sign < 0, _MIRROR_OUT, 1.0)
    mi = jnp.where(sign < 0, _MIRROR_IN, 1.0)
    if cone.jac_a is None:
        raise ValueError("tap_covariance needs a cone made with reachable_cone(..., jacobians=True)")
    Js = (L * cone.interpolate(cone.jac_a, r) + cone.interpolate(cone.jac_b, r)) * mo[:, None] * mi[None, :]
    Jp = L * cone.interpolate(cone.jac_p, r) * mo[:, None]
    var_s, var_v = striker_variances(device)
    F = jnp.stack([L, jnp.zeros_like(L), r * L])
    psd = jnp.asarray(parameter_sd)
    S = (Js * var_s[None, :]) @ Js.T + 4.0 * var_v * jnp.outer(F, F) + (Jp * psd[None, :] ** 2) @ Jp.T
    return 0.5 * (S + S.T)


def hit_probability(S, tolerance):
    """Gaussian probability (zero mean, covariance ``S`` of ``(x, y, theta)``) of the box
    ``|(x, y)| <= tol_x``, ``|theta| <= tol_theta``: ``(1 - exp(-tol_x^2 / (S_xx + S_yy)))
    erf(tol_theta / sqrt(2 S_tt))`` (the position factor exact for an isotropic spread)."""
    tiny = 1e-30
    p_pos = 1.0 - jnp.exp(-tolerance[0] ** 2 / jnp.maximum(S[0, 0] + S[1, 1], tiny))
    p_ang = erf(tolerance[1] / jnp.sqrt(2.0 * jnp.maximum(S[2, 2], tiny)))
    return p_pos * p_ang


def conservative_interval(c, e, D, A, x1):
    """The first-tap rotations ``theta1`` whose error segment ``theta1 (1 +- e)`` (Eq. 7.2)
    lies in the feasible subgoals of the goal ``(D, A)`` (module docstring): ``(lo, hi)``
    [rad] for ``|A|``, the sign of ``A`` to be applied by the caller (empty: ``lo > hi``)."""
    L1, L2 = jnp.abs(x1), jnp.abs(D - x1)
    a = jnp.abs(A)
    lo = jnp.maximum(0.0, (a - c * L2) / (1.0 - e))
    hi = jnp.minimum(c * L1, a + c * L2) / (1.0 + e)
    return lo, hi


def u_grid(points: int, extent):
    """The ``u`` grid of the cones: ``points`` (odd) nodes on ``[-extent, extent]`` [m],
    dense near the goal (``u = extent sign(w) w^2``)."""
    w = jnp.linspace(-1.0, 1.0, points)
    return extent * jnp.sign(w) * w * w


def multi_tap_cones(cone, u, e_x, tolerance, levels: int):
    """``H`` (levels + 1, len(u)) [rad]: the union of cones ``0..k`` is ``|a| <= H[k](u)``
    (module docstring; ``_NEG`` where there is none)."""
    lo, hi = cone.length_bounds()
    c = cone.c
    s = jnp.abs(u[None, :] - u[:, None])  # [i, j]: from u_i to u_j
    reach = (s >= lo) & (s <= hi)
    H = jnp.where(jnp.abs(u) <= tolerance[0], tolerance[1], _NEG)
    out = [H]
    for _ in range(levels):
        ok = reach & (H[None, :] - e_x * s >= 0.0)
        back = jnp.max(jnp.where(ok, (c - e_x) * s + H[None, :], _NEG), axis=1)
        H = jnp.maximum(H, back)
        out.append(H)
    return jnp.stack(out)


def _level(H, u_grid_, u, a_abs):
    """Lowest k with ``a_abs <= H[k](u)`` (``H.shape[0]``: none)."""
    h = jax.vmap(lambda row: jnp.interp(u, u_grid_, row))(H)
    inside = a_abs <= h * (1.0 + 1e-12) + 1e-15
    return jnp.where(jnp.any(inside), jnp.argmax(inside), H.shape[0])


@pytree_dataclass(static=("kind", "levels", "points", "candidates", "away", "lookahead"))
class ErrorPlanner:
    """A planner of :mod:`tapjax.planning.error_planners` (``plan(pose, goal, tolerance=None)
    -> Tap``; made by :func:`tapjax.make_planner`).  A pytree: its numbers are leaves of
    one compiled program per kind and shape."""

    kind: str
    body: object
    surface: object
    device: object
    contact_model: object
    table: object
    cone: ReachableCone
    tolerance: jax.Array
    rotation_error: jax.Array
    parameter_sd: jax.Array
    tap_cost: jax.Array
    extent: jax.Array
    value: jax.Array = None
    value_extent: jax.Array = None
    value_tolerance: jax.Array = None
    horizon: jax.Array = None
    levels: int = 12
    points: int = 161
    candidates: int = 24
    away: bool = True
    lookahead: str = "value"

    def __call__(self, pose, goal, tolerance=None):
        return _plan(self, *plan_arguments(self, pose, goal, tolerance))

    def cones(self, tolerance=None):
        """``(u, H)``: the multi-tap cone sequence (:func:`multi_tap_cones`) for plotting."""
        tol = self.tolerance if tolerance is None else jnp.asarray(tolerance)
        u = u_grid(self.points, self.extent)
        return u, multi_tap_cones(self.cone, u, self.rotation_error, tol, self.levels)

    def with_tolerance(self, tolerance):
        """The same planner for another ``tolerance`` (position [m], angle [rad]): the
        expected-distance planner's value table rebuilt for it (value iteration only; the
        cone and its Jacobians are kept; the closed loop compiled for this planner runs it
        without recompiling).  Other kinds: only the tolerance replaced."""
        tol = jnp.asarray(tolerance, self.tolerance.dtype)
        c = concrete(tol)
        if tol.shape != (2,) or (c is not None and not (np.all(np.isfinite(c)) and np.all(c > 0))):
            raise ValueError(f"tolerance must be (position [m], angle [rad]), both finite and > 0, got {tolerance!r}")
        if self.value is None:
            return self.replace(tolerance=tol)
        V = _converged_value_table(self.cone, self.device, self.parameter_sd, tol, self.value_extent, self.horizon,
                                   shape=self.value.shape, candidates=self.candidates, away=self.away)
        return self.replace(tolerance=tol, value_tolerance=tol, value=V)

    def finish_within(self, pose, goal, taps=6, candidates=None):
        """:class:`FinishWithin` at ``goal - pose`` (world poses, any batch shape ``(..., 3)``):
        under the planner's linearised model, the largest probability that any choice of its
        candidate taps finishes within ``k = 1..taps`` taps (``taps`` static) -- the first
        tap evaluated at the state itself, the later ones on :func:`within_table`.
        ``candidates`` (default the planner's): tap lengths per direction of the candidate
        set, to see how the best changes with a finer set (it can only be a lower estimate
        of what any tap could do).  Expected-distance with ``lookahead="value"`` only.
        Building the table is one value-table sweep per ``k`` up to ``taps - 1`` (about 3 s
        each at the default grid and candidates on this project's 2-core machine)."""
        if self.value is None:
            raise ValueError("finish_within needs the expected-distance planner with lookahead='value'")
        if isinstance(taps, bool) or int(taps) != taps or int(taps) < 1:
            raise ValueError(f"taps must be an integer >= 1, got {taps!r}")
        n = self.candidates if candidates is None else candidates
        if isinstance(n, bool) or int(n) != n or int(n) < 2:
            raise ValueError(f"candidates must be an integer >= 2, got {candidates!r}")
        K, n = int(taps), int(n)
        # W_1..W_{K-1} on the grid, and a last row that _within_values does not read
        last = jnp.zeros((1,) + self.value.shape, self.value.dtype)
        W = last if K == 1 else jnp.concatenate([within_table(
            self.cone, self.device, self.parameter_sd, self.value_tolerance, self.value_extent, shape=self.value.shape,
            candidates=n, away=self.away, taps=K - 1), last])
        d = jnp.asarray(goal) - jnp.asarray(pose)
        D, A = jnp.hypot(d[..., 0], d[..., 1]), wrap_angle(d[..., 2])
        tol = self.value_tolerance

        def at(Di, Ai):
            G = _within_values(self.cone, self.device, self.parameter_sd, n, self.away, W, self.value_extent, Di,
                               Ai, tol)[0]
            done = (Di <= tol[0]) & (jnp.abs(Ai) <= tol[1])
            return jnp.where(done, 1.0, jnp.maximum(jnp.max(G, axis=1), 0.0))

        flat = jax.vmap(at)(D.reshape(-1), A.reshape(-1))
        return FinishWithin(jnp.arange(1, K + 1), flat.reshape(D.shape + (K,)))

    def value_of(self, pose, goal):
        """The value table at ``goal - pose`` (world poses): the expected taps to go of the
        value rule (0 inside the tolerance it was built for; expected-distance with
        ``lookahead="value"`` only)."""
        if self.value is None:
            raise ValueError("value_of needs the expected-distance planner with lookahead='value'")
        d = jnp.asarray(goal) - jnp.asarray(pose)
        return value_at(self.value, self.value_extent, self.cone, jnp.hypot(d[0], d[1]), wrap_angle(d[2]))

    @property
    def grid(self):
        """The planner's :class:`ReachableCone` (its edge narrowed by ``cone_margin``; the
        name the first planners used)."""
        return self.cone


@pytree_dataclass
class FinishWithin:
    """The probability of finishing within ``taps`` (K,) ``= 1..K`` taps under an
    expected-distance planner's linearised model (:meth:`ErrorPlanner.finish_within`):
    ``best`` (..., K) the largest that any choice of its candidate taps reaches, tap by
    tap knowing the taps left (the budget-``k`` programme of :func:`within_table`): within
    the model, no planner choosing among the same candidates does better (up to the
    table's quadrature and interpolation, checked against sampled runs in the tests); a
    finer candidate set can (``finish_within(..., candidates=n)``)."""

    taps: jax.Array
    best: jax.Array


def _command(P, pose, phi, s, t):
    """The striker command of the tap ``s`` [m] along the world angle ``phi`` (negative:
    away) with rotation ``t`` [rad], from ``pose``: exact unit solve and scaling."""
    L = jnp.abs(s)
    ok_in = L > 0
    Ls = jnp.where(ok_in, L, 1.0)
    direction = phi + jnp.where(s < 0, jnp.pi, 0.0)
    ratio = jnp.clip(t / Ls, -P.cone.c, P.cone.c)
    unit = nominal_tap(P.body, P.surface, P.device.striker, P.contact_model, distance=jnp.ones_like(ratio),
                       rotation=ratio, deceleration=P.device.deceleration, table=P.table, forward=False)
    twist0, contact, normal, incidence, speed = scale_unit_tap(unit, Ls, direction, pose[2])
    dev = P.device
    slack = _SLACK * dev.speed_max
    ok = (ok_in & (unit.status == RESULTS.converged) & (jnp.abs(incidence) <= dev.max_incidence * (1.0 + 1e-12))
          & (speed >= dev.speed_min - slack) & (speed <= dev.speed_max + slack))
    failed = jnp.where((unit.status != RESULTS.converged) & (unit.status != RESULTS.unreachable),
                       RESULTS.not_converged, RESULTS.unreachable)
    return twist0, contact, normal, incidence, speed, ok, failed


def _direct(P, D, A):
    """The goal ``(D, A)`` is one tap away (cone and speed range)."""
    r = A / jnp.where(D > 0, D, 1.0)
    return (D > 0) & (jnp.abs(r) <= P.cone.c * (1.0 + 1e-12)) & _in_range(P.cone, D, r)


def _conservative(P, D, A, tol):
    """``(s, t, taps_left, found)`` of the conservative two-tap planner."""
    e = P.rotation_error
    c = P.cone.c
    lo_all, hi_all = P.cone.length_bounds()
    n = 8 * P.candidates
    w = (jnp.arange(n) + 1.0) / n
    x_fwd = (D + hi_all) * w
    x1 = jnp.concatenate([x_fwd, -hi_all * w]) if P.away else x_fwd
    lo, hi = conservative_interval(c, e, D, A, x1)
    theta1 = 0.5 * (lo + hi)
    L1, L2 = jnp.abs(x1), jnp.abs(D - x1)
    a = jnp.abs(A)
    safe = lambda L: jnp.where(L > 0, L, 1.0)  # noqa: E731
    r1 = theta1 / safe(L1)
    r2a = (a - theta1 * (1.0 - e)) / safe(L2)
    r2b = (a - theta1 * (1.0 + e)) / safe(L2)
    feasible = ((lo <= hi) & _in_range(P.cone, L1, r1) & _in_range(P.cone, L2, r2a)
                & _in_range(P.cone, L2, r2b) & (L2 > 0))
    total = jnp.where(feasible, L1 + L2, jnp.inf)
    best = jnp.min(total)
    pick = jnp.argmin(jnp.where(feasible & (total <= best * (1.0 + 1e-9)), L1, jnp.inf))
    direct = _direct(P, D, A)
    sgn = jnp.where(A < 0, -1.0, 1.0)
    s = jnp.where(direct, D, x1[pick])
    t = jnp.where(direct, A, sgn * theta1[pick])
    found = direct | jnp.any(feasible)
    return s, t, jnp.where(direct, 1, 2), found


def _multi(P, D, A, tol):
    """``(s, t, taps_left, found)`` of the multi-tap planner (cones, entry choices)."""
    e = P.rotation_error
    c = P.cone.c
    u = u_grid(P.points, P.extent)
    H = multi_tap_cones(P.cone, u, e, tol, P.levels)
    K = H.shape[0]
    lo_all, hi_all = P.cone.length_bounds()
    a0 = -A  # the body's rotation relative to the goal
    s = u + D  # landing on u_j from u = -D
    L = jnp.abs(s)
    t = jnp.clip(-a0, -c * L, c * L)
    a1 = a0 + t
    reach = (L >= lo_all) & (L <= hi_all)
    if not P.away:
        reach = reach & (s > 0)
    need = jnp.abs(a1) + e * L
    inside = need[None, :] <= H * (1.0 + 1e-12) + 1e-15
    level = jnp.where(jnp.any(inside, 0), jnp.argmax(inside, 0), K)
    level = jnp.where(reach, level, K + 1)
    best = jnp.min(level)
    here = _level(H, u, -D, jnp.abs(a0))
    # ties: closest to the goal orientation, then (entering) closest to the start or
    # (from cone to cone) closest to the middle of the cone on the landing's side
    cand = level == best
    amin = jnp.min(jnp.where(cand, jnp.abs(a1), jnp.inf))
    cand = cand & (jnp.abs(a1) <= amin + 1e-9)
    prev = jnp.where(best > 0, H[jnp.maximum(best - 1, 0)], _NEG)
    in_cone = (H[jnp.minimum(best, K - 1)] > prev + 1e-12) & (H[jnp.minimum(best, K - 1)] > _NEG / 2)

    def middle(side):
        m = in_cone & (jnp.sign(u) == side)
        return 0.5 * (jnp.min(jnp.where(m, u, jnp.inf)) + jnp.max(jnp.where(m, u, -jnp.inf)))

    mid = jnp.where(u >= 0, middle(1.0), middle(-1.0))
    tie = jnp.where(here >= K, L, jnp.abs(u - mid))
    tie = jnp.where(jnp.isfinite(tie), tie, L)
    pick_cone = jnp.argmin(jnp.where(cand, tie, jnp.inf))
    # outside every cone: the landing deepest inside the largest one
    slack = jnp.interp(u, u, H[-1]) - need
    pick_out = jnp.argmax(jnp.where(reach, slack, -jnp.inf))
    in_seq = best < K
    pick = jnp.where(in_seq, pick_cone, pick_out)
    taps_left = jnp.where(in_seq, jnp.where(here < K, here, best + 1), -1)
    direct_now = _direct(P, D, A) & (here <= 1)
    s_pick = jnp.where(direct_now, D, s[pick])
    t_pick = jnp.where(direct_now, A, t[pick])
    return s_pick, t_pick, jnp.where(direct_now, 1, taps_left), jnp.any(reach)


def _expected_two_tap(P, D, A, tol):
    """``(s, t, taps_left, found)`` of the expected-distance planner's two-tap lookahead
    (``lookahead="two-tap"``, and the fallback for a tolerance the value table was not built
    for)."""
    cone, dev = P.cone, P.device
    c = cone.c
    lo_all, hi_all = cone.length_bounds()
    n = P.candidates
    w = jnp.linspace(0.0, 1.0, n)
    lengths = lo_all * (hi_all / lo_all) ** w  # geometric: dense at the short taps
    s_all = jnp.concatenate([lengths, -lengths]) if P.away else lengths
    m = 9
    f = jnp.linspace(-1.0, 1.0, m)
    S_, F_ = jnp.meshgrid(s_all, f, indexing="ij")
    L = jnp.abs(S_)
    T = F_ * c * L
    # plus, per length, the rotation that leaves the least to turn
    t_best = jnp.clip(A, -c * jnp.abs(s_all), c * jnp.abs(s_all))
    s_c = jnp.concatenate([S_.ravel(), s_all, D[None]])
    t_c = jnp.concatenate([T.ravel(), t_best, A[None]])
    is_direct = jnp.arange(s_c.shape[0]) == s_c.shape[0] - 1
    L = jnp.abs(s_c)
    r = t_c / jnp.where(L > 0, L, 1.0)
    ok = _in_range(cone, L, r) & (jnp.abs(r) <= c * (1.0 + 1e-12))
    psd = P.parameter_sd
    S1 = jax.vmap(lambda Li, ri: tap_covariance(cone, dev, psd, Li, ri))(L, r)
    # to the line frame (x towards the goal): a tap away is the tap frame turned by pi
    flip = jnp.where(s_c < 0, -1.0, 1.0)
    R = jax.vmap(lambda fl: jnp.diag(jnp.stack([fl, fl, 1.0])))(flip)
    S1 = R @ S1 @ R
    # landing (goal-centred): along u, rotation left
    u1 = -D + s_c
    A1 = A - t_c
    L2 = jnp.abs(u1)
    r2 = A1 / jnp.where(L2 > 0, L2, 1.0)
    S2 = jax.vmap(lambda Li, ri: tap_covariance(cone, dev, psd, Li, ri))(L2, r2)
    p_last = jax.vmap(hit_probability, (0, None))(S2, tol)
    lo2, hi2 = cone.translation_range(r2)
    sg_u = jnp.where(u1 >= 0, 1.0, -1.0)
    sg_a = jnp.where(A1 >= 0, 1.0, -1.0)
    # cone margin c L2 - |A1| and its standard deviation under the first tap's errors
    g = jnp.stack([c * sg_u, jnp.zeros_like(sg_u), sg_a], -1)  # d(margin)/d(u, y, a_body) (a_body = -A1)
    var_cone = jnp.einsum("ki,kij,kj->k", g, S1, g)
    su = jnp.sqrt(jnp.maximum(S1[:, 0, 0], 1e-30))
    Phi = lambda z: 0.5 * (1.0 + erf(z / math.sqrt(2.0)))  # noqa: E731
    p_reach = (Phi((c * L2 - jnp.abs(A1)) / jnp.sqrt(jnp.maximum(var_cone, 1e-30))) * Phi((L2 - lo2) / su)
               * Phi((hi2 - L2) / su))
    p_reach = jnp.where(jnp.isfinite(p_reach), p_reach, 0.0)
    p_direct = jax.vmap(hit_probability, (0, None))(S1, tol)
    p_hit = jnp.where(is_direct, p_direct, p_reach * p_last)
    pull = ((u1**2 + S1[:, 0, 0] + S1[:, 1, 1]) / tol[0] ** 2 + (A1**2 + S1[:, 2, 2]) / tol[1] ** 2)
    score = (1.0 - p_hit) + P.tap_cost * jnp.where(is_direct, 0.0, 1.0) + 1e-4 * jnp.where(is_direct, 0.0, pull)
    score = jnp.where(ok, score, jnp.inf)
    pick = jnp.argmin(score)
    return s_c[pick], t_c[pick], jnp.where(is_direct[pick], 1, 2), jnp.any(ok)


# ----------------------------------------------------------------------------- value

# Gauss-Hermite (probabilists') rule of 3 points per dimension, tensor product in 3-D:
# 27 nodes and weights of the standard normal (exact for polynomials of degree <= 5).
_GH_X, _GH_W = np.polynomial.hermite_e.hermegauss(3)
_GH_W = _GH_W / _GH_W.sum()
_GH_NODES = np.stack(np.meshgrid(_GH_X, _GH_X, _GH_X, indexing="ij"), -1).reshape(-1, 3)
_GH_WEIGHTS = np.prod(np.stack(np.meshgrid(_GH_W, _GH_W, _GH_W, indexing="ij"), -1).reshape(-1, 3), -1)
_ROTATIONS = 9  # rotation candidates per tap length (fractions -1..1 of the largest)
_TIE = 1e-7  # weight of the tie-break (normalised squared distance of the landing) [taps]


def value_grid(points: int, extent):
    """The nodes of one axis of the value table: ``points`` nodes on ``[0, extent]``,
    ``x = extent (w + w^2) / 2`` for ``w`` uniform on ``[0, 1]`` (three times denser at 0
    than at ``extent``)."""
    w = jnp.linspace(0.0, 1.0, points)
    return extent * 0.5 * (w + w * w)


def _grid_position(x, extent, points):
    """``(i, f)``: the cell ``[i, i + 1]`` of :func:`value_grid` holding ``x`` (clamped to
    the grid) and the fraction ``f`` of the way across it (the inverse map is exact)."""
    q = jnp.clip(x / extent, 0.0, 1.0)
    w = 0.5 * (jnp.sqrt(1.0 + 8.0 * q) - 1.0)
    g = w * (points - 1)
    i = jnp.clip(jnp.floor(g), 0, points - 2).astype(jnp.int32)
    x0 = value_grid(points, extent)  # small: the cell's ends exactly as the nodes
    lo, hi = x0[i], x0[i + 1]
    f = jnp.clip((jnp.minimum(x, extent) - lo) / (hi - lo), 0.0, 1.0)
    return i, f


def _per_tap(cone):
    """``(longest, rotation)``: the longest tap [m] and the largest rotation of one tap
    [rad] of the cone and the device's speed range."""
    r = jnp.minimum(cone.ratios, cone.c)
    _, hi = cone.translation_range(r)
    ok = cone.usable & jnp.isfinite(hi)
    return jnp.max(jnp.where(ok, hi, 0.0)), jnp.max(jnp.where(ok, r * hi, 0.0))


def _bilinear(T, extent, D, A):
    """The table ``T`` ((nD, nA) over :func:`value_grid` nodes of ``extent``) at ``(|D|,
    |A|)`` (any shape), bilinear; clamped to the grid (beyond it: the edge's value)."""
    nD, nA = T.shape
    i, fi = _grid_position(jnp.abs(D), extent[0], nD)
    j, fj = _grid_position(jnp.abs(A), extent[1], nA)
    return (T[i, j] * (1 - fi) * (1 - fj) + T[i + 1, j] * fi * (1 - fj) + T[i, j + 1] * (1 - fi) * fj
            + T[i + 1, j + 1] * fi * fj)


def value_at(V, extent, cone, D, A):
    """The value table ``V`` ((nD, nA) over :func:`value_grid` nodes of ``extent = (D_max
    [m], A_max [rad])``) at the states ``(D, |A|)`` (any shape), bilinear; beyond the grid
    the value at its edge plus the taps the excess needs at least (the excess distance
    over the longest tap, the excess rotation over the largest rotation of one tap)."""
    D = jnp.abs(D)
    A = jnp.abs(A)
    longest, rot = _per_tap(cone)
    return (_bilinear(V, extent, D, A) + jnp.maximum(D - extent[0], 0.0) / longest
            + jnp.maximum(A - extent[1], 0.0) / rot)


def _chol3(S):
    """Lower Cholesky factor of symmetric positive semidefinite (..., 3, 3) (zero pivots
    give zero columns: no NaN for a singular or zero covariance)."""
    def safe_div(a, b):
        return jnp.where(b > 0, a / jnp.where(b > 0, b, 1.0), 0.0)
    l00 = jnp.sqrt(jnp.maximum(S[..., 0, 0], 0.0))
    l10 = safe_div(S[..., 1, 0], l00)
    l20 = safe_div(S[..., 2, 0], l00)
    l11 = jnp.sqrt(jnp.maximum(S[..., 1, 1] - l10**2, 0.0))
    l21 = safe_div(S[..., 2, 1] - l20 * l10, l11)
    l22 = jnp.sqrt(jnp.maximum(S[..., 2, 2] - l20**2 - l21**2, 0.0))
    z = jnp.zeros_like(l00)
    return jnp.stack([jnp.stack([l00, z, z], -1), jnp.stack([l10, l11, z], -1), jnp.stack([l20, l21, l22], -1)], -2)


_GH5_X, _GH5_W = np.polynomial.hermite_e.hermegauss(5)
_GH5_W = _GH5_W / _GH5_W.sum()


def box_probability(u, a, S, tolerance):
    """Gaussian probability that a landing of mean ``(u, 0, a)`` (line frame: ``u`` [m]
    along the line from the goal, ``a`` [rad] the rotation from the goal's) and covariance
    ``S`` (..., 3, 3) lies in the tolerance ``|(x, y)| <= tol_x``, ``|theta| <= tol_theta``:
    the disk's chord ``|x| <= sqrt(tol_x^2 - y^2)`` averaged over the lateral error ``y``
    by the 5-node Gauss-Hermite rule, the position and rotation errors taken as independent
    (their correlation dropped).  Exact for a lateral spread much smaller than the
    tolerance, the usual case (the thesis set-up's lateral errors are about 0.1 mm per
    10 mm of tap); for an isotropic position spread ``s`` it is off where the chord's
    kink meets the nodes (against sampling: 0.890 for 0.864 at ``s = 0.5 tol_x``, 0.405
    for 0.500 at ``0.85 tol_x``, 0.317 for 0.292 at ``1.2 tol_x``)."""
    Phi = lambda z: 0.5 * (1.0 + erf(z / math.sqrt(2.0)))  # noqa: E731
    u = jnp.asarray(u)
    sx = jnp.sqrt(jnp.maximum(S[..., 0, 0], 1e-30))
    sy = jnp.sqrt(jnp.maximum(S[..., 1, 1], 0.0))
    st = jnp.sqrt(jnp.maximum(S[..., 2, 2], 1e-30))
    y = sy[..., None] * jnp.asarray(_GH5_X, sx.dtype)
    half = jnp.sqrt(jnp.maximum(tolerance[0] ** 2 - y**2, 0.0))
    uu, ss = u[..., None], sx[..., None]
    chord = jnp.where(half > 0, Phi((half - uu) / ss) - Phi((-half - uu) / ss), 0.0)
    px = chord @ jnp.asarray(_GH5_W, sx.dtype)
    pt = Phi((tolerance[1] - a) / st) - Phi((-tolerance[1] - a) / st)
    return jnp.clip(px * pt, 0.0, 1.0)


def _value_candidates(cone, n: int, away: bool, D, A):
    """``(s, t)`` (C,): the candidate taps of the value rule from the state ``(D, A)``:
    ``n`` lengths (geometric, the shortest tap of every ratio to the longest of any) each
    way, ``_ROTATIONS`` rotations across what the cone and the speed range allow at that
    length, the rotation leaving the least to turn, and the direct tap ``(D, A)``."""
    lo_all, _ = cone.length_bounds()
    longest, _ = _per_tap(cone)
    w = jnp.linspace(0.0, 1.0, n)
    lengths = lo_all * (longest / lo_all) ** w
    # the largest ratio whose speed range reaches the length: s1(r) <= v_max / sqrt(L)
    us = jnp.where(cone.usable, cone.unit_speed, jnp.inf)
    us = jax.lax.cummax(jnp.where(jnp.isfinite(us), us, 1e30)) + 1e-12 * jnp.arange(us.shape[0])
    r_lim = jnp.minimum(jnp.interp(cone.speed_max / jnp.sqrt(lengths), us, cone.ratios), cone.c)
    s_all = jnp.concatenate([lengths, -lengths]) if away else lengths
    r_all = jnp.concatenate([r_lim, r_lim]) if away else r_lim
    f = jnp.linspace(-1.0, 1.0, _ROTATIONS)
    T = f[None, :] * (r_all * jnp.abs(s_all))[:, None]
    S_ = jnp.broadcast_to(s_all[:, None], T.shape)
    t_best = jnp.clip(A, -r_all * jnp.abs(s_all), r_all * jnp.abs(s_all))
    return jnp.concatenate([S_.ravel(), s_all, D[None]]), jnp.concatenate([T.ravel(), t_best, A[None]])


def _line_covariances(cone, device, parameter_sd, s, t):
    """``(ok, S)``: the taps ``(s, t)`` lie in the cone and the speed range; the linearised
    covariance of each landing, line frame (``x`` towards the goal)."""
    L = jnp.abs(s)
    r = t / jnp.where(L > 0, L, 1.0)
    ok = _in_range(cone, L, r) & (jnp.abs(r) <= cone.c * (1.0 + 1e-12))
    S = jax.vmap(lambda Li, ri: tap_covariance(cone, device, parameter_sd, Li, ri))(L, r)
    flip = jnp.where(s < 0, -1.0, 1.0)  # a tap away: its frame turned by pi
    R = jax.vmap(lambda fl: jnp.diag(jnp.stack([fl, fl, jnp.ones_like(fl)])))(flip)
    return ok, R @ S @ R


def _filled(V, extent, tol):
    """The value table with its nodes inside the tolerance replaced by the mean of the
    values at the first nodes beyond it in distance and in rotation (same row / column):
    the table a miss near the tolerance sees, continuous across its edge."""
    nD, nA = V.shape
    Dg, Ag, inside = _grid_nodes(V.shape, extent, tol)
    iD = jnp.minimum(jnp.sum(Dg <= tol[0]), nD - 1)  # the first distance node beyond the tolerance
    jA = jnp.minimum(jnp.sum(Ag <= tol[1]), nA - 1)
    near = 0.5 * (V[iD, :][None, :] + V[:, jA][:, None])
    return jnp.where(inside, near, V)


def _tap_landings(cone, device, parameter_sd, n, away, D, A, tol):
    """``(s, t, ok, p_in, Dn, An, (u1, a1))``: the value rule's candidate taps from the
    state ``(D, A)`` (:func:`_value_candidates`), whether each lies in the cone and the
    speed range, its probability of landing inside ``tol`` (:func:`box_probability`),
    the states ``(Dn, An)`` (C, 27) of its Gauss-Hermite landing nodes and its mean
    landing ``(u1, a1)``: what :func:`_q_values` and :func:`_within_values` share."""
    s, t = _value_candidates(cone, n, away, D, A)
    ok, S = _line_covariances(cone, device, parameter_sd, s, t)
    u1 = s - D  # along the line, goal at 0
    a1 = t - A  # the body's rotation relative to the goal's
    p_in = box_probability(u1, a1, S, tol)
    Lc = _chol3(S)
    e = jnp.einsum("cij,kj->cki", Lc, jnp.asarray(_GH_NODES, S.dtype))  # (C, 27, 3)
    Dn = jnp.sqrt((u1[:, None] + e[..., 0]) ** 2 + e[..., 1] ** 2)
    An = a1[:, None] + e[..., 2]
    return s, t, ok, p_in, Dn, An, (u1, a1)


def _q_from(V, extent, cone, tol, ok, p_in, Dn, An):
    """``Q = 1 + (1 - P_in) E[max(V, 1) | miss]`` of each candidate (inf where not ``ok``)."""
    Vn = jnp.maximum(value_at(_filled(V, extent, tol), extent, cone, Dn, An), 1.0)
    EV = Vn @ jnp.asarray(_GH_WEIGHTS, Vn.dtype)
    return jnp.where(ok, 1.0 + (1.0 - p_in) * EV, jnp.inf)


def _within_from(W, extent, cone, tol, ok, p_in, Dn, An):
    """``P_in + (1 - P_in) E[W | miss]`` of each candidate (-1 where not ``ok``): the
    probability of finishing within ``k`` taps when ``W`` is that of ``k - 1`` taps (the
    miss's expectation on the filled table, as for ``Q``; landings beyond the table read
    its edge)."""
    Wn = _bilinear(_filled(W, extent, tol), extent, Dn, An)
    EW = Wn @ jnp.asarray(_GH_WEIGHTS, Wn.dtype)
    return jnp.where(ok, jnp.clip(p_in + (1.0 - p_in) * EW, 0.0, 1.0), -1.0)


def _q_values(cone, device, parameter_sd, n, away, V, extent, D, A, tol):
    """``(Q, s, t, ok, landing)``: the expected taps to go ``Q = 1 + (1 - P_in) E[max(V, 1)
    | miss]`` of each candidate tap (the miss's expectation on the filled table,
    :func:`_filled`) from the state ``(D, A)`` (module docstring); ``landing``
    ``(u1, a1)`` its mean."""
    s, t, ok, p_in, Dn, An, landing = _tap_landings(cone, device, parameter_sd, n, away, D, A, tol)
    return _q_from(V, extent, cone, tol, ok, p_in, Dn, An), s, t, ok, landing


def _within_values(cone, device, parameter_sd, n, away, W, extent, D, A, tol):
    """``(G, ok, landing, (s, t), (p_in, Dn, An))``: ``G`` (K, C) the probability that
    each candidate tap from ``(D, A)`` finishes within ``k = 1..K`` taps when the taps
    after it finish as the table ``W`` ((K, nD, nA): ``W[k-1]`` within ``k`` taps) says;
    the rest as :func:`_tap_landings` (for ``Q`` of the same landings)."""
    s, t, ok, p_in, Dn, An, landing = _tap_landings(cone, device, parameter_sd, n, away, D, A, tol)
    prev = jnp.concatenate([jnp.zeros_like(W[:1]), W[:-1]])  # W_0 = 0 outside the tolerance (filled: 0 everywhere)
    G = jax.vmap(lambda Wk: _within_from(Wk, extent, cone, tol, ok, p_in, Dn, An))(prev)
    return G, ok, landing, (s, t), (p_in, Dn, An)


def _grid_nodes(shape, extent, tolerance):
    """``(D nodes, A nodes, inside the tolerance)`` of the value grid ``shape`` over ``extent``."""
    nD, nA = shape
    Dg, Ag = value_grid(nD, extent[0]), value_grid(nA, extent[1])
    return Dg, Ag, (Dg[:, None] <= tolerance[0]) & (Ag[None, :] <= tolerance[1])


@functools.partial(jax.jit, static_argnames=("shape", "candidates", "away", "sweeps"))
def value_table(cone, device, parameter_sd, tolerance, extent, horizon, *, shape, candidates: int, away: bool,
                sweeps: int = 100, converged=None):
    """Value iteration of the expected taps to go (module docstring): ``(V, sweeps_made,
    change)`` -- ``V`` (shape) on :func:`value_grid` nodes of ``extent = (D_max [m], A_max
    [rad])``, 0 inside ``tolerance``, at most ``horizon``; the last sweep's largest change
    (below ``converged`` -- default ``max(1e-7, 100 eps horizon)`` -- when the iteration
    converged within ``sweeps``; NaN ends it too, and is reported as such)."""
    Dg, Ag, inside = _grid_nodes(shape, extent, tolerance)
    if converged is None:
        converged = jnp.maximum(1e-7, 100.0 * jnp.finfo(Dg.dtype).eps * horizon)
    horizon = jnp.asarray(horizon, Dg.dtype)

    def sweep(V):
        def row(D):
            return jax.vmap(lambda A: jnp.min(_q_values(cone, device, parameter_sd, candidates, away, V, extent, D, A,
                                                        tolerance)[0]))(Ag)
        Q = jax.lax.map(row, Dg)
        return jnp.where(inside, 0.0, jnp.minimum(Q, horizon))

    def cond(c):
        k, _, change = c
        return (k < sweeps) & ~(change <= converged)  # (NaN stops the loop: reported by the caller)

    def body(c):
        k, V, _ = c
        V2 = sweep(V)
        return k + 1, V2, jnp.max(jnp.abs(V2 - V))

    V0 = jnp.where(inside, 0.0, horizon)
    k, V, change = jax.lax.while_loop(cond, body, (jnp.asarray(0), V0, jnp.asarray(jnp.inf, Dg.dtype)))
    return V, k, change


def _converged_value_table(*args, **kw):
    """:func:`value_table`, raising ``RuntimeError`` when its iteration did not converge
    (concrete values; under a trace the table is returned unchecked)."""
    V, k, change = value_table(*args, **kw)
    c, h = concrete(change), concrete(args[5])
    if c is not None and h is not None and not float(c) <= max(1e-7, 100.0 * float(jnp.finfo(V.dtype).eps) * float(h)):
        raise RuntimeError(f"the expected-distance value iteration did not converge: last change {float(c):.3g} "
                           f"after {int(k)} sweeps (NaN: a non-finite covariance or cone); try another "
                           f"value_extent or value_points, or lookahead='two-tap'")
    return V


@functools.partial(jax.jit, static_argnames=("shape", "candidates", "away", "taps"))
def within_table(cone, device, parameter_sd, tolerance, extent, *, shape, candidates: int, away: bool, taps: int):
    """``W`` (taps, nD, nA): under the linearised model of the value rule (module
    docstring), the largest probability that *any* choice of the candidate taps finishes
    within ``k = 1..taps`` taps from each node (``W[k-1]``; 1 inside ``tolerance``): the
    budget-``k`` dynamic programme ``W_k = max_taps P_in + (1 - P_in) E[W_{k-1} | miss]``,
    ``W_0 = 0`` outside the tolerance (the miss's expectation as for the value table:
    27 Gauss-Hermite nodes on the table filled inside the tolerance; a node with no
    feasible candidate gets 0).  Within the model no planner choosing among these
    candidates has a larger ``P(taps <= k)``, up to the accuracy of the table's quadrature
    and interpolation (sampled runs of the policy it describes agree within 0.03 in the
    tests); a planner with more candidates can.  One sweep of the grid per ``k`` (each
    about one sweep of :func:`value_table`)."""
    Dg, Ag, inside = _grid_nodes(shape, extent, tolerance)

    def step(W, _):
        def node(D, A):
            s, t, ok, p_in, Dn, An, _ = _tap_landings(cone, device, parameter_sd, candidates, away, D, A, tolerance)
            return jnp.maximum(jnp.max(_within_from(W, extent, cone, tolerance, ok, p_in, Dn, An)), 0.0)
        W2 = jnp.where(inside, 1.0, jax.lax.map(lambda D: jax.vmap(lambda A: node(D, A))(Ag), Dg))
        return W2, W2

    _, Ws = jax.lax.scan(step, jnp.where(inside, 1.0, 0.0), None, length=taps)
    return Ws


def _tie(landing, tol):
    u1, a1 = landing
    return _TIE * (u1**2 / tol[0] ** 2 + a1**2 / tol[1] ** 2)


def _value_pick(Q, tie):
    """The value rule's candidate and ``taps_left`` (Q rounded; -1: none below the cap)."""
    pick = jnp.argmin(Q + tie)
    return pick, Q[pick]


def _expected_value(P, D, A, tol):
    """``(s, t, taps_left, found)`` of the expected-distance planner's value rule; the
    two-tap rule where ``tol`` is not the tolerance its value table was built for."""
    Q, s, t, ok, landing = _q_values(P.cone, P.device, P.parameter_sd, P.candidates, P.away, P.value,
                                     P.value_extent, D, A, tol)
    pick, q = _value_pick(Q, _tie(landing, tol))
    left = jnp.where(q < P.horizon, jnp.maximum(jnp.round(q), 1.0), -1.0).astype(jnp.int32)
    s2, t2, left2, found2 = _expected_two_tap(P, D, A, tol)
    same = jnp.all(tol == P.value_tolerance)
    return (jnp.where(same, s[pick], s2), jnp.where(same, t[pick], t2), jnp.where(same, left, left2),
            jnp.where(same, jnp.any(ok), found2))


def _expected(P, D, A, tol):
    return _expected_value(P, D, A, tol) if P.lookahead == "value" else _expected_two_tap(P, D, A, tol)


_RULES = {"conservative-two-tap": _conservative, "multi-tap": _multi, "expected-distance": _expected}


@jax.jit
def _plan(P, pose, goal, tol):
    valid, disp, tol, done = goal_offset(pose, goal, tol)
    D = jnp.sqrt(jnp.sum(disp[:2] ** 2))
    A = disp[2]
    phi = jnp.arctan2(disp[1], disp[0])
    s, t, taps_left, found = _RULES[P.kind](P, D, A, tol)
    twist0, contact, normal, incidence, speed, ok, failed = _command(P, pose, phi, s, t)
    ok = ok & found
    target = jnp.stack([s * jnp.cos(phi), s * jnp.sin(phi), t])
    return masked_tap(valid, done, ok, failed, twist0, contact, normal, incidence, speed, taps_left, target)


def make_error_planner(kind, body, surface, device, contact_model, *, tolerance, table, away, cone_margin,
                       candidates, rotation_error=None, levels: int = 12, points: int = 161, parameter_sd=None,
                       tap_cost=0.01, extent=None, lookahead="value", value_points=(49, 61), horizon=12,
                       value_extent=None):
    """An :class:`ErrorPlanner` (called by :func:`tapjax.make_planner`, which documents the
    options; concrete bad options raise ``ValueError`` naming them)."""
    if rotation_error is None:
        rotation_error = 0.25 if kind == "conservative-two-tap" else math.radians(0.1) / 1e-3
    e = float(rotation_error)
    if not np.isfinite(e) or e < 0 or (kind == "conservative-two-tap" and e >= 1):
        raise ValueError(f"rotation_error must be finite, >= 0{' and < 1' if kind == 'conservative-two-tap' else ''}, "
                         f"got {rotation_error!r}")
    levels, points, candidates = int(levels), int(points), int(candidates)
    if levels < 1:
        raise ValueError(f"levels must be an integer >= 1, got {levels}")
    if points < 11 or points % 2 == 0:
        raise ValueError(f"points must be an odd integer >= 11, got {points}")
    if candidates < 2:
        raise ValueError(f"candidates must be an integer >= 2, got {candidates}")
    psd = np.asarray(THESIS_PARAMETER_SD if parameter_sd is None else parameter_sd, dtype=float)
    if psd.shape != (3,) or not np.all(np.isfinite(psd)) or np.any(psd < 0):
        raise ValueError(f"parameter_sd must be 3 finite standard deviations >= 0 of (mu, torque_scale, e), got "
                         f"{parameter_sd!r}")
    tc = float(tap_cost)
    if not np.isfinite(tc) or tc < 0:
        raise ValueError(f"tap_cost must be finite and >= 0, got {tap_cost!r}")
    if lookahead not in ("value", "two-tap"):
        raise ValueError(f"lookahead must be 'value' or 'two-tap', got {lookahead!r}")
    vp = np.asarray(value_points)
    if vp.shape != (2,) or not np.all(np.isfinite(vp)) or np.any(vp != np.round(vp)) or np.any(vp < 5):
        raise ValueError(f"value_points must be two integers >= 5 (distance and rotation nodes), got {value_points!r}")
    h = float(horizon)
    if not np.isfinite(h) or h < 2:
        raise ValueError(f"horizon must be a number of taps >= 2, got {horizon!r}")
    if value_extent is not None:
        vx = np.asarray(value_extent, dtype=float)
        if vx.shape != (2,) or not np.all(np.isfinite(vx)) or np.any(vx <= 0):
            raise ValueError(f"value_extent must be (distance [m], rotation [rad]), both finite and > 0, got "
                             f"{value_extent!r}")
    table = resolve_table(table, body, surface, direct_ok=False,
                          hint=f"the {kind} planner runs on the axisymmetric table (a disk or annulus)")
    cone = _planner_cone(body, surface, device, contact_model, table, kind == "expected-distance")
    margin = float(cone_margin)
    if not 0.0 <= margin < 1.0:
        raise ValueError(f"cone_margin must be a relative margin in [0, 1), got {cone_margin!r}")
    cone = cone.narrowed(margin)
    if not float(cone.c) > 0.0:
        raise ValueError("the device cannot make any rotating tap of this body (incidence limit or no strike)")
    if extent is None:
        extent = 2.0 * float(cone.length_bounds()[1])
    dtype = jnp.result_type(float)
    tol = jnp.asarray(tolerance, dtype)
    value = value_ext = value_tol = horizon_ = None
    if kind == "expected-distance" and lookahead == "value":
        longest, rot = (float(v) for v in _per_tap(cone))
        if value_extent is None:
            value_extent = (2.0 * longest, min(math.pi, 4.0 * rot))
        value_ext, horizon_, value_tol = jnp.asarray(value_extent, dtype), jnp.asarray(h, dtype), tol
        value = _converged_value_table(cone, device, jnp.asarray(psd, dtype), tol, value_ext, horizon_,
                                       shape=tuple(int(k) for k in vp), candidates=candidates, away=bool(away))
    return ErrorPlanner(kind, body, surface, device, contact_model, table, cone, tol,
                        jnp.asarray(e, dtype), jnp.asarray(psd, dtype), jnp.asarray(tc, dtype),
                        jnp.asarray(float(extent), dtype), value, value_ext, value_tol, horizon_, levels, points,
                        candidates, bool(away), lookahead if kind == "expected-distance" else "value")


@functools.partial(jax.jit, static_argnames="jacobians")
def _planner_cone(body, surface, device, contact_model, table, jacobians):
    return reachable_cone(body, surface, device, contact_model, table=table, jacobians=jacobians)
