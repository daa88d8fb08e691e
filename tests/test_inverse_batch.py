"""The lane-refilling inverse batch (:func:`tapjax.solve_slide_batch`) against
independent computations: the per-target Newton of :func:`tapjax.solve_slide` (same
iterations, same evaluations, same statuses, twists to rounding), tight direct slides of
the returned twists, the inverse of the slide Jacobian for the implicit derivatives; its
work bound and its input checks."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import tapjax as tj

SURF = tj.Surface(0.25)
SQUARE = tj.rectangle(0.0762, 0.0762, 0.2051)
N = 6
_ANG = np.sort(np.random.default_rng(3).uniform(0, 2 * np.pi, 7))
HEPTAGON = tj.polygon(np.stack([0.06 * np.cos(_ANG), 0.035 * np.sin(_ANG)], 1), 0.2)


def _targets(body, seed=0):
    """Reachable targets: forward slides of random twists, a pure spin among them."""
    rng = np.random.default_rng(seed)
    v, a, w = rng.uniform(0.2, 1.8, N), rng.uniform(-np.pi, np.pi, N), rng.uniform(-25.0, 25.0, N)
    tw = np.stack([v * np.cos(a), v * np.sin(a), w], 1)
    tw[2] = [0.0, 0.0, 12.0]
    th = jnp.asarray(rng.uniform(-np.pi, np.pi, N))
    tw = jnp.asarray(tw)
    return tj.slide(body, SURF, tw, th).displacement, th, tw


def _direct(body, twist, theta0):
    return np.asarray(jax.vmap(lambda w, h: tj.slide(body, SURF, w, h, rtol=1e-12).displacement)(twist, theta0))


def test_matches_per_target_newton_for_any_lanes_and_order():
    targets, th, _ = _targets(SQUARE)
    ref = tj.solve_slide(SQUARE, SURF, targets, th, method="newton")
    # (one compiled program: other lane counts in the slow test of the other bodies)
    for lanes, order in ((3, np.arange(N)), (3, np.random.default_rng(1).permutation(N))):
        res = tj.solve_slide_batch(SQUARE, SURF, targets[order], th[order], lanes=lanes)
        back = np.argsort(order)
        for field in ("status", "iterations", "evaluations"):
            np.testing.assert_array_equal(np.asarray(getattr(res, field))[back], np.asarray(getattr(ref, field)))
        # the same steps with the same tangents: the same Newton path to rounding
        np.testing.assert_allclose(np.asarray(res.twist0)[back], np.asarray(ref.twist0), rtol=1e-10, atol=1e-12)
    assert bool(np.all(np.asarray(res.converged)))
    # independent check: tight slides of the returned twists reach the targets
    d = _direct(SQUARE, res.twist0, th[order])
    # (to the accuracy of the solver's rtol 1e-10 slides: up to about 1.5e-8 of 1 + |x| on
    # random square slides turning several radians, measured against rtol 1e-13)
    assert np.all(np.abs(d - np.asarray(targets[order])) <= 2e-8 * (1.0 + np.abs(np.asarray(targets[order]))))


def test_work_bound_and_unreached_targets_are_flagged():
    targets, th, _ = _targets(SQUARE)
    # one slide per target: the start only, never the tolerance
    res = tj.solve_slide_batch(SQUARE, SURF, targets, th, lanes=2, max_evaluations=1)
    assert np.all(np.asarray(res.evaluations) == 1)
    # the pure spin (target 2) is met by the start itself: the equivalent disk has the
    # body's pure-spin torque and spin decay (Eq. 6.1), so its spin is exact
    conv = np.asarray(res.converged)
    assert conv[2] and not np.any(np.delete(conv, 2))
    np.testing.assert_array_equal(np.delete(np.asarray(res.status), 2), int(tj.RESULTS.max_steps))
    # the residual is the slide from the returned twist, measured independently
    d = _direct(SQUARE, res.twist0, th)
    np.testing.assert_allclose(np.asarray(res.residual), d - np.asarray(targets), atol=1e-8)
    # max_iter as for solve_slide
    one = tj.solve_slide_batch(SQUARE, SURF, targets, th, lanes=2, max_iter=1)
    ref = tj.solve_slide(SQUARE, SURF, targets, th, method="newton", max_iter=1)
    np.testing.assert_array_equal(np.asarray(one.status), np.asarray(ref.status))
    assert not np.all(np.asarray(one.converged))
    # nothing stops on a frictionless surface
    res = tj.solve_slide_batch(SQUARE, tj.Surface(0.0), targets, th, lanes=2)
    assert not np.any(np.asarray(res.converged))
    with pytest.raises(RuntimeError, match="did not reach"):
        tj.solve_slide_batch(SQUARE, SURF, targets, th, lanes=2, max_evaluations=1, throw=True)


def test_bad_input_is_rejected_clearly():
    targets, th, _ = _targets(SQUARE)
    with pytest.raises(ValueError, match="displacements"):
        tj.solve_slide_batch(SQUARE, SURF, targets[0])
    with pytest.raises(ValueError, match="displacements"):
        tj.solve_slide_batch(SQUARE, SURF, targets.at[1, 0].set(jnp.nan))
    with pytest.raises(ValueError, match="theta0"):
        tj.solve_slide_batch(SQUARE, SURF, targets, th[:2])
    with pytest.raises(ValueError, match="lanes"):
        tj.solve_slide_batch(SQUARE, SURF, targets, lanes=0)
    with pytest.raises(ValueError, match="max_evaluations"):
        tj.solve_slide_batch(SQUARE, SURF, targets, max_evaluations=0)
    with pytest.raises(ValueError, match="tol"):
        tj.solve_slide_batch(SQUARE, SURF, targets, tol=2.0)
    # a traced NaN target: invalid input, NaN twist, the others solved
    f = jax.jit(lambda t: tj.solve_slide_batch(SQUARE, SURF, t, th, lanes=2))
    res = f(targets.at[1, 2].set(jnp.nan))
    assert int(res.status[1]) == int(tj.RESULTS.invalid_input)
    assert np.all(np.isnan(np.asarray(res.twist0[1])))
    assert bool(np.all(np.asarray(res.converged)[[0, 2, 3, 4, 5]]))


def test_axisymmetric_bodies_round_trip():
    """Disks go to the ratio method: checked by independent tight slides of the twists."""
    disk = tj.disk(0.05, 0.1)
    targets = jnp.array([[0.2, 0.1, 3.0], [0.0, 0.0, -2.0], [0.3, 0.0, 0.0]])
    res = tj.solve_slide_batch(disk, SURF, targets)
    assert bool(np.all(np.asarray(res.converged)))
    d = _direct(disk, res.twist0, jnp.zeros(3))
    assert np.max(np.abs(d - np.asarray(targets))) <= 1e-8
    with pytest.raises(ValueError, match="max_evaluations"):
        tj.solve_slide_batch(disk, SURF, targets, max_evaluations=True)


def test_refill_lanes_attend_matches_a_plain_loop_for_any_lanes_and_collection():
    """The lane loop with pauses (what solve_slide_batch runs on) against a Python loop:
    computation i runs P_i phases of L(i, phase) passes, attended between phases."""
    from tapjax._core.lanes import refill_lanes

    n = 11

    def length(i, phase):
        return 1 + (3 * i + 5 * phase) % 7

    def phases(i):
        return 1 + i % 4

    expected = [sum(length(i, p) * (i + 1) * (p + 1) for p in range(phases(i))) for i in range(n)]

    def init(i):
        return (jnp.asarray(0), jnp.asarray(0), jnp.asarray(0))

    def advance(i, c):
        k, phase, acc = c
        run = k < length(i, phase)
        k, acc = jnp.where(run, k + 1, k), jnp.where(run, acc + (i + 1) * (phase + 1), acc)
        return (k, phase, acc), k >= length(i, phase)

    def attend(i, c):
        k, phase, acc = c
        return (jnp.zeros_like(k), phase + 1, acc), phase + 1 >= phases(i)

    for lanes in (1, 3, 8):
        for collect_at in (1, 2, 5):
            out = jax.jit(lambda: refill_lanes(n, lanes, init, advance, lambda i, c: c[2], jnp.zeros(n, int),
                                               collect_at=collect_at, attend=attend))()
            np.testing.assert_array_equal(np.asarray(out), expected)


@pytest.mark.slow  # compiles the implicit derivative through the lanes (~30 s)
def test_implicit_derivatives_are_the_inverse_slide_jacobian():
    targets, th, _ = _targets(SQUARE)
    jac = jax.jacfwd(lambda t: tj.solve_slide_batch(SQUARE, SURF, t, th, lanes=3).twist0)(targets)
    res = tj.solve_slide_batch(SQUARE, SURF, targets, th, lanes=3)
    for i in range(N):
        j_slide = jax.jacfwd(lambda w: tj.slide(SQUARE, SURF, w, th[i], rtol=1e-12).displacement)(res.twist0[i])
        inv = np.linalg.inv(np.asarray(j_slide))
        # (the solver's slides are integrated to rtol 1e-10, the reference to 1e-12)
        np.testing.assert_allclose(np.asarray(jac[i, :, i, :]), inv, rtol=1e-5, atol=1e-5 * np.abs(inv).max())
        others = np.delete(np.asarray(jac[i]), i, axis=1)
        assert np.all(others == 0)  # each twist depends on its own target only


@pytest.mark.slow  # a barbell and a random heptagon (~40 s of compilation)
@pytest.mark.parametrize("body", [tj.barbell(0.1, 0.1), HEPTAGON], ids=["barbell", "heptagon"])
def test_other_bodies_match_per_target_newton(body):
    targets, th, _ = _targets(body, seed=2)
    res = tj.solve_slide_batch(body, SURF, targets, th, lanes=4)
    ref = tj.solve_slide(body, SURF, targets, th, method="newton")
    np.testing.assert_array_equal(np.asarray(res.status), np.asarray(ref.status))
    np.testing.assert_array_equal(np.asarray(res.evaluations), np.asarray(ref.evaluations))
    np.testing.assert_allclose(np.asarray(res.twist0), np.asarray(ref.twist0), rtol=1e-10, atol=1e-12)
    c = np.asarray(res.converged)
    d = _direct(body, res.twist0, th)
    assert np.max(np.abs(d - np.asarray(targets))[c]) <= 1e-7


@pytest.mark.slow  # 18 targets in 16 lanes: paused lanes wait for a collection of two (~25 s)
def test_many_lanes_with_collections_match_per_target_newton():
    rng = np.random.default_rng(5)
    v, a, w = rng.uniform(0.2, 1.8, 18), rng.uniform(-np.pi, np.pi, 18), rng.uniform(-25.0, 25.0, 18)
    tw = jnp.asarray(np.stack([v * np.cos(a), v * np.sin(a), w], 1))
    th = jnp.asarray(rng.uniform(-np.pi, np.pi, 18))
    targets = tj.slide(SQUARE, SURF, tw, th).displacement
    res = tj.solve_slide_batch(SQUARE, SURF, targets, th, lanes=16)
    ref = tj.solve_slide(SQUARE, SURF, targets, th, method="newton")
    np.testing.assert_array_equal(np.asarray(res.status), np.asarray(ref.status))
    np.testing.assert_array_equal(np.asarray(res.evaluations), np.asarray(ref.evaluations))
    np.testing.assert_allclose(np.asarray(res.twist0), np.asarray(ref.twist0), rtol=1e-10, atol=1e-12)
