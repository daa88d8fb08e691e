"""Measured-impact loading and fitting: synthetic recovery, malformed logs, the MIT dataset
(skipped when ../shared/data/mit-planar-impact is absent)."""

import numpy as np
import pytest

import tapjax as tj
from tapjax.fitting.impact_data import default_mit_path


def synthetic(n=600, mu=0.2, e=0.6, law="poisson", seed=0, k=0.0):
    rng = np.random.default_rng(seed)
    m, kg = 0.05, 0.02
    phi = rng.uniform(-0.6, 0.6, n)  # contact-arm angles: B3 of both signs
    nrow = np.stack([np.zeros(n), np.ones(n), 0.03 * np.sin(phi)], 1)
    drow = np.stack([np.ones(n), np.zeros(n), 0.03 * np.cos(phi)], 1)
    q = np.stack([rng.uniform(-1, 1, n), -rng.uniform(1.5, 3.5, n), rng.uniform(-10, 10, n)], 1)
    data = tj.impact_data_from_arrays(nrow, drow, q, np.ones((n, 2)), mass=m, radius_of_gyration=kg)
    ee = e * (-data.C0 / np.median(-data.C0)) ** (-k)
    r = tj.impact_impulse(data.B1, data.B2, data.B3, data.C0, data.S0, mu, ee, law=law)
    P = np.stack([np.asarray(r.Px), np.asarray(r.Py)], 1)
    return data.replace(P_true=P), nrow, drow, q, P


@pytest.mark.parametrize("variant, restitution, k", [("poisson", "constant", 0.0), ("newton", "power", 0.3)])
def test_fit_recovers_parameters_of_synthetic_impacts(variant, restitution, k):
    data, *_ = synthetic(law=variant, k=k)
    fit = tj.fit_impact_model(data, variant, restitution, steps=3000, learning_rate=0.02)
    assert fit.converged
    np.testing.assert_allclose(fit.params["mu_r"], 0.2, atol=2e-3)
    np.testing.assert_allclose(fit.params["e0"], 0.6, atol=2e-3)
    if restitution == "power":
        np.testing.assert_allclose(fit.params["k"], k, atol=1e-2)
    assert fit.train_median < 1e-3
    P = tj.predict_impulses(fit, data)
    assert np.median(tj.relative_impulse_error(P, data.P_true)) < 1e-3


def test_no_recompile_for_new_values():
    from tapjax.fitting.impact_fit import _fit_scan

    data, *_ = synthetic(n=200)
    tj.fit_impact_model(data, steps=50)
    n = _fit_scan._cache_size()
    data2, *_ = synthetic(n=200, mu=0.3, seed=1)
    tj.fit_impact_model(data2, steps=50)
    assert _fit_scan._cache_size() == n


def test_malformed_logs_and_excluded_impacts(tmp_path):
    data, nrow, drow, q, P = synthetic(n=20)
    with pytest.raises(ValueError, match="d has 19 rows"):
        tj.impact_data_from_arrays(nrow, drow[:19], q, P, mass=0.05, radius_of_gyration=0.02)
    bad = q.copy()
    bad[3, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        tj.impact_data_from_arrays(nrow, drow, bad, P, mass=0.05, radius_of_gyration=0.02)
    with pytest.raises(ValueError, match="mass"):
        tj.impact_data_from_arrays(nrow, drow, q, P, mass=-1.0, radius_of_gyration=0.02)
    with pytest.raises(ValueError, match=r"shape \(N, 2\)"):
        tj.impact_data_from_arrays(nrow, drow, q, P[:, :1], mass=0.05, radius_of_gyration=0.02)
    # a separating impact is excluded and reported, not silently dropped
    sep = q.copy()
    sep[5, 1] = 1.0
    d = tj.impact_data_from_arrays(nrow, drow, sep, P, mass=0.05, radius_of_gyration=0.02)
    assert d.excluded.tolist() == [5] and len(d.C0) == 19
    np.savez(tmp_path / "log.npz", n=nrow, d=drow, qdot_pre=q)
    with pytest.raises(ValueError, match="p_true"):
        tj.load_impact_dataset(tmp_path / "log.npz")
    np.savez(tmp_path / "ok.npz", n=nrow, d=drow, qdot_pre=q, p_true=P)
    assert len(tj.load_impact_dataset(tmp_path / "ok.npz").C0) == 20
    with pytest.raises(FileNotFoundError):
        tj.load_impact_dataset(tmp_path / "nothing")
    with pytest.raises(ValueError, match="variant"):
        tj.fit_impact_model(data, "stronge")


MIT = default_mit_path()
needs_data = pytest.mark.skipif(not (MIT / "data_ellipse.mat").is_file(), reason=f"MIT impact data absent at {MIT}")


@needs_data
def test_mit_loader_is_consistent():
    data = tj.load_impact_dataset(MIT)
    assert len(data.C0) == 1718 and len(data.excluded) == 0
    assert np.all(np.linalg.eigvalsh(np.stack([np.stack([data.B1, -data.B3], -1), np.stack([-data.B3, data.B2], -1)], 1)) > 0)
    # column order of p_models: the dataset README's medians (AP Newton best, Drumwright-Shell worst)
    med = {k: np.median(tj.relative_impulse_error(v, data.P_true)) for k, v in data.published.items()}
    assert min(med, key=med.get) == "AP Newton" and max(med, key=med.get) == "Drumwright-Shell"
    np.testing.assert_allclose(med["AP Newton"], 0.0914, atol=5e-5)
    np.testing.assert_allclose(med["Wang-Mason"], 0.0943, atol=5e-5)


@needs_data
def test_mit_heldout_fit_beats_published():
    data = tj.load_impact_dataset(MIT)
    order = np.random.default_rng(1).permutation(len(data.C0))
    train, test = order[:1200], order[1200:]
    fit = tj.fit_impact_model(data, "tangential", "power", indices=train, steps=800)
    ours = np.median(tj.relative_impulse_error(tj.predict_impulses(fit, data, test), data.P_true[test]))
    for name, P in data.published.items():
        assert ours < np.median(tj.relative_impulse_error(P[test], data.P_true[test])), name
