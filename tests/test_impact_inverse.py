"""Inverse impact (Appendix A.2): round trips in every mode, the friction-cone limit, Tables A.2-A.4."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import tapjax as tj


def _random(n, seed):
    rng = np.random.default_rng(seed)
    B1 = rng.uniform(0.1, 5, n)
    B2 = rng.uniform(0.1, 5, n)
    B3 = rng.uniform(-1, 1, n) * np.sqrt(B1 * B2) * rng.uniform(0, 0.995, n)
    v = rng.uniform(0.05, 3, n)
    beta = rng.uniform(-1.5, 1.5, n)
    return B1, B2, B3, v, beta, rng.uniform(0, 1.5, n), rng.uniform(0, 1, n)


@pytest.mark.parametrize("law", ["poisson", "newton"])
def test_round_trip_every_mode(law):
    B1, B2, B3, v, beta, mu, e = _random(5000, 11)
    C0, S0 = -v * np.cos(beta), v * np.sin(beta)
    fwd = tj.impact_impulse(B1, B2, B3, C0, S0, mu, e, law=law)
    st = tj.strike_for_impulse(B1, B2, B3, fwd.Px, fwd.Py, mu, e, law=law)
    assert bool(jnp.all(st.feasible))
    back = tj.impact_impulse(B1, B2, B3, -st.speed * jnp.cos(st.incidence), st.speed * jnp.sin(st.incidence), mu, e,
                             law=law)
    rel = np.hypot(back.Px - fwd.Px, back.Py - fwd.Py) / np.hypot(fwd.Px, fwd.Py)
    modes = np.asarray(fwd.mode)
    for m in range(5):
        assert np.sum(modes == m) > 5, f"mode {tj.IMPACT_MODES[m]} under-sampled"
        assert np.max(rel[modes == m]) <= 1e-9
    # outside sliding, the striker setting is unique: recovered exactly
    ns = modes != 0
    np.testing.assert_allclose(np.asarray(st.speed)[ns], v[ns], rtol=1e-8)
    np.testing.assert_allclose(np.asarray(st.incidence)[ns], beta[ns], rtol=1e-8, atol=1e-9)
    assert np.all(np.asarray(st.mode)[ns] == modes[ns])
    # a sliding impulse is reached from every steeper angle; the slowest setting is returned
    assert np.all(np.asarray(st.speed)[~ns] <= v[~ns] * (1 + 1e-9))


def test_outside_friction_cone_not_producible():
    st = tj.strike_for_impulse(2.0, 2.0, 0.5, 0.5, 1.0, 0.3, 0.5)
    assert not bool(st.feasible) and np.isnan(float(st.speed)) and int(st.mode) == -1
    st = tj.strike_for_impulse(2.0, 2.0, 0.5, 0.0, -1.0, 0.3, 0.5)  # tensile
    assert not bool(st.feasible)
    # on the cone's edge (|Px/Py| = mu_r): producible, by the slowest setting, and the
    # forward model at that setting gives the impulse back in the mode reported
    st = tj.strike_for_impulse(2.0, 2.0, 0.5, 0.3, 1.0, 0.3, 0.5)
    assert bool(st.feasible)
    back = tj.impact_impulse(2.0, 2.0, 0.5, st.C0, st.S0, 0.3, 0.5)
    np.testing.assert_allclose([float(back.Px), float(back.Py)], [0.3, 1.0], rtol=1e-12)
    assert int(back.mode) == int(st.mode)
    steeper = tj.impact_impulse(2.0, 2.0, 0.5, -1.2 * np.cos(1.2), 1.2 * np.sin(1.2), 0.3, 0.5)
    assert tj.IMPACT_MODES[int(steeper.mode)] == "sliding"  # steeper strikes slide throughout
    fast = tj.strike_for_impulse(2.0, 2.0, 0.5, float(steeper.Px), float(steeper.Py), 0.3, 0.5)
    assert float(fast.speed) <= 1.2 * (1 + 1e-12)
    with pytest.raises(ValueError, match="positive definite"):
        tj.strike_for_impulse(1.0, 1.0, 2.0, 0.1, 1.0, 0.3, 0.5)


def test_table_A4_generalized_central_impacts():
    """B3 = 0: C-sticking for |Px/Py| < mu_r/(1+e), R-sticking up to mu_r, sliding at mu_r;
    the striker velocities are C0 = -B2 Py/(1+e), S0 = -B1 Px (Eqs. A.36-A.37)."""
    B1, B2, mu, e = 3.0, 2.0, 0.4, 0.6
    for ratio in np.linspace(-0.999 * mu, 0.999 * mu, 41):
        st = tj.strike_for_impulse(B1, B2, 0.0, ratio, 1.0, mu, e)
        name = tj.IMPACT_MODES[int(st.mode)]
        if abs(ratio) < mu / (1 + e) * (1 - 1e-9):
            assert name == "C-sticking"
            np.testing.assert_allclose([st.C0, st.S0], [-B2 / (1 + e), -B1 * ratio], rtol=1e-12, atol=1e-15)
        elif abs(ratio) > mu / (1 + e) * (1 + 1e-9):
            assert name == "R-sticking"


def test_table_A2_A3_ratio_ranges():
    """Sweeping the angle of incidence covers the whole friction cone, each ratio by one mode,
    and the ratio is monotone in the angle (B independent of the angle)."""
    for B3 in (0.8, -0.8, 2.5, -2.5):  # |B3/B1| < mu_r (Table A.2) and > mu_r (Table A.3)
        B1, B2, mu, e = 3.0, 4.0, 0.5, 0.5
        beta = np.linspace(-1.55, 1.55, 4001)
        r = tj.impact_impulse(B1, B2, B3, -np.cos(beta), np.sin(beta), mu, e)
        ratio = np.asarray(r.Px / r.Py)
        assert np.all(np.diff(ratio) <= 1e-12)  # more CCW incidence, more -x impulse
        np.testing.assert_allclose([ratio.max(), ratio.min()], [mu, -mu], rtol=1e-12)
        modes = set(np.asarray(r.mode).tolist())
        if abs(B3 / B1) < mu:
            assert modes == {0, 1, 2}
        else:
            assert 3 in modes or 4 in modes


def test_geometric_inverse_strike_for_twist():
    sq = tj.rectangle(0.076, 0.076, 0.205)
    ball = tj.Striker.sphere(0.0293, 0.0127)
    c, n = jnp.array([-0.038, -0.0193]), jnp.array([1.0, 0.0])
    r = tj.strike(sq, ball, contact=c, normal=n, speed=1.05, incidence=0.2, mu_r=0.2, e=0.76)
    st = tj.strike_for_twist(sq, ball, contact=c, normal=n, twist=r.twist, mu_r=0.2, e=0.76)
    assert bool(st.feasible)
    np.testing.assert_allclose([st.speed, st.incidence], [1.05, 0.2], rtol=1e-10)
    # a spin this contact cannot give
    bad = r.twist.at[2].add(1.0)
    st = tj.strike_for_twist(sq, ball, contact=c, normal=n, twist=bad, mu_r=0.2, e=0.76)
    assert not bool(st.feasible) and abs(float(st.omega_residual) - 1.0) < 1e-9


def test_inverse_under_jit_vmap_and_jacfwd():
    f = jax.jit(jax.vmap(lambda px, py: tj.strike_for_impulse(3.0, 2.0, 0.5, px, py, 0.4, 0.6).speed))
    px = jnp.linspace(-0.3, 0.3, 9)
    out = f(px, jnp.ones(9))
    np.testing.assert_allclose(np.asarray(out), np.asarray(tj.strike_for_impulse(3.0, 2.0, 0.5, px, 1.0, 0.4, 0.6).speed),
                               rtol=1e-14)
    g = jax.jacfwd(lambda px: tj.strike_for_impulse(3.0, 2.0, 0.5, px, 1.0, 0.4, 0.6).speed)(0.05)
    h = 1e-6
    fd = (tj.strike_for_impulse(3.0, 2.0, 0.5, 0.05 + h, 1.0, 0.4, 0.6).speed
          - tj.strike_for_impulse(3.0, 2.0, 0.5, 0.05 - h, 1.0, 0.4, 0.6).speed) / (2 * h)
    np.testing.assert_allclose(g, fd, rtol=1e-6)


@pytest.mark.slow  # default-run budget: ~15 s
def test_mode_ranges_tables_A2_A3():
    """impact_mode_ranges: the forward model's mode inside each range of incidence."""
    rng = np.random.default_rng(21)
    checked = 0
    for _ in range(300):
        B1, B2 = rng.uniform(0.2, 4, 2)
        B3 = rng.uniform(-1, 1) * np.sqrt(B1 * B2) * rng.uniform(0, 0.99)
        mu, e = rng.uniform(0.05, 1.2), rng.uniform(0, 1)
        m = tj.impact_mode_ranges(B1, B2, B3, mu, e)
        stop = "sticking" if bool(m.sticks) else "reversed sliding"
        for sign, c_to_r, r_to_s in ((1, float(m.c_to_r), float(m.r_to_sliding)),
                                     (-1, -float(m.c_to_r_minus), -float(m.r_to_sliding_minus))):
            probes = []
            if c_to_r > 1e-6:
                probes.append((c_to_r / 2, f"C-{stop}"))
            if r_to_s - c_to_r > 1e-6:
                probes.append(((c_to_r + r_to_s) / 2, f"R-{stop}"))
            if r_to_s < 1.45:
                probes.append((r_to_s + 0.05, "sliding"))
            for beta, want in probes:
                mode = tj.impact_impulse(B1, B2, B3, -np.cos(beta), sign * np.sin(beta), mu, e).mode
                assert tj.IMPACT_MODES[int(mode)] == want, (B1, B2, B3, mu, e, sign, beta, want)
                checked += 1
        beta = float(m.r_to_sliding)
        if 0 < beta < 1.5:  # at the sliding boundary the impulse ratio is the cone's edge
            np.testing.assert_allclose(float(m.ratio_r_to_sliding), -mu, rtol=1e-9)
    assert checked > 500
