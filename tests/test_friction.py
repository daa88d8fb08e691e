"""Friction wrench: agreement with adaptive quadrature about the ICR, limits, AD safety."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.spatial import ConvexHull

import reference as ref
import tapjax as tj

MU, G, TS = 0.3, 9.81, 1.3
S = tj.Surface(MU, G, TS)


def _cases(seed, n):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        scale = 10 ** rng.uniform(-3, 3)  # |ICR| from 1e-3 to 1e3 times the size
        d = rng.normal(size=2)
        d /= np.linalg.norm(d)
        w = rng.normal() * 10
        out.append((np.array([*(d * abs(w) * 0.05 * scale), w]), rng.uniform(-3, 3)))
    # special twists: pure spin, pure translation, ICR on the rim
    out += [(np.array([0.0, 0.0, 3.0]), 0.2), (np.array([1.0, -0.5, 0.0]), 0.4), (np.array([0.0, 0.15, 3.0]), 0.0)]
    return out


def _err(got, want, force_scale, torque_scale):
    got = np.asarray(got)
    return max(np.max(np.abs(got[:2] - want[:2])) / force_scale, abs(got[2] - want[2]) / torque_scale)


@pytest.mark.parametrize("twist, theta", _cases(0, 6))
def test_axisymmetric_against_quadrature(twist, theta):
    mass, r = 0.1, 0.05
    fs, tsc = MU * G * mass, MU * G * mass * r
    w = ref.wrench_annulus(0.0, r, mass, MU, G, TS, twist)
    assert _err(tj.friction_wrench(tj.disk(r, mass), S, twist, theta), w, fs, tsc) < 1e-12
    w = ref.wrench_annulus(0.02, r, mass, MU, G, TS, twist)
    assert _err(tj.friction_wrench(tj.annulus(0.02, r, mass), S, twist, theta), w, fs, tsc) < 1e-12
    w = ref.wrench_ring(r, mass, MU, G, TS, twist)
    assert _err(tj.friction_wrench(tj.ring(r, mass), S, twist, theta), w, fs, tsc) < 1e-12


@pytest.mark.parametrize("twist, theta", _cases(1, 5))
def test_polygon_against_quadrature(twist, theta):
    rng = np.random.default_rng(int(abs(twist[2]) * 1000) % 2**31)
    pts = rng.normal(size=(8, 2)) * 0.03
    hull = pts[ConvexHull(pts).vertices]
    body = tj.polygon(hull, 0.1)
    w = ref.wrench_polygon(np.asarray(body.vertices), 0.1, MU, G, TS, twist, theta)
    got = tj.friction_wrench(body, S, twist, theta)
    assert _err(got, w, MU * G * 0.1, MU * G * 0.1 * float(body.extent)) < 1e-12


def test_rectangle_icr_on_vertex_edge_and_centre():
    body = tj.rectangle(0.08, 0.04, 0.2)
    v = np.asarray(body.vertices)
    for icr in [v[0], 0.5 * (v[0] + v[1]), np.zeros(2), np.array([0.04, 0.001])]:
        w = 5.0
        vel = -w * np.array([-icr[1], icr[0]])  # v = -omega z x c
        twist = np.array([vel[0], vel[1], w])
        want = ref.wrench_polygon(v, 0.2, MU, G, TS, twist)
        got = tj.friction_wrench(body, S, twist)
        assert _err(got, want, MU * G * 0.2, MU * G * 0.2 * 0.045) < 1e-12


def test_points_are_exact_sums():
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(5, 2)) * 0.05
    masses = rng.uniform(0.1, 1.0, 5)
    body = tj.points(pts, masses)
    for twist, theta in _cases(3, 4):
        want = ref.wrench_points(np.asarray(body.points), masses, MU, G, TS, twist, theta)
        got = np.asarray(tj.friction_wrench(body, S, twist, theta))
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-15)


def test_pressure_map_equals_points_with_same_weights():
    pts = np.array([[0.03, 0.0], [-0.015, 0.026], [-0.015, -0.026]])
    pm = tj.pressure_map(pts, [1.0, 1.0, 1.0], mass=0.3, inertia=0.3 * 0.03**2)
    pt = tj.points(pts, [0.1, 0.1, 0.1])
    tw = jnp.array([0.3, -0.2, 4.0])
    np.testing.assert_allclose(tj.friction_wrench(pm, S, tw, 0.7), tj.friction_wrench(pt, S, tw, 0.7), rtol=1e-14)


@pytest.mark.parametrize(
    "body",
    [tj.disk(0.05, 0.1), tj.ring(0.05, 0.1), tj.annulus(0.01, 0.05, 0.1), tj.rectangle(0.06, 0.03, 0.1),
     tj.polygon([[0, 0], [0.05, 0], [0.06, 0.04], [0.0, 0.03]], 0.1)],
)
def test_closed_form_limits(body):
    mass = float(body.mass)
    # pure translation: -mu M g v_hat, no torque
    w = np.asarray(tj.friction_wrench(body, S, jnp.array([0.6, 0.8, 0.0]), 0.3))
    np.testing.assert_allclose(w[:2], -MU * G * mass * np.array([0.6, 0.8]), rtol=1e-13)
    assert abs(w[2]) < 1e-14
    # pure spin: no force, torque -mu g tau_s int |r| dm
    w = np.asarray(tj.friction_wrench(body, S, jnp.array([0.0, 0.0, -2.0]), 0.3))
    if isinstance(body, tj.Polygon):
        pv = np.asarray(body.vertices)
        abs_moment = mass / float(body.area) * ref._polar_integrals(
            lambda e: ref._ray_interval_polygon(pv, np.zeros(2), e), [np.arctan2(p[1], p[0]) for p in pv])[1]
    else:
        abs_moment = float(body.abs_moment)
    if not (isinstance(body, tj.Polygon) and float(body.vertices[0, 0]) != -float(body.vertices[2, 0])):
        assert np.max(np.abs(w[:2])) < 1e-13  # centrally symmetric: no net force in pure spin
    assert w[2] == pytest.approx(MU * G * TS * abs_moment, rel=1e-12)


@pytest.mark.parametrize(
    "body", [tj.disk(0.05, 0.1), tj.ring(0.05, 0.1), tj.annulus(0.01, 0.05, 0.1), tj.rectangle(0.06, 0.03, 0.1),
             tj.barbell(0.1, 0.1)])
def test_finite_values_and_gradients_at_special_twists(body):
    f = lambda tw: jnp.sum(tj.friction_wrench(body, S, tw, 0.1) * jnp.array([1.0, 2.0, 30.0]))  # noqa: E731
    ext = float(body.extent)
    specials = [
        jnp.zeros(3),  # at rest
        jnp.array([0.0, 0.0, 2.0]),  # pure spin
        jnp.array([1.0, 0.0, 0.0]),  # pure translation
        jnp.array([0.0, 2.0 * ext, 2.0]),  # ICR on the rim / a support point / a vertex-free edge point
    ]
    if isinstance(body, tj.Points):
        p = np.asarray(body.points)[1]
        specials.append(jnp.array([2.0 * p[1], -2.0 * p[0], 2.0]))  # ICR exactly on a point
    checks = jax.jit(lambda tw: (tj.friction_wrench(body, S, tw, 0.1), jax.grad(f)(tw), jax.jacfwd(f)(tw)))
    for tw in specials:
        value, grad, jac = checks(tw)
        assert np.all(np.isfinite(np.asarray(value)))
        assert np.all(np.isfinite(np.asarray(grad))), tw
        assert np.all(np.isfinite(np.asarray(jac)))


def test_jit_vmap_consistency_and_rotation_covariance():
    body = tj.rectangle(0.06, 0.03, 0.1)
    tws = jnp.array([[0.1, 0.2, 3.0], [0.5, -0.1, 0.2], [0.0, 0.0, -1.0]])
    ths = jnp.array([0.1, 1.0, -2.0])
    batched = jax.jit(jax.vmap(lambda t, th: tj.friction_wrench(body, S, t, th)))(tws, ths)
    for i in range(3):
        np.testing.assert_allclose(batched[i], tj.friction_wrench(body, S, tws[i], ths[i]), rtol=1e-13, atol=1e-16)
    # rotating the world rotates the force and leaves the torque unchanged
    a = 0.7
    R = jnp.array([[jnp.cos(a), -jnp.sin(a)], [jnp.sin(a), jnp.cos(a)]])
    w1 = tj.friction_wrench(body, S, tws[0], ths[0])
    w2 = tj.friction_wrench(body, S, jnp.concatenate([R @ tws[0, :2], tws[0, 2:]]), ths[0] + a)
    np.testing.assert_allclose(w2[:2], R @ w1[:2], rtol=1e-12, atol=1e-16)
    assert float(w2[2]) == pytest.approx(float(w1[2]), rel=1e-12)


def test_one_log_asinh_against_numpy_and_its_derivative():
    """The polygon loads' one-logarithm ``asinh`` (tapjax._core.safe_math.asinh) against
    numpy's ``arcsinh`` over 600 decades, odd, and its derivative against the closed form
    ``1/sqrt(1 + x^2)`` (including at 0 and far out) and against central differences."""
    from tapjax._core.safe_math import asinh

    a = np.concatenate([np.geomspace(1e-300, 1e300, 20001), [0.5, 1.0, 1.0 + 1e-15, 1.0 - 1e-16, 2.0]])
    x = np.concatenate([a, -a, [0.0]])
    got = np.asarray(asinh(jnp.asarray(x)))
    want = np.arcsinh(x)
    rel = np.abs(got - want) / np.maximum(np.abs(want), 1e-300)
    assert rel.max() <= 4.5e-16, rel.max()
    assert np.all(got[: a.size] == -got[a.size: 2 * a.size]) and got[-1] == 0.0
    xs = jnp.asarray([0.0, 1e-8, -0.3, 0.999999, 1.0, 1.000001, 7.0, -1e5, 1e200])
    d = np.asarray(jax.vmap(jax.grad(asinh))(xs))
    np.testing.assert_allclose(d, 1.0 / np.sqrt(1.0 + np.asarray(xs) ** 2), rtol=1e-15)
    for x0 in [-2.0, -0.5, 0.3, 1.0, 3.0]:
        h = 1e-6
        fd = (float(asinh(x0 + h)) - float(asinh(x0 - h))) / (2 * h)
        assert abs(fd - float(jax.grad(asinh)(x0))) <= 1e-9


def test_bad_twist_and_body():
    with pytest.raises(ValueError, match="twist"):
        tj.friction_wrench(tj.disk(0.1, 1.0), S, [1.0, 0.0])
    with pytest.raises(TypeError, match="body"):
        tj.friction_wrench("disk", S, [1.0, 0.0, 0.0])


from hypothesis import example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_BODIES = [tj.disk(0.05, 0.1), tj.ring(0.05, 0.1), tj.annulus(0.02, 0.05, 0.1), tj.rectangle(0.06, 0.03, 0.1),
           tj.barbell(0.1, 0.1)]
_W = jax.jit(lambda b, tw, th: tj.friction_wrench(b, tj.Surface(MU, G, 1.0), tw, th), static_argnums=())


@settings(max_examples=60, deadline=None)
@given(i=st.integers(0, len(_BODIES) - 1), vx=st.floats(-3, 3), vy=st.floats(-3, 3), w=st.floats(-80, 80),
       th=st.floats(-4, 4))
@example(i=0, vx=3.82123748291747e-154, vy=3.82123748291747e-154, w=0.0, th=-2.5)  # subnormal squares
def test_friction_is_bounded_and_dissipative(i, vx, vy, w, th):
    body = _BODIES[i]
    tw = jnp.array([vx, vy, w])
    f = np.asarray(_W(body, tw, th))
    mug = MU * G * float(body.mass)
    assert np.hypot(f[0], f[1]) <= mug * (1 + 1e-12)
    # power of friction = -mu g int |u| dm <= 0, and |tau| <= mu g int |r| dm
    power = f[0] * vx + f[1] * vy + f[2] * w
    assert power <= 1e-12 * mug * (abs(vx) + abs(vy) + abs(w) * 0.05)
    assert abs(f[2]) <= MU * G * float(body.mass) * float(body.extent) * (1 + 1e-12)


def test_tiny_and_huge_velocities_keep_the_force_bounded():
    """Velocities whose squared components are subnormal (flushed to zero by XLA on CPU)
    or overflow: the direction of the force is still exact (found by the property test
    above: |F| was 1% above mu M g at v ~ 4e-154)."""
    f = jax.jit(lambda b, tw, th: tj.friction_wrench(b, S, tw, th))
    for body in _BODIES:
        mug = MU * G * float(body.mass)
        for scale in (3.82e-154, 1e-160, 1e150):
            tw = jnp.array([scale, scale, 0.0])
            w = np.asarray(f(body, tw, -2.5))
            np.testing.assert_allclose(np.hypot(w[0], w[1]), mug, rtol=1e-12)
            np.testing.assert_allclose(w[:2] / mug, -np.array([1.0, 1.0]) / np.sqrt(2), rtol=1e-12)
