"""Bodies: mass properties, normalisation of polygons and point sets, validation."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import tapjax as tj


def test_rectangle_inertia_closed_form():
    b = tj.rectangle(0.3, 0.1, 2.0)
    assert float(b.inertia) == pytest.approx(2.0 * (0.3**2 + 0.1**2) / 12, rel=1e-14)
    assert float(b.area) == pytest.approx(0.03, rel=1e-14)


def test_polygon_winding_and_frame_do_not_matter():
    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]) + [5.0, -3.0]
    a = tj.polygon(sq, 1.0)
    b = tj.polygon(sq[::-1], 1.0)
    np.testing.assert_allclose(np.sort(np.asarray(a.vertices), 0), np.sort(np.asarray(b.vertices), 0), atol=1e-14)
    assert float(a.area) > 0 and float(b.area) > 0
    np.testing.assert_allclose(np.asarray(a.vertices).mean(0), 0.0, atol=1e-14)
    assert float(a.inertia) == pytest.approx(1.0 / 6.0, rel=1e-13)


def test_random_polygon_inertia_by_monte_carlo_free_triangulation():
    rng = np.random.default_rng(1)
    ang = np.sort(rng.uniform(0, 2 * np.pi, 9))
    v = np.c_[np.cos(ang), 0.6 * np.sin(ang)] * 0.1
    p = tj.polygon(v, 3.0)
    # independent: integrate x^2 + y^2 over a fine grid restricted to the hull
    from scipy.spatial import Delaunay

    pv = np.asarray(p.vertices)
    tri = Delaunay(pv)
    xs = np.linspace(pv[:, 0].min(), pv[:, 0].max(), 1601)
    ys = np.linspace(pv[:, 1].min(), pv[:, 1].max(), 1601)
    X, Y = np.meshgrid(xs, ys)
    inside = tri.find_simplex(np.c_[X.ravel(), Y.ravel()]) >= 0
    r2 = (X.ravel() ** 2 + Y.ravel() ** 2)[inside]
    j_grid = r2.mean()
    assert float(p.inertia) / 3.0 == pytest.approx(j_grid, rel=2e-3)


def test_points_moved_to_centre_of_mass_and_barbell():
    p = tj.points([[0.0, 0.0], [3.0, 0.0]], [2.0, 1.0])
    np.testing.assert_allclose(np.asarray(p.points), [[-1.0, 0.0], [2.0, 0.0]], atol=1e-15)
    assert float(p.inertia) == pytest.approx(2.0 * 1 + 1.0 * 4)
    b = tj.barbell(0.1, 0.1)
    assert float(b.inertia) == pytest.approx(2 * 0.1 * 0.05**2)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: tj.disk(-1.0, 1.0), "radius"),
        (lambda: tj.disk(0.1, 0.0), "mass"),
        (lambda: tj.disk(float("nan"), 1.0), "radius"),
        (lambda: tj.ring(0.1, -2.0), "mass"),
        (lambda: tj.annulus(0.2, 0.1, 1.0), "inner_radius"),
        (lambda: tj.rectangle(0.0, 1.0, 1.0), "width"),
        (lambda: tj.polygon([[0, 0], [1, 0], [2, 0]], 1.0), "degenerate"),
        (lambda: tj.polygon([[0, 0], [2, 0], [1, 0.2], [2, 2], [0, 2]], 1.0), "convex"),
        (lambda: tj.polygon([[0, 0], [1, 0], [1, 0], [0, 1]], 1.0), "repeated"),
        (lambda: tj.polygon([[0, 0], [1, 1]], 1.0), "at least 3"),
        (lambda: tj.polygon([[0, 0, 0], [1, 0, 0], [0, 1, 0]], 1.0), r"\(N, 2\)"),
        (lambda: tj.points([[0, 0], [1, 0]], [1.0]), "masses"),
        (lambda: tj.points([[0, 0], [1, 0]], [1.0, -1.0]), "masses"),
        (lambda: tj.points([[1, 1], [1, 1]], [1.0, 1.0]), "coincide"),
        (lambda: tj.pressure_map([[1, 0], [2, 0]], [1.0, 1.0], 1.0, 1.0), "centre of pressure"),
        (lambda: tj.pressure_map([[1, 0], [-1, 0]], [1.0, 1.0], 1.0, -1.0), "inertia"),
        (lambda: tj.Surface(-0.1), "mu"),
        (lambda: tj.Surface(0.1, g=0.0), "g"),
        (lambda: tj.Surface(0.1, torque_scale=0.0), "torque_scale"),
        (lambda: tj.Surface(float("nan")), "mu"),
    ],
)
def test_invalid_inputs_raise_named_errors(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_bodies_are_pytrees_and_differentiable():
    f = lambda r: tj.disk(r, 0.1).inertia  # noqa: E731
    assert float(jax.grad(f)(0.05)) == pytest.approx(0.1 * 0.05)
    leaves = jax.tree_util.tree_leaves(tj.rectangle(0.1, 0.2, 1.0))
    assert len(leaves) == 2
    # constructing inside jit works (shape checks only)
    v = jax.jit(lambda w: tj.rectangle(w, 0.2, 1.0).inertia)(jnp.asarray(0.1))
    assert float(v) == pytest.approx((0.01 + 0.04) / 12)


def test_surface_pytree_roundtrip_skips_validation():
    s = tj.Surface(0.3)
    g = jax.grad(lambda s: -s.mu * s.g)(s)  # a Surface of (negative) cotangents
    assert float(g.mu) == pytest.approx(-9.81)
