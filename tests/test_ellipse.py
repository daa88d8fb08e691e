"""The ellipse, added through the body protocol alone: loads against adaptive quadrature
(every ICR location, on and near the rim included), the disk limit, AD safety, its
boundary for strikes, the impact cone by the generic smooth-boundary path, and slides
and inverse slides by the generic (nonaxisymmetric) machinery."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import reference as ref
import tapjax as tj
from test_cones import brute_force_K, check_contact_mapping

MU, G, TS = 0.3, 9.81, 1.3
S = tj.Surface(MU, G, TS)
MIT = (0.035, 0.025, 0.0364)  # the MIT planar-impact ellipse (semi-axes [m], mass [kg])


def _icr_cases(a, b, seed):
    """Twists whose ICR lies at the centre, inside, just inside / on / just outside the
    rim (1e-12 .. 1e-2 away), outside, far away; plus pure spin and pure translation."""
    rng = np.random.default_rng(seed)
    out = []
    for s in [0.0, 0.3, 0.8, 1 - 1e-2, 1 - 1e-6, 1 - 1e-12, 1.0, 1 + 1e-12, 1 + 1e-6, 1 + 1e-2, 1.7, 3.0, 30.0]:
        t = rng.uniform(0, 2 * np.pi)
        c = s * np.array([a * np.cos(t), b * np.sin(t)])  # the ICR, body frame
        w = rng.choice([-1.0, 1.0]) * rng.uniform(1.0, 20.0)
        v = -w * np.array([-c[1], c[0]])  # v = -omega z x c
        out.append(np.array([v[0], v[1], w]))
    out += [np.array([0.0, 0.0, 4.0]), np.array([0.7, -0.3, 0.0])]
    return out


@pytest.mark.parametrize("a, b, seed", [(MIT[0], MIT[1], 0), pytest.param(0.06, 0.03, 1, marks=pytest.mark.slow),
                                         pytest.param(0.01, 0.05, 2, marks=pytest.mark.slow),
                                         pytest.param(0.05, 0.005, 3, marks=pytest.mark.slow)])
def test_loads_against_adaptive_quadrature(a, b, seed):
    """<= 1e-9 of mu M g (force) and mu M g max(a, b) (torque) at every ICR location
    (measured about 1e-14 .. 1e-12 for aspect ratios 1.4 to 10)."""
    mass = 0.2
    body = tj.ellipse(a, b, mass)
    f = jax.jit(lambda tw, th: tj.friction_wrench(body, S, tw, th))
    fs, tsc = MU * G * mass, MU * G * mass * max(a, b)
    worst = 0.0
    for twist in _icr_cases(a, b, seed):
        theta = 0.4
        # the same ICR in the body frame: rotate the twist's velocity into the world
        vw = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]]) @ twist[:2]
        tw = np.array([vw[0], vw[1], twist[2]])
        want = ref.wrench_ellipse(a, b, mass, MU, G, TS, tw, theta)
        got = np.asarray(f(jnp.asarray(tw), theta))
        err = max(np.max(np.abs(got[:2] - want[:2])) / fs, abs(got[2] - want[2]) / tsc)
        worst = max(worst, err)
    assert worst < 1e-9


def test_angular_resolution_follows_the_aspect_ratio():
    assert tj.ellipse(0.035, 0.025, 1.0).panels == 16 and tj.ellipse(0.05, 0.005, 1.0).panels == 40
    # under tracing the semi-axes are unknown: the resolution for aspect ratios up to 16
    tw = jnp.array([0.3, -0.2, 9.0])
    eager = tj.friction_wrench(tj.ellipse(0.06, 0.03, 0.2), S, tw)
    traced = jax.jit(lambda a: tj.friction_wrench(tj.ellipse(a, 0.03, 0.2), S, tw))(0.06)
    np.testing.assert_allclose(np.asarray(traced), np.asarray(eager), rtol=1e-13, atol=1e-16)
    with pytest.raises(ValueError, match="panels"):
        tj.ellipse(0.06, 0.03, 0.2, panels=2)


def test_circular_ellipse_is_the_disk():
    rng = np.random.default_rng(3)
    e, d = tj.ellipse(0.05, 0.05, 0.3), tj.disk(0.05, 0.3)
    f = jax.jit(jax.vmap(lambda body, tw: tj.friction_wrench(body, S, tw), in_axes=(None, 0)))
    q = 10 ** rng.uniform(-3, 3, 200)
    ang, w = rng.uniform(0, 2 * np.pi, 200), rng.choice([-1, 1], 200) * rng.uniform(0.1, 50, 200)
    tw = jnp.asarray(np.stack([np.cos(ang) * q * 0.05 * np.abs(w), np.sin(ang) * q * 0.05 * np.abs(w), w], 1))
    got, want = np.asarray(f(e, tw)), np.asarray(f(d, tw))
    assert np.max(np.abs(got[:, :2] - want[:, :2])) < 1e-12 * MU * G * 0.3
    assert np.max(np.abs(got[:, 2] - want[:, 2])) < 1e-12 * MU * G * 0.3 * 0.05
    assert float(e.inertia) == pytest.approx(float(d.inertia), rel=1e-15)


def test_finite_values_and_gradients_at_special_twists():
    body = tj.ellipse(0.06, 0.03, 0.2)

    def w(tw, a):
        return tj.friction_wrench(tj.ellipse(a, 0.03, 0.2), S, tw, 0.3)

    special = [[0.0, 0.0, 0.0], [0.0, 0.0, 2.0], [1.0, 0.3, 0.0], [0.0, 0.06, 1.0], [0.0, -0.06, 1.0],
               [0.03, 0.0, 1.0], [1e-9, 0.0, 1.0], [0.0, 0.06 * (1 + 1e-12), 1.0], [5.0, 0.0, 1e-6]]
    checks = jax.jit(lambda tw: (w(tw, 0.06), jax.jacfwd(w, argnums=(0, 1))(tw, 0.06),
                                 jax.jacrev(w, argnums=(0, 1))(tw, 0.06)))
    for tw in special:
        value, (jt, ja), (rt, ra) = checks(jnp.asarray(tw))
        for x in (value, jt, ja, rt, ra):
            assert bool(jnp.all(jnp.isfinite(x))), tw
    # away from the rim, forward and reverse mode agree and match central differences
    tw = jnp.array([0.4, -0.2, 6.0])
    _, (jf, _), (jr, _) = checks(tw)
    jf, jr = np.asarray(jf), np.asarray(jr)
    wj = jax.jit(w)
    h = 1e-6
    fd = np.stack([(np.asarray(wj(tw + h * e, 0.06)) - np.asarray(wj(tw - h * e, 0.06))) / (2 * h) for e in np.eye(3)], 1)
    assert np.max(np.abs(jf - jr)) <= 1e-12 * np.max(np.abs(jf))
    assert np.max(np.abs(jf - fd)) <= 1e-7 * np.max(np.abs(jf))
    assert float(body.area) == pytest.approx(math.pi * 0.06 * 0.03, rel=1e-15)


def test_closed_form_limits():
    a, b, m = 0.06, 0.03, 0.2
    body = tj.ellipse(a, b, m)
    w = np.asarray(tj.friction_wrench(body, S, jnp.array([0.6, 0.8, 0.0]), 0.3))
    np.testing.assert_allclose(w[:2], -MU * G * m * np.array([0.6, 0.8]), rtol=1e-13)
    assert abs(w[2]) < 1e-14
    # pure spin: torque -mu g tau_s int |r| dm, int |r| dA = int_0^2pi R(phi)^3/3 dphi
    from scipy import integrate

    r3 = integrate.quad(lambda p: (1 / np.sqrt((np.cos(p) / a) ** 2 + (np.sin(p) / b) ** 2)) ** 3 / 3, 0, 2 * np.pi,
                        epsabs=0, epsrel=1e-13)[0]
    w = np.asarray(tj.friction_wrench(body, S, jnp.array([0.0, 0.0, -2.0]), 0.3))
    assert np.max(np.abs(w[:2])) < 1e-14
    assert w[2] == pytest.approx(MU * G * TS * m / (math.pi * a * b) * r3, rel=1e-12)


def test_boundary_for_strikes():
    a, b = 0.06, 0.03
    body = tj.ellipse(a, b, 0.2)
    s = jnp.linspace(0.0, 2 * np.pi, 37)
    p, n = (np.asarray(x) for x in tj.boundary_contact(body, s))
    np.testing.assert_allclose((p[:, 0] / a) ** 2 + (p[:, 1] / b) ** 2, 1.0, rtol=1e-14)
    np.testing.assert_allclose(np.hypot(n[:, 0], n[:, 1]), 1.0, rtol=1e-14)
    tangent = np.stack([-a * np.sin(s), b * np.cos(s)], 1)
    np.testing.assert_allclose(np.sum(n * tangent, 1), 0.0, atol=1e-15)  # perpendicular to the outline
    assert np.all(np.sum(n * p, 1) < 0)  # pointing inward
    np.testing.assert_allclose(np.asarray(tj.contact_normal(body, p)), n, atol=1e-14)
    # the generic parameter-of-normal map inverts the normal
    ang = np.arctan2(-n[:, 1], -n[:, 0])
    np.testing.assert_allclose(np.cos(np.asarray(body.boundary_parameter(jnp.asarray(ang))) - np.asarray(s)), 1.0,
                               atol=1e-13)


@pytest.mark.slow  # default-run budget: ~15 s
def test_impact_cone_by_the_generic_path():
    body = tj.ellipse(0.06, 0.03, 0.2)
    for mu in (0.15, 0.6):
        for eta in np.linspace(0.1, 6.2, 13):
            k = tj.directed_ratio_set(body, eta, mu)
            lo, hi = brute_force_K(body, eta, mu)
            scale = max(abs(lo), abs(hi))
            assert bool(k.feasible)
            # the scan resolves the arc's ends to 2 pi / 2e5 in s: 2e-3 of the range
            assert abs(float(k.lower) - lo) < 2e-3 * scale and abs(float(k.upper) - hi) < 2e-3 * scale
            # exactly: the extreme ratios are struck where the normal is on the cone's edge
            for ratio, side in ((k.lower, -1.0), (k.upper, 1.0)):
                c = tj.contact_point_mapping(body, ratio, eta, mu)
                ang = math.atan2(float(c.normal[1]), float(c.normal[0]))
                off = (eta - ang + math.pi) % (2 * math.pi) - math.pi
                assert abs(abs(off) - math.atan(mu)) < 1e-9
    # contact-point mapping: a contact on the outline, inside the cone, with the wanted ratio
    rng = np.random.default_rng(5)
    for _ in range(25):
        eta = rng.uniform(0, 2 * math.pi)
        k = tj.directed_ratio_set(body, eta, 0.3)
        check_contact_mapping(body, eta, rng.uniform(float(k.lower), float(k.upper)), 0.3, point_atol=1e-14)
    assert not bool(tj.contact_point_mapping(body, float(k.upper) + 1.0, eta, 0.3).found)
    # its derivative (implicit function theorem) matches central differences
    f = lambda r: tj.contact_point_mapping(body, r, 0.7, 0.3).s  # noqa: E731
    k = tj.directed_ratio_set(body, 0.7, 0.3)
    r0 = 0.5 * float(k.lower + k.upper)
    h = 1e-6 * (float(k.upper) - float(k.lower))
    assert float(jax.grad(f)(r0)) == pytest.approx((float(f(r0 + h)) - float(f(r0 - h))) / (2 * h), rel=1e-6)


def test_strike_and_slide_an_ellipse():
    body = tj.ellipse(*MIT)
    ball = tj.Striker.sphere(0.0293, 0.0127)
    c, n = tj.boundary_contact(body, 3.3)
    r = tj.strike(body, ball, contact=c, normal=n, speed=0.8, incidence=0.2, mu_r=0.2, e=0.6)
    np.testing.assert_allclose(np.asarray(r.twist[:2]), np.asarray(r.impulse) / MIT[2], rtol=1e-14)
    np.testing.assert_allclose(float(r.twist[2]), float(jnp.cross(c, r.impulse)) / float(body.inertia), rtol=1e-13)
    res = tj.slide(body, S, r.twist, 0.2)
    assert bool(res.converged)
    # an independent integration of the same slide (scipy DOP853 with the ellipse loads)
    from test_sliding import _reference

    want, t_want = _reference(body, S, np.asarray(r.twist), 0.2)
    got = np.asarray(res.displacement)
    assert np.linalg.norm(got[:2] - want[:2]) / np.linalg.norm(want[:2]) < 1e-7
    assert abs(got[2] - want[2]) / max(abs(want[2]), 1e-3) < 1e-7
    assert float(res.duration) == pytest.approx(t_want, rel=1e-7)


@pytest.mark.slow  # default-run budget: ~15 s
def test_inverse_slide_of_an_ellipse():
    body = tj.ellipse(*MIT)
    twist, theta0 = jnp.array([0.6, 0.2, 9.0]), 0.5
    target = tj.slide(body, S, twist, theta0).displacement
    res = tj.solve_slide(body, S, target, theta0, method="newton")
    assert bool(res.converged)
    np.testing.assert_allclose(np.asarray(res.twist0), np.asarray(twist), rtol=1e-6)
