"""One collision (Appendix A.1): agreement with an exact piece-by-piece trace of the
impulse path, the thesis's closed forms in their regimes, limits, energy, symmetry, AD."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import tapjax as tj
from reference_impact import trace_impulse


def random_case(rng):
    B1, B2 = rng.uniform(0.1, 5.0, 2)
    B3 = rng.uniform(-1, 1) * np.sqrt(B1 * B2) * rng.uniform(0.0, 0.995)
    C0 = -rng.uniform(0.05, 3.0)
    S0 = rng.normal() * rng.choice([0.0, 0.05, 0.5, 2.0])
    mu = rng.choice([0.0, rng.uniform(0.0, 1.5)])
    e = rng.choice([0.0, 1.0, rng.uniform()])
    return B1, B2, B3, C0, S0, mu, e


CASES = [random_case(np.random.default_rng(s)) for s in range(600)]


@pytest.mark.parametrize("law", ["poisson", "newton"])
def test_against_exact_path_trace_every_mode(law):
    worst, seen = 0.0, set()
    for case in CASES:
        Px, Py, mode = tj.impact_impulse(*case, law=law)
        rx, ry, rmode = trace_impulse(*case, law=law)
        scale = max(abs(rx), abs(ry))
        worst = max(worst, abs(float(Px) - rx) / scale, abs(float(Py) - ry) / scale)
        assert int(mode) == rmode, (case, int(mode), rmode)
        seen.add(rmode)
    assert worst <= 1e-12
    assert seen == {0, 1, 2, 3, 4}, f"random cases must cover every mode, saw {seen}"


def test_vectorised_equals_scalar():
    arr = [np.array(c) for c in zip(*CASES[:50])]
    Px, Py, mode = tj.impact_impulse(*arr)
    for i, case in enumerate(CASES[:50]):
        s = tj.impact_impulse(*case)
        assert float(Px[i]) == float(s.Px) and float(Py[i]) == float(s.Py) and int(mode[i]) == int(s.mode)


# Thesis closed forms (Eqs. A.21-A.31), with the mu_r the text extraction dropped restored.
def thesis_closed_form(B1, B2, B3, C0, S0, mu, e, mode):
    s = 1.0 if S0 >= 0 else -1.0
    if mode == "sliding":
        Py = -(1 + e) * C0 / (B2 + s * mu * B3)
        return -s * mu * Py, Py
    if mode == "R-sticking":
        Py = -(1 + e) * C0 / (B2 + s * mu * B3)
        return (B3 * Py - S0) / B1, Py
    if mode == "C-sticking":
        Py = -(1 + e) * (B1 * C0 + B3 * S0) / (B1 * B2 - B3**2)
        return (B3 * Py - S0) / B1, Py
    if mode == "R-reversed sliding":
        Py = -(1 + e) * C0 / (B2 + s * mu * B3)
        return s * mu * Py - 2 * s * mu * S0 / (B3 + s * mu * B1), Py
    if mode == "C-reversed sliding":
        Py = -(1 + e) * (C0 + 2 * s * mu * B3 * S0 / (B3 + s * mu * B1)) / (B2 - s * mu * B3)
        return s * mu * Py - 2 * s * mu * S0 / (B3 + s * mu * B1), Py
    raise AssertionError(mode)


def test_closed_forms_A21_A31_in_their_regimes():
    counts = dict.fromkeys(tj.IMPACT_MODES, 0)
    for case in CASES:
        Px, Py, mode = tj.impact_impulse(*case)
        name = tj.IMPACT_MODES[int(mode)]
        cx, cy = thesis_closed_form(*case, name)
        scale = max(abs(cx), abs(cy))
        assert abs(float(Px) - cx) <= 1e-12 * scale and abs(float(Py) - cy) <= 1e-12 * scale, (case, name)
        counts[name] += 1
    assert min(counts.values()) > 0, counts


def test_table_A1_classification():
    """Mode from Pd = s S0 (B2 + s mu B3), Pq = -C0 (mu B1 + s B3) and mu vs |mu_s| (Table A.1)."""
    for B1, B2, B3, C0, S0, mu, e in CASES:
        s = 1.0 if S0 >= 0 else -1.0
        Pd, Pq = s * S0 * (B2 + s * mu * B3), -C0 * (mu * B1 + s * B3)
        mode = tj.IMPACT_MODES[int(tj.impact_impulse(B1, B2, B3, C0, S0, mu, e).mode)]
        if Pd >= (1 + e) * Pq:
            assert mode == "sliding"
        else:
            phase = "C" if Pq > Pd else "R"
            sticks = mu >= abs(B3 / B1)
            assert mode == (f"{phase}-sticking" if sticks else f"{phase}-reversed sliding")
            if not sticks:
                assert S0 * B3 > 0 or S0 == 0


def test_frictionless_and_central_limits():
    rng = np.random.default_rng(5)
    for _ in range(50):
        B1, B2, B3, C0, S0, _, e = random_case(rng)
        for law in ("poisson", "newton"):
            Px, Py, _ = tj.impact_impulse(B1, B2, B3, C0, S0, 0.0, e, law=law)
            assert float(Px) == 0.0
            np.testing.assert_allclose(float(Py), -(1 + e) * C0 / B2, rtol=1e-14)
    # direct central impact of two spheres: Newton's law, v1' - v2' = -e (v1 - v2)
    m1, m2, v1, v2, e = 0.3, 0.7, -1.0, 0.5, 0.6
    B = 1 / m1 + 1 / m2
    Px, Py, mode = tj.impact_impulse(B, B, 0.0, v1 - v2, 0.0, 0.4, e)
    u1, u2 = v1 + float(Py) / m1, v2 - float(Py) / m2
    np.testing.assert_allclose(u1 - u2, -e * (v1 - v2), rtol=1e-14)
    assert float(Px) == 0.0 and tj.IMPACT_MODES[int(mode)] == "C-sticking"


def test_poisson_never_gains_energy_newton_can():
    gains = {"poisson": 0, "newton": 0}
    for law in gains:
        for case in CASES:
            Px, Py, _ = tj.impact_impulse(*case, law=law)
            dE = float(tj.impact_energy_change(case[0], case[1], case[2], case[3], case[4], Px, Py))
            ke_scale = case[3] ** 2 / case[1] + case[4] ** 2 / case[0]
            if dE > 1e-12 * ke_scale:
                gains[law] += 1
    assert gains["poisson"] == 0
    assert gains["newton"] > 0  # Kane's paradox (the docstring example is one such case)
    Px, Py, _ = tj.impact_impulse(1.2, 1.0, 1.0, -1.0, 0.1, 1.0, 1.0, law="newton")
    assert float(tj.impact_energy_change(1.2, 1.0, 1.0, -1.0, 0.1, Px, Py)) > 0.4


def test_energy_change_equals_kinetic_energy_of_bodies():
    """impact_energy_change agrees with the bodies' kinetic energies before and after."""
    body = tj.rectangle(0.08, 0.05, 0.3)
    striker = tj.Striker.general(0.1, 2e-5, (0.004, -0.02))
    c = tj.collide(body, striker, contact=(-0.04, 0.01), normal=(1.0, 0.0), twist=jnp.array([0.1, 0.0, 1.0]),
                   striker_twist=jnp.array([1.0, 0.3, -2.0]), mu_r=0.5, e=0.7)

    def ke(tw, m, i):
        return 0.5 * m * (tw[0] ** 2 + tw[1] ** 2) + 0.5 * i * tw[2] ** 2

    before = ke(jnp.array([0.1, 0.0, 1.0]), 0.3, body.inertia) + ke(jnp.array([1.0, 0.3, -2.0]), 0.1, 2e-5)
    after = ke(c.twist, 0.3, body.inertia) + ke(c.striker_twist, 0.1, 2e-5)
    B1, B2, B3 = tj.impact_parameters(body, striker, contact=(-0.04, 0.01), normal=(1.0, 0.0))
    dE = tj.impact_energy_change(B1, B2, B3, c.C0, c.S0, c.contact_impulse[0], c.contact_impulse[1])
    np.testing.assert_allclose(float(after - before), float(dE), rtol=1e-12)


def test_mirror_symmetry():
    for B1, B2, B3, C0, S0, mu, e in CASES[:200]:
        if S0 == 0:
            continue
        a = tj.impact_impulse(B1, B2, B3, C0, S0, mu, e)
        b = tj.impact_impulse(B1, B2, -B3, C0, -S0, mu, e)  # the mirrored geometry
        np.testing.assert_allclose(float(b.Px), -float(a.Px), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(float(b.Py), float(a.Py), rtol=1e-12)
        assert int(a.mode) == int(b.mode)
        c = tj.impact_impulse(B1, B2, 0.0, C0, -S0, mu, e)  # central: S0 -> -S0 alone flips Px
        d = tj.impact_impulse(B1, B2, 0.0, C0, S0, mu, e)
        np.testing.assert_allclose(float(c.Px), -float(d.Px), rtol=1e-12, atol=1e-15)


def test_impulse_is_continuous_across_mode_boundaries():
    # sweep S0 through sliding -> R-sticking -> C-sticking for a fixed contact
    B1, B2, B3, C0, mu, e = 3.0, 2.0, 0.4, -1.0, 0.3, 0.5
    S0 = np.linspace(-3, 3, 20001)
    Px, Py, mode = tj.impact_impulse(B1, B2, B3, C0, S0, mu, e)
    assert len(set(np.asarray(mode).tolist())) >= 3
    assert np.max(np.abs(np.diff(np.asarray(Px)))) < 1e-3 and np.max(np.abs(np.diff(np.asarray(Py)))) < 1e-3


def test_jit_vmap_jacfwd_grad_and_fd():
    f = jax.jit(lambda x: jnp.stack(tj.impact_impulse(x[0], x[1], x[2], x[3], x[4], x[5], x[6])[:2]))
    for case in CASES[:80]:
        x = jnp.array(case, dtype=float)
        J = jax.jacfwd(f)(x)
        g = jax.grad(lambda x: f(x)[0] + 2 * f(x)[1])(x)
        assert np.all(np.isfinite(J)) and np.all(np.isfinite(g))
        np.testing.assert_allclose(g, J[0] + 2 * J[1], rtol=1e-12, atol=1e-12)
        # central differences away from mode boundaries (skip when a step changes the mode)
        h = 1e-6
        m0 = int(tj.impact_impulse(*case).mode)
        for i in (0, 1, 2, 3, 4, 6):
            dx = jnp.zeros(7).at[i].set(h)
            if i == 6 and not (h <= case[6] <= 1 - h):
                continue
            mp, mm = int(tj.impact_impulse(*(x + dx)).mode), int(tj.impact_impulse(*(x - dx)).mode)
            if mp != m0 or mm != m0:
                continue
            fd = (f(x + dx) - f(x - dx)) / (2 * h)
            np.testing.assert_allclose(J[:, i], fd, rtol=1e-5, atol=1e-7)
    batch = jnp.array(CASES[:40], dtype=float)
    np.testing.assert_allclose(np.asarray(jax.vmap(f)(batch)), np.stack([np.asarray(f(c)) for c in batch]), rtol=1e-15)


def test_invalid_input_errors_and_flags():
    good = dict(B1=3.0, B2=2.0, B3=0.5, C0=-1.0, S0=0.2, mu_r=0.3, e=0.5)
    for key, bad, msg in [("C0", 0.0, "C0"), ("C0", 0.5, "approach"), ("e", 1.2, "e "), ("e", -0.1, "e "),
                          ("mu_r", -0.1, "mu_r"), ("B3", 3.0, "positive definite"), ("B1", -1.0, "positive definite"),
                          ("S0", float("nan"), "S0")]:
        kw = dict(good, **{key: bad})
        with pytest.raises(ValueError, match=msg):
            tj.impact_impulse(**kw)
    with pytest.raises(ValueError, match="law"):
        tj.impact_impulse(**good, law="stronge")
    # traced: flagged, NaN
    f = jax.jit(lambda c0: tj.impact_impulse(3.0, 2.0, 0.5, c0, 0.2, 0.3, 0.5))
    r = f(0.5)
    assert int(r.mode) == tj.INVALID_IMPACT and np.isnan(float(r.Px)) and np.isnan(float(r.Py))
    assert int(f(-0.5).mode) >= 0


def test_no_recompile_when_values_change():
    f = jax.jit(tj.impact_impulse)
    f(3.0, 2.0, 0.5, -1.0, 0.2, 0.3, 0.5)
    n = f._cache_size()
    f(2.0, 2.5, -0.5, -2.0, -0.7, 0.1, 0.9)
    assert f._cache_size() == n


def test_tangential_restitution_model():
    rng = np.random.default_rng(9)
    for _ in range(100):
        B1, B2, B3, C0, S0, mu, e = random_case(rng)
        et = rng.uniform(-1, 1)
        Px, Py, mode = tj.tangential_restitution_impulse(B1, B2, B3, C0, S0, mu, e, et)
        if int(mode) < 0:
            assert B2 - mu * abs(B3) <= 0
            continue
        S = S0 + B1 * float(Px) - B3 * float(Py)
        C = C0 - B3 * float(Px) + B2 * float(Py)
        np.testing.assert_allclose(C, -e * C0, rtol=1e-10, atol=1e-12)  # Newton's normal law
        if tj.IMPACT_MODES[int(mode)] == "sliding":
            np.testing.assert_allclose(abs(float(Px)), mu * float(Py), rtol=1e-12)
        else:
            np.testing.assert_allclose(S, -et * S0, rtol=1e-10, atol=1e-12)
            assert abs(float(Px)) <= mu * float(Py) * (1 + 1e-12)
    with pytest.raises(ValueError, match="e_t"):
        tj.tangential_restitution_impulse(3.0, 2.0, 0.5, -1.0, 0.2, 0.3, 0.5, 1.5)
