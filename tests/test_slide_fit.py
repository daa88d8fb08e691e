"""Trajectory-level slide fits (tapjax.fit_slides): the trajectory model against an
independent time-domain reference, the support family against reference quadrature,
recovery of simulated truths within the reported error bars, far starts, the
identifiability report, striker mode, the thesis baseline, and named errors.

Compilation dominates: every slide-mode fit here uses the session's six-trial disk log
(conftest.disk_trials), so they share one compiled program (padded to 8 trials)."""

import dataclasses
import math

import jax.numpy as jnp
import numpy as np
import pytest

import tapjax as tj
from reference import wrench_annulus, wrench_ring
from test_sliding import _reference

from conftest import DISK_TRIALS


# ------------------------------------------------------------------ the model


def test_trajectory_at_arbitrary_times_matches_a_time_domain_reference():
    """slide_trajectory(times=...) -- the model the fits evaluate at logged sample times,
    including times before the tap and after rest -- against solve_ivp's dense output."""
    body, surface = tj.disk(0.048, 0.1), tj.Surface(0.17, torque_scale=3.0)
    twist = np.array([0.3, 0.1, 9.0])
    sol = _reference(body, surface, twist, 0.4, rtol=1e-12, stop=1e-9, dense=True)
    t_end = float(sol.t[-1])
    rng = np.random.default_rng(0)
    times = np.sort(np.r_[-0.01, 0.0, rng.uniform(0.0, t_end, 40), t_end + 0.05])
    tr = tj.slide_trajectory(body, surface, twist, 0.4, times=times, rtol=1e-12)
    assert bool(tr.converged)
    ref = sol.sol(np.clip(times, 0.0, t_end))
    pose_ref = np.stack([ref[3], ref[4], ref[5]], -1)
    scale = float(np.hypot(*pose_ref[-1, :2]))
    np.testing.assert_allclose(np.asarray(tr.poses)[:, :2], pose_ref[:, :2], atol=2e-8 * scale)
    np.testing.assert_allclose(np.asarray(tr.poses)[:, 2], pose_ref[:, 2], atol=2e-7)
    assert np.all(np.asarray(tr.twists)[0] == 0.0)  # before the tap: at rest
    np.testing.assert_allclose(np.asarray(tr.twists)[1:-1], np.stack(ref[:3], -1)[1:-1], atol=1e-6 * np.abs(twist).max())


@pytest.mark.slow  # default-run budget: ~10 s
def test_radial_support_loads_are_the_weighted_reference_loads():
    """RadialSupport's loads = sum of uniform-pressure bins and the rim, against the
    independent quadrature of tests/reference.py (annuli, ring)."""
    R, M, mu, g = 0.05, 0.2, 0.3, 9.81
    w = np.array([0.2, 0.3, 0.1, 0.4])  # three bins and the rim
    body = tj.radial_support(R, M, w)
    rng = np.random.default_rng(3)
    for _ in range(6):
        tw = np.array([*rng.normal(0, 0.3, 2), rng.normal(0, 8)])
        got = np.asarray(tj.friction_wrench(body, tj.Surface(mu), jnp.asarray(tw), 0.0))
        ref = sum(w[k] * np.asarray(wrench_annulus(R * k / 3, R * (k + 1) / 3, M, mu, g, 1.0, tw)) for k in range(3))
        ref = ref + w[3] * np.asarray(wrench_ring(R, M, mu, g, 1.0, tw))
        np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-13)
    assert float(body.inertia) == pytest.approx(0.5 * M * R * R)
    with pytest.raises(ValueError, match="weights"):
        tj.radial_support(R, M, [1.0])
    with pytest.raises(ValueError, match="weights"):
        tj.radial_support(R, M, [1.0, -0.5])


# ------------------------------------------------------------------ recovery


@pytest.fixture(scope="module")
def far_fit(disk_trials):
    """Started far off (mu x 2, torque scale 1), as the issue asks."""
    return tj.fit_slides(disk_trials.trials, ("mu", "torque_scale"), initial={"mu": 0.34, "torque_scale": 1.0})


def test_fit_recovers_the_truth_within_its_error_bars(far_fit, disk_trials):
    f, truth = far_fit, disk_trials.truth
    assert f.converged, f.message
    for k in ("mu", "torque_scale"):
        assert 0 < f.stderr[k] < 0.05 * f.values[k]
        assert abs(f.values[k] - DISK_TRIALS[k]) < 4 * f.stderr[k], (k, f.values[k], f.stderr[k])
    tw_true = np.asarray(truth["twist0"])
    assert np.all(np.abs(f.twist0 - tw_true) < 5 * f.twist0_stderr + 1e-12)
    speed, speed_true = np.hypot(*f.twist0[:, :2].T), np.hypot(*tw_true[:, :2].T)
    assert np.all(np.abs(speed / speed_true - 1) < 5e-3)  # the 0.5 %
    assert np.all(np.abs(f.t_impact - np.asarray(truth["t_impact"])) < 5 * f.t_impact_stderr)
    assert 0.8e-4 < f.sigma < 1.2e-4  # the simulated noise, 0.1 mm per coordinate
    assert all(s == tj.RESULTS.converged for s in f.trial_status.values())
    c = f.correlation
    assert np.allclose(np.diag(c), 1.0) and abs(c[0, 1]) < 0.98
    ident = f.identifiability()
    assert ident.rank == 2 and ident.determined == {"mu": True, "torque_scale": True} and not ident.warnings


def test_fit_from_the_default_start_reaches_the_same_optimum(far_fit, disk_trials):
    f = tj.fit_slides(disk_trials.trials, ("mu", "torque_scale"))
    assert f.converged
    for k in f.params:
        assert abs(f.values[k] - far_fit.values[k]) < 1e-3 * far_fit.stderr[k]


def test_predictions_reproduce_the_logged_samples(far_fit, disk_trials):
    pred = far_fit.predict()
    for tr in disk_trials.trials:
        t, pose, twist = pred[tr.id]
        assert np.array_equal(t, tr.t)
        assert np.sqrt(np.mean((pose[:, :2] - tr.pose[:, :2]) ** 2)) < 2e-4
        assert np.all(twist[t < far_fit.t_impact[list(far_fit.ids).index(tr.id)]] == 0.0)


def test_fit_jacobians_match_central_differences(far_fit):
    """The jacfwd Jacobians the fit runs on (through the adaptive slides) against float64
    central differences of its own residuals (same compiled program, no new compile).
    The slides are integrated to rtol 1e-8, whose step-size changes make the residuals
    piecewise smooth at ~1e-10 m: the steps are chosen well above that noise."""
    f = far_fit
    p, q = np.array([f.values[k] for k in f.params]), f.local
    r, st, _, A, B = f.evaluate(p, q)
    assert np.all(st == tj.RESULTS.converged)
    for j in range(len(p)):  # mu, torque scale
        dp = np.zeros_like(p)
        dp[j] = 1e-4 * p[j]
        fd = (f.evaluate(p + dp, q)[0] - f.evaluate(p - dp, q)[0]) / (2 * dp[j])
        assert np.abs(fd - A[:, :, j]).max() <= 2e-3 * np.abs(A[:, :, j]).max(), f.params[j]
    for j, h in [(3, 1e-4), (5, 1e-3), (6, 1e-7)]:  # vx0 [m/s], omega0 [rad/s], the impact time [s]
        dq = np.zeros_like(q)
        dq[:, j] = h
        fd = (f.evaluate(p, q + dq)[0] - f.evaluate(p, q - dq)[0]) / (2 * h)
        assert np.abs(fd - B[:, :, j]).max() <= 2e-3 * np.abs(B[:, :, j]).max(), f.local_names[j]


def test_pure_translations_fix_mu_but_not_the_torque_scale(disk_trials):
    """The identifiability report says so (same compiled program: 2 trials pad to 8)."""
    f = tj.fit_slides(disk_trials.trials.select(["2", "4"]), ("mu", "torque_scale"))
    ident = f.identifiability()
    assert ident.determined["mu"] and not ident.determined["torque_scale"]
    assert any("torque_scale" in w and "pure translations fix mu" in w for w in ident.warnings), ident.warnings
    assert abs(f.values["mu"] - DISK_TRIALS["mu"]) < 4 * f.stderr["mu"]


def test_thesis_procedure_is_worse_than_the_trajectory_fit(far_fit, disk_trials):
    th = tj.fit_slides(disk_trials.trials, ("mu",), method="thesis")
    assert th.method == "thesis" and math.isnan(th.stderr["mu"])
    err_th = abs(th.values["mu"] - DISK_TRIALS["mu"])
    err_tr = abs(far_fit.values["mu"] - DISK_TRIALS["mu"])
    assert err_tr < err_th


@pytest.mark.slow  # default-run budget: ~30 s
def test_striker_mode_recovers_e():
    R = 0.048
    body = tj.disk(R, 0.1)
    s = np.array([-0.6, -0.2, 0.0, 0.3, 0.7, 0.0])
    contacts = np.stack([-R * np.cos(s), -R * np.sin(s)], -1)
    ts = tj.simulate_trials(body, tj.Surface(0.17, torque_scale=3.0), striker=tj.Striker.rod(0.1138),
                            contact_model=tj.ContactModel(0.2, 0.86), contacts=contacts, normals=-contacts / R,
                            speeds=[0.4, 0.5, 0.45, 0.35, 0.5, 0.55], incidences=[0.3, -0.2, 0.0, 0.2, -0.3, 0.0],
                            markers=DISK_TRIALS["markers"], noise=1e-4, seed=4)
    with pytest.raises(ValueError, match="mu_r"):
        tj.fit_slides(ts, ("mu", "torque_scale", "e"))
    f = tj.fit_slides(ts, ("mu", "torque_scale", "e"), known={"mu_r": 0.2})
    assert f.converged and f.mode == "striker"
    for k, v in (("mu", 0.17), ("torque_scale", 3.0), ("e", 0.86)):
        assert abs(f.values[k] - v) < 4 * f.stderr[k], (k, f.values[k], f.stderr[k])
    assert f.stderr["e"] < 0.01 * 0.86


# ------------------------------------------------------------------ errors


def test_bad_input_is_named(disk_trials):
    ts = disk_trials.trials
    with pytest.raises(ValueError, match="params: unknown parameter 'nu'"):
        tj.fit_slides(ts, ("nu",))
    with pytest.raises(ValueError, match="need the striker"):
        tj.fit_slides(ts, ("mu", "e"), mode="slide")
    with pytest.raises(ValueError, match="rim_fraction.*axisymmetric"):
        tj.fit_slides(ts, ("mu", "rim_fraction"), body=tj.rectangle(0.07, 0.07, 0.1))
    with pytest.raises(ValueError, match="initial: mu must be"):
        tj.fit_slides(ts, ("mu",), initial={"mu": -1.0})
    with pytest.raises(ValueError, match="known: unknown parameter"):
        tj.fit_slides(ts, ("mu",), known={"mass": 1.0})
    with pytest.raises(ValueError, match="method"):
        tj.fit_slides(ts, ("mu",), method="magic")
    with pytest.raises(TypeError, match="TrialSet"):
        tj.fit_slides([1, 2], ("mu",))
    still = dataclasses.replace(ts.trials[0], pose=np.repeat(ts.trials[0].pose[:1], ts.trials[0].num_samples, 0),
                                markers=None)
    with pytest.raises(ValueError, match="trial '0'.*no motion"):
        tj.fit_slides(dataclasses.replace(ts, trials=(still,), marker_geometry=None), ("mu",))


# ------------------------------------------------------------------ slow: other bodies


@pytest.mark.slow
def test_square_fit_recovers_the_truth_from_random_poses():
    body, surface = tj.rectangle(0.0762, 0.0762, 0.2), tj.Surface(0.21, torque_scale=2.17)
    rng = np.random.default_rng(5)
    n = 6
    a, v = rng.uniform(-np.pi, np.pi, n), rng.uniform(0.2, 0.35, n)
    tw = np.stack([v * np.cos(a), v * np.sin(a), [0.0, 0.0, 6.0, -8.0, 4.0, -5.0]], -1)
    poses = np.stack([rng.uniform(-0.1, 0.1, n), rng.uniform(-0.1, 0.1, n), rng.uniform(-np.pi, np.pi, n)], -1)
    ts = tj.simulate_trials(body, surface, tw, poses0=poses, markers=DISK_TRIALS["markers"], noise=1e-4, seed=5)
    f = tj.fit_slides(ts, ("mu", "torque_scale"), initial={"mu": 0.42, "torque_scale": 1.0})
    assert f.converged, f.message
    for k, want in (("mu", 0.21), ("torque_scale", 2.17)):
        assert abs(f.values[k] - want) < 4 * f.stderr[k], (k, f.values[k], f.stderr[k])


@pytest.mark.slow
def test_support_fit_says_the_rim_carries_the_load():
    """Data from a puck resting mostly on its rim: the radial-support fit recovers the rim
    fraction, and compare_fits prefers it to a torque scale on a uniform disk."""
    R = 0.048
    truth = tj.radial_support(R, 0.1, [0.3, 0.7])
    ts = tj.simulate_trials(truth, tj.Surface(0.2), DISK_TRIALS["twists"], markers=DISK_TRIALS["markers"],
                            noise=1e-4, seed=6)
    disk = tj.disk(R, 0.1)
    rim = tj.fit_slides(ts, ("mu", "rim_fraction"), body=disk)
    ts_fit = tj.fit_slides(ts, ("mu", "torque_scale"), body=disk)
    assert rim.converged and ts_fit.converged
    assert abs(rim.values["rim_fraction"] - 0.7) < 4 * rim.stderr["rim_fraction"]
    assert abs(rim.values["mu"] - 0.2) < 4 * rim.stderr["mu"]
    ranking = tj.compare_fits(ts_fit, rim, labels=["torque scale", "rim fraction"])
    assert ranking[0]["label"] == "rim fraction" and ranking[1]["delta_aic"] > 10
