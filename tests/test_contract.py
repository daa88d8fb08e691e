"""The solver contract: traced options (no recompilation when a tolerance, a bound or a
physical value changes), status codes that say why, ``throw=``, and derivatives of every
inverse path by the implicit function theorem (the eigendirection and the table inverse
included), checked against float64 finite differences."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import tapjax as tj
from tapjax import RESULTS

DISK = tj.disk(0.05, 0.1)
SURF = tj.Surface(0.25)


def test_status_codes_say_why():
    tw = jnp.array([1.0, 0.0, 10.0])
    assert int(tj.slide(DISK, SURF, tw).status) == RESULTS.converged
    assert int(tj.slide(DISK, SURF, tw, max_steps=5).status) == RESULTS.max_steps
    assert int(tj.slide(DISK, tj.Surface(0.0), tw).status) == RESULTS.no_dissipation
    # traced invalid input: the invalid status and NaN values, never a converged-looking number
    f = jax.jit(lambda t, mu: tj.slide(DISK, tj.Surface(mu), t))
    r = f(jnp.array([jnp.nan, 0.0, 1.0]), 0.25)
    assert int(r.status) == RESULTS.invalid_input and bool(jnp.all(jnp.isnan(r.displacement)))
    r = f(tw, -0.1)
    assert int(r.status) == RESULTS.invalid_input and bool(jnp.all(jnp.isnan(r.displacement)))
    # concrete invalid input raises, naming the parameter
    with pytest.raises(ValueError, match="twist0"):
        tj.slide(DISK, SURF, jnp.array([jnp.nan, 0.0, 1.0]))
    with pytest.raises(ValueError, match="rtol"):
        tj.slide(DISK, SURF, tw, rtol=0.0)
    with pytest.raises(ValueError, match="max_steps"):
        tj.slide(DISK, SURF, tw, max_steps=0)
    for bad in (0.0, -1.0, float("nan"), [1e-6, 1e-6]):
        with pytest.raises(ValueError, match="duration_rtol"):
            tj.slide(DISK, SURF, tw, duration_rtol=bad)
    assert [RESULTS.message(c) for c in range(len(RESULTS.names))][0] == "converged"
    assert RESULTS.name(RESULTS.max_steps) == "max_steps"


def test_throw_raises_concretely_and_under_jit():
    tw = jnp.array([1.0, 0.0, 10.0])
    with pytest.raises(RuntimeError, match="max_steps"):
        tj.slide(DISK, SURF, tw, max_steps=5, throw=True)
    f = jax.jit(lambda m: tj.slide(DISK, SURF, tw, max_steps=m, throw=True).displacement)
    assert bool(jnp.all(jnp.isfinite(f(4096))))
    with pytest.raises(Exception, match="did not come to rest"):
        jax.block_until_ready(f(5))
    with pytest.raises(RuntimeError, match="no strike produces"):
        tj.strike_for_impulse(2.0, 2.0, 0.5, 0.5, 1.0, 0.3, 0.5, throw=True)


def test_no_recompilation_when_tolerances_bounds_or_values_change():
    from tapjax._sliding.inverse import _solve_one_jit
    from tapjax._sliding.slide import _direct_one
    from tapjax._sliding.trajectory import _trajectory_jit

    tw = jnp.array([0.8, 0.2, 15.0])
    tj.slide(DISK, SURF, tw)
    n = _direct_one._cache_size()
    for kw in (dict(rtol=1e-8), dict(max_steps=1000), dict(s_max=12.0), dict(duration_rtol=float("inf")),
               dict(duration_rtol=1e-6)):
        tj.slide(DISK, SURF, tw, **kw)
    tj.slide(tj.disk(0.07, 0.3), tj.Surface(0.4, 9.8, 1.2), tw, 0.4)
    assert _direct_one._cache_size() == n
    target = jnp.array([0.2, 0.05, 3.0])
    tj.solve_slide(DISK, SURF, target)
    n = _solve_one_jit._cache_size()
    tj.solve_slide(DISK, SURF, target, tol=1e-7, max_iter=12, rtol=1e-9, max_steps=3000)
    tj.solve_slide(tj.disk(0.06, 0.2), tj.Surface(0.3), target, 0.2)
    assert _solve_one_jit._cache_size() == n
    tj.slide_trajectory(DISK, SURF, tw, num_samples=64)
    n = _trajectory_jit._cache_size()
    tj.slide_trajectory(DISK, tj.Surface(0.3), tw, 0.1, rate=250.0, rtol=1e-9, s_max=14.0, num_samples=64)
    assert _trajectory_jit._cache_size() == n


@pytest.mark.slow  # default-run budget: ~15 s
def test_eigendirection_gradient_matches_finite_differences():
    def ratio(ts, radius):
        return tj.eigendirection(tj.disk(radius, 0.1), tj.Surface(0.25, torque_scale=ts))[0]

    g_ts, g_r = jax.grad(ratio, argnums=(0, 1))(1.3, 0.05)
    h = 1e-6
    fd_ts = (float(ratio(1.3 + h, 0.05)) - float(ratio(1.3 - h, 0.05))) / (2 * h)
    fd_r = (float(ratio(1.3, 0.05 + 1e-8)) - float(ratio(1.3, 0.05 - 1e-8))) / 2e-8
    assert float(g_ts) == pytest.approx(fd_ts, rel=1e-6)
    assert float(g_r) == pytest.approx(fd_r, rel=1e-6)
    # dimensional analysis: omega/v scales as 1/R, so R d(ratio)/dR = -ratio
    assert float(g_r) * 0.05 == pytest.approx(-float(ratio(1.3, 0.05)), rel=1e-9)
    assert float(jax.jacfwd(ratio)(1.3, 0.05)) == pytest.approx(float(g_ts), rel=1e-10)


@pytest.mark.slow  # default-run budget: compiles for about a minute
def test_table_inverse_has_implicit_derivatives():
    body = tj.annulus(0.02, 0.05, 0.1)
    target = jnp.array([0.3, 0.1, 4.0])

    def solve(t, ts):
        return tj.solve_slide(body, tj.Surface(0.25, torque_scale=ts), t, method="table").twist0

    jt, jts = jax.jacfwd(solve, argnums=(0, 1))(target, 1.1)
    h = 1e-6
    fd = np.stack([(solve(target.at[i].add(h), 1.1) - solve(target.at[i].add(-h), 1.1)) / (2 * h)
                   for i in range(3)], 1)
    assert np.max(np.abs(np.asarray(jt) - fd)) <= 1e-6 * np.max(np.abs(fd))
    fd_ts = (solve(target, 1.1 + h) - solve(target, 1.1 - h)) / (2 * h)
    np.testing.assert_allclose(np.asarray(jts), fd_ts, rtol=1e-6, atol=1e-6 * np.max(np.abs(fd_ts)))
    # a table passed in gives the same answer as one built per call
    table = tj.axisymmetric_table(body, tj.Surface(0.25, torque_scale=1.1))
    a = tj.solve_slide(body, tj.Surface(0.25, torque_scale=1.1), target, table=table)
    np.testing.assert_allclose(np.asarray(a.twist0), np.asarray(solve(target, 1.1)), rtol=1e-13)
    assert bool(a.converged)


def test_solve_reports_its_iteration_bound():
    square = tj.rectangle(0.0762, 0.0762, 0.2051)
    target = tj.slide(square, SURF, jnp.array([0.2, 1.5, -30.0]), 1.0).displacement
    res = tj.solve_slide(square, SURF, target, 1.0, method="newton", max_iter=1)
    assert int(res.status) in (RESULTS.max_steps, RESULTS.not_converged) and not bool(res.converged)
    res = tj.solve_slide(square, SURF, target, 1.0, method="newton")
    assert bool(res.converged)
    np.testing.assert_allclose(np.asarray(res.twist0), [0.2, 1.5, -30.0], rtol=1e-6)
    # the body-frame twist at theta0
    tb = np.asarray(res.twist0_body)
    c, s = np.cos(1.0), np.sin(1.0)
    np.testing.assert_allclose(tb[:2], [c * 0.2 + s * 1.5, -s * 0.2 + c * 1.5], rtol=1e-6)


def test_pytree_idiom_validates_once_and_replaces():
    with pytest.raises(ValueError, match="radius"):
        tj.Disk(radius=-1.0, mass=1.0)  # direct construction validates too
    d = tj.disk(0.05, 0.1)
    assert float(d.replace(radius=0.07).radius) == 0.07
    with pytest.raises(ValueError, match="mass"):
        d.replace(mass=0.0)
    with pytest.raises(ValueError, match="e "):
        tj.ContactModel(0.2, 1.5)
    cm = tj.ContactModel(0.2, 0.6).replace(law="newton")
    assert cm.law == "newton"
    # transformations rebuild objects without re-validating (cotangents may be negative)
    g = jax.grad(lambda b: -b.inertia)(d)
    assert float(g.mass) < 0
    px, py, mode = tj.impact_impulse(3.0, 2.0, 0.5, -1.0, 0.3, 0.2, 0.6)
    assert tj.IMPACT_MODES[int(mode)] == "C-sticking" and float(py) > 0
