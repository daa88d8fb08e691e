"""Elliptic building blocks against mpmath at 30 digits."""

import mpmath as mp
import numpy as np
import pytest

from tapjax._core import special as sp

mp.mp.dps = 30
MS = [0.0, 1e-12, 1e-6, 1e-3, 0.1, 0.25, 0.2500001, 0.5, 0.9, 0.99, 1 - 1e-6, 1 - 1e-12]


def _ref(f, m):
    return float(mp.quad(lambda t: f(t, mp.mpf(m)), [0, mp.pi / 2]))


@pytest.mark.parametrize("m", MS)
def test_against_mpmath(m):
    k, e, ekc, rd = (float(x) for x in sp.elliptic_set(m))
    assert k == pytest.approx(float(mp.ellipk(m)), rel=1e-14)
    assert e == pytest.approx(float(mp.ellipe(m)), rel=1e-14)
    assert ekc == pytest.approx(_ref(lambda t, m: mp.cos(t) ** 2 / mp.sqrt(1 - m * mp.sin(t) ** 2), m), rel=1e-13)
    c2, s3, q4 = (float(x) for x in sp.disk_integrals(m))
    assert c2 == pytest.approx(_ref(lambda t, m: mp.cos(t) ** 2 * mp.sqrt(1 - m * mp.sin(t) ** 2), m), rel=1e-13)
    assert s3 == pytest.approx(_ref(lambda t, m: (1 - m * mp.sin(t) ** 2) ** 1.5, m), rel=1e-13)
    assert q4 == pytest.approx(_ref(lambda t, m: mp.cos(t) ** 4 / mp.sqrt(1 - m * mp.sin(t) ** 2), m), rel=1e-13)


def test_limits_at_one_are_finite():
    c2, s3, q4 = (float(x) for x in sp.disk_integrals(1.0))
    assert c2 == pytest.approx(2 / 3, rel=1e-12)
    assert s3 == pytest.approx(2 / 3, rel=1e-12)
    assert q4 == pytest.approx(2 / 3, rel=1e-12)
    assert float(sp.e_minus_kc(1.0)) == pytest.approx(1.0, rel=1e-12)


def test_gradients_finite_and_match_differences():
    import jax

    for m in [0.0, 0.2, 0.6, 0.97]:
        g = jax.grad(lambda m: sum(sp.disk_integrals(m)))(m)
        h = 1e-6
        lo = max(m - h, 0.0)
        fd = (float(sum(sp.disk_integrals(m + h))) - float(sum(sp.disk_integrals(lo)))) / (m + h - lo)
        assert np.isfinite(float(g))
        assert float(g) == pytest.approx(fd, rel=1e-5, abs=1e-7)
