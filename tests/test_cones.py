"""Velocity ratios, directed ratio sets K, impact cones and the contact-point mapping (Ch. 3)."""

import math

import jax
import jax.numpy as jnp
import numpy as np

import tapjax as tj


def brute_force_K(body, eta, mu, n_s=200000, allowed_edges=None):
    """Sample contacts densely along the boundary and keep those whose friction cone holds
    the direction eta; the ratio range over them.  Independent of the closed forms."""
    n_edges = body.vertices.shape[0] if isinstance(body, tj.Polygon) else None
    s = np.linspace(0, n_edges if n_edges else 2 * math.pi, n_s, endpoint=False)
    p, n = (np.asarray(a) for a in tj.boundary_contact(body, s))
    d = (eta - np.arctan2(n[:, 1], n[:, 0]) + math.pi) % (2 * math.pi) - math.pi
    keep = np.abs(d) <= math.atan(mu)
    if allowed_edges is not None:
        keep &= np.asarray(allowed_edges)[s.astype(int)]
    if not keep.any():
        return np.inf, -np.inf
    r = float(body.mass / body.inertia) * (p[keep, 0] * math.sin(eta) - p[keep, 1] * math.cos(eta))
    return r.min(), r.max()


def test_circle_closed_form_eq_3_7():
    for body, rho2 in ((tj.disk(0.05, 2.0), 0.05**2 / 2), (tj.ring(0.05, 2.0), 0.05**2)):
        for mu in (0.1, 0.25, 1.0):
            k = tj.directed_ratio_set(body, jnp.linspace(0, 6.28, 7), mu)
            bound = 0.05 * mu / (rho2 * math.sqrt(1 + mu * mu))
            np.testing.assert_allclose(k.upper, bound, rtol=1e-13)
            np.testing.assert_allclose(k.lower, -bound, rtol=1e-13)
            lo, hi = brute_force_K(body, 1.0, mu)
            assert abs(hi - bound) < 2e-3 * bound and abs(lo + bound) < 2e-3 * bound


def test_square_and_polygon_against_brute_force():
    sq = tj.rectangle(0.1, 0.1, 1.0)
    hept = tj.polygon([[math.cos(a) * (1 + 0.2 * math.sin(3 * a)) * 0.05, math.sin(a) * (1 + 0.2 * math.sin(3 * a)) * 0.05]
                       for a in np.linspace(0, 2 * math.pi, 7, endpoint=False)], 0.5)
    for body, mu in ((sq, 0.25), (sq, 1.2), (hept, 0.3)):
        for eta in np.linspace(0.05, 6.2, 23):
            k = tj.directed_ratio_set(body, eta, mu)
            lo, hi = brute_force_K(body, eta, mu)
            if not bool(k.feasible):
                assert not np.isfinite(lo)
                continue
            scale = max(abs(float(k.lower)), abs(float(k.upper)))
            assert abs(float(k.lower) - lo) < 2e-3 * scale and abs(float(k.upper) - hi) < 2e-3 * scale


def test_square_eq_3_9_edge_normal_direction():
    """Velocity along an edge normal: contacts along that edge give (M/I) * offset, so
    K = [-3/s, 3/s] for a uniform square of side s (I/M = s^2/6)."""
    s = 0.1
    k = tj.directed_ratio_set(tj.rectangle(s, s, 1.0), 0.0, 0.25)
    np.testing.assert_allclose([k.lower, k.upper], [-3 / s, 3 / s], rtol=1e-12)


def test_excluded_edges_and_arcs():
    sq = tj.rectangle(0.1, 0.1, 1.0)
    allowed = np.array([True, True, False, True])  # edge 2 (the top, normal -y) excluded
    k = tj.directed_ratio_set(sq, -math.pi / 2, 0.25, allowed=allowed)
    assert not bool(k.feasible)
    k = tj.directed_ratio_set(sq, 0.0, 0.25, allowed=allowed)
    assert bool(k.feasible)
    disk = tj.disk(0.05, 1.0)
    # only the left half-circle may be struck: directions pointing +x are fine, -x impossible
    arc = (math.pi / 2, math.pi)
    assert bool(tj.directed_ratio_set(disk, 0.0, 0.25, allowed=arc).feasible)
    assert not bool(tj.directed_ratio_set(disk, math.pi, 0.25, allowed=arc).feasible)
    # a partial arc shrinks the interval: contacts between 180 and 190 degrees only
    k = tj.directed_ratio_set(disk, 0.0, 0.25, allowed=(math.pi, math.radians(10)))
    full = tj.directed_ratio_set(disk, 0.0, 0.25)
    np.testing.assert_allclose(float(k.lower), 0.0, atol=1e-12)
    assert float(k.upper) < float(full.upper)


def check_contact_mapping(body, eta, ratio, mu, point_atol=1e-12):
    """The contact for ``ratio`` along ``eta``: found, giving that velocity ratio (Eq. 3.3),
    on the boundary with the boundary's normal, inside the friction cone."""
    c = tj.contact_point_mapping(body, ratio, eta, mu)
    assert bool(c.found)
    u = jnp.array([math.cos(eta), math.sin(eta)])
    np.testing.assert_allclose(float(tj.velocity_ratio(body, c.point, u)), ratio, rtol=1e-10, atol=1e-10)
    p, n = tj.boundary_contact(body, c.s)
    np.testing.assert_allclose(c.point, p, atol=point_atol)
    np.testing.assert_allclose(c.normal, n, atol=1e-12)
    assert float(u @ c.normal) >= 1 / math.sqrt(1 + mu * mu) - 1e-12
    assert bool(tj.in_impact_cone(body, jnp.array([*(2.0 * u), 2.0 * ratio]), mu))
    return c


def test_contact_point_mapping_round_trip_and_velocity_ratio():
    rng = np.random.default_rng(4)
    for body in (tj.disk(0.05, 0.3), tj.rectangle(0.1, 0.06, 0.3)):
        hits = 0
        for _ in range(60):
            eta = rng.uniform(0, 2 * math.pi)
            k = tj.directed_ratio_set(body, eta, 0.3)
            if not bool(k.feasible):
                continue
            check_contact_mapping(body, eta, rng.uniform(float(k.lower), float(k.upper)), 0.3)
            hits += 1
        assert hits > 10
        # outside K: not found, not in the cone
        eta = 0.3
        k = tj.directed_ratio_set(body, eta, 0.3)
        if bool(k.feasible):
            bad = float(k.upper) + 1.0
            assert not bool(tj.contact_point_mapping(body, bad, eta, 0.3).found)
            u = jnp.array([math.cos(eta), math.sin(eta)])
            assert not bool(tj.in_impact_cone(body, jnp.array([*u, bad]), 0.3))


def test_eq_3_3_agrees_with_strike():
    """omega0/|v0| of an actual strike equals the velocity ratio of its impulse (Eq. 3.3)."""
    body = tj.rectangle(0.08, 0.05, 0.2)
    ball = tj.Striker.sphere(0.03, 0.01)
    c = jnp.array([-0.04, 0.013])
    r = tj.strike(body, ball, contact=c, normal=jnp.array([1.0, 0.0]), speed=0.7, incidence=-0.2, mu_r=0.3, e=0.5)
    np.testing.assert_allclose(float(r.twist[2] / jnp.linalg.norm(r.twist[:2])),
                               float(tj.velocity_ratio(body, c, r.impulse)), rtol=1e-13)


def test_cones_vmap_jit():
    sq = tj.rectangle(0.1, 0.1, 1.0)
    f = jax.jit(jax.vmap(lambda eta: tj.directed_ratio_set(sq, eta, 0.25).upper))
    eta = jnp.linspace(0, 6, 50)
    batched = np.asarray(f(eta))
    single = np.array([float(tj.directed_ratio_set(sq, float(e), 0.25).upper) for e in eta])
    np.testing.assert_allclose(batched, single, rtol=1e-14)
