"""The thesis's section-6.1 estimation procedure (``tapjax.fitting.thesis_procedure``) on
synthetic trials with closed-form motion (no tapjax integrator): a disk translating under
uniform deceleration ``mu g``, and a disk spinning in place under uniform angular
deceleration ``4 mu g / (3 R)`` (friction torque ``2/3 mu M g R`` over inertia ``1/2 M
R^2``), sampled at 500 Hz with the impact at a random phase between samples."""

import math

import numpy as np
import pytest

from tapjax.fitting.thesis_procedure import ThesisEstimate, thesis_estimates, velocity_profiles
from tapjax.fitting.trials import Trial, TrialSet

MU, G, DT = 0.19, 9.81, 1.0 / 500.0
R = 0.049  # the thesis's plexiglas disk
RG = R / math.sqrt(2.0)  # its radius of gyration


def _decel(tau, v0, a):
    """Distance (or angle) travelled ``tau`` after the impact under uniform deceleration."""
    tau = np.clip(tau, 0.0, v0 / a)
    return v0 * tau - 0.5 * a * tau**2


def _trial(tid, *, v0=0.0, w0=0.0, direction=0.0, delta=0.5, j=20, t_after=0.05, noise=0.0,
           theta_noise=0.0, rng=None):
    """A trial sampled at 500 Hz: rest for ``j`` samples, the impact ``delta`` [s] before
    sample ``j + 1``, uniform deceleration (translation at ``mu g`` along ``direction``
    and/or spin at ``4 mu g / (3 R)``), then rest for ``t_after``.  Returns ``(trial,
    t0)``."""
    a, alpha = MU * G, 4.0 * MU * G / (3.0 * R)
    t_slide = max(v0 / a, w0 / alpha if w0 else 0.0)
    k = j + 1 + int(math.ceil((t_slide + t_after) / DT))
    t = 0.3 + DT * np.arange(k)
    t0 = t[j + 1] - delta
    s = _decel(t - t0, v0, a) if v0 else np.zeros(k)
    th = np.sign(w0) * _decel(t - t0, abs(w0), alpha) if w0 else np.zeros(k)
    pose = np.stack([0.01 + s * math.cos(direction), -0.02 + s * math.sin(direction), 0.3 + th], axis=1)
    if noise or theta_noise:
        pose = pose + rng.normal(size=pose.shape) * np.array([noise, noise, theta_noise])
    return Trial(tid, t, pose), t0


def _expected_max(v0, a, delta):
    """The closed-form maximum of the first-difference profile: the interval holding the
    impact (moved for ``delta``) or the first full interval (midpoint ``delta + dt/2``
    after the impact)."""
    return max(_decel(delta, v0, a) / DT, v0 - a * (delta + DT / 2))


def test_velocity_profiles_are_first_differences():
    tr, _ = _trial("a", v0=0.5, direction=0.7, delta=0.3 * DT)
    t_mid, speed, omega = velocity_profiles(tr)
    assert t_mid.shape == speed.shape == omega.shape == (tr.num_samples - 1,)
    np.testing.assert_allclose(t_mid, 0.5 * (tr.t[1:] + tr.t[:-1]))
    np.testing.assert_allclose(speed, np.linalg.norm(np.diff(tr.pose[:, :2], axis=0), axis=1) / DT)
    assert np.all(speed >= 0) and np.all(omega == 0)


def test_noise_free_translations_recover_mu_and_the_biased_maximum():
    rng = np.random.default_rng(0)
    trials, truth = [], []
    for i in range(4):
        v0, direction, delta = rng.uniform(0.3, 0.8), rng.uniform(-np.pi, np.pi), rng.uniform(0.02, 0.98) * DT
        tr, t0 = _trial(f"tr{i}", v0=v0, direction=direction, delta=delta, j=10 + i)
        trials.append(tr)
        truth.append((v0, direction, delta, t0, tr.t[10 + i]))
    est = thesis_estimates(TrialSet(trials=tuple(trials)), length=RG, motion_tol=1e-9)
    assert isinstance(est, ThesisEstimate) and est.reason is None
    assert est.translations == est.ids == ("tr0", "tr1", "tr2", "tr3") and est.is_translation.all()
    # the line fit on exact uniform deceleration is exact (the impact interval excluded)
    assert abs(est.mu - MU) < 1e-6
    np.testing.assert_allclose(est.mu_per_trial, MU, atol=1e-6)
    np.testing.assert_allclose(est.slopes, -MU * G, rtol=1e-6)
    assert np.all(est.fit_points >= 3)
    a = MU * G
    for i, (v0, direction, delta, t0, t_start) in enumerate(truth):
        # v0 from the maximum: biased low, by at most mu g (dt/2 + delta), as the closed form says
        bias = v0 - est.v0[i]
        assert est.v0[i] == pytest.approx(_expected_max(v0, a, delta), rel=1e-9)
        assert 0 < bias <= a * (DT / 2 + delta) * (1 + 1e-9)
        np.testing.assert_allclose(est.twist0[i, :2], est.v0[i] * np.array([np.cos(direction), np.sin(direction)]),
                                   atol=1e-9)
        assert est.twist0[i, 2] == 0.0 and est.spin_ratio[i] == 0.0
        # the start of the interval holding the impact
        assert est.t_impact[i] == t_start and t_start < t0 < t_start + DT
    # default motion_tol (0.5 mm): the same mu and maxima; the impact guess at most one interval late
    est2 = thesis_estimates(trials, length=RG)
    assert abs(est2.mu - MU) < 1e-6
    np.testing.assert_allclose(est2.v0, est.v0, rtol=1e-12)
    assert np.all((est2.t_impact == est.t_impact) | np.isclose(est2.t_impact, est.t_impact + DT))


def test_noisy_translations_give_a_finite_but_worse_mu():
    """0.1 mm position noise (and the angle noise of markers 70 mm apart): first differences
    are noisy, the maxima and the slopes with them; the error is reported, not pinned."""
    rng = np.random.default_rng(1)
    trials, v0s = [], []
    for i in range(6):
        v0 = rng.uniform(0.5, 0.9)
        v0s.append(v0)
        trials.append(_trial(f"n{i}", v0=v0, direction=rng.uniform(-np.pi, np.pi), delta=rng.uniform(0, DT),
                             noise=1e-4, theta_noise=1e-4 * math.sqrt(2) / 0.07, rng=rng)[0])
    # angle noise makes |omega0| RG / v0 of a true translation about 0.1-0.25: a safe margin
    # the literal reading (maxima over the whole motion): the noisiest estimates
    est = thesis_estimates(trials, length=RG, translation_ratio=0.5, peak_window=None)
    assert len(est.translations) == 6 and est.reason is None
    err = abs(est.mu - MU)
    print(f"noisy thesis procedure: mu = {est.mu:.4f} +- {est.mu_std:.4f} (true {MU}), error {err:.2e}; "
          f"v0 error {np.abs(est.v0 - v0s).max():.3f} m/s; spin ratios {np.round(est.spin_ratio, 2)}")
    assert math.isfinite(est.mu) and math.isfinite(est.mu_std) and est.mu_std > 0
    assert 1e-6 < err < 0.3 * MU
    assert np.all(np.isfinite(est.mu_per_trial)) and np.all(est.mu_per_trial > 0)
    assert np.all(np.abs(est.v0 - v0s) < 0.25)  # noise of ~0.07 m/s per first difference, maximum taken
    assert np.all(np.abs(est.twist0[:, 2]) > 0)  # the noise gives a translation a spin


def _spin(tid, w0, delta):
    return _trial(tid, w0=w0, delta=delta, j=15)


def test_pure_spin_omega0_is_the_signed_maximum_and_not_a_translation():
    alpha = 4.0 * MU * G / (3.0 * R)
    rng = np.random.default_rng(2)
    trials, truth = [], []
    for i, w0 in enumerate([12.0, -8.0]):
        delta = rng.uniform(0.02, 0.98) * DT
        tr, t0 = _spin(f"s{i}", w0, delta)
        trials.append(tr)
        truth.append((w0, delta, t0, tr.t[15]))
    tr, _ = _trial("tr", v0=0.6, direction=1.0, delta=0.4 * DT)
    est = thesis_estimates(TrialSet(trials=(trials[0], tr, trials[1])), length=RG, motion_tol=1e-9)
    assert est.translations == ("tr",) and list(est.is_translation) == [False, True, False]
    assert np.all(np.isinf(est.spin_ratio[[0, 2]]))
    assert np.isnan(est.mu_per_trial[[0, 2]]).all() and est.fit_points[0] == est.fit_points[2] == 0
    assert est.mu == pytest.approx(est.mu_per_trial[1]) and abs(est.mu - MU) < 1e-6 and math.isnan(est.mu_std)
    for i, (w0, delta, t0, t_start) in zip([0, 2], truth):
        expected = math.copysign(_expected_max(abs(w0), alpha, delta), w0)
        assert est.twist0[i, 2] == pytest.approx(expected, rel=1e-9)
        assert 0 < abs(w0) - abs(est.twist0[i, 2]) <= alpha * (DT / 2 + delta) * (1 + 1e-9)
        assert est.v0[i] == 0.0 and est.t_impact[i] == t_start


def test_all_spinning_gives_nan_mu_with_a_reason():
    spin_slide, _ = _trial("both", v0=0.3, w0=20.0, delta=0.5 * DT)  # |omega0| RG / v0 ~ 2
    est = thesis_estimates([_spin("s0", 10.0, 0.3 * DT)[0], spin_slide], length=RG)
    assert math.isnan(est.mu) and est.translations == () and not est.is_translation.any()
    assert "no pure translations" in est.reason and "'both'" in est.reason
    assert np.isnan(est.mu_per_trial).all() and np.isnan(est.slopes).all()


def test_length_from_the_body_of_the_trial_set():
    import tapjax as tj

    tr, _ = _trial("tr", v0=0.5, delta=0.5 * DT)
    est = thesis_estimates(TrialSet(trials=(tr,), body=tj.Disk(radius=R, mass=0.0525)))
    assert est.length == pytest.approx(RG) and abs(est.mu - MU) < 1e-6
    with pytest.raises(ValueError, match="length"):
        thesis_estimates([tr])
    assert thesis_estimates(tr, length=RG).ids == ("tr",)  # a single trial is accepted


def test_bad_input_names_the_trial():
    tr, _ = _trial("ok", v0=0.5, delta=0.5 * DT)
    still = Trial("still", tr.t, np.tile(tr.pose[:1], (tr.num_samples, 1)))
    with pytest.raises(ValueError, match=r"'still'.*no motion"):
        thesis_estimates([tr, still], length=RG)
    # a nudge that moves in one or two intervals only
    t = 0.01 * np.arange(12)
    pose = np.zeros((12, 3))
    pose[6:, 0] = 2e-3
    with pytest.raises(ValueError, match=r"'nudge'.*too few moving samples"):
        thesis_estimates([Trial("nudge", t, pose)], length=RG)
    # a slow slide: moves, but too few samples to fit a line
    pose[6:, 0] = [1e-3, 1.5e-3, 1.55e-3, 1.55e-3, 1.55e-3, 1.55e-3]
    with pytest.raises(ValueError, match=r"'slow'.*too few moving samples to fit"):
        thesis_estimates([Trial("slow", t, pose)], length=RG, motion_tol=1e-4)
    with pytest.raises(ValueError, match=r"'short'.*too few samples"):
        thesis_estimates([Trial("short", t[:2], pose[:2])], length=RG)
    with pytest.raises(ValueError, match=r"'back'.*strictly increasing"):
        thesis_estimates([Trial("back", t[::-1], pose)], length=RG)
    with pytest.raises(ValueError, match=r"'nan'.*finite"):
        thesis_estimates([Trial("nan", t, np.where(pose == 0, np.nan, pose))], length=RG)
