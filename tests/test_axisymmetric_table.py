"""The axisymmetric table fast path against direct integration."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import tapjax as tj

S = tj.Surface(0.25, torque_scale=1.3)


def _twists(n, seed=0):
    rng = np.random.default_rng(seed)
    v = rng.uniform(0.0, 2.0, n)
    a = rng.uniform(-np.pi, np.pi, n)
    w = rng.uniform(-60, 60, n)
    tw = np.stack([v * np.cos(a), v * np.sin(a), w], 1)
    tw[0] = [1.2, 0.0, 0.0]  # pure translation
    tw[1] = [0.0, 0.0, -30.0]  # pure spin
    return jnp.asarray(tw)


# The table path is held to the same 1e-7 relative accuracy as direct integration.
TABLE_TOL = 1e-7


@pytest.mark.parametrize("body", [tj.disk(0.05, 0.1), pytest.param(tj.annulus(0.02, 0.05, 0.1), marks=pytest.mark.slow)])
def test_table_matches_direct_integration(body):
    tw = _twists(200)
    fast = tj.slide(body, S, tw, method="table")
    ref = tj.slide(body, S, tw, method="direct", rtol=1e-13)
    d, dr = np.asarray(fast.displacement), np.asarray(ref.displacement)
    assert bool(jnp.all(fast.converged))
    pos = np.hypot(*(d[:, :2] - dr[:, :2]).T) / np.maximum(np.hypot(*dr[:, :2].T), 1e-300)
    pos[1] = 0.0  # pure spin: no translation in either
    assert np.max(pos) < TABLE_TOL
    th = np.abs(d[:, 2] - dr[:, 2]) / np.maximum(np.abs(dr[:, 2]), 1e-300)
    th[0] = 0.0
    assert np.max(th) < TABLE_TOL
    assert abs(d[1, 0]) < 1e-15 and abs(d[0, 2]) < 1e-15
    np.testing.assert_allclose(np.asarray(fast.duration), np.asarray(ref.duration), rtol=TABLE_TOL)


@pytest.mark.slow  # default-run budget: compiles for about a minute
def test_methods_never_depend_on_the_batch_size():
    """511 and 512 copies of one twist give the same numbers (to 1e-12), and both support
    jacfwd and grad: the default method integrates directly at every batch size."""
    body = tj.disk(0.05, 0.1)
    tw = jnp.array([0.8, 0.2, 15.0])
    one = tj.slide(body, S, tw)
    J1 = jax.jacfwd(lambda t: tj.slide(body, S, t).displacement)(tw)
    rows = {}
    for n in (511, 512):
        batch = tj.slide(body, S, jnp.tile(tw, (n, 1)))
        assert int(jnp.min(batch.steps)) > 0  # integrated, not looked up
        np.testing.assert_allclose(np.asarray(batch.displacement), np.tile(np.asarray(one.displacement), (n, 1)),
                                   rtol=1e-12, atol=1e-15)
        # forward mode through the whole batch: the same Jacobian in every row (vectorised
        # lanes round differently from a single call: 1e-11 of it)
        jac = np.asarray(jax.jit(jax.vmap(jax.jacfwd(lambda t: tj.slide(body, S, t).displacement)))(
            jnp.tile(tw, (n, 1))))
        np.testing.assert_allclose(jac, np.tile(jac[:1], (n, 1, 1)), rtol=1e-13, atol=1e-16)
        np.testing.assert_allclose(jac[0], np.asarray(J1), rtol=1e-9)
        rows[n] = jac[0]
    np.testing.assert_allclose(rows[511], rows[512], rtol=1e-12)
    # reverse mode through a batch
    g = jax.grad(lambda t: jnp.sum(tj.slide(body, S, t).displacement[:, 0]))(jnp.tile(tw, (512, 1)))
    np.testing.assert_allclose(np.asarray(g), np.tile(np.asarray(J1[0]), (512, 1)), rtol=1e-10)


@pytest.mark.slow  # default-run budget: compiles for about a minute
def test_a_table_built_once_serves_every_call_and_is_differentiable():
    body = tj.disk(0.05, 0.1)
    table = tj.axisymmetric_table(body, S)
    assert bool(table.converged)
    tw = _twists(5)
    a = tj.slide(body, S, tw, table=table)
    b = tj.slide(body, S, tw, method="table")
    np.testing.assert_allclose(np.asarray(a.displacement), np.asarray(b.displacement), rtol=1e-13, atol=1e-16)
    assert int(jnp.max(a.steps)) == 0 and bool(jnp.all(a.converged))
    # one twist too (no batch needed)
    c = tj.slide(body, S, tw[3], table=table)
    np.testing.assert_allclose(np.asarray(c.displacement), np.asarray(a.displacement[3]), rtol=1e-13)
    # reverse mode through the table construction (explicit Jacobian): grad wrt the torque
    # scale vs central differences (mu and g enter only through the time scale 1/(mu g))
    twist = jnp.array([0.8, 0.2, 15.0])

    def theta_f(ts):
        return tj.slide(body, tj.Surface(0.25, torque_scale=ts), twist, method="table").displacement[2]

    g = float(jax.grad(theta_f)(1.3))
    h = 1e-6
    fd = (float(theta_f(1.3 + h)) - float(theta_f(1.3 - h))) / (2 * h)
    assert g == pytest.approx(fd, rel=1e-6)


def test_table_rules():
    with pytest.raises(TypeError, match="table"):
        tj.slide(tj.ring(0.05, 0.1), S, _twists(4), method="table")
    with pytest.raises(TypeError, match="table"):
        tj.axisymmetric_table(tj.rectangle(0.1, 0.1, 0.1), S)
    with pytest.raises(ValueError, match="method"):
        tj.slide(tj.disk(0.05, 0.1), S, [1.0, 0.0, 0.0], method="fast")
    table = tj.axisymmetric_table(tj.disk(0.05, 0.1), S)
    with pytest.raises(ValueError, match="another body or surface"):
        tj.slide(tj.disk(0.06, 0.1), S, [1.0, 0.0, 0.0], table=table)
    with pytest.raises(ValueError, match="another body or surface"):
        tj.slide(tj.disk(0.05, 0.1), tj.Surface(0.3), [1.0, 0.0, 0.0], table=table)
    with pytest.raises(ValueError, match="direct"):
        tj.slide(tj.disk(0.05, 0.1), S, [1.0, 0.0, 0.0], method="direct", table=table)
