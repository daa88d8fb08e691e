"""The axisymmetric table fast path against direct integration."""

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


@pytest.mark.parametrize("body", [tj.disk(0.05, 0.1), tj.annulus(0.02, 0.05, 0.1)])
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


def test_auto_takes_the_table_for_large_disk_batches():
    body = tj.disk(0.05, 0.1)
    tw = jnp.tile(_twists(64), (40, 1))  # 2560 >= TABLE_MIN_BATCH (512)
    r = tj.slide(body, S, tw)
    assert int(jnp.max(r.steps)) == 0 and bool(jnp.all(r.converged))
    one = tj.slide(body, S, tw[5])
    np.testing.assert_allclose(np.asarray(r.displacement[5]), np.asarray(one.displacement), rtol=1e-7)


def test_table_rules():
    with pytest.raises(ValueError, match="table"):
        tj.slide(tj.ring(0.05, 0.1), S, _twists(4), method="table")
    with pytest.raises(ValueError, match="batch"):
        tj.slide(tj.disk(0.05, 0.1), S, [1.0, 0.0, 0.0], method="table")
    with pytest.raises(ValueError, match="method"):
        tj.slide(tj.disk(0.05, 0.1), S, [1.0, 0.0, 0.0], method="fast")
    # small batches integrate directly under the default "auto" (steps > 0) and agree
    # with single calls
    r = tj.slide(tj.disk(0.05, 0.1), S, _twists(3))
    assert int(r.steps[2]) > 0
    one = tj.slide(tj.disk(0.05, 0.1), S, _twists(3)[2])
    np.testing.assert_allclose(np.asarray(r.displacement[2]), np.asarray(one.displacement), rtol=1e-12)
