"""The polygon loads' far field (inverse-distance expansion of the ICR) and the
lane-refilling batch of slides: independent references, not recorded numbers.

* the expansion against a dense fan Gauss rule (exact to rounding there: the integrand
  is analytic when the ICR is far), from 8 circumradii to pure translation;
* the expansion against the exact per-edge closed form where both apply (8-32
  circumradii): two independent computations of the same integral;
* the series coefficients against the binomial theorem, the moments against the
  rectangle's closed forms;
* :func:`tapjax.slide_batch` against :func:`tapjax.slide` (statuses, steps, values),
  independent of the number of lanes and of the order of the batch.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import tapjax as tj
from reference import random_twists
from tapjax._geometry.body import weighted_point_loads
from tapjax._geometry.far_field import (FAR_ORDER, expansion_coefficients, far_field_coefficients,
                                        far_field_loads)
from tapjax._geometry.polygon import _closed_form, fan_quadrature, polygon_moments

S = tj.Surface(0.25)


def _heptagon():
    rng = np.random.default_rng(3)
    ang = np.sort(rng.uniform(0, 2 * np.pi, 7))
    return tj.polygon(np.stack([0.06 * np.cos(ang), 0.035 * np.sin(ang)], 1), 0.2)


POLYGONS = [tj.rectangle(0.0762, 0.0762, 0.2051), _heptagon()]


def _far_twists(body, ratios, n, seed):
    """Body-frame ``(v, omega)`` with the ICR at ``ratio`` circumradii (random direction
    and spin sign), plus pure translations."""
    rng = np.random.default_rng(seed)
    r = float(body.extent)
    vs, ws = [], []
    for beta in ratios:
        phi = rng.uniform(0, 2 * np.pi, n)
        w = rng.choice([-1.0, 1.0], n) * rng.uniform(0.5, 20, n)
        vs.append(np.stack([np.cos(phi), np.sin(phi)], 1) * (beta * r * np.abs(w))[:, None])
        ws.append(w)
    phi = rng.uniform(0, 2 * np.pi, n)
    vs.append(np.stack([np.cos(phi), np.sin(phi)], 1))
    ws.append(np.zeros(n))
    return jnp.asarray(np.concatenate(vs)), jnp.asarray(np.concatenate(ws))


def test_series_coefficients_are_the_binomial_ones():
    a, b = expansion_coefficients(FAR_ORDER)
    for j in range(FAR_ORDER + 1):
        # (-1)^j binom(1/2, j) and binom(2j, j) / 4^j
        binom_half = math.prod(0.5 - i for i in range(j)) / math.factorial(j)
        assert a[j] == pytest.approx((-1) ** j * binom_half, rel=1e-14, abs=1e-300)
        assert b[j] == pytest.approx(math.comb(2 * j, j) / 4**j, rel=1e-14)


def test_rectangle_moments_are_exact():
    w, h = 0.07, 0.03
    m = np.asarray(polygon_moments(tj.rectangle(w, h, 1.0).vertices))
    area = w * h
    np.testing.assert_allclose(m[0, 0], area, rtol=1e-14)
    np.testing.assert_allclose(m[1, 1], area * (w * w + h * h) / 12, rtol=1e-13)  # int |z|^2
    np.testing.assert_allclose(m[2, 0], area * (w * w - h * h) / 12, rtol=1e-13)  # int z^2 = int x^2 - y^2
    assert abs(m[1, 0]) < 1e-18 and abs(m[0, 1]) < 1e-18  # the centroid is the origin
    # z -> -z symmetry of the rectangle: odd moments vanish
    assert abs(m[2, 1]) < 1e-18 and abs(m[3, 0]) < 1e-18


@pytest.mark.parametrize("body", POLYGONS, ids=["square", "heptagon"])
def test_far_loads_against_a_dense_gauss_rule(body):
    v, w = _far_twists(body, [8.0, 16.0, 1e3, 1e8], 200, seed=1)
    pts, wts = fan_quadrature(body.vertices, 40)
    ref_f, ref_t = jax.vmap(lambda a, b: weighted_point_loads(pts, wts, a, b))(v, w)
    prepared = body.prepared()
    got_f, got_t = jax.jit(jax.vmap(prepared.unit_loads))(v, w)
    density, area, r = float(body.mass / body.area), float(body.area), float(body.extent)
    assert float(jnp.max(jnp.abs(got_f / density - ref_f))) / area < 1e-13
    assert float(jnp.max(jnp.abs(got_t / density - ref_t))) / (area * r) < 1e-13
    # pure translation: force A v_hat, no torque, exactly
    pure = w == 0
    vhat = v / jnp.linalg.norm(v, axis=1, keepdims=True)
    np.testing.assert_allclose(got_f[pure] / density, area * vhat[pure], rtol=1e-14, atol=1e-18)
    assert float(jnp.max(jnp.abs(got_t[pure]))) < 1e-18


@pytest.mark.parametrize("body", POLYGONS, ids=["square", "heptagon"])
def test_expansion_and_closed_form_agree_where_both_apply(body):
    v, w = _far_twists(body, [8.0, 12.0, 20.0, 32.0], 100, seed=2)
    v, w = v[w != 0], w[w != 0]
    coef = far_field_coefficients(polygon_moments(body.vertices))
    far_f, far_t = jax.vmap(lambda a, b: far_field_loads(coef, a, b))(v, w)

    def closed(a, b):
        c = jnp.stack([-a[1], a[0]]) / b
        iv, irho = _closed_form(body.vertices, c)
        s = jnp.sign(b)
        return s * jnp.stack([-iv[1], iv[0]]), s * (c @ iv + irho)

    cf_f, cf_t = jax.vmap(closed)(v, w)
    area, r = float(body.area), float(body.extent)
    assert float(jnp.max(jnp.abs(far_f - cf_f))) / area < 1e-12
    assert float(jnp.max(jnp.abs(far_t - cf_t))) / (area * r) < 1e-12


def test_far_field_gradients_are_finite_through_pure_translation_and_rest():
    body = POLYGONS[1].prepared()
    g = jax.jit(jax.jacfwd(lambda x: jnp.concatenate([body.unit_loads(x[:2], x[2])[0],
                                                      body.unit_loads(x[:2], x[2])[1][None]])))
    for x in ([1.0, 0.5, 0.0], [0.0, 0.0, 0.0], [1e-160, 1e-160, 0.0], [3.0, -1.0, 1e-3]):
        assert np.all(np.isfinite(np.asarray(g(jnp.asarray(x)))))


# ----------------------------------------------------------------- slide_batch

def _twists(n, seed):
    """Random twists (tests/reference.py) and random orientations."""
    theta = np.random.default_rng(seed + 1000).uniform(-np.pi, np.pi, n)
    return jnp.asarray(random_twists(n, seed)), jnp.asarray(theta)


@pytest.mark.parametrize("body", [POLYGONS[0], pytest.param(tj.barbell(0.1, 0.1), marks=pytest.mark.slow)],
                         ids=["square", "barbell"])
def test_slide_batch_matches_slide_for_any_lanes_and_order(body):
    """(The barbell -- pivoting supports in the lanes -- in the slow run.)"""
    tw, th = _twists(12, seed=4)
    tw = tw.at[3].set(jnp.array([0.7, -0.2, 0.0]))  # pure translation in the batch
    base = tj.slide(body, S, tw, th, rtol=1e-8)
    for lanes, order in ((3, np.arange(12)), (12, np.random.default_rng(0).permutation(12))):
        res = tj.slide_batch(body, S, tw[order], th[order], rtol=1e-8, lanes=lanes)
        back = np.argsort(order)
        np.testing.assert_array_equal(np.asarray(res.status)[back], np.asarray(base.status))
        np.testing.assert_array_equal(np.asarray(res.steps)[back], np.asarray(base.steps))
        # same steps, same arithmetic: agreement far below the integration tolerance
        np.testing.assert_allclose(np.asarray(res.displacement)[back], np.asarray(base.displacement),
                                   rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(np.asarray(res.duration)[back], np.asarray(base.duration), rtol=1e-9)
    assert bool(np.all(np.asarray(base.converged)))


def test_slide_batch_flags_invalid_input_and_rejects_bad_arguments():
    body = POLYGONS[0]
    tw, th = _twists(4, seed=5)
    with pytest.raises(ValueError, match="twists"):
        tj.slide_batch(body, S, tw.at[1, 0].set(jnp.nan), th)
    with pytest.raises(ValueError, match="lanes"):
        tj.slide_batch(body, S, tw, th, lanes=0)
    with pytest.raises(ValueError, match="twists"):
        tj.slide_batch(body, S, tw[0], th)
    # traced NaN and a traced negative mu: the invalid status and NaN values, never converged
    f = jax.jit(lambda t, s: tj.slide_batch(body, s, t, th, lanes=2))
    res = f(tw.at[1, 2].set(jnp.nan), S)
    assert int(res.status[1]) == int(tj.RESULTS.invalid_input) and np.all(np.isnan(np.asarray(res.displacement[1])))
    assert bool(np.all(np.asarray(res.converged)[[0, 2, 3]]))
    bad = jax.tree_util.tree_map(lambda x: x, S)
    object.__setattr__(bad, "mu", jnp.asarray(-0.1))
    res = f(tw, bad)
    assert not bool(np.any(np.asarray(res.converged)))


# ------------------------------------------------- the loads' analytic twist Jacobian

def _mixed_twists(body, n, seed):
    """Body-frame ``(v, omega)``: the ICR inside, near, beyond the switch to the far
    field, pure translation and pure spin, tiny and large twists."""
    rng = np.random.default_rng(seed)
    r = float(body.extent)
    beta = np.exp(rng.uniform(np.log(0.05), np.log(200.0), n))  # ICR distance / extent
    phi, w = rng.uniform(0, 2 * np.pi, n), rng.choice([-1.0, 1.0], n) * np.exp(rng.uniform(-3, 4, n))
    x = np.stack([np.cos(phi) * beta * r * np.abs(w), np.sin(phi) * beta * r * np.abs(w), w], 1)
    x[:4] = [[0.8, -0.3, 0.0], [0.0, 0.0, 5.0], [1e-150, 2e-150, 1e-152], [-2.0, 1.0, -1e-9]]
    x[4] = [8.0 * r * 3.0, 0.0, 3.0]  # the ICR on the switch radius
    x[5] = [1e-170, 0.0, 0.0]  # a tiny pure translation (an underflowing |v|^2)
    x[6] = [1e-170, -3e-171, 1e-169]  # tiny, ICR near
    return jnp.asarray(x)


@pytest.mark.parametrize("body", POLYGONS, ids=["square", "heptagon"])
def test_analytic_load_jacobian_matches_autodiff_and_finite_differences(body):
    """The custom forward derivative of the polygon loads (divergence-theorem edge sums
    near, the differentiated series far) against forward-mode autodiff of the plain
    formulas, and against float64 central differences where the loads are smooth."""
    from tapjax._geometry.polygon import _plain_loads, polygon_loads

    pb = body.prepared()
    args = (pb.polygon.vertices, pb.polygon.mass, pb.far_coefficients)

    def as_vec(fn):
        return lambda x: jnp.concatenate([fn(*args, x[:2], x[2])[0], fn(*args, x[:2], x[2])[1][None]])

    x = _mixed_twists(body, 400, seed=7)
    j_new = np.asarray(jax.jit(jax.vmap(jax.jacfwd(as_vec(polygon_loads))))(x))
    j_ad = np.array(jax.jit(jax.vmap(jax.jacfwd(as_vec(_plain_loads))))(x))
    assert np.all(np.isfinite(j_new))
    # where plain autodiff overflows (tiny twists: 1/omega^2 terms), the reference is the
    # autodiff Jacobian at the unit twist, scaled: the loads depend on the direction only,
    # so J(x) = J(x/|x|)/|x|
    bad = ~np.all(np.isfinite(j_ad), axis=(1, 2))
    assert bad.sum() <= 2 and not bad[7:].any()
    xb = np.asarray(x)[bad]
    big = np.max(np.abs(xb), axis=1, keepdims=True)
    size = big * np.linalg.norm(xb / big, axis=1, keepdims=True)  # (no underflowing squares)
    j_unit = np.asarray(jax.vmap(jax.jacfwd(as_vec(_plain_loads)))(jnp.asarray(xb / size)))
    j_ad[bad] = j_unit / size[:, :, None]
    # scale: the loads' own size over the twist's (they depend on its direction only)
    ext = float(body.extent)
    xs = np.asarray(x) * np.array([1.0, 1.0, ext])
    big = np.max(np.abs(xs), axis=1, keepdims=True)
    scale = float(body.mass) / (big[:, 0] * np.linalg.norm(xs / big, axis=1))
    # rows: force [kg] and torque [kg m]; columns: velocity and spin (times the extent)
    units = np.array([1.0, 1.0, ext])[:, None] * np.array([1.0, 1.0, 1.0 / ext])[None, :]
    err = np.max(np.abs(j_new - j_ad) / units, axis=(1, 2)) / scale
    assert err.max() < 1e-10, (err.max(), np.asarray(x)[np.argmax(err)])
    # independent: central differences (step relative to the twist) at generic twists
    f = jax.jit(as_vec(polygon_loads))
    for i in range(10, 30):
        xi = np.asarray(x)[i]
        h = 1e-6 * np.linalg.norm(xi)
        fd = np.stack([(np.asarray(f(jnp.asarray(xi + h * e))) - np.asarray(f(jnp.asarray(xi - h * e)))) / (2 * h)
                       for e in np.eye(3)], 1)
        np.testing.assert_allclose(j_new[i], fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())
    # the loads depend on the direction only: the Jacobian annihilates the twist
    np.testing.assert_allclose(np.einsum("nij,nj->ni", j_new, np.asarray(x)), 0.0,
                               atol=1e-9 * float(body.mass))
    # reverse mode transposes the rule (twist) ...
    for xi in x[10:14]:
        gx = jax.grad(lambda xx: jnp.dot(as_vec(polygon_loads)(xx), jnp.array([1.0, -2.0, 30.0])))(xi)
        gx0 = jax.grad(lambda xx: jnp.dot(as_vec(_plain_loads)(xx), jnp.array([1.0, -2.0, 30.0])))(xi)
        np.testing.assert_allclose(np.asarray(gx), np.asarray(gx0), rtol=1e-9, atol=1e-12 * np.abs(gx0).max())
    # ... and tangents of the body go through the formulas
    g = jax.grad(lambda m, xx: polygon_loads(args[0], m, args[2], xx[:2], xx[2])[1])(args[1], x[12])
    g0 = jax.grad(lambda m, xx: _plain_loads(args[0], m, args[2], xx[:2], xx[2])[1])(args[1], x[12])
    np.testing.assert_allclose(float(g), float(g0), rtol=1e-12)
    gv = jax.grad(lambda vv: jnp.sum(polygon_loads(vv, *args[1:], x[13][:2], x[13][2])[0]))(args[0])
    gv0 = jax.grad(lambda vv: jnp.sum(_plain_loads(vv, *args[1:], x[13][:2], x[13][2])[0]))(args[0])
    np.testing.assert_allclose(np.asarray(gv), np.asarray(gv0), rtol=1e-10, atol=1e-14)
