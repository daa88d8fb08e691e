"""fit_summary: parameters recovered from synthetic slides by every metric, bad input
named, and an honest status (a bound hit or an exhausted budget is never 'converged').

Cheap by design: one disk, four trials; the forward metric integrates directly (the
program that synthesises the data), the velocity metrics share one table per value."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import tapjax as tj
from tapjax import SummaryFit, fit_summary

# strongly typed leaves, like fit_summary's own: the synthesis and the fit share programs
_f = lambda x: jnp.asarray(x, float)  # noqa: E731
DISK = jax.tree_util.tree_map(_f, tj.disk(0.048, 0.2455))
TRUE = tj.Surface(_f(0.17), g=_f(9.81), torque_scale=_f(3.0))
TWISTS = np.array([[0.25, 0.02, -1.5], [0.21, -0.03, 2.0], [0.36, 0.05, 1.8], [0.30, 0.0, 0.5]])
GROUPS = ["A", "A", "B", "B"]


@pytest.fixture(scope="module")
def slides():
    r = tj.slide(DISK, TRUE, jnp.asarray(TWISTS), method="direct")
    assert bool(jnp.all(r.converged))
    return np.asarray(r.displacement)


@pytest.mark.slow  # default-run budget: ~30 s
def test_recovers_the_torque_scale_by_both_metrics(slides):
    surf = TRUE.replace(torque_scale=_f(1.0))
    fd = fit_summary(DISK, TWISTS, slides, surface=surf, metric="displacement", groups=GROUPS, method="direct")
    fv = fit_summary(DISK, TWISTS, slides, surface=surf, metric="velocity", groups=GROUPS)
    for fit in (fd, fv):
        assert isinstance(fit, SummaryFit) and fit.converged and fit.status == tj.RESULTS.converged
        assert fit.values["torque_scale"] == pytest.approx(3.0, rel=1e-6)
        assert fit.cost < 1e-16 and np.all(fit.trial_status == tj.RESULTS.converged)
        assert fit.residuals.shape == (2, 2) and fit.groups == ("A", "B")
        # the objective averages the differences over each group
        np.testing.assert_allclose(fit.residuals, [fit.trial_residuals[:2].mean(0), fit.trial_residuals[2:].mean(0)])
        assert float(fit.surface.torque_scale) == fit.values["torque_scale"]
    assert fd.components == ("translation", "rotation") and fv.components == ("speed", "spin")
    # a mirrored geometry (vy, omega, dy, dtheta negated) gives the same fit
    flip = np.array([1.0, -1.0, -1.0])
    fm = fit_summary(DISK, TWISTS * flip, slides * flip, surface=surf, metric="velocity", groups=GROUPS)
    assert fm.values["torque_scale"] == pytest.approx(fv.values["torque_scale"], rel=1e-9)


@pytest.mark.slow  # default-run budget: ~15 s
def test_recovers_mu_and_both_parameters(slides):
    # the thesis's disk step: mu alone by the translational velocity (torque scale known)
    fmu = fit_summary(DISK, TWISTS, slides, params="mu", surface=TRUE.replace(mu=_f(0.3)),
                      metric="translational_velocity", groups=GROUPS, bounds=(0.05, 0.5))
    assert fmu.converged and fmu.values["mu"] == pytest.approx(0.17, rel=1e-6)
    # both at once (bounded least squares from a coarse grid), per trial
    f2 = fit_summary(DISK, TWISTS, slides, params=("mu", "torque_scale"), metric="displacement", method="direct",
                     grid=3, bounds={"mu": (0.05, 0.5), "torque_scale": (0.5, 10.0)})
    assert f2.converged, f2.message
    assert f2.values["mu"] == pytest.approx(0.17, rel=1e-6)
    assert f2.values["torque_scale"] == pytest.approx(3.0, rel=1e-6)
    assert set(f2.stderr) == {"mu", "torque_scale"} and all(math.isfinite(s) for s in f2.stderr.values())


def test_status_is_honest(slides):
    surf = TRUE.replace(torque_scale=_f(1.0))
    kw = dict(surface=surf, metric="displacement", method="direct")
    # the truth (3.0) lies outside the search interval: the optimum is the bound, not converged
    f = fit_summary(DISK, TWISTS, slides, bounds=(0.5, 2.0), **kw)
    assert not f.converged and f.status == tj.RESULTS.not_converged
    assert f.values["torque_scale"] == pytest.approx(2.0, rel=1e-6) and "upper bound" in f.message
    assert math.isnan(f.stderr["torque_scale"])
    # the evaluation budget runs out
    f = fit_summary(DISK, TWISTS, slides, max_evals=2, grid=3, **kw)
    assert not f.converged and f.status == tj.RESULTS.max_steps
    with pytest.raises(RuntimeError, match="max_steps"):
        fit_summary(DISK, TWISTS, slides, max_evals=2, grid=3, throw=True, **kw)
    f = fit_summary(DISK, TWISTS, slides, params=("mu", "torque_scale"), grid=3, max_evals=2, **kw)
    assert not f.converged and f.status == tj.RESULTS.max_steps


@pytest.mark.parametrize("kwargs, match", [
    (dict(twists0=np.zeros((4, 2))), "twists0 must have shape"),
    (dict(displacements=np.zeros((3, 3))), "displacements must have one row per twist"),
    (dict(displacements=np.full((4, 3), np.nan)), "displacements must be finite"),
    (dict(twists0=[[0.1, 0.0, "x"]] * 4), "twists0 must be a numeric array"),
    (dict(params=("friction",)), "params: unknown parameter"),
    (dict(params=("mu", "torque_scale", "mu")), "params must name 1 or 2"),
    (dict(params=()), "params must name 1 or 2"),
    (dict(metric="energy"), "metric: unknown metric"),
    (dict(bounds=(2.0, 1.0)), "bounds for torque_scale"),
    (dict(bounds={"mu": (0.1, 0.2)}), "bounds given for parameter"),
    (dict(groups=["A", "B"]), "groups must give one label per trial"),
    (dict(theta0=np.zeros(3)), "theta0 must be a scalar or of shape"),
    (dict(length=-1.0), "length must be finite and > 0"),
    (dict(surface=None), "surface is required"),
    (dict(method="bisection"), "method must be one of"),
    (dict(grid=2), "grid must be an integer >= 3"),
])
def test_bad_input_is_named(kwargs, match):
    args = dict(twists0=TWISTS, displacements=np.zeros((4, 3)), surface=TRUE)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        fit_summary(DISK, args.pop("twists0"), args.pop("displacements"), **args)


def test_table_method_needs_a_tabulable_body():  # a ring's slides are integrated, never tabulated
    with pytest.raises(ValueError, match="method='table' needs a disk or annulus"):
        fit_summary(tj.ring(0.05, 0.1), TWISTS, np.zeros((4, 3)), surface=TRUE, method="table")
    with pytest.raises(TypeError, match="body must be a tapjax body"):
        fit_summary("disk", TWISTS, np.zeros((4, 3)), surface=TRUE)
