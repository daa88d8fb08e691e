"""Slides to rest: closed forms, agreement with solve_ivp, scaling, symmetry, AD."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import tapjax as tj

S = tj.Surface(0.25)
DISK = tj.disk(0.05, 0.1)


def _reference(body, surface, twist, theta0=0.0, *, rtol=1e-13, stop=1e-10, dense=False):
    """solve_ivp (DOP853, rtol 1e-13) in time with a terminal event at 1e-10 of the
    initial speed; friction from tapjax.friction_wrench (itself checked against
    quadrature in test_friction).  ``dense=True`` returns the solution object (dense
    output) instead of the displacement and duration."""
    wf = jax.jit(lambda tw, th: tj.friction_wrench(body, surface, tw, th))
    M, I = float(body.mass), float(body.inertia)
    k = np.sqrt(I / M)
    r0 = np.sqrt(twist[0] ** 2 + twist[1] ** 2 + k * k * twist[2] ** 2)

    def f(t, y):
        w = np.asarray(wf(jnp.asarray(y[:3]), y[5]))
        return [w[0] / M, w[1] / M, w[2] / I, y[0], y[1], y[2]]

    def ev(t, y):
        return np.sqrt(y[0] ** 2 + y[1] ** 2 + k * k * y[2] ** 2) - stop * r0

    ev.terminal = True
    sol = solve_ivp(f, [0, 1e3], [*twist, 0, 0, theta0], method="DOP853", rtol=rtol, atol=1e-2 * rtol * r0,
                    events=ev, dense_output=dense)
    if dense:
        return sol
    y = sol.y_events[0][0]
    return np.array([y[3], y[4], y[5] - theta0]), sol.t_events[0][0]


@pytest.mark.parametrize("body", [DISK, tj.ring(0.05, 0.1), tj.annulus(0.02, 0.05, 0.1), tj.rectangle(0.07, 0.04, 0.1)])
def test_closed_forms_translation_and_spin(body):
    mu, g = 0.25, 9.81
    for v0, direction in [(1.3, 0.0), (0.4, 2.0)]:
        tw = jnp.array([v0 * np.cos(direction), v0 * np.sin(direction), 0.0])
        r = tj.slide(body, S, tw, 0.3)
        assert bool(r.converged)
        assert float(jnp.hypot(r.displacement[0], r.displacement[1])) == pytest.approx(v0**2 / (2 * mu * g), rel=1e-12)
        assert float(r.duration) == pytest.approx(v0 / (mu * g), rel=1e-12)
        assert abs(float(r.displacement[2])) < 1e-14
    if isinstance(body, tj.Polygon):
        return
    for ts in [1.0, 2.17]:
        surf = tj.Surface(mu, g, ts)
        w0 = -7.0
        r = tj.slide(body, surf, jnp.array([0.0, 0.0, w0]))
        denom = mu * g * ts * float(body.abs_moment)
        assert float(r.displacement[2]) == pytest.approx(-float(body.inertia) * w0**2 / (2 * denom), rel=1e-12)
        assert float(r.duration) == pytest.approx(float(body.inertia) * abs(w0) / denom, rel=1e-12)
        assert float(jnp.max(jnp.abs(r.displacement[:2]))) < 1e-15


def _random_twists(seed, n):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        v = rng.uniform(0.05, 2.0)
        a = rng.uniform(-np.pi, np.pi)
        out.append(np.array([v * np.cos(a), v * np.sin(a), rng.uniform(-60, 60)]))
    return out


@pytest.mark.parametrize("twist", _random_twists(0, 3))
def test_disk_against_solve_ivp(twist):
    want, t_want = _reference(DISK, S, twist)
    r = tj.slide(DISK, S, jnp.asarray(twist))
    got = np.asarray(r.displacement)
    assert bool(r.converged)
    assert np.linalg.norm(got[:2] - want[:2]) / np.linalg.norm(want[:2]) < 1e-7
    assert abs(got[2] - want[2]) / abs(want[2]) < 1e-7
    assert float(r.duration) == pytest.approx(t_want, rel=1e-7)


@pytest.mark.parametrize("twist", _random_twists(1, 3))
def test_polygon_against_solve_ivp(twist):
    body = tj.polygon([[0.0, 0.0], [0.06, -0.01], [0.07, 0.03], [0.02, 0.05]], 0.15)
    want, t_want = _reference(body, S, twist, 0.4)
    r = tj.slide(body, S, jnp.asarray(twist), 0.4)
    got = np.asarray(r.displacement)
    assert bool(r.converged)
    assert np.linalg.norm(got[:2] - want[:2]) / np.linalg.norm(want[:2]) < 1e-7
    assert abs(got[2] - want[2]) / max(abs(want[2]), 1e-3) < 1e-7
    assert float(r.duration) == pytest.approx(t_want, rel=1e-7)


@pytest.mark.parametrize("twist", _random_twists(1, 2) + [np.array([1.5, -0.4, 2.0])])
def test_final_pose_mode_against_solve_ivp(twist):
    """``duration_rtol=inf`` stops once the displacement has settled: the displacement
    keeps the direct integration's accuracy against the independent solve_ivp slide, in
    fewer steps, and the duration stays within the documented ``rtol / u`` of the stop."""
    body = tj.polygon([[0.0, 0.0], [0.06, -0.01], [0.07, 0.03], [0.02, 0.05]], 0.15)
    want, t_want = _reference(body, S, twist, 0.4)
    full = tj.slide(body, S, jnp.asarray(twist), 0.4)
    fast = tj.slide(body, S, jnp.asarray(twist), 0.4, duration_rtol=float("inf"))
    got = np.asarray(fast.displacement)
    assert bool(fast.converged)
    assert np.linalg.norm(got[:2] - want[:2]) / np.linalg.norm(want[:2]) < 1e-7
    assert abs(got[2] - want[2]) / max(abs(want[2]), 1e-3) < 1e-7
    assert int(fast.steps) < int(full.steps)
    assert float(fast.duration) == pytest.approx(t_want, rel=1e-4)
    assert float(full.duration) == pytest.approx(t_want, rel=1e-7)
    # the batch loop takes the same steps (same stepper)
    batch = tj.slide_batch(body, S, jnp.asarray(twist)[None], 0.4, duration_rtol=float("inf"))
    np.testing.assert_allclose(np.asarray(batch.displacement[0]), got, rtol=1e-12, atol=1e-15)
    assert int(batch.steps[0]) == int(fast.steps)


def test_trajectory_scaling_and_symmetry():
    tw = jnp.array([0.7, 0.0, 12.0])
    d1 = tj.slide(DISK, S, tw).displacement
    d2 = tj.slide(DISK, S, 2.5 * tw).displacement
    np.testing.assert_allclose(d2, 6.25 * d1, rtol=1e-8, atol=1e-14)
    dm = tj.slide(DISK, S, tw * jnp.array([1.0, 1.0, -1.0])).displacement
    assert float(dm[0]) == pytest.approx(float(d1[0]), rel=1e-10)  # x_f even in omega0
    assert float(dm[2]) == pytest.approx(-float(d1[2]), rel=1e-10)  # theta_f odd


def test_monotonicity_implications_2_16_to_2_19():
    f = jax.jit(jax.vmap(lambda tw: tj.slide(DISK, S, tw).displacement))
    base = np.array([0.8, 0.0, 15.0])
    more_v = base + [0.1, 0, 0]
    more_w = base + [0, 0, 2.0]
    d = np.asarray(f(jnp.asarray([base, more_v, more_w])))
    assert d[1, 0] > d[0, 0] and d[1, 2] > d[0, 2]  # 2.16, 2.17
    assert d[2, 0] > d[0, 0] and d[2, 2] > d[0, 2]  # 2.18, 2.19


def test_ratio_map_is_monotone_and_ends_on_eigendirection():
    ratios = jnp.linspace(1.0, 80.0, 12)
    xr = jax.jit(jax.vmap(lambda w: tj.displacement_ratio(DISK, S, w)))(ratios)
    assert np.all(np.diff(np.asarray(xr)) < 0)
    w_star, ok = tj.eigendirection(DISK, S)
    assert bool(ok)
    # a slide started on the eigendirection keeps x_f/theta_f = v0/omega0 (constant ratio)
    d = tj.slide(DISK, S, jnp.array([1.0, 0.0, float(w_star)])).displacement
    assert float(d[0] / d[2]) == pytest.approx(1.0 / float(w_star), rel=1e-8)
    # the literature value for a uniform disk: v/(R omega) -> 0.653 (Farkas et al. 2003)
    q_star = 1.0 / (float(w_star) * 0.05)
    assert q_star == pytest.approx(0.653, abs=5e-4)


@pytest.mark.parametrize("body", [DISK, tj.rectangle(0.07, 0.04, 0.1), tj.barbell(0.1, 0.1)])
def test_energy_never_increases_along_trajectory(body):
    tr = tj.slide_trajectory(body, S, jnp.array([0.9, 0.3, 10.0]), 0.2)
    tw = np.asarray(tr.twists)
    e = 0.5 * float(body.mass) * (tw[:, 0] ** 2 + tw[:, 1] ** 2) + 0.5 * float(body.inertia) * tw[:, 2] ** 2
    assert np.all(np.diff(e) <= 1e-12 * e[0])
    assert bool(tr.complete) and bool(tr.converged)
    r = tj.slide(body, S, jnp.array([0.9, 0.3, 10.0]), 0.2)
    np.testing.assert_allclose(np.asarray(tr.poses[-1]) - [0, 0, 0.2], np.asarray(r.displacement), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("body", [DISK, pytest.param(tj.rectangle(0.07, 0.04, 0.1), marks=pytest.mark.slow)])
def test_jacfwd_grad_and_finite_differences_agree(body):
    kw = dict(rtol=1e-13)
    tw = jnp.array([0.8, 0.2, 15.0])
    f = lambda t: tj.slide(body, S, t, 0.3, **kw).displacement  # noqa: E731
    jf = np.asarray(jax.jacfwd(f)(tw))
    jr = np.asarray(jax.jacrev(f)(tw))
    h = 1e-5
    fd = np.stack([(np.asarray(f(tw + h * e)) - np.asarray(f(tw - h * e))) / (2 * h) for e in np.eye(3)], 1)
    scale = np.max(np.abs(jf))
    assert np.max(np.abs(jf - jr)) / scale < 1e-12
    assert np.max(np.abs(jf - fd)) / scale < 1e-6
    # surface leaves and theta0
    g = jax.grad(lambda s: tj.slide(body, s, tw, 0.3, **kw).displacement[0])(S)
    hmu = 1e-6
    fd_mu = (float(tj.slide(body, tj.Surface(0.25 + hmu), tw, 0.3, **kw).displacement[0])
             - float(tj.slide(body, tj.Surface(0.25 - hmu), tw, 0.3, **kw).displacement[0])) / (2 * hmu)
    assert float(g.mu) == pytest.approx(fd_mu, rel=1e-6)


def test_body_parameter_gradient():
    kw = dict(rtol=1e-13)
    tw = jnp.array([0.8, 0.2, 15.0])
    g = jax.grad(lambda r: tj.slide(tj.disk(r, 0.1), S, tw, **kw).displacement[2])(0.05)
    h = 1e-7
    fd = (float(tj.slide(tj.disk(0.05 + h, 0.1), S, tw, **kw).displacement[2])
          - float(tj.slide(tj.disk(0.05 - h, 0.1), S, tw, **kw).displacement[2])) / (2 * h)
    assert float(g) == pytest.approx(fd, rel=1e-6)


def test_vmap_matches_loop_and_no_recompilation():
    tws = jnp.asarray(_random_twists(5, 4))
    batched = jax.jit(jax.vmap(lambda t: tj.slide(DISK, S, t).displacement))(tws)
    for i in range(4):
        np.testing.assert_allclose(batched[i], tj.slide(DISK, S, tws[i]).displacement, rtol=1e-12, atol=1e-15)
    from tapjax._sliding.slide import _direct_one

    tj.slide(DISK, tj.Surface(0.3), tws[0])
    n = _direct_one._cache_size()
    tj.slide(tj.disk(0.07, 0.2), tj.Surface(0.4, torque_scale=1.5), tws[1], 0.5)
    # tolerances and bounds are traced too
    tj.slide(DISK, S, tws[2], rtol=1e-8, max_steps=2000, s_max=15.0)
    assert _direct_one._cache_size() == n


def test_convergence_flags_are_honest():
    r = tj.slide(DISK, tj.Surface(0.0), jnp.array([1.0, 0.0, 1.0]))
    assert not bool(r.converged)
    r = tj.slide(DISK, S, jnp.array([1.0, 0.0, 10.0]), max_steps=5)
    assert not bool(r.converged)
    r = tj.slide(DISK, S, jnp.zeros(3))
    assert bool(r.converged) and float(jnp.max(jnp.abs(r.displacement))) == 0.0


def test_barbell_pivot_matches_constrained_rotation():
    """A barbell spun about one of its masses pivots there from the start: the
    closed form is a rotation about that mass with constant deceleration."""
    bb = tj.barbell(0.1, 0.1)
    w0 = 3.0  # below sqrt(mu g / L) so the pivot holds
    # twist with the ICR on the mass at (+0.05, 0): v = -omega z x p
    tw = jnp.array([0.0, -w0 * 0.05, w0])
    r = tj.slide(bb, tj.Surface(0.2), tw)
    alpha = 0.2 * 9.81 * 0.1 * 0.1 / (0.1 * 0.1**2)  # mu g m L / I_pivot
    dth = w0**2 / (2 * alpha)
    assert bool(r.converged)
    assert float(r.displacement[2]) == pytest.approx(dth, rel=1e-6)
    com = np.array([0.05, 0.0]) + np.array([[np.cos(dth), -np.sin(dth)], [np.sin(dth), np.cos(dth)]]) @ [-0.05, 0.0]
    np.testing.assert_allclose(np.asarray(r.displacement[:2]), com, atol=1e-8)
    assert float(r.duration) == pytest.approx(w0 / alpha, rel=1e-6)


def test_invalid_slide_inputs():
    with pytest.raises(ValueError, match="twist0"):
        tj.slide(DISK, S, [1.0, 2.0])
    with pytest.raises(ValueError, match="theta0"):
        tj.slide(DISK, S, [1.0, 0.0, 0.0], theta0=[0.0, 1.0])
    with pytest.raises(ValueError, match="rate"):
        tj.slide_trajectory(DISK, S, [1.0, 0.0, 0.0], rate=-5)
