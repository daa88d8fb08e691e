"""Inverse sliding: round trips against independent direct slides, closed forms,
honest convergence flags, implicit derivatives against finite differences."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import tapjax as tj

DISK = tj.disk(0.05, 0.1)
SURF = tj.Surface(0.25)
SQUARE = tj.rectangle(0.0762, 0.0762, 0.2051)
BARBELL = tj.barbell(0.1, 0.1)


def _direct(body, surface, twist, theta0=0.0):
    """Independent forward check: a tight direct integration of the returned twist."""
    return np.asarray(tj.slide(body, surface, twist, theta0, method="direct", rtol=1e-12).displacement)


def _targets_axisymmetric(n, seed=0):
    rng = np.random.default_rng(seed)
    d = rng.uniform(0.0, 0.5, n)
    a = rng.uniform(-np.pi, np.pi, n)
    th = rng.uniform(-10.0, 10.0, n)
    t = np.stack([d * np.cos(a), d * np.sin(a), th], 1)
    t[0] = [0.3, 0.0, 0.0]  # pure translation
    t[1] = [0.0, 0.0, -4.0]  # pure rotation, negative
    t[2] = [1e-7, -2e-7, 3e-6]  # tiny
    t[3] = [2.0, 1.0, 40.0]  # large
    t[4] = [0.0, 0.0, 0.0]  # nothing to do
    return t


def test_ratio_method_round_trips_every_kind_of_target():
    targets = _targets_axisymmetric(16)
    res = tj.solve_slide(DISK, SURF, targets, method="ratio")
    assert bool(jnp.all(res.converged))
    tw = np.asarray(res.twist0)
    for t, w in zip(targets, tw):
        d = _direct(DISK, SURF, w)
        assert np.hypot(*(d[:2] - t[:2])) <= 1e-8 * (1 + np.hypot(*t[:2]))
        assert abs(d[2] - t[2]) <= 1e-8 * (1 + abs(t[2]))
    # pure translation: v0 = sqrt(2 mu g d) along the target, no spin
    np.testing.assert_allclose(tw[0], [np.sqrt(2 * 0.25 * 9.81 * 0.3), 0.0, 0.0], rtol=1e-12, atol=1e-15)
    # pure rotation: no translation, spin of the target's sign
    assert tw[1, 0] == 0.0 and tw[1, 1] == 0.0 and tw[1, 2] < 0
    np.testing.assert_array_equal(tw[4], 0.0)
    # the translation direction is the target direction
    i = 5
    np.testing.assert_allclose(np.arctan2(tw[i, 1], tw[i, 0]), np.arctan2(targets[i, 1], targets[i, 0]), atol=1e-12)


def test_mirror_and_scaling_symmetry():
    t = jnp.array([0.2, 0.05, 3.0])
    a = tj.solve_slide(DISK, SURF, t).twist0
    b = tj.solve_slide(DISK, SURF, t * jnp.array([1.0, 1.0, -1.0])).twist0
    np.testing.assert_allclose(np.asarray(b), np.asarray(a) * [1, 1, -1], rtol=1e-9)
    c = tj.solve_slide(DISK, SURF, 4.0 * t).twist0  # displacements x k^2 <-> twists x k
    np.testing.assert_allclose(np.asarray(c), 2.0 * np.asarray(a), rtol=1e-9)


@pytest.mark.parametrize("body", [DISK, pytest.param(tj.annulus(0.02, 0.05, 0.1), marks=pytest.mark.slow)])
def test_table_batch_converges_everywhere_and_round_trips(body):
    targets = _targets_axisymmetric(600, seed=1)
    targets[3] = [0.4, 0.1, 9.0]  # keep the range d <= 0.5 m, |alpha| <= 10
    # torque scale 2: pure translation is a degenerate stable direction (h ~ psi^3), where
    # the table is the slow manifold of its ODEs (the same compiled programs serve both)
    for surface, stride in [(SURF, 20), (tj.Surface(0.25, torque_scale=2.0), 60)]:
        res = tj.solve_slide(body, surface, targets, method="table")
        assert bool(jnp.all(res.converged))
        assert int(jnp.max(res.iterations)) < 40
        tw = np.asarray(res.twist0)
        for j in range(0, 600, stride):  # independent check by direct integration
            d = _direct(body, surface, tw[j])
            assert np.hypot(*(d[:2] - targets[j, :2])) <= 1e-7
            assert abs(d[2] - targets[j, 2]) <= 1e-6


def test_thesis_bisection_reaches_its_tolerance_and_agrees_with_the_ratio_method():
    t = [0.08, 0.03, 1.5]
    b = tj.thesis_bisection(DISK, SURF, t)
    assert b.converged and b.iterations >= 3 and b.evaluations >= b.iterations
    d = _direct(DISK, SURF, b.twist0)
    assert np.hypot(*(d[:2] - np.array(t[:2]))) <= 0.05e-3 * 1.001
    assert abs(d[2] - t[2]) <= np.deg2rad(0.057) * 1.001
    exact = np.asarray(tj.solve_slide(DISK, SURF, t).twist0)
    assert np.max(np.abs(b.twist0 - exact) / np.abs(exact)) < 0.01
    # negative rotation by mirror symmetry
    bn = tj.thesis_bisection(DISK, SURF, [0.08, 0.03, -1.5])
    np.testing.assert_allclose(bn.twist0, b.twist0 * [1, 1, -1], rtol=1e-12)
    r = tj.solve_slide(DISK, SURF, t, method="bisection", tol=1e-9, max_iter=60)
    assert bool(r.converged) and np.max(np.abs(np.asarray(r.residual))) < 1e-8


@pytest.mark.parametrize("method", ["newton", pytest.param("practical", marks=pytest.mark.slow),
                                    pytest.param("practical-newton", marks=pytest.mark.slow)])
def test_nonaxisymmetric_methods_reach_targets_made_by_forward_slides(method):
    twists = jnp.array([[0.8, 0.3, 10.0], [1.5, -0.2, -5.0], [0.3, 0.1, 25.0]])
    theta0 = jnp.array([0.3, -1.0, 2.0])
    targets = jax.vmap(lambda w, th: tj.slide(SQUARE, SURF, w, th).displacement)(twists, theta0)
    res = tj.solve_slide(SQUARE, SURF, targets, theta0, method=method)
    assert bool(jnp.all(res.converged))
    for w, th, t in zip(np.asarray(res.twist0), np.asarray(theta0), np.asarray(targets)):
        d = _direct(SQUARE, SURF, w, th)
        assert np.max(np.abs(d - t)) <= 1e-8 * (1 + np.max(np.abs(t)))
    np.testing.assert_allclose(np.asarray(res.twist0), np.asarray(twists), rtol=1e-6)


@pytest.mark.slow  # default-run budget: ~20 s
def test_barbell_newton():
    tw, th = jnp.array([1.2, 0.2, 8.0]), 0.4
    target = tj.slide(BARBELL, SURF, tw, th).displacement
    res = tj.solve_slide(BARBELL, SURF, target, th)
    assert bool(res.converged) and float(jnp.max(jnp.abs(res.residual))) < 1e-8


def test_unreachable_and_failing_solves_are_not_reported_converged():
    # nothing stops on a frictionless surface
    res = tj.solve_slide(DISK, tj.Surface(0.0), [0.1, 0.0, 1.0])
    assert not bool(res.converged)
    res = tj.solve_slide(SQUARE, tj.Surface(0.0), [0.1, 0.0, 1.0], method="newton")
    assert not bool(res.converged)
    # Newton stopped after one iteration from a poor guess
    target = tj.slide(SQUARE, SURF, jnp.array([0.2, 1.5, -30.0]), 1.0).displacement
    res = tj.solve_slide(SQUARE, SURF, target, 1.0, method="newton", max_iter=1)
    assert not bool(res.converged)
    assert float(jnp.max(jnp.abs(res.residual))) > 1e-9
    with pytest.raises(RuntimeError, match="did not reach"):
        tj.solve_slide(SQUARE, SURF, target, 1.0, method="newton", max_iter=1, throw=True)


def test_bad_input_is_rejected_clearly():
    with pytest.raises(ValueError, match="method"):
        tj.solve_slide(DISK, SURF, [0.1, 0.0, 1.0], method="newton")
    with pytest.raises(ValueError, match="method"):
        tj.solve_slide(SQUARE, SURF, [0.1, 0.0, 1.0], method="ratio")
    with pytest.raises(ValueError, match="finite"):
        tj.solve_slide(DISK, SURF, [np.nan, 0.0, 1.0])
    with pytest.raises(ValueError, match="shape"):
        tj.solve_slide(DISK, SURF, [0.1, 0.0])
    with pytest.raises(TypeError, match="axisymmetric"):
        tj.thesis_bisection(SQUARE, SURF, [0.1, 0.0, 1.0])
    # throw=True under jit: a failing solve makes the compiled computation fail with the
    # message; a converging one returns normally
    solve = jax.jit(lambda t, mu: tj.solve_slide(DISK, tj.Surface(mu), t, throw=True).twist0)
    assert bool(jnp.all(jnp.isfinite(solve(jnp.array([0.1, 0.0, 1.0]), 0.25))))
    with pytest.raises(Exception, match="did not reach"):
        jax.block_until_ready(solve(jnp.array([0.1, 0.0, 1.0]), 0.0))


@pytest.mark.parametrize("body,method", [(DISK, "ratio"), (SQUARE, "newton")])
@pytest.mark.slow  # default-run budget: ~40 s per case
def test_implicit_derivatives_match_finite_differences(body, method):
    target = jnp.array([0.3, 0.1, 4.0])

    def solve(t, mu, ts):
        r = tj.solve_slide(body, tj.Surface(mu, torque_scale=ts), t, 0.2, method=method, rtol=1e-13, tol=1e-12)
        return r.twist0

    jac_t, jac_mu, jac_ts = jax.jacfwd(solve, argnums=(0, 1, 2))(target, 0.25, 1.0)
    h = 1e-5
    fd = np.stack([(solve(target.at[i].add(h), 0.25, 1.0) - solve(target.at[i].add(-h), 0.25, 1.0)) / (2 * h)
                   for i in range(3)], 1)
    assert np.max(np.abs(np.asarray(jac_t) - fd)) <= 1e-6 * np.max(np.abs(fd))
    fd_mu = (solve(target, 0.25 + h, 1.0) - solve(target, 0.25 - h, 1.0)) / (2 * h)
    fd_ts = (solve(target, 0.25, 1.0 + h) - solve(target, 0.25, 1.0 - h)) / (2 * h)
    np.testing.assert_allclose(np.asarray(jac_mu), fd_mu, rtol=1e-6)
    np.testing.assert_allclose(np.asarray(jac_ts), fd_ts, rtol=1e-6, atol=1e-6 * np.max(np.abs(fd_ts)))
    # reverse mode through the same implicit rule
    g = jax.grad(lambda mu: solve(target, mu, 1.0)[2])(0.25)
    assert abs(float(g) / float(fd_mu[2]) - 1) <= 1e-6
