"""The planners of thesis sections 7.2.2-7.2.3 and the expected-distance planner
(tapjax/planning/error_planners.py), and the closed-loop simulator's bookkeeping.

Fast tests check the planners' geometry on a synthetic ratio grid against brute force
(the conservative interval against sampled first taps, the multi-tap cones against a
search for a tap whose whole error segment lands in the next cone) and the Gaussian
tolerance probability against sampling, and the expected-distance value table (on a
synthetic cone) against its Bellman equation and the noise-free one-tap set.  Slow tests
(one module fixture: the table and the three planners) execute planned taps with
tapjax.tap, check the conservative error segment with one_tap_reachable, the
expected-distance covariance against Monte Carlo of tapjax.offset_tap, its expected taps
to go against closed-loop runs, and a batched closed loop."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import tapjax as tj
from tapjax.planning import error_planners as ep

DEG = math.pi / 180


DEV = tj.Device(tj.Striker.rod(0.1138), math.sqrt(1.7e-3), math.sqrt(35e-3))  # unit speed 1: 1.7-35 mm


def _grid(c=12.0, n=9):
    """A cone with unit striker speed at every ratio: taps of 1.7-35 mm under DEV."""
    ratio = jnp.linspace(0.0, c, n)
    return tj.ReachableCone(jnp.asarray(c), jnp.asarray(c), ratio, jnp.ones(n), jnp.zeros(n),
                            jnp.asarray(DEV.speed_min), jnp.asarray(DEV.speed_max), jnp.asarray(0))


def test_conservative_interval_is_the_set_of_safe_first_taps():
    """Every theta1 in [lo, hi] keeps the error segment theta1 (1 +- e) in both cones;
    a theta1 outside it (sampled) breaks a cone condition for some point of the segment."""
    rng = np.random.default_rng(0)
    c, e, m = 12.0, 0.25, 300
    D, A = rng.uniform(0.002, 0.03, m), rng.uniform(-0.5, 0.5, m)
    x1 = rng.uniform(-0.03, D + 0.03)
    lo, hi = (np.asarray(v) for v in jax.jit(ep.conservative_interval)(c, e, D, A, x1))
    L1, L2 = np.abs(x1)[:, None, None], np.abs(D - x1)[:, None, None]
    th = np.linspace(0.0, 0.6, 2401)
    seg = th[None, :, None] * np.array([1 - e, 1.0, 1 + e])  # the segment's ends and middle (convex conditions)
    ok = np.all((np.abs(seg) <= c * L1 + 1e-12) & (np.abs(np.abs(A)[:, None, None] - seg) <= c * L2 + 1e-12), -1)
    inside = (th[None] >= lo[:, None] + 1e-9) & (th[None] <= hi[:, None] - 1e-9)
    outside = (th[None] < lo[:, None] - 1e-6) | (th[None] > hi[:, None] + 1e-6)
    assert np.all(ok[inside]) and not np.any(ok[outside])
    assert 20 < np.sum(lo <= hi) < m  # both cases occur


@pytest.fixture(scope="module")
def cones():
    grid = _grid()
    u = ep.u_grid(121, 0.07)
    tol = jnp.array([1e-3, DEG])
    e_x = math.radians(0.1) / 1e-3
    H = jax.jit(ep.multi_tap_cones, static_argnums=4)(grid, u, e_x, tol, 6)
    return grid, u, tol, e_x, np.asarray(H)


def test_cone_one_is_the_trapezoid_and_cones_grow(cones):
    grid, u, tol, e_x, H = cones
    u = np.asarray(u)
    c = float(grid.c)
    assert np.all(np.diff(H, axis=0) >= -1e-15)  # unions of cones grow
    # Cone 1 (Fig. 7.9): a tap of |u| in the device's range whose rotation error e_x |u|
    # fits the tolerance: |a| <= (c - e_x) |u| + tol_theta (aimed at the goal's centre:
    # the grid's landing nodes within the tolerance can only add)
    one = (np.abs(u) >= 1.7e-3) & (np.abs(u) <= min(35e-3, float(tol[1]) / e_x))
    assert np.all(H[1][one] >= (c - e_x) * np.abs(u[one]) + float(tol[1]) - 1e-12)
    assert np.all(H[1][(np.abs(u) > float(tol[0])) & (np.abs(u) < 1.7e-3 - float(tol[0]))] < 0)
    assert np.sum(H[-1] > 0) > np.sum(H[1] > 0)


def test_every_cone_state_has_a_tap_into_the_next_cone(cones):
    """Brute force: from random states (off the grid) inside cone k there is a tap (|s| in
    the device's range, |t| <= c |s|, landing on a node of the grid, as the planner lands)
    whose whole error segment (+- e_x |s|) lies in the union of cones 0..k-1."""
    grid, u, tol, e_x, H = cones
    u = np.asarray(u)
    c = float(grid.c)
    rng = np.random.default_rng(1)
    for k in range(1, H.shape[0]):
        q = rng.uniform(-0.07, 0.07, 4000)
        h = np.interp(q, u, H[k])
        q = q[h > 0][:8]
        for uq in q:
            a = 0.98 * np.interp(uq, u, H[k]) * rng.choice([-1.0, 1.0])
            L = np.abs(u - uq)
            a1 = a - np.clip(a, -c * L, c * L)
            need = np.abs(a1) + e_x * L
            assert np.any((L >= 1.7e-3) & (L <= 35e-3) & (need <= H[k - 1] + 1e-12)), (k, uq, a)


def test_hit_probability_against_sampling():
    rng = np.random.default_rng(2)
    tol = jnp.array([1e-3, DEG])
    for S in [np.diag([0.6e-3**2, 0.6e-3**2, (0.7 * DEG) ** 2]), np.diag([0.2e-3**2, 0.2e-3**2, (0.3 * DEG) ** 2])]:
        z = rng.standard_normal((100_000, 3)) * np.sqrt(np.diag(S))
        mc = np.mean((np.hypot(z[:, 0], z[:, 1]) <= 1e-3) & (np.abs(z[:, 2]) <= DEG))
        assert float(jax.jit(ep.hit_probability)(S, tol)) == pytest.approx(mc, abs=0.006)


def _noisy_grid(c=12.0, n=9, sd=True):
    """_grid with synthetic tap Jacobians: parameter errors giving 5 % of the tap's
    length in x (and 1 rad per metre of tap in theta) and 5 % in y (parameter_sd (1, 1,
    0))."""
    g = _grid(c, n)
    z = jnp.zeros((n, 3, 3))
    jp = jnp.zeros((n, 3, 3)).at[:, 0, 0].set(0.05).at[:, 1, 1].set(0.05).at[:, 2, 0].set(1.0)
    return g.replace(jac_a=z, jac_b=z, jac_p=jp)


_VSHAPE, _VEXT, _VTOL = (15, 19), jnp.array([0.07, 40 * DEG]), jnp.array([1e-3, DEG])


def _value(device, psd):
    cone = _noisy_grid()
    V, k, change = ep.value_table(cone, device, jnp.asarray(psd), _VTOL, _VEXT, 12.0, shape=_VSHAPE, candidates=8,
                                  away=True)
    return cone, np.asarray(V), int(k), float(change)


def _sweep(cone, device, psd, V):
    """One Bellman update of V at every node (the value rule's own Q of each candidate)."""
    Dg, Ag = ep.value_grid(_VSHAPE[0], _VEXT[0]), ep.value_grid(_VSHAPE[1], _VEXT[1])
    q = jax.jit(jax.vmap(jax.vmap(lambda D, A: jnp.min(ep._q_values(cone, device, jnp.asarray(psd), 8, True,
                                                                    jnp.asarray(V), _VEXT, D, A, _VTOL)[0]),
                                  (None, 0)), (0, None)))
    return np.asarray(Dg), np.asarray(Ag), np.asarray(q(Dg, Ag))


def test_value_table_solves_its_bellman_equation():
    """The expected-distance value table (synthetic cone, speed and parameter errors): 0
    exactly inside the tolerance, at least 1 outside, at most the horizon; the iteration
    converged, and the table is the fixed point of the Bellman update V = min(horizon, min
    Q) at every node outside the tolerance (Q = 1 + (1 - P_in) E[max(V, 1) | miss])."""
    dev = DEV.replace(speed_sd=0.025)
    psd = (1.0, 0.3, 0.0)
    cone, V, k, change = _value(dev, psd)
    assert change <= 1e-7 and 2 <= k < 100
    Dg, Ag, Q = _sweep(cone, dev, psd, V)
    inside = (Dg[:, None] <= float(_VTOL[0])) & (Ag[None, :] <= float(_VTOL[1]))
    assert np.all(V[inside] == 0.0) and np.all(V[~inside] >= 1.0) and np.all(V <= 12.0)
    np.testing.assert_allclose(V[~inside], np.minimum(Q[~inside], 12.0), atol=1e-6)
    # more rotation to make never needs fewer taps (far from the grid's edge)
    assert np.all(np.diff(V[3:, :-3], axis=1) >= -0.05)


def test_expected_taps_of_a_tap_against_sampled_landings():
    """Q of a candidate tap against an independent Monte Carlo of its landing: 1 tap, plus
    the (filled) table's value, at least 1, where a sampled landing misses the tolerance
    (the exact disk-and-window indicator, no Gauss-Hermite), for taps that hit about half
    the time -- where counting the hit twice would be off by about P (1 - P) (V - 1),
    about 0.5 tap here."""
    dev = DEV.replace(speed_sd=0.025)
    psd = jnp.asarray((1.0, 0.3, 0.0))
    cone = _noisy_grid()
    Dg, Ag = ep.value_grid(_VSHAPE[0], _VEXT[0]), ep.value_grid(_VSHAPE[1], _VEXT[1])
    inside = (Dg[:, None] <= _VTOL[0]) & (Ag[None, :] <= _VTOL[1])
    V = jnp.where(inside, 0.0, 3.0 + 40.0 * Dg[:, None])  # a synthetic table: 0 inside, >= 3 outside
    rng = np.random.default_rng(7)
    checked = 0
    for D, A in [(6e-3, 2 * DEG), (12e-3, 5 * DEG), (20e-3, 0.0)]:
        Q, s, t, ok, (u1, a1) = ep._q_values(cone, dev, psd, 8, True, V, _VEXT, jnp.asarray(D), jnp.asarray(A), _VTOL)
        _, S = ep._line_covariances(cone, dev, psd, s, t)
        p_in = np.asarray(ep.box_probability(u1, a1, S, _VTOL))
        for i in np.flatnonzero(np.asarray(ok) & (p_in > 0.25) & (p_in < 0.75))[:4]:
            z = rng.multivariate_normal(np.zeros(3), np.asarray(S[i]), 40_000)
            x, y, th = float(u1[i]) + z[:, 0], z[:, 1], float(a1[i]) + z[:, 2]
            hit = (np.hypot(x, y) <= float(_VTOL[0])) & (np.abs(th) <= float(_VTOL[1]))
            # a miss's value: the table filled inside the tolerance by its values just outside
            v = np.maximum(np.asarray(ep.value_at(ep._filled(V, _VEXT, _VTOL), _VEXT, cone, jnp.hypot(x, y), th)),
                           1.0)
            mc = 1.0 + np.mean(np.where(hit, 0.0, v))
            # the hit counted once: Q = 1 + (1 - P_in) E[V | miss] (P_in's own accuracy, which
            # ignores the position-rotation correlation, is tested against sampling above)
            assert float(Q[i]) == pytest.approx(1.0 + (1.0 - p_in[i]) * v[~hit].mean(), abs=0.06)
            # and against the sampled hits, within what that approximation allows
            assert float(Q[i]) == pytest.approx(mc, abs=0.06 + abs(p_in[i] - hit.mean()) * v[~hit].mean())
            checked += 1
    assert checked >= 4


def test_noise_free_value_is_one_exactly_on_the_one_tap_set():
    """Without errors the value is 1 exactly where the direct tap is in the cone and the
    device's range (1.7-35 mm, |A| <= c D) and at least 2 where no exact tap of the
    device lands in the tolerance (a brute-force search over taps), and the hit
    probability of a zero covariance is that of the mean."""
    dev = DEV
    cone, V, _, _ = _value(dev, (0.0, 0.0, 0.0))
    Dg, Ag = (np.asarray(ep.value_grid(n, e)) for n, e in zip(_VSHAPE, _VEXT))
    D, A = np.meshgrid(Dg, Ag, indexing="ij")
    inside = (D <= 1e-3) & (A <= DEG)
    c = float(cone.c)
    direct = (D >= 1.7e-3) & (D <= 35e-3) & (A <= c * D) & ~inside
    assert direct.sum() > 10
    np.testing.assert_array_equal(V[direct], 1.0)
    # brute force: any tap s in +-[1.7, 35] mm, |t| <= c |s| landing in the tolerance
    s = np.concatenate([np.linspace(1.7e-3, 35e-3, 3000), -np.linspace(1.7e-3, 35e-3, 3000)])
    h = 1e-3
    lands = np.abs(s[None, None, :] - D[..., None]) <= h
    turns = np.abs(A[..., None]) <= c * np.abs(s)[None, None, :] + DEG
    none = ~np.any(lands & turns, -1) & ~inside
    assert none.sum() > 10
    assert np.all(V[none] >= 2.0 - 1e-12)
    S0 = jnp.zeros((3, 3))
    assert float(ep.box_probability(0.0, 0.0, S0, _VTOL)) == 1.0
    assert float(ep.box_probability(2e-3, 0.0, S0, _VTOL)) == 0.0


def _within(dev, psd, cone, taps=5):
    return np.asarray(ep.within_table(cone, dev, psd, _VTOL, _VEXT, shape=_VSHAPE, candidates=8, away=True,
                                      taps=taps))


def _best_of_candidates(cone, dev, psd, W, k):
    """``(D, A) -> max_taps P_in + (1 - P_in) E[W_{k-1}]`` (W_0 = 0), one step recomputed."""
    prev = jnp.asarray(W[k - 2]) if k > 1 else jnp.zeros(_VSHAPE)

    def best(D, A):
        _, _, ok, p_in, Dn, An, _ = ep._tap_landings(cone, dev, psd, 8, True, D, A, _VTOL)
        return jnp.max(ep._within_from(prev, _VEXT, cone, _VTOL, ok, p_in, Dn, An))
    return jax.jit(jax.vmap(jax.vmap(best, (None, 0)), (0, None)))


def test_finish_within_table_solves_its_recursion():
    """The budget-k table W (the best probability of finishing within k taps, synthetic
    cone with errors): 1 inside the tolerance, in [0, 1], not decreasing in k, and its own
    recursion W_k = max P_in + (1 - P_in) E[W_{k-1}] (one step recomputed at every node;
    W_1 the largest one-tap hit probability).  Without errors W_1 is 1 exactly on the
    direct one-tap set (value 1) and 0 where no exact tap of the device lands in the
    tolerance (value >= 2, itself checked by brute force above)."""
    dev = DEV.replace(speed_sd=0.025)
    psd = jnp.asarray((1.0, 0.3, 0.0))
    cone = _noisy_grid()
    W = _within(dev, psd, cone)
    Dg, Ag = (np.asarray(ep.value_grid(n, e)) for n, e in zip(_VSHAPE, _VEXT))
    inside = (Dg[:, None] <= float(_VTOL[0])) & (Ag[None, :] <= float(_VTOL[1]))
    assert np.all(W[:, inside] == 1.0) and np.all((W >= 0) & (W <= 1)) and np.all(np.diff(W, axis=0) >= 0)
    for k in (1, 3):
        np.testing.assert_allclose(W[k - 1][~inside], np.asarray(_best_of_candidates(cone, dev, psd, W, k)(Dg, Ag))
                                   [~inside], atol=1e-12)
    assert 0.2 < np.mean(W[1][~inside]) < np.mean(W[2][~inside]) < 1.0
    # the first tap evaluated at a state (what finish_within does) reads W_{k-1} for k taps:
    # at the grid's nodes it is W itself
    at = jax.jit(lambda D, A: jnp.max(ep._within_values(cone, dev, psd, 8, True, jnp.asarray(W), _VEXT, D, A,
                                                        _VTOL)[0], axis=1))
    for i, j in [(4, 9), (8, 3), (10, 15)]:
        np.testing.assert_allclose(np.asarray(at(Dg[i], Ag[j])), W[:, i, j], atol=1e-12)
    cone0, V0, _, _ = _value(DEV, (0.0, 0.0, 0.0))
    W0 = _within(DEV, jnp.zeros(3), cone0)  # (the same compiled table)
    np.testing.assert_array_equal(W0[0][V0 == 1.0], 1.0)
    np.testing.assert_array_equal(W0[0][V0 >= 2.0], 0.0)
    assert np.sum(V0 == 1.0) > 10 and np.sum(V0 >= 2.0) > 10


def _pickers(cone, dev, psd, V, W):
    """The two policies of the sampled runs, compiled once: "budget" -- the tap of the
    largest probability of finishing within the taps left (W) -- and "value" (least
    expected taps to go on V): ``(D, A, left) -> (u, a, S)`` of the chosen tap's landing."""
    Wj, Vj = jnp.asarray(W), jnp.asarray(V)

    def make(rule):
        def pick(D, A, left):
            G, ok, landing, (s, t), (p_in, Dn, An) = ep._within_values(cone, dev, psd, 8, True, Wj, _VEXT, D, A,
                                                                        _VTOL)
            Q = ep._q_from(Vj, _VEXT, cone, _VTOL, ok, p_in, Dn, An)
            i = jnp.argmax(G[left - 1]) if rule == "budget" else ep._value_pick(Q, ep._tie(landing, _VTOL))[0]
            _, S = ep._line_covariances(cone, dev, psd, s[i][None], t[i][None])
            return landing[0][i], landing[1][i], S[0]
        return jax.jit(jax.vmap(pick, (0, 0, None)))
    return {rule: make(rule) for rule in ("budget", "value")}


def _sampled_runs(pick, D0, A0, n, taps, seed):
    """Sampled runs under the linearised Gaussian model: each tap's landing drawn from its
    covariance (line frame), the exact disk-and-window test for a hit, the next state
    re-expressed along the new line (D' = |(u + e_x, e_y)|, A' = a + e_theta)."""
    rng = np.random.default_rng(seed)
    D, A = np.full(n, D0), np.full(n, A0)
    finished = np.zeros(n, dtype=int)  # the tap that finished, 0: not yet
    for k in range(1, taps + 1):
        u, a, S = (np.asarray(v) for v in pick(jnp.asarray(D), jnp.asarray(A), jnp.asarray(taps - k + 1)))
        z = np.einsum("nij,nj->ni", np.linalg.cholesky(S + 1e-30 * np.eye(3)), rng.standard_normal((n, 3)))
        x, y, th = u + z[:, 0], z[:, 1], a + z[:, 2]
        hit = (np.hypot(x, y) <= float(_VTOL[0])) & (np.abs(th) <= float(_VTOL[1])) & (finished == 0)
        finished[hit] = k
        D, A = np.hypot(x, y), th
    return np.array([np.mean((finished > 0) & (finished <= k)) for k in range(1, taps + 1)])


@pytest.mark.slow
def test_finish_within_against_sampled_runs():
    """The best probability of finishing within k taps (first tap at the state itself,
    the rest on the table: Gauss-Hermite quadrature on interpolated tables, hits by
    box_probability, which drops the position-rotation correlation) against 3,000
    sampled runs of the policy it describes (each tap the largest probability of
    finishing within the taps left; exact hit test, states off the grid) under the
    same Gaussian model with uncorrelated errors and a lateral spread well below the
    tolerance (box_probability's domain, as for the thesis set-up's taps): within 0.015
    for one tap (there only box_probability approximates) and 0.03 for two and three;
    and the value rule's sampled runs (least expected taps) never finish within k taps
    more often than that, beyond 0.03."""
    n = 9
    z = jnp.zeros((n, 3, 3))
    jp = z.at[:, 0, 0].set(0.05).at[:, 1, 2].set(0.01).at[:, 2, 1].set(1.0)  # mu -> x, e -> y, torque scale -> theta
    cone = _grid(12.0, n).replace(jac_a=z, jac_b=z, jac_p=jp)
    dev, psd = DEV, jnp.asarray((1.0, 0.3, 1.0))  # no speed error: uncorrelated landings
    V = np.asarray(ep.value_table(cone, dev, psd, _VTOL, _VEXT, 12.0, shape=_VSHAPE, candidates=8, away=True)[0])
    W = _within(dev, psd, cone, taps=4)
    pick = _pickers(cone, dev, psd, V, W)
    G = jax.jit(lambda D, A: ep._within_values(cone, dev, psd, 8, True, jnp.asarray(W), _VEXT, D, A, _VTOL)[0])
    for i, (D0, A0) in enumerate([(0.017, 3.9 * DEG), (0.0129, 15 * DEG), (0.0314, 30 * DEG)]):
        best = np.asarray(jnp.max(G(D0, A0), axis=1))
        for k in (1, 2, 3):
            sampled = _sampled_runs(pick["budget"], D0, A0, 3000, k, seed=10 * i + k)[-1]
            assert sampled == pytest.approx(best[k - 1], abs=0.015 if k == 1 else 0.03), (D0, A0, k, best)
        value = _sampled_runs(pick["value"], D0, A0, 3000, 3, seed=100 + i)
        assert np.all(value <= best[:3] + 0.03), (D0, A0, value, best)


def test_box_probability_against_sampling():
    """P_in of an offset landing against sampling of the disk and angle window (the chord
    averaged over the lateral error: within a few per cent)."""
    rng = np.random.default_rng(4)
    tol = jnp.array([1e-3, DEG])
    for (u, a), S in [((0.0, 0.0), np.diag([0.6e-3**2, 0.6e-3**2, (0.7 * DEG) ** 2])),
                      ((0.8e-3, 0.5 * DEG), np.diag([0.3e-3**2, 0.3e-3**2, (0.4 * DEG) ** 2])),
                      ((1.5e-3, 0.0), np.diag([0.7e-3**2, 0.1e-3**2, (0.2 * DEG) ** 2]))]:
        z = rng.standard_normal((100_000, 3)) * np.sqrt(np.diag(S))
        mc = np.mean((np.hypot(u + z[:, 0], z[:, 1]) <= 1e-3) & (np.abs(a + z[:, 2]) <= DEG))
        assert float(ep.box_probability(u, a, jnp.asarray(S), tol)) == pytest.approx(mc, abs=0.03)


def test_options_and_noise_are_validated_naming_them():
    body, surf, model = tj.disk(0.048, 0.2455), tj.Surface(0.17, torque_scale=3.64), tj.ContactModel(0.5, 0.86)
    for kind, opts, name in [("conservative-two-tap", dict(rotation_error=1.0), "rotation_error"),
                             ("multi-tap", dict(rotation_error=-1.0), "rotation_error"),
                             ("multi-tap", dict(levels=0), "levels"), ("multi-tap", dict(points=100), "points"),
                             ("expected-distance", dict(parameter_sd=(1.0, 2.0)), "parameter_sd"),
                             ("expected-distance", dict(tap_cost=-1.0), "tap_cost"),
                             ("expected-distance", dict(candidates=1), "candidates"),
                             ("expected-distance", dict(lookahead="three"), "lookahead"),
                             ("expected-distance", dict(value_points=(49,)), "value_points"),
                             ("expected-distance", dict(value_points=(4, 61)), "value_points"),
                             ("expected-distance", dict(horizon=1), "horizon"),
                             ("expected-distance", dict(value_extent=(0.07, -1.0)), "value_extent"),
                             ("exact-two-tap", dict(rotation_error=0.1), "rotation_error"),
                             ("multi-tap", dict(tolerance=(0.0, 1.0)), "tolerance")]:
        with pytest.raises(ValueError, match=name):
            tj.make_planner(kind, body, surf, DEV, model, **opts)
    with pytest.raises(ValueError, match="vision_position"):
        tj.PositioningNoise(vision_position=-1e-3)
    with pytest.raises(ValueError, match="vision_angle"):
        tj.PositioningNoise(vision_angle=np.nan)


# ----------------------------------------------------------------------------- slow

SETUP = tj.thesis_setup()
BODY, SURF, MODEL = SETUP.body, SETUP.surface, SETUP.contact_model
WORLD_DEV = SETUP.device.replace(placement_sd=0.5e-3, angle_sd=0.5 * DEG, speed_sd=0.025)
GOAL = jnp.array([0.01, 0.0, 10 * DEG])


@pytest.fixture(scope="module")
def plans():
    table = tj.axisymmetric_table(BODY, SURF)
    return table, {k: tj.planner(k, table=table, device=WORLD_DEV if k == "expected-distance" else None)
                   for k in ("conservative-two-tap", "multi-tap", "expected-distance")}


def _execute(t, pose):
    r = tj.tap(BODY, SURF, SETUP.device.striker, MODEL, pose=pose, contact=t.contact, normal=t.normal, speed=t.speed,
               incidence=t.incidence, rtol=1e-12)
    assert int(r.status) == tj.RESULTS.converged
    return r.final_pose


@pytest.mark.slow
def test_planned_taps_reach_their_targets_and_the_goal(plans):
    """Noise-free: each planned tap executed with tapjax.tap makes the displacement it was
    planned to (the subgoal or the goal), the plan's taps_left counts down by one, and the
    goal is reached in the number of taps the first plan announced."""
    _, ps = plans
    rng = np.random.default_rng(5)
    for kind, plan in ps.items():
        start = jnp.asarray([rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(-3, 3)])
        phi = rng.uniform(-np.pi, np.pi)
        goal = start + jnp.asarray([0.01 * math.cos(phi), 0.01 * math.sin(phi), 10 * DEG])
        pose, first = start, None
        for k in range(8):
            t = plan(pose, goal)
            assert int(t.status) == tj.RESULTS.converged, kind
            if bool(t.done):
                break
            first = int(t.taps_left) if first is None else first
            assert int(t.taps_left) == first - k, kind
            new = _execute(t, pose)
            d = np.asarray(new - pose)
            np.testing.assert_allclose(d, np.asarray(t.target), atol=1e-7, err_msg=kind)
            pose = new
        assert bool(t.done) and k == first, (kind, k, first)


@pytest.mark.slow
def test_conservative_error_segment_lies_in_the_feasible_subgoals(plans):
    """The first tap of a conservative plan: both ends of its error segment theta1 (1 +-
    e) (Eq. 7.2) are one-tap reachable from the start and reach the goal in one tap
    (tapjax.one_tap_reachable, an independent computation)."""
    _, ps = plans
    plan = ps["conservative-two-tap"]
    e = float(plan.rotation_error)
    t = plan(jnp.zeros(3), GOAL)
    assert int(t.taps_left) == 2
    sub = np.asarray(t.target)
    for f in (1 - e, 1 + e):
        end = sub * np.array([1, 1, f])
        assert bool(tj.one_tap_reachable(BODY, SURF, SETUP.device, MODEL, end, table=plans[0]).reachable)
        rest = np.asarray(GOAL) - end
        assert bool(tj.one_tap_reachable(BODY, SURF, SETUP.device, MODEL, rest, theta0=end[2],
                                         table=plans[0]).reachable)


@pytest.mark.slow
def test_expected_distance_covariance_against_monte_carlo(plans):
    """The planner's linearised covariance of a tap (scaling law over tabulated jacfwd
    Jacobians) against the sample covariance of tapjax.offset_tap under drawn striker
    errors, and the affine-in-length Jacobian against tap_sensitivity at that length."""
    table, ps = plans
    plan = ps["expected-distance"]
    L, r = 0.015, 0.6 * float(plan.cone.c)
    sens = tj.tap_sensitivity(BODY, SURF, WORLD_DEV.striker, MODEL, distance=L, rotation=r * L,
                              tip_radius=WORLD_DEV.tip_radius, deceleration=WORLD_DEV.deceleration, table=table,
                              physical=False)
    no_params = jnp.zeros(3)
    S = np.asarray(ep.tap_covariance(plan.cone, WORLD_DEV, no_params, L, r))
    var_s, var_v = ep.striker_variances(WORLD_DEV)
    J = np.asarray(sens.striker)
    Cs = np.diag(np.r_[np.asarray(var_s), float(var_v) * float(sens.nominal.speed) ** 2])
    np.testing.assert_allclose(S, J @ Cs @ J.T, rtol=0.03, atol=1e-14)
    rng = np.random.default_rng(3)
    z = rng.standard_normal((400, 4)) * np.sqrt(np.diag(Cs))
    poses = jax.jit(jax.vmap(lambda dv: tj.offset_tap(BODY, SURF, WORLD_DEV.striker, MODEL, sens.nominal, dv,
                                                      table=table).final_pose))(jnp.asarray(z))
    C_mc = np.cov(np.asarray(poses).T)
    sd, sd_mc = np.sqrt(np.diag(S)), np.sqrt(np.diag(C_mc))
    np.testing.assert_allclose(sd[[0, 2]], sd_mc[[0, 2]], rtol=0.15)
    # the planner's miss probability of a direct tap against the sampled hit rate
    err = np.asarray(poses) - np.asarray(sens.nominal.final_pose)
    tol = jnp.array([0.3e-3, 0.1 * DEG])
    hit = np.mean((np.hypot(err[:, 0], err[:, 1]) <= 0.3e-3) & (np.abs(err[:, 2]) <= 0.1 * DEG))
    assert float(ep.hit_probability(jnp.asarray(S), tol)) == pytest.approx(hit, abs=0.1)


@pytest.mark.slow
def test_expected_taps_agree_with_the_closed_loop(plans):
    """The expected-distance value (expected taps to go under the linearised model) at the
    start of a task that needs at least three taps (10 mm with 25 deg) against the mean
    taps of closed-loop runs in a world drawing the errors the model assumes (the device's
    spreads and THESIS_PARAMETER_SD): within 3 Monte-Carlo standard errors plus 0.1 tap
    (an allowance for the linearisation, the Gaussian quadrature and the table's
    interpolation).  A tolerance the table was not built for falls back to the two-tap
    rule (taps_left 1 or 2); with_tolerance rebuilds the table for it."""
    _, ps = plans
    plan = ps["expected-distance"]
    goal = jnp.array([0.01, 0.0, 25 * DEG])
    expected = float(plan.value_of(jnp.zeros(3), goal))
    first = plan(jnp.zeros(3), goal)
    assert int(first.taps_left) == round(expected) >= 3
    n = 96
    noise = tj.PositioningNoise(mu=0.03, torque_scale=0.1, e=0.02)
    psd = np.asarray(plan.parameter_sd)
    np.testing.assert_allclose(psd, [0.03 * float(SURF.mu), 0.1 * float(SURF.torque_scale), 0.02])
    runs = jax.jit(lambda k: tj.simulate_positioning_batch(plan, BODY, SURF, WORLD_DEV, jnp.zeros((n, 3)), goal, k,
                                                           contact_model=MODEL, noise=noise, max_taps=10,
                                                           lanes=32))(jax.random.split(jax.random.PRNGKey(7), n))
    taps = np.asarray(runs.taps)
    assert np.all(np.asarray(runs.success))
    se = taps.std(ddof=1) / math.sqrt(n)
    assert abs(taps.mean() - expected) <= 3 * se + 0.1, (taps.mean(), expected, se)
    # finish_within: the best over the planner's candidates of finishing within k taps;
    # 3 taps at least (the floor), agreeing with the closed loop's fraction in 3 taps (3
    # standard errors and 0.05 for the model), and never lower for a candidate set that
    # contains the planner's (47 lengths per direction hold its 24)
    best = np.asarray(plan.finish_within(jnp.zeros(3), goal, taps=4).best)
    assert np.all(np.diff(best) >= 0) and best[-1] > 0.99 and best[1] < 0.05
    frac3 = np.mean(taps <= 3)
    assert abs(frac3 - best[2]) <= 3 * math.sqrt(best[2] * (1 - best[2]) / n) + 0.05, (frac3, best)
    finer = np.asarray(plan.finish_within(jnp.zeros(3), goal, taps=4, candidates=47).best)
    assert np.all(finer >= best - 1e-9), (finer, best)
    with pytest.raises(ValueError, match="taps"):
        plan.finish_within(jnp.zeros(3), goal, taps=0)
    tight = jnp.array([0.5e-3, 0.5 * DEG])
    assert int(plan(jnp.zeros(3), goal, tight).taps_left) in (1, 2)
    rebuilt = plan.with_tolerance(tight)
    assert float(rebuilt.value_of(jnp.zeros(3), goal)) >= expected
    assert int(rebuilt(jnp.zeros(3), goal).taps_left) >= 3


@pytest.mark.slow
def test_unreachable_goal_tolerance_traced_and_closed_loop(plans):
    table, ps = plans
    plan = ps["multi-tap"]
    far = plan(jnp.zeros(3), jnp.array([0.3, 0.0, 0.0]))
    assert int(far.status) != tj.RESULTS.converged or int(far.taps_left) == -1
    for kind, p in ps.items():
        t = p(jnp.zeros(3), jnp.array([0.0005, 0.0, 0.5 * DEG]))
        assert bool(t.done) and int(t.taps_left) == 0
        t2 = p(jnp.zeros(3), jnp.array([0.0005, 0.0, 0.5 * DEG]), jnp.array([1e-4, 0.1 * DEG]))
        assert not bool(t2.done)
        with pytest.raises(ValueError, match="pose"):
            p(jnp.array([np.nan, 0.0, 0.0]), GOAL)
    bad = jax.jit(lambda q: plan(q, GOAL))(jnp.array([np.nan, 0.0, 0.0]))  # traced: a status, no exception
    assert int(bad.status) == tj.RESULTS.invalid_input and not bool(bad.done) and np.isnan(float(bad.speed))
    n = 8
    keys = jax.random.split(jax.random.PRNGKey(0), n)
    noise = tj.PositioningNoise(mu=0.03, torque_scale=0.1, e=0.02)
    # the thesis's task, and (runs 2 and 5) goals one direct tap away and already reached:
    # runs of different lengths, so that the batch below refills lanes at different passes
    goals = np.tile(np.asarray(GOAL), (n, 1))
    goals[2] = [0.02, 0.0, 0.5 * float(GOAL[2]) * 0.2]
    goals[5] = [0.0003, 0.0, 0.2 * DEG]
    goals = jnp.asarray(goals)
    sim = jax.jit(jax.vmap(lambda g, k: tj.simulate_positioning(plan, BODY, SURF, WORLD_DEV, jnp.zeros(3), g, k,
                                                                contact_model=MODEL, noise=noise, max_taps=10)))
    runs = sim(goals, keys)
    # the batch with refilled lanes (3 lanes for 8 runs) makes exactly the same runs
    batch = jax.jit(lambda g, k: tj.simulate_positioning_batch(plan, BODY, SURF, WORLD_DEV, jnp.zeros((n, 3)), g, k,
                                                               contact_model=MODEL, noise=noise, max_taps=10,
                                                               lanes=3))(goals, keys)
    for name in ("poses", "speeds", "planned", "final_pose", "error"):
        np.testing.assert_array_equal(np.asarray(getattr(batch, name)), np.asarray(getattr(runs, name)), err_msg=name)
    for name in ("taps", "success", "status", "taps_left", "replans", "observed_done"):
        np.testing.assert_array_equal(np.asarray(getattr(batch, name)), np.asarray(getattr(runs, name)), err_msg=name)
    assert int(runs.taps[5]) == 0 and int(runs.taps[2]) >= 1 and int(runs.taps[0]) >= 2
    err = np.asarray(goals) - np.asarray(runs.final_pose)
    within = (np.hypot(err[:, 0], err[:, 1]) <= 1e-3) & (np.abs(err[:, 2]) <= DEG)
    np.testing.assert_array_equal(np.asarray(runs.success), within)  # success is the simulator's pose
    assert np.all(np.asarray(runs.replans) <= np.maximum(np.asarray(runs.taps) - 1, 0))
    assert np.mean(within) >= 0.75


def test_contact_parameter_round_trip():
    """boundary_contact(contact_parameter(p, n)) gives back the contact of every outline
    (the closed-loop simulator's striker is placed from it)."""
    rng = np.random.default_rng(5)
    for body in (tj.rectangle(0.0762, 0.0762, 0.2051), tj.disk(0.048, 0.2455), tj.ellipse(0.05, 0.03, 0.3)):
        s = rng.uniform(0.0, 3.99, 12) if isinstance(body, tj.Polygon) else rng.uniform(-np.pi, np.pi, 12)
        p, n = body.boundary_contact(jnp.asarray(s))
        p2, n2 = body.boundary_contact(body.contact_parameter(p, n))
        np.testing.assert_allclose(np.asarray(p2), np.asarray(p), atol=1e-12)
        np.testing.assert_allclose(np.asarray(n2), np.asarray(n), atol=1e-12)
    # a square's vertex: the edge is the one whose normal is given
    sq = tj.rectangle(0.0762, 0.0762, 0.2051)
    for s in (1.0, 2.0, 3.0):
        p, n_after = sq.boundary_contact(jnp.asarray(s))
        _, n_before = sq.boundary_contact(jnp.asarray(s - 0.5))
        for n in (n_after, n_before):
            p2, n2 = sq.boundary_contact(sq.contact_parameter(p, n))
            np.testing.assert_allclose(np.asarray(p2), np.asarray(p), atol=1e-12)
            np.testing.assert_allclose(np.asarray(n2), np.asarray(n), atol=1e-12)


@pytest.mark.slow
def test_square_staircase_planner_lands_and_positions():
    """The square's planner (staircase taps, each solved on the square itself): its first
    tap, executed by the simulator's strike and slide, lands on the planned displacement;
    in the closed-loop simulator (the square's exact mechanics) with an error-free device
    every run reaches 1 mm / 1 deg, and success is the simulated pose's."""
    sq, surf = tj.rectangle(0.0762, 0.0762, 0.2051), tj.Surface(0.21, torque_scale=2.17)
    ball, model = tj.Striker.sphere(0.0293, 0.0127), tj.ContactModel(0.2, 0.76)
    dev = tj.Device(ball, 0.02, 10.0, tip_radius=0.0127)
    plan = tj.staircase_planner(sq, surf, dev, model)
    n = 3
    rng = np.random.default_rng(3)
    starts = np.column_stack([rng.uniform(-0.1, 0.1, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    ang = rng.uniform(-np.pi, np.pi, n)
    goals = starts + np.column_stack([0.01 * np.cos(ang), 0.01 * np.sin(ang), np.full(n, 10 * DEG)])
    runs = jax.jit(lambda s, g, k: tj.simulate_positioning_batch(plan, sq, surf, dev, s, g, k, contact_model=model,
                                                                 max_taps=6, lanes=2))(
        jnp.asarray(starts), jnp.asarray(goals), jax.random.split(jax.random.PRNGKey(0), n))
    # an error-free device executes the planned strike exactly (offset_tap with no
    # deviation: strike and slide of the square), so each first tap lands on its plan
    moved = np.asarray(runs.poses[:, 1] - runs.poses[:, 0])
    np.testing.assert_allclose(moved, np.asarray(runs.planned[:, 0]), atol=1e-6)
    assert np.all(np.isin(np.asarray(runs.taps_left[:, 0]), (1, 2)))
    err = goals - np.asarray(runs.final_pose)
    err[:, 2] = np.angle(np.exp(1j * err[:, 2]))
    within = (np.hypot(err[:, 0], err[:, 1]) <= 1e-3) & (np.abs(err[:, 2]) <= DEG)
    np.testing.assert_array_equal(np.asarray(runs.success), within)
    assert np.all(within) and np.all(np.asarray(runs.taps) <= 4), np.asarray(runs.taps)
