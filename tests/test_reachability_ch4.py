"""Thesis Ch. 4: the reachable displacement cone, its backprojection, the two-tap region
(Fig. 4.1), the local two-tap set (Fig. 4.2, STLC), the spiral staircase (Eq. 4.1,
Figs. 4.6-4.9), and one-tap reachability of a square (section 4.2).

Default tests use cones built by hand (a unit-speed law linear in the ratio, so that
the cone's interpolation is exact): the geometry against the closed forms re-derived
in the modules' docstrings.  The physics compiles slides and carries the ``slow`` marker: the
experiment's quick run (backprojected starts of the thesis set-up tapped with tapjax.tap
onto the goal, the closest subgoal inside the two-tap region, staircase plans of the
square executed by solve_slide + slide), and the square's one-tap reachability round
trip and flags."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import tapjax as tj

C = 12.0  # rad/m
S0 = 0.6  # m/s per sqrt(m) of a pure translation


def _cone(speed_min=0.1, speed_max=0.6):
    ratios = jnp.linspace(0.0, C, 9)
    unit = S0 * (1.0 + 0.5 * ratios / C)  # linear: the interpolation is exact
    return tj.ReachableCone(jnp.asarray(C), jnp.asarray(C), ratios, unit, 0.0 * ratios, jnp.asarray(speed_min),
                            jnp.asarray(speed_max), jnp.asarray(0))


def _inside(x, theta, vmin, vmax):
    r = abs(theta) / x
    s1 = S0 * (1.0 + 0.5 * r / C)
    return r <= C and (vmin / s1) ** 2 <= x <= (vmax / s1) ** 2


def test_cone_contains_and_backprojection_is_the_reflection():
    cone = _cone()
    rng = np.random.default_rng(0)
    x = rng.uniform(0.001, 1.2, 400)
    th = rng.uniform(-1.5, 1.5, 400) * C * x
    phi = rng.uniform(-math.pi, math.pi, 400)
    d = np.stack([x * np.cos(phi), x * np.sin(phi), th], 1)
    got = np.asarray(jax.jit(lambda c, d: c.contains(d))(cone, jnp.asarray(d)))
    want = np.array([_inside(a, b, 0.1, 0.6) for a, b in zip(x, th)])
    assert got.tolist() == want.tolist()
    assert 0.2 < want.mean() < 0.8
    # the backprojection of a goal is the cone reflected through it, and (the cone being
    # symmetric) the same as the cone of the opposite direction (section 4.1)
    goal = np.stack([rng.uniform(-1, 1, 400), rng.uniform(-1, 1, 400), rng.uniform(-0.5, 0.5, 400)], 1)
    small = np.abs(th) < 2.5  # rotations that stay in [-pi, pi) after wrapping
    backprojects = jax.jit(jax.vmap(lambda s, g: cone.backprojects(s, g)))
    back = np.asarray(backprojects(jnp.asarray(goal - d), jnp.asarray(goal)))
    ahead = np.asarray(backprojects(jnp.asarray(goal + d), jnp.asarray(goal)))
    assert back[small].tolist() == want[small].tolist() == ahead[small].tolist()
    lo, hi = jax.jit(lambda c, r: c.translation_range(r))(cone, jnp.asarray([0.0, C, 1.01 * C]))
    np.testing.assert_allclose(np.asarray(lo[:2]), [(0.1 / S0) ** 2, (0.1 / (1.5 * S0)) ** 2], rtol=1e-12)
    assert math.isnan(float(hi[2]))


def test_two_tap_region_is_the_cone_intersected_with_the_backprojection():
    # without speed limits the region is {|theta1| <= c |x1|, |A - theta1| <= c |D - x1|}
    # (Fig. 4.1), never empty: every configuration is reachable in two taps
    cone = _cone(0.0, 1e6)
    x1 = jnp.linspace(-0.5, 1.0, 151)
    t1 = jnp.linspace(-3.0, 3.0, 121)
    rng = np.random.default_rng(1)
    region = jax.jit(tj.two_tap_region)
    for D, A in zip(rng.uniform(0.01, 0.5, 5), rng.uniform(-3.0, 3.0, 5)):
        reg = np.asarray(region(cone, jnp.array([D * 0.6, D * 0.8, A]), x1, t1))
        X, T = np.meshgrid(np.asarray(x1), np.asarray(t1), indexing="ij")
        want = (np.abs(T) <= C * np.abs(X)) & (np.abs(A - T) <= C * np.abs(D - X)) & (X != 0) & (X != D)
        margin = (np.abs(np.abs(T) - C * np.abs(X)) > 1e-9) & (np.abs(np.abs(A - T) - C * np.abs(D - X)) > 1e-9)
        assert reg[margin].tolist() == want[margin].tolist()
        assert reg.any()


def test_local_two_tap_set_is_stlc_without_a_minimum_tap():
    # Fig. 4.2: +a then -b inside |x| <= eps reaches {|x| < eps, |theta| <= c (2 eps - |x|)},
    # which holds the neighbourhood |x| < eps, |theta| <= c eps, for every eps
    cone = _cone(0.0, 1e6)
    local = jax.jit(lambda c, e, x, t: tj.local_two_tap_set(c, e, x, t, taps=41))
    for eps in (1e-3, 1e-2):
        x = jnp.linspace(-eps, eps, 21)
        th = jnp.linspace(-2.2 * C * eps, 2.2 * C * eps, 45)
        st = np.asarray(local(cone, eps, x, th))
        X, T = np.meshgrid(np.asarray(x), np.asarray(th), indexing="ij")
        hood = (np.abs(X) < eps * 0.999) & (np.abs(T) <= C * eps)
        assert st[hood].all()
        step = eps / 40
        assert not st[np.abs(T) > C * (2 * eps - np.abs(X) + step) + 1e-12].any()
    # a device whose smallest tap is longer than eps reaches only the start
    big = _cone(0.6 * 0.999, 1e6)  # (0.6 / 0.6)^2 ~ 1 m minimum
    st = np.asarray(local(big, 0.01, jnp.linspace(-0.01, 0.01, 21), jnp.array([-0.1, -0.05, 0.0, 0.05, 0.1])))
    assert st.sum() == 1 and st[10, 2]


def _dcone(lo, hi, eta=0.3):
    return tj.DirectionalCone(jnp.asarray(eta), jnp.asarray(lo), jnp.asarray(hi), jnp.asarray(lo), jnp.asarray(hi))


def test_staircase_inner_edge_is_eq_4_1():
    theta = jnp.linspace(-2 * math.pi + 0.01, -0.01, 50)
    distance = jax.jit(tj.staircase_distance)
    # a cone of positive rotations only: Eq. 4.1, k <= theta / s, i.e. d >= -theta / s
    d = distance(_dcone(0.0, 5.0), theta)
    np.testing.assert_allclose(np.asarray(d), -np.asarray(theta) / 5.0, rtol=1e-12)
    # both signs: the lift -theta - 2 pi turns the other way, d = (2 pi + theta) / |s_lo|
    d = distance(_dcone(-3.0, 5.0), theta)
    want = np.minimum(-np.asarray(theta) / 5.0, (2 * math.pi + np.asarray(theta)) / 3.0)
    np.testing.assert_allclose(np.asarray(d), want, rtol=1e-12)
    assert float(tj.spanning_distance(_dcone(-3.0, 5.0))) == pytest.approx(2 * math.pi / 8.0)
    # a staircase point reaches the goal in one tap along its own tap direction
    goal = jnp.array([0.1, -0.2, 0.7])
    cone = _dcone(-3.0, 5.0)
    pts = jax.jit(tj.staircase_points)(cone, goal, theta, d * 1.5)
    plans = jax.jit(jax.vmap(lambda s: tj.staircase_two_tap(cone, s, goal, max_distance=5.0, candidates=64)))(pts)
    assert np.all(np.asarray(plans.found))
    np.testing.assert_allclose(np.asarray(plans.second), 0.0, atol=1e-12)  # the direct tap
    np.testing.assert_allclose(np.asarray(plans.first[:, :2] + pts[:, :2]), np.tile(goal[:2], (50, 1)), atol=1e-12)


def test_staircase_two_tap_plans_compose_to_the_goal():
    rng = np.random.default_rng(2)
    plan = jax.jit(jax.vmap(lambda c, s, g, m: tj.staircase_two_tap(c, s, g, max_distance=m, candidates=512),
                            in_axes=(None, 0, 0, None)))
    for lo, hi, eta in ((-3.0, 5.0, 0.3), (1.0, 6.0, -0.2), (-12.0, 12.0, 0.0)):
        cone = _dcone(lo, hi, eta)
        span = float(tj.spanning_distance(cone))
        starts = jnp.asarray(np.c_[rng.uniform(-0.5, 0.5, (20, 2)), rng.uniform(-3, 3, 20)])
        goals = jnp.asarray(np.c_[rng.uniform(-0.5, 0.5, (20, 2)), rng.uniform(-3, 3, 20)])
        p = plan(cone, starts, goals, 4 * span + 2.0)
        assert np.all(np.asarray(p.found))
        s, g, f, sec = (np.asarray(a) for a in (starts, goals, p.first, p.second))
        np.testing.assert_allclose(s[:, :2] + f[:, :2] + sec[:, :2], g[:, :2], atol=1e-12)
        turn = s[:, 2] + f[:, 2] + sec[:, 2] - g[:, 2]
        np.testing.assert_allclose(np.angle(np.exp(1j * turn)), 0.0, atol=1e-9)
        for k in range(20):  # each tap along the body's eta direction, its rotation in the cone
            for th, tap in ((s[k, 2], f[k]), (s[k, 2] + f[k, 2], sec[k])):
                dist = math.hypot(tap[0], tap[1])
                if dist == 0:
                    continue
                ang = math.atan2(tap[1], tap[0]) - th - eta
                assert abs(math.remainder(ang, 2 * math.pi)) < 1e-9
                assert lo * dist - 1e-9 <= tap[2] <= hi * dist + 1e-9


def test_input_errors_name_the_parameter():
    sq = tj.rectangle(0.0762, 0.0762, 0.2051)
    surf = tj.Surface(0.21)
    with pytest.raises(ValueError, match="slide_body"):
        tj.directional_cone(sq, sq, surf, 0.3, 0.0)
    with pytest.raises(ValueError, match="eta"):
        tj.directional_cone(sq, tj.disk(0.04, 0.2), surf, 0.3, 0.5)  # outside every edge's friction cone
    dev = tj.Device(tj.Striker.rod(0.1), 0.1, 1.0)
    with pytest.raises(ValueError, match="displacement"):
        tj.one_tap_reachable_general(sq, surf, dev, tj.ContactModel(0.3, 0.7), jnp.zeros(2))
    with pytest.raises(TypeError, match="device"):
        tj.one_tap_reachable_general(sq, surf, dev.striker, tj.ContactModel(0.3, 0.7), jnp.zeros(3))
    with pytest.raises(ValueError, match="displacement"):
        tj.two_tap_region(_cone(), jnp.array([0.01, jnp.nan, 0.0]), jnp.zeros(2), jnp.zeros(2))


# ------------------------------------------------------------------ physics (slow)

@pytest.mark.slow
def test_square_one_tap_reachability_round_trip_and_flags():
    sq = tj.rectangle(0.0762, 0.0762, 0.2051)
    surf = tj.Surface(0.21, torque_scale=2.17)
    dev = tj.Device(tj.Striker.sphere(0.0293, 0.0127), 0.05, 3.0)
    model = tj.ContactModel(0.3, 0.76)
    theta0 = 0.3
    rot = lambda v: jnp.array([math.cos(theta0) * v[0] - math.sin(theta0) * v[1],  # noqa: E731
                               math.sin(theta0) * v[0] + math.cos(theta0) * v[1], v[2]])
    inside, outside = jnp.array([0.4, 0.05, 3.0]), jnp.array([0.4, 0.0, 30.0])
    assert bool(tj.in_impact_cone(sq, inside, 0.3)) and not bool(tj.in_impact_cone(sq, outside, 0.3))
    d = tj.slide(sq, surf, rot(inside), theta0).displacement
    r = tj.one_tap_reachable_general(sq, surf, dev, model, d, theta0=theta0, forward=True)
    assert r.why() == "reachable" and int(r.solve_status) == tj.RESULTS.converged
    # the planned strike, executed by tapjax.tap, lands on the displacement
    t = tj.tap(sq, surf, dev.striker, model, pose=jnp.array([0.0, 0.0, theta0]), contact=r.nominal.contact,
               normal=r.nominal.normal, speed=r.nominal.speed, incidence=r.nominal.incidence)
    np.testing.assert_allclose(np.asarray(t.final_pose - jnp.array([0.0, 0.0, theta0])), np.asarray(d), atol=1e-7)
    assert float(r.ratio_set[0]) <= float(r.ratio) <= float(r.ratio_set[1])
    d_out = tj.slide(sq, surf, rot(outside), theta0).displacement
    r = tj.one_tap_reachable_general(sq, surf, dev, model, d_out, theta0=theta0)
    assert r.why() == "outside_impact_cone" and int(r.solve_status) == tj.RESULTS.converged
    assert not bool(r.reachable) and math.isnan(float(r.speed))
    # a solve that cannot meet its tolerance is reported as such, never as a cone verdict
    r = tj.one_tap_reachable_general(sq, surf, dev, model, d, theta0=theta0, tol=1e-300, max_iter=2)
    assert r.why() == "not_converged" and int(r.solve_status) != tj.RESULTS.converged and not bool(r.reachable)
