"""Rings and annuli: the slides whose instantaneous centre crosses a rim, integrated
exactly (against an independent reference), and the inverse that relies on them (round
trips through independent tight direct slides, 100 % convergence on held-out targets)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import integrate, special

import tapjax as tj

R = 0.03
RING = tj.ring(R, 0.1)
ANNULUS = tj.annulus(0.02, 0.06, 0.1)
MU, G = 0.25, 9.81


# ------------------------------------------------------------------ independent reference


def _ring_loads(q):
    """A thin ring's ``(f, t)`` at ``q = |v| / (R |omega|)`` from scipy's elliptic integrals
    (``(E - (1-m) K) / m = (1-m) R_D(0, 1, 1-m) / 3``)."""
    inside = q <= 1
    m = q * q if inside else 1.0 / (q * q)
    mc = 1.0 - m
    e = special.ellipe(m)
    ekc = mc * special.elliprd(0.0, 1.0, mc) / 3.0 if mc > 0 else 1.0
    return (2 / np.pi * q * ekc, 2 / np.pi * e) if inside else (2 / np.pi * e, 2 / np.pi * ekc / q)


def _ring_reference(torque_scale, psi0, rtol=1e-13):
    """``(X, Theta, psi_end)`` of the unit ring slide from ``(v, k omega) = (cos psi0, sin
    psi0)``: the reduced flow in ``s = ln(r0/r)`` (``dpsi/ds = h/p``, ``dx/ds = e^-2s cos
    psi / p``, ``dtheta/ds = e^-2s sin psi / (k p)``) by DOP853 at rtol 1e-13, stopped at
    the rim direction (``psi = pi/4`` for a ring, ``k = R``) by an event and restarted
    there, so that no step of the reference straddles the rim."""
    k, rim = R, np.pi / 4

    def rhs(s, y):
        c, sn = np.cos(y[0]), np.sin(y[0])
        f, t = _ring_loads(c / sn)
        a, b = MU * G * f, MU * G * torque_scale * t  # ring: k M R / I = 1
        p, h = a * c + b * sn, a * sn - b * c
        e = np.exp(-2 * s)
        return [h / p, e * c / p, e * sn / (k * p)]

    def at_rim(s, y):
        return y[0] - rim

    at_rim.terminal = True
    s0, y = 0.0, np.array([psi0, 0.0, 0.0])
    events = at_rim if abs(psi0 - rim) > 1e-12 else None
    while True:
        sol = integrate.solve_ivp(rhs, [s0, 40.0], y, method="DOP853", rtol=rtol, atol=1e-3 * rtol, events=events)
        if sol.status == 1:  # crossed the rim: restart exactly on it
            s0, y, events = sol.t_events[0][0], sol.y_events[0][0], None
            continue
        return sol.y[1, -1], sol.y[2, -1], sol.y[0, -1]


@jax.jit
def _ring_slides(twists, torque_scales):
    """Ring slides (``tapjax.slide`` at its default tolerance), one surface per twist:
    ``(displacement, duration, status)``; one compiled program serves every test here
    (8 twists)."""
    def one(tw, ts):
        r = tj.slide(RING, tj.Surface(MU, G, ts), tw)
        return r.displacement, r.duration, r.status

    return jax.vmap(one)(twists, torque_scales)


def test_ring_slides_across_and_onto_the_rim_agree_with_an_independent_reference():
    """At torque scale 3 the ratio q = v/(R omega) grows through 1 (the balance is
    negative at q = 1): slides started inside the rim cross it in finite time, where the
    loads have an infinite slope; at torque scale 1 the rim is the eigendirection (the
    ICR ends on the ring).  The slide meets the reference to about its tolerance
    in both regimes, started before, on and just after the rim."""
    rim = np.pi / 4
    for ts in (1.0, 3.0):  # the mechanics behind the cases: the balance at q = 1
        b = float(tj.balance(RING, tj.Surface(MU, G, ts), 1.0))
        assert (b < 0) if ts > 1 else abs(b) < 1e-12
    psis = np.array([rim + 0.3, rim + 0.05, rim + 1e-6, rim, rim - 1e-6, rim - 0.05, rim + 0.3, rim - 0.3])
    tss = np.array([3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 1.0, 1.0])
    tw = np.stack([np.cos(psis), 0 * psis, np.sin(psis) / R], 1)
    d, dur, st = map(np.asarray, _ring_slides(jnp.asarray(tw), jnp.asarray(tss)))
    assert np.all(st == 0) and np.all(dur > 0)
    for i, (p, ts) in enumerate(zip(psis, tss)):
        xr, thr, p_end = _ring_reference(ts, p)
        if ts == 3.0:
            assert p_end < rim - 0.5  # it ends near pure translation: the rim was crossed
        else:
            assert abs(p_end - rim) < 1e-6  # the ICR ends on the ring
        assert abs(d[i, 0] / xr - 1) < 2e-9, (p, ts, d[i, 0] / xr - 1)
        assert abs(d[i, 2] / thr - 1) < 2e-9, (p, ts, d[i, 2] / thr - 1)


def test_ring_slide_closed_forms_and_symmetries():
    """Pure translation and pure spin are constant decelerations (thesis Eqs. 2.26-2.27);
    displacements scale with |twist|^2 and follow the initial velocity; spin is odd."""
    w = np.array([0.3, 0.4, 12.0])
    tw = np.array([[0.6, -0.8, 0.0], [0.0, 0.0, -20.0], w, -2.0 * w, [0.0, 0.0, 0.0], w, w, w])
    ts = np.array([2.0, 2.0, 1.7, 1.7, 1.0, 1.0, 1.0, 1.0])
    d, dur, st = map(np.asarray, _ring_slides(jnp.asarray(tw), jnp.asarray(ts)))
    assert np.all(st == 0)
    np.testing.assert_allclose(d[0], [0.6 / (2 * MU * G), -0.8 / (2 * MU * G), 0.0], rtol=1e-13, atol=1e-16)
    assert dur[0] == pytest.approx(1.0 / (MU * G), rel=1e-13)
    inertia, abs_moment = float(RING.inertia), float(RING.abs_moment)
    assert d[1, 2] == pytest.approx(-inertia * 400.0 / (2 * MU * G * 2.0 * abs_moment), rel=1e-13)
    assert dur[1] == pytest.approx(inertia * 20.0 / (MU * G * 2.0 * abs_moment), rel=1e-13)
    assert np.max(np.abs(d[1, :2])) == 0.0
    np.testing.assert_allclose(d[3], -4.0 * d[2], rtol=1e-13)
    np.testing.assert_allclose(d[2, :2] / np.hypot(*d[2, :2]), [0.6, 0.8], rtol=1e-13)
    np.testing.assert_array_equal(d[4], 0.0)


# ------------------------------------------------------------------------------- inverse


def _targets(n, seed):
    """Held-out targets: |d| <= 0.5 m in any direction, |alpha| <= 10 rad, mu in [0.15, 0.4],
    torque scale in [1, 3]."""
    rng = np.random.default_rng(seed)
    d = rng.uniform(0.0, 0.5, n)
    a = rng.uniform(-np.pi, np.pi, n)
    th = rng.uniform(-10.0, 10.0, n)
    return np.stack([d * np.cos(a), d * np.sin(a), th], 1), rng.uniform(0.15, 0.4, n), rng.uniform(1.0, 3.0, n)


BODIES = {"ring": RING, "annulus": ANNULUS}


def _round_trip(body, targets, mu, torque_scale):
    """Solve a batch on one surface; check the flag, the solver's own residual and the
    round trip through independent tight direct slides.  Every call with a batch of the
    same size reuses one compiled solve; the direct slides are the single-twist program
    the other slide tests compile."""
    surface = tj.Surface(mu, G, torque_scale)
    res = tj.solve_slide(body, surface, jnp.asarray(targets))
    assert bool(jnp.all(res.converged)), (torque_scale, np.flatnonzero(~np.asarray(res.converged)))
    r = np.asarray(res.residual)
    assert np.all(np.hypot(r[:, 0], r[:, 1]) <= 1e-9 * (1 + np.hypot(*targets[:, :2].T)))
    assert np.all(np.abs(r[:, 2]) <= 1e-9 * (1 + np.abs(targets[:, 2])))
    for w, t in zip(np.asarray(res.twist0), targets):
        d = np.asarray(tj.slide(body, surface, jnp.asarray(w), 0.0, method="direct", rtol=1e-12).displacement)
        assert np.hypot(*(d[:2] - t[:2])) <= 1e-7
        assert abs(d[2] - t[2]) <= 1e-6
    return res


@pytest.mark.parametrize("name", ["ring", pytest.param("annulus", marks=pytest.mark.slow)])
def test_inverse_converges_and_round_trips_where_slides_cross_a_rim(name):
    """A small held-out set, weighted to the regime that failed (R |alpha| / d in
    [0.7, 1.1] at torque scales above 1, where the instantaneous centre crosses a rim),
    with the closed forms of pure rotation and pure translation."""
    body = BODIES[name]
    targets, mus, _ = _targets(16, seed=11)
    rng = np.random.default_rng(12)
    extent = float(body.extent)
    for i in range(10):
        d = np.hypot(*targets[i, :2])
        targets[i, 2] = np.sign(targets[i, 2]) * min(rng.uniform(0.7, 1.1) * d / extent, 10.0)
    targets[14] = [0.0, 0.0, -7.0]  # pure rotation
    targets[15] = [0.2, -0.3, 0.0]  # pure translation
    for j, ts in enumerate([1.5, 3.0]):
        sl = slice(8 * j, 8 * j + 8)
        res = _round_trip(body, targets[sl], float(mus[j]), ts)
    tw, mug = np.asarray(res.twist0), float(mus[1]) * G
    # pure rotation: I w^2 / 2 = mu g tau_s |alpha| int |r| dm;  pure translation: v^2 = 2 mu g d
    w_spin = -np.sqrt(2 * mug * 3.0 * float(body.abs_moment) * 7.0 / float(body.inertia))
    np.testing.assert_allclose(tw[6], [0.0, 0.0, w_spin], rtol=1e-9)
    np.testing.assert_allclose(tw[7], [0.2, -0.3, 0.0] / np.hypot(0.2, 0.3) * np.sqrt(2 * mug * np.hypot(0.2, 0.3)),
                               rtol=1e-12, atol=1e-15)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ring", "annulus"])
def test_inverse_converges_on_every_held_out_target(name):
    """100 % on held-out targets (mu and the torque scale drawn per batch of 8: 25 random
    surfaces with torque scales in [1, 3], then 1, 1.5, 2 and 3 exactly), each
    round-tripped through an independent tight direct slide."""
    targets, mus, tss = _targets(400, seed=21)
    tss[200:250], tss[250:300], tss[300:350], tss[350:] = 1.0, 1.5, 2.0, 3.0
    for j in range(50):
        sl = slice(8 * j, 8 * j + 8)
        _round_trip(BODIES[name], targets[sl], float(mus[8 * j]), float(tss[8 * j]))


@pytest.mark.slow
def test_ring_implicit_derivatives_match_finite_differences():
    target = jnp.array([0.2, 0.1, 6.0])  # R alpha / d ~ 0.8: the slide crosses the rim

    def solve(t, ts):
        return tj.solve_slide(RING, tj.Surface(MU, G, ts), t, rtol=1e-13, tol=1e-12).twist0

    jac_t, jac_ts = jax.jacfwd(solve, argnums=(0, 1))(target, 2.0)
    h = 1e-5
    fd = np.stack([(solve(target.at[i].add(h), 2.0) - solve(target.at[i].add(-h), 2.0)) / (2 * h) for i in range(3)], 1)
    assert np.max(np.abs(np.asarray(jac_t) - fd)) <= 1e-6 * np.max(np.abs(fd))
    fd_ts = (solve(target, 2.0 + h) - solve(target, 2.0 - h)) / (2 * h)
    np.testing.assert_allclose(np.asarray(jac_ts), fd_ts, rtol=1e-6, atol=1e-6 * np.max(np.abs(fd_ts)))
    g = jax.grad(lambda ts: solve(target, ts)[2])(2.0)
    assert abs(float(g) / float(fd_ts[2]) - 1) <= 1e-6
