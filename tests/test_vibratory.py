"""Vibratory manipulation (thesis Ch. 8): the exact 1-D tapping simulator against an
independent event-by-event reference in 40-digit arithmetic, its limiting cases, the
bouncing-ball return maps and the stability band, the Table 8.1 limiting cases against
independent quadrature, and repeated 2-D taps converging to the intermittent limit."""

import math
import os
from fractions import Fraction

import jax
import jax.numpy as jnp
import mpmath as mp
import numpy as np
import pytest

import tapjax as tj

# ----------------------------------------------------------------------------------------------
# an independent event-by-event reference (mpmath, 40 digits): scan the closed-form gap on a
# fine grid (sign changes of h, and of h' to catch a dip between samples), bisect the bracket


def _reference(A, w, V, phase, mu, e, g, n, gap0=0.0, u0=0.0, stick=0.0, dps=40):
    """Impacts ``(t, phase mod 2pi, u_before, u_after, x)`` of 1-D tapping, each found
    independently of tapjax: ``s(t) = V t + A sin(w t + phase)``, object decelerating at
    ``mu g`` while moving, Newton restitution ``e``, sticking (pushing) when the rebound
    is at most ``stick`` while the striker presses."""
    mp.mp.dps = dps
    A, w, V, phase, a, e = (mp.mpf(x) for x in (A, w, V, phase, mu * g, e))
    stick = mp.mpf(stick)

    def s(t):
        return V * t + A * mp.sin(w * t + phase)

    def sd(t):
        return V + A * w * mp.cos(w * t + phase)

    def sdd(t):
        return -A * w * w * mp.sin(w * t + phase)

    t, x, u = mp.mpf(0), s(0) + gap0, mp.mpf(u0)
    out = []
    contact = False
    period = 2 * mp.pi / w
    while len(out) < n:
        if contact:  # pushed until s'' = -a (s'' falling) or s' = 0 (falling)
            cands = []
            if a <= A * w * w:
                ps = mp.asin(a / (A * w * w))
                cands.append((((ps - (w * t + phase)) % (2 * mp.pi)) / w, False))
            if abs(V) <= A * w:
                pz = mp.acos(-V / (A * w))
                cands.append((((pz - (w * t + phase)) % (2 * mp.pi)) / w, True))
            if not cands:  # pushed for ever
                break
            dt, stops = min(cands)
            t1 = t + dt
            x = x + s(t1) - s(t)
            u = mp.mpf(0) if stops else sd(t1)
            t, contact = t1, False
            t0, x0, u0_ = t, x, u
            first = t + period * mp.mpf("1e-12")
        else:
            t0, x0, u0_ = t, x, u
            first = t + period * mp.mpf("1e-25")
        ts = t0 + u0_ / a

        def xo(tt, t0=t0, x0=x0, u0_=u0_, ts=ts):
            tc = min(tt, ts) - t0
            return x0 + u0_ * tc - a * tc * tc / 2

        def xod(tt, t0=t0, u0_=u0_, ts=ts):
            return u0_ - a * (min(tt, ts) - t0)

        def h(tt):
            return xo(tt) - s(tt)

        def hd(tt):
            return xod(tt) - sd(tt)

        def bisect(lo, hi, f):
            for _ in range(int(dps * 3.5) + 10):
                mid = (lo + hi) / 2
                if f(mid) > 0:
                    lo = mid
                else:
                    hi = mid
            return (lo + hi) / 2

        step = period / 200
        lo = first
        root = t0 if (h(t0) <= 0 and hd(t0) < 0) else None  # struck at once
        assert root is not None or h(lo) >= 0
        for _ in range(10 ** 6 if root is None else 0):
            hi = lo + step
            if h(hi) <= 0:
                root = bisect(lo, hi, h)
                break
            if hd(lo) < 0 < hd(hi):  # a minimum inside: is the gap closed there?
                tm = bisect(lo, hi, lambda tt: -hd(tt))
                if h(tm) <= 0:
                    root = bisect(lo, tm, h)
                    break
            lo = hi
        assert root is not None
        ub, sv = xod(root), sd(root)
        ua = sv + e * (sv - ub)
        out.append((root, (w * root + phase) % (2 * mp.pi), ub, ua, xo(root)))
        t, x = root, xo(root)
        if e * (sv - ub) <= stick and -a - sdd(root) < 0:
            contact, u = True, sv
        else:
            u = ua
    return np.array([[float(v) for v in row] for row in out])


@pytest.mark.slow  # (default-run time budget; .ci/run runs the slow step)
def test_the_reference_itself_matches_an_exact_rational_sequence():
    """The reference's kinematics against exact rationals: with ``A = 0`` (a constant-
    velocity striker) an object struck from rest is struck again before it stops
    (``2 (u+ - V) / a`` later, arriving at ``2V - u+``): every event is rational."""
    V, mu, g, e = Fraction(1, 2), Fraction(1, 4), Fraction(981, 100), Fraction(4, 5)
    a = mu * g
    t, x, u, rows = Fraction(0), Fraction(0), Fraction(0), []
    for _ in range(6):
        ua = V + e * (V - u)
        rows.append((t, u, ua, x))
        tau = 2 * (ua - V) / a
        t, x, u = t + tau, x + V * tau, ua - a * tau
    ref = _reference(0.0, 1.0, float(V), 0.0, float(mu), float(e), float(g), 6)
    exact = np.array([[float(c) for c in r] for r in rows])
    np.testing.assert_allclose(ref[:, [0, 2, 3, 4]], exact, rtol=1e-15, atol=1e-15)
    # and the simulator (the striker's velocity is constant: its phase plays no role)
    sim = tj.simulate_tapping(tj.StrikerMotion(0.0, 1.0, float(V)), float(mu), float(e), g=float(g), n_impacts=6)
    got = np.stack([sim.impact_time, sim.velocity_before, sim.velocity_after, sim.impact_position], 1)
    np.testing.assert_allclose(got, exact, rtol=1e-14, atol=1e-15)


@pytest.fixture(scope="module")
def one_impact():
    """One compiled, vmapped simulator (the next impact from a given state), shared."""

    def one(A, w, V, ph, mu, e, gap0, u0):
        return tj.simulate_tapping(tj.StrikerMotion(A, w, V, ph), mu, e, n_impacts=1, gap0=gap0, velocity0=u0)

    return jax.jit(jax.vmap(one))


def _random_cases(n, seed, gamma=(0.4, 2.5), v_rel=(0.3, 3.0)):
    rng = np.random.default_rng(seed)
    w = rng.uniform(20, 80, n)
    mu = rng.uniform(0.1, 0.5, n)
    e = rng.uniform(0.3, 0.9, n)
    a = mu * 9.81
    # Gamma = A w^2 / (mu g): sticking, period one, period doubling, chaos; v_rel = V / V*
    # (V* = pi mu g / w: below ~1 the object stops between impacts, intermittent tapping)
    A = rng.uniform(*gamma, n) * a / w ** 2
    V = rng.uniform(*v_rel, n) * math.pi * a / w
    ph = rng.uniform(0, 2 * math.pi, n)
    gap0 = rng.uniform(0, 2, n) * A
    u0 = rng.uniform(0, 1, n) * V
    return A, w, V, ph, mu, e, gap0, u0


def _stick(A, w, V, mu):
    return 1e-7 * (A * w + V + mu * 9.81 / w)  # the simulator's default stick_speed


def test_every_event_matches_the_independent_reference(one_impact):
    """Event by event over random striker motions (chaotic ones included): from each
    reference impact, the simulator's next impact agrees with the reference's to 1e-12
    (time in units of 1/omega, velocities of A omega + V)."""
    cases = _random_cases(5, 11)
    starts, want = [], []
    for i in range(5):
        A, w, V, ph, mu, e, gap0, u0 = (float(c[i]) for c in cases)
        ref = _reference(A, w, V, ph, mu, e, 9.81, 9, gap0=gap0, u0=u0, stick=_stick(A, w, V, mu))
        for k in range(len(ref) - 1):
            if e * (ref[k, 3] - ref[k, 2]) / (1 + e) <= _stick(A, w, V, mu):
                continue  # a contact follows: not a free start
            starts.append((A, w, V, ref[k, 1], mu, e, 0.0, ref[k, 3]))
            want.append((ref[k + 1, 0] - ref[k, 0], ref[k + 1, 2], ref[k + 1, 3], ref[k + 1, 4] - ref[k, 4],
                         A * w + V, w))
    starts, want = np.array(starts), np.array(want)
    r = one_impact(*(jnp.asarray(c) for c in starts.T))
    assert bool(jnp.all(r.converged)) and len(starts) >= 30
    vs, w = want[:, 4], want[:, 5]
    x0 = starts[:, 0] * np.sin(starts[:, 3])  # the simulator starts at s(0) = A sin(phase)
    np.testing.assert_array_less(np.abs(np.asarray(r.impact_time[:, 0]) - want[:, 0]) * w, 1e-12)
    np.testing.assert_array_less(np.abs(np.asarray(r.velocity_before[:, 0]) - want[:, 1]) / vs, 1e-12)
    np.testing.assert_array_less(np.abs(np.asarray(r.velocity_after[:, 0]) - want[:, 2]) / vs, 1e-12)
    np.testing.assert_array_less(np.abs(np.asarray(r.impact_position[:, 0]) - x0 - want[:, 3]) * w / vs, 1e-12)


@pytest.mark.slow  # (default-run time budget; .ci/run runs the slow step)
def test_whole_runs_match_the_reference_where_the_motion_is_not_chaotic(one_impact):
    """24 impacts, random motions with Gamma < 1 (no period doubling): whole trajectories
    (including sticking and pushing) agree with the reference to 1e-12."""

    @jax.jit
    @jax.vmap
    def run(A, w, V, ph, mu, e, gap0, u0):
        return tj.simulate_tapping(tj.StrikerMotion(A, w, V, ph), mu, e, n_impacts=24, gap0=gap0, velocity0=u0)

    cases = _random_cases(4, 7, gamma=(0.3, 1.0), v_rel=(1.0, 3.0))
    r = run(*(jnp.asarray(c) for c in cases))
    assert bool(jnp.all(r.converged))
    for i in range(4):
        A, w, V, ph, mu, e, gap0, u0 = (float(c[i]) for c in cases)
        ref = _reference(A, w, V, ph, mu, e, 9.81, 24, gap0=gap0, u0=u0, stick=_stick(A, w, V, mu))
        m = len(ref)
        assert int(r.count[i]) == m
        tscale, vscale = 1.0 / w, A * w + V
        got = np.stack([np.asarray(r.impact_time[i]), np.asarray(r.impact_phase[i]), np.asarray(r.velocity_before[i]),
                        np.asarray(r.velocity_after[i]), np.asarray(r.impact_position[i])], 1)[:m]
        err_t = np.max(np.abs(got[:, 0] - ref[:, 0])) / tscale
        dph = np.abs(got[:, 1] - ref[:, 1])
        err_ph = np.max(np.minimum(dph, 2 * math.pi - dph))
        err_v = np.max(np.abs(got[:, 2:4] - ref[:, 2:4])) / vscale
        err_x = np.max(np.abs(got[:, 4] - ref[:, 4])) / (vscale / w)
        assert max(err_t, err_ph, err_v, err_x) <= 1e-12, (i, err_t, err_ph, err_v, err_x)


# ----------------------------------------------------------------------------------------------
# bouncing-ball equivalence and the stability band


def test_band_closed_forms_and_the_printed_example():
    e, mu, w = 0.8, 0.25, 2 * math.pi * 5
    a_min, a_max = tj.stable_tapping_band(e, mu, w)
    g = mu * 9.81
    # the thesis's example: A > 0.856 / omega^2 (its Eq. 8.8 lost the pi in extraction)
    assert float(a_min) * w ** 2 == pytest.approx(0.856, abs=5e-4)
    # the band's edges are where the high-bounce Jacobian's eigenvalues reach +1 and -1
    for amp, edge in ((float(a_min) * (1 + 1e-9), 1.0), (float(a_max), -1.0)):
        lam = np.linalg.eigvals(np.asarray(tj.return_map_jacobian(amp, w, e, g)))
        assert np.min(np.abs(lam - edge)) < 1e-3  # at the saddle-node 1 - O(sqrt(A - A_min))
    inside = 0.5 * (float(a_min) + float(a_max))
    assert np.max(np.abs(np.linalg.eigvals(np.asarray(tj.return_map_jacobian(inside, w, e, g))))) < 1
    # the fixed point is one of the map, in both mechanics
    fp = tj.fixed_point(inside, w, e, g)
    ph, v = tj.holmes_map(fp.phase, fp.velocity, inside, w, e, g)
    assert float(ph) == pytest.approx(float(fp.phase), abs=1e-12) and float(v) == pytest.approx(float(fp.velocity))
    ph, v, st = tj.exact_map(fp.phase, fp.velocity, inside, w, e, g)
    assert int(st) == tj.RESULTS.converged
    assert float(ph) == pytest.approx(float(fp.phase), abs=1e-12) and float(v) == pytest.approx(float(fp.velocity))


@pytest.mark.slow  # ~20 s: jacfwd through the simulator, bisected
def test_exact_period_doubling_matches_its_closed_form():
    """Bisection on the eigenvalues of jacfwd(exact map) against the known exact-mechanics
    bound Gamma^2 = (pi (1-e)/(1+e))^2 + (2 (1 + e^2) / (1 + e)^2)^2 (det J = e^2)."""
    e, mu, w = 0.8, 0.25, 2 * math.pi * 5
    g = mu * 9.81
    _, a_max = tj.stable_tapping_band(e, mu, w, method="exact", tol=1e-9)
    r = math.pi * (1 - e) / (1 + e)
    want = g / w ** 2 * math.sqrt(r * r + (2 * (1 + e * e) / (1 + e) ** 2) ** 2)
    assert float(a_max) == pytest.approx(want, rel=1e-7)
    jac = np.asarray(tj.return_map_jacobian(0.9 * want, w, e, g, method="exact"))
    assert np.linalg.det(jac) == pytest.approx(e * e, rel=1e-9)


def test_band_by_direct_simulation():
    """Fig. 8.4 by simulation, 2 % either side of each edge of the exact band: below it the
    object ends against the striker (pushed), inside it the motion is period one, above
    it period two.  The striker's mean speed is 3 v* so the object never stops."""
    e, mu = 0.8, 0.25
    w = jnp.array([2 * math.pi * 3, 2 * math.pi * 11])
    a_min, _ = tj.stable_tapping_band(e, mu, w)
    r = math.pi * (1 - e) / (1 + e)
    a_max = mu * 9.81 / w ** 2 * math.sqrt(r * r + (2 * (1 + e * e) / (1 + e) ** 2) ** 2)
    amps = jnp.stack([0.98 * a_min, 1.02 * a_min, 0.98 * a_max, 1.02 * a_max], 1).ravel()
    ws = jnp.repeat(w, 4)
    vstar = tj.continuous_tapping_speed(mu, ws)

    @jax.jit
    @jax.vmap
    def run(A, w, v):
        # launched from the (1,1) fixed point (phase 0 where it does not exist), 0.1 % off
        fp_phase = jnp.arccos(jnp.clip((1 - e) * v / ((1 + e) * A * w), -1, 1))
        st = tj.StrikerMotion(A, w, 3 * v, fp_phase)
        u0 = 3 * v + 1.001 * v  # the ball's velocity is relative to the frame moving at V
        return tj.periodicity(tj.simulate_tapping(st, mu, e, n_impacts=400, velocity0=u0), tail=16)

    got = np.asarray(run(amps, ws, vstar)).reshape(2, 4)
    np.testing.assert_array_equal(got, [[0, 1, 1, 2], [0, 1, 1, 2]])


# ----------------------------------------------------------------------------------------------
# Table 8.1: the limiting cases against an independent quadrature of the friction loads


def _ring_loads(q, n=4096):
    """Force and torque per unit mass and mu g of a thin ring of radius 1 sliding at
    (v, omega) = (q, 1): the periodic trapezoid rule (exponentially accurate off q = 1)."""
    phi = (np.arange(n) + 0.5) * 2 * np.pi / n
    ux, uy = q - np.sin(phi), np.cos(phi)
    nrm = np.hypot(ux, uy)
    return np.mean(ux / nrm), np.mean((np.cos(phi) * uy - np.sin(phi) * ux) / nrm)


def _disk_loads(q, m=48):
    """The uniform unit disk as rings of radius rho (weight 2 rho), Gauss-Legendre on each
    side of the instantaneous centre's radius rho = q."""
    x, w = np.polynomial.legendre.leggauss(m)
    f = t = 0.0
    for a, b in ((0.0, min(q, 1.0)), (min(q, 1.0), 1.0)):
        if b <= a:
            continue
        rho = 0.5 * (b - a) * x + 0.5 * (a + b)
        for r, wt in zip(rho, 0.5 * (b - a) * w):
            fr, tr = _ring_loads(q / r, 512)
            f, t = f + wt * 2 * r * fr, t + wt * 2 * r * r * tr
    return f, t


def _independent_table(loads, inertia, R=0.05, mu_r=0.25):
    from scipy.optimize import brentq

    target = mu_r / math.sqrt(1 + mu_r ** 2)  # T / (F R)
    # q = v / (R omega); T/F in units of R; ratio omega / v = 1 / (q R)
    cont_q = brentq(lambda q: loads(q)[1] / loads(q)[0] - target, 0.05, 20, xtol=1e-13)
    eig_q = brentq(lambda q: loads(q)[1] / (inertia * loads(q)[0]) - 1 / q, 0.2, 0.99, xtol=1e-13) if inertia < 1 \
        else 1.0
    cone = mu_r / (inertia * R * math.sqrt(1 + mu_r ** 2))
    return 1 / (cont_q * R), cone, 1 / (eig_q * R)


@pytest.mark.slow  # (default-run time budget; .ci/run runs the slow step)
def test_table_8_1_against_independent_quadrature():
    s = tj.Surface(0.25)
    disk, ring = tj.limiting_cases(tj.disk(0.05, 1.0), s, 0.25), tj.limiting_cases(tj.ring(0.05, 1.0), s, 0.25)
    for lc, loads, inertia in ((disk, _disk_loads, 0.5), (ring, _ring_loads, 1.0)):
        cont, cone, eig = _independent_table(loads, inertia)
        assert float(lc.continuous_ratio) == pytest.approx(cont, rel=1e-6)
        assert float(lc.cone_ratio) == pytest.approx(cone, rel=1e-12)
        assert float(lc.eigen_ratio) == pytest.approx(eig, rel=1e-6)
        # Fig. 8.9 / Sec. 8.4: the alignment lies below the eigendirection for both
        assert float(lc.cone_ratio) < float(lc.continuous_ratio) < float(lc.eigen_ratio) and not bool(lc.closed)
    # the thesis's printed disk eigendirection 30.798 is off by 0.55 %: not a rounding
    assert abs(float(disk.eigen_ratio) - 30.798) / 30.798 > 4e-3


def _independent_slide_ratio(loads, inertia, ratio0, R=0.05):
    """x_f / theta_f of the reduced slide (v, omega) from omega0/v0 = ratio0, integrated
    with scipy from the quadrature loads (independent of tapjax's closed forms)."""
    from scipy.integrate import solve_ivp

    k = math.sqrt(inertia) * R  # radius of gyration

    def rhs(_, y):
        v, w = max(y[0], 0.0), max(y[1], 0.0)
        q = v / (R * w) if w > 0 else 1e6
        f, t = loads(q)
        return [-f, -t * R / (inertia * R * R), v, w]

    stop = lambda _, y: math.hypot(y[0], k * y[1]) - 1e-7  # noqa: E731
    stop.terminal = True
    sol = solve_ivp(rhs, [0, 10], [1.0, ratio0, 0, 0], rtol=1e-10, atol=1e-13, events=stop)
    return sol.y[2, -1] / sol.y[3, -1]


@pytest.mark.slow
def test_intermittent_cor_against_an_independent_slide():
    s = tj.Surface(0.25)
    for body, loads, inertia in ((tj.disk(0.05, 1.0), _disk_loads, 0.5), (tj.ring(0.05, 1.0), _ring_loads, 1.0)):
        lc = tj.limiting_cases(body, s, 0.25)
        want = _independent_slide_ratio(loads, inertia, float(lc.cone_ratio))
        assert float(lc.intermittent_cor) == pytest.approx(want, rel=1e-4)
        # below the eigendirection the ratio grows during the slide: the net COR is closer
        # than the instantaneous one (the printed ring value 0.208 > 0.206 cannot be)
        assert float(lc.intermittent_cor) < float(lc.cone_cor)


@pytest.mark.slow  # (default-run time budget; .ci/run runs the slow step)
def test_intermittent_cor_below_the_cone_cor_and_the_1d_limits():
    s = tj.Surface(0.25)
    for body in (tj.disk(0.05, 1.0), tj.ring(0.05, 1.0)):
        lc = tj.limiting_cases(body, s, 0.25)
        assert float(lc.continuous_cor) < float(lc.intermittent_cor) < float(lc.cone_cor)
    # Eqs. 8.1-8.4 against a slide: one tap of v0 = sqrt(2 mu g d / n) slides d / n in t_tap
    it = tj.intermittent_tapping(0.3, 4, 0.25)
    r = tj.slide(tj.disk(0.05, 0.1), s, jnp.array([float(it.v0), 0.0, 0.0]))
    assert float(r.displacement[0]) == pytest.approx(0.3 / 4, rel=1e-9)
    assert float(r.duration) == pytest.approx(float(it.tap_time), rel=1e-9)
    many = tj.intermittent_tapping(0.3, jnp.array([1.0, 100.0, 1e4]), 0.25)
    assert np.all(np.diff(np.asarray(many.average_velocity)) < 0)
    assert float(many.average_velocity[2]) == pytest.approx(math.sqrt(0.25 * 9.81 * 0.3 / 2e4))


def test_bad_input_names_the_parameter():
    with pytest.raises(ValueError, match="amplitude"):
        tj.StrikerMotion(-1.0, 10.0, 0.1)
    with pytest.raises(ValueError, match="omega"):
        tj.StrikerMotion(1e-3, 0.0, 0.1)
    st = tj.StrikerMotion(1e-3, 30.0, 0.1)
    with pytest.raises(ValueError, match="e "):
        tj.stable_tapping_band(1.0, 0.25, 30.0)
    with pytest.raises(ValueError, match="e must be"):
        tj.simulate_tapping(st, 0.25, 1.5)
    with pytest.raises(ValueError, match="mu"):
        tj.simulate_tapping(st, -0.1, 0.5)
    with pytest.raises(ValueError, match="n_impacts"):
        tj.simulate_tapping(st, 0.25, 0.5, n_impacts=0)
    with pytest.raises(ValueError, match="mu_r"):
        tj.limiting_cases(tj.disk(0.05, 1.0), tj.Surface(0.25), -0.1)
    with pytest.raises(TypeError, match="axisymmetric"):
        tj.limiting_cases(tj.rectangle(0.1, 0.1, 1.0), tj.Surface(0.25), 0.25)


def test_forward_derivatives_of_the_steady_state_match_finite_differences():
    """Period-one tapping: jacfwd through the event-driven simulation of the steady impact
    speed and of the drift (average velocity) w.r.t. (A, omega, V) against central
    differences; the drift tends to the striker's mean speed (d/dV -> 1)."""
    e, mu = 0.8, 0.25

    def steady(p):
        A, w, V = p[0], p[1], p[2]
        st = tj.StrikerMotion(A, w, V, 0.3)
        r = tj.simulate_tapping(st, mu, e, n_impacts=24, velocity0=V + math.pi * mu * 9.81 / w)
        return jnp.stack([r.approach_speed[-1], tj.drift_velocity(r, 4)])

    w = 2 * math.pi * 5
    a_min, a_max = tj.stable_tapping_band(e, mu, w)
    p0 = jnp.array([0.5 * (float(a_min) + float(a_max)), w, 3 * tj.continuous_tapping_speed(mu, w)])
    f = jax.jit(steady)
    jac = np.asarray(jax.jit(jax.jacfwd(steady))(p0))
    h = np.array([1e-7, 1e-5, 1e-6])
    fd = np.stack([(np.asarray(f(p0.at[i].add(h[i]))) - np.asarray(f(p0.at[i].add(-h[i])))) / (2 * h[i])
                   for i in range(3)], 1)
    np.testing.assert_allclose(jac[0], fd[0], rtol=1e-5, atol=1e-6 * np.abs(fd[0]).max())
    np.testing.assert_allclose(jac[1], fd[1], rtol=1e-5, atol=1e-6)
    # the drift is the striker's mean speed once the motion is periodic (a transient remains)
    assert float(f(p0)[1]) == pytest.approx(float(p0[2]), rel=1e-3) and jac[1, 2] == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("kind", ["disk", pytest.param("ring", marks=pytest.mark.slow)])
def test_repeated_small_taps_converge_to_the_intermittent_limiting_cor(kind):
    """Sec. 8.2, Fig. 8.6: identical sliding rim taps on a disk or a ring (impulse on the
    friction-cone edge) compose to a rotation about one fixed point; as the tap shrinks its
    distance tends to limiting_cases(...).intermittent_cor, with the excess
    theta/2 / sin(theta/2) - 1 that trajectory scaling predicts (x_f / theta_f independent
    of the tap size)."""
    body, surface = (tj.disk if kind == "disk" else tj.ring)(0.05, 1.0), tj.Surface(0.25)
    striker, model = tj.Striker.fixed(), tj.ContactModel(0.25, 0.5)
    taps = 4

    @jax.jit
    def run(speeds):  # one compilation for both
        taps_ = jax.vmap(lambda v: tj.repeated_taps(body, surface, striker, model, contact=jnp.array([0.0, -0.05]),
                                                    normal=jnp.array([0.0, 1.0]), speed=v, incidence=1.0,
                                                    taps=taps))(speeds)
        return taps_, tj.limiting_cases(body, surface, 0.25).intermittent_cor

    r, ic = run(jnp.array([0.3, 0.1, 0.03]))
    ic = float(ic)
    assert np.all(np.asarray(r.status) == tj.RESULTS.converged) and r.poses.shape == (3, taps + 1, 3)
    poses = np.asarray(r.poses)
    # identical taps: the same displacement in each tap's starting body frame
    d = np.diff(poses, axis=1)
    th0 = poses[:, :-1, 2]
    local = np.stack([np.cos(th0) * d[..., 0] + np.sin(th0) * d[..., 1],
                      -np.sin(th0) * d[..., 0] + np.cos(th0) * d[..., 1], d[..., 2]], -1)
    np.testing.assert_allclose(local, np.broadcast_to(local[:, :1], local.shape), rtol=1e-9, atol=1e-13)
    # the centres lie on one circle about the net COR of the sequence
    cor = np.asarray(r.net_cor)
    np.testing.assert_allclose(np.asarray(r.per_tap_cor), np.broadcast_to(cor[:, None], (3, taps)), rtol=1e-9)
    theta = np.abs(d[:, 0, 2])
    np.testing.assert_allclose(cor, ic * (theta / 2) / np.sin(theta / 2), rtol=1e-7)
    err = cor / ic - 1
    assert np.all(err > 0) and np.all(np.diff(err) < 0) and err[-1] < 1e-5


def test_repeated_taps_bad_input():
    with pytest.raises(ValueError, match="taps"):
        tj.repeated_taps(tj.disk(0.05, 1.0), tj.Surface(0.25), tj.Striker.fixed(), tj.ContactModel(0.25, 0.5),
                         contact=jnp.array([0.0, -0.05]), normal=jnp.array([0.0, 1.0]), speed=0.1, incidence=1.0,
                         taps=0)


# ------------------------------------------------ batches with lane refilling


def _random_strikers(n, seed):
    rng = np.random.default_rng(seed)
    mu, e = rng.uniform(0.1, 0.5, n), rng.uniform(0.3, 0.9, n)
    w = rng.uniform(20, 80, n)
    A = rng.uniform(0.4, 2.0, n) * mu * 9.81 / w**2
    V = rng.uniform(1.0, 3.0, n) * math.pi * mu * 9.81 / w
    return A, w, V, rng.uniform(0, 2 * math.pi, n), mu, e


def test_batch_equals_single_simulations_for_any_lanes_and_order():
    n, impacts = 10, 12
    A, w, V, ph, mu, e = _random_strikers(n, 7)
    singles = [tj.simulate_tapping(tj.StrikerMotion(A[i], w[i], V[i], ph[i]), mu[i], e[i], n_impacts=impacts,
                                   velocity0=V[i]) for i in range(n)]
    steps = np.array([int(s.steps) for s in singles])
    assert steps.max() > 1.5 * steps.min()  # uneven work: what the refilling is for
    order = np.random.default_rng(1).permutation(n)
    for lanes, idx in ((3, np.arange(n)), (n, order)):
        strikers = jax.vmap(tj.StrikerMotion)(*(jnp.asarray(x[idx]) for x in (A, w, V, ph)))
        got = tj.simulate_tapping_batch(strikers, mu[idx], e[idx], n_impacts=impacts, velocity0=V[idx], lanes=lanes)
        for k, i in enumerate(idx):
            for name in ("impact_time", "velocity_after", "impact_position", "time", "position", "count", "steps",
                         "status", "in_contact"):
                a, b = np.asarray(getattr(got, name))[k], np.asarray(getattr(singles[i], name))
                np.testing.assert_array_equal(a, b, err_msg=f"{name}, lanes {lanes}")  # the same bits


def test_batch_flags_traced_bad_input_and_names_concrete_bad_input():
    A, w, V, ph, mu, e = _random_strikers(4, 3)
    e_bad = e.copy()
    e_bad[2] = 1.5
    strikers = jax.vmap(tj.StrikerMotion)(*(jnp.asarray(x) for x in (A, w, V, ph)))
    with pytest.raises(ValueError, match=r"e must be in \[0, 1\]; simulation 2"):
        tj.simulate_tapping_batch(strikers, mu, e_bad, n_impacts=5)
    with pytest.raises(ValueError, match="mu must be a scalar or of shape"):
        tj.simulate_tapping_batch(strikers, mu[:3], e, n_impacts=5)
    with pytest.raises(ValueError, match="lanes"):
        tj.simulate_tapping_batch(strikers, mu, e, n_impacts=5, lanes=0)
    with pytest.raises(TypeError, match="StrikerMotion"):
        tj.simulate_tapping_batch((A, w, V), mu, e, n_impacts=5)
    run = jax.jit(lambda s, m, ee: tj.simulate_tapping_batch(s, m, ee, n_impacts=5, lanes=2))
    r = run(strikers, jnp.asarray(mu), jnp.asarray(e_bad))
    status = np.asarray(r.status)
    assert status[2] == tj.RESULTS.invalid_input and np.all(np.isnan(np.asarray(r.impact_time)[2]))
    assert np.all(status[[0, 1, 3]] == tj.RESULTS.converged)


@pytest.mark.slow
def test_batch_split_over_two_devices_gives_the_same_bits():
    """A fresh 2-device process: the batch split over both devices (one refilling loop
    each, padded to an even count) equals the 1-device batch bit for bit."""
    import subprocess
    import sys
    import textwrap

    code = textwrap.dedent("""
        import jax
        jax.config.update("jax_enable_x64", True)
        import jax.numpy as jnp, numpy as np, tapjax as tj
        assert len(jax.local_devices()) == 2
        rng = np.random.default_rng(5)
        n = 9
        mu, e = rng.uniform(0.1, 0.5, n), rng.uniform(0.3, 0.9, n)
        w = rng.uniform(20, 80, n)
        A = rng.uniform(0.4, 2.0, n) * mu * 9.81 / w**2
        V = rng.uniform(1.0, 3.0, n) * np.pi * mu * 9.81 / w
        st = jax.vmap(tj.StrikerMotion)(jnp.asarray(A), jnp.asarray(w), jnp.asarray(V), jnp.zeros(n))
        two = tj.simulate_tapping_batch(st, mu, e, n_impacts=8, velocity0=V, lanes=2)
        one = tj.simulate_tapping_batch(st, mu, e, n_impacts=8, velocity0=V, lanes=2, devices=jax.local_devices()[:1])
        for a, b in zip(jax.tree_util.tree_leaves(two), jax.tree_util.tree_leaves(one)):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
        print("ok")
    """)
    env = dict(os.environ, JAX_NUM_CPU_DEVICES="2")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0 and "ok" in out.stdout, out.stderr[-2000:]
