"""The result of a slide fit (layer 4): :class:`SlideFit` and its identifiability report
(what the Fisher information of the shared parameters says the trials determine)."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from .._core.status import RESULTS
from .._sliding.surface import Surface

__all__ = ["SlideFit", "Identifiability", "identifiability_report", "thesis_result"]


@dataclasses.dataclass(frozen=True)
class Identifiability:
    """Which shared parameters the trials determine (from the Fisher information).

    rank : numerical rank of the Fisher information (relative tolerance ``1e-10`` of
        its correlation form); ``condition``: condition number of the correlation form;
    weakest : the unit combination of the (scaled) parameters with the least information
        (``{name: coefficient}``); ``determined``: per parameter, whether its relative
        standard error is below ``rel_tol`` and it is not (nearly) collinear with others;
    warnings : human-readable findings (empty when everything is determined).
    """

    rank: int
    condition: float
    weakest: dict
    determined: dict
    warnings: tuple
    rel_tol: float = 0.1
    corr_tol: float = 0.98

    def __str__(self):
        n_det = sum(bool(v) for v in self.determined.values())
        lines = [f"Fisher information: numerical rank {self.rank} of {len(self.determined)}, condition "
                 f"{self.condition:.3g} (correlation form); {n_det} of {len(self.determined)} parameters determined "
                 f"(relative standard error < {self.rel_tol:g}, |correlation| < {self.corr_tol:g})"]
        lines += [f"  {k}: {'determined' if v else 'NOT determined'}" for k, v in self.determined.items()]
        lines += [f"  warning: {w}" for w in self.warnings]
        return "\n".join(lines)


@dataclasses.dataclass(frozen=True)
class SlideFit:
    """Result of :func:`fit_slides`.

    values, stderr : ``{name: value}`` of the fitted shared parameters and their standard
        errors (``sigma^2 S^{-1}``; NaN where not available, e.g. ``method="thesis"``).
    correlation : (P, P) correlation matrix of the shared parameters (order ``params``).
    covariance, fisher : (P, P) covariance and Fisher information of the shared ones.
    twist0 : (N, 3) per-trial initial twist, world frame [m/s, m/s, rad/s];
        ``twist0_stderr`` its standard errors.  ``t_impact`` (N,) [s] the impact times
        (``t_impact_stderr``); ``pose0`` (N, 3) the rest poses before the impact.
    residuals : ``{trial id: RMS residual}`` [m] of each trial at the fit;
        ``trial_status``: ``{trial id: RESULTS code}`` of its simulation at the fit.
    sigma : the residual standard deviation [m]; ``cost``: half the sum of squares.
    status : :data:`tapjax.RESULTS` code (``converged`` is ``status == 0``);
        ``message``: why it stopped.  ``iterations``, ``seconds``: work done.
    params, ids, method, mode, known : what was fitted and with what held fixed.
    """

    params: tuple
    values: dict
    stderr: dict
    correlation: np.ndarray
    covariance: np.ndarray
    fisher: np.ndarray
    twist0: np.ndarray
    twist0_stderr: np.ndarray
    t_impact: np.ndarray
    t_impact_stderr: np.ndarray
    pose0: np.ndarray
    residuals: dict
    trial_status: dict
    sigma: float
    cost: float
    status: int
    message: str
    iterations: int
    seconds: float
    ids: tuple
    method: str
    mode: str
    known: dict
    local: np.ndarray = None
    local_names: tuple = ()
    predict: object = dataclasses.field(default=None, repr=False, compare=False)
    #: ``evaluate(p, q) -> (residuals (N, R), status (N,), twist0 (N, 3), A (N, R, P),
    #: B (N, R, Q))`` at shared values ``p`` and per-trial unknowns ``q`` (``local``):
    #: the compiled residuals and their ``jacfwd`` Jacobians the fit used (for checks)
    evaluate: object = dataclasses.field(default=None, repr=False, compare=False)

    @property
    def converged(self) -> bool:
        return self.status == RESULTS.converged

    @property
    def surface(self) -> Surface:
        """The fitted :class:`tapjax.Surface` (fitted values, the known ones otherwise)."""
        v = {**self.known, **self.values}
        return Surface(v.get("mu", math.nan), v.get("g", 9.81), v.get("torque_scale", 1.0))

    def identifiability(self, rel_tol: float = 0.1, corr_tol: float = 0.98) -> Identifiability:
        """What the trials determine (see :class:`Identifiability`)."""
        return identifiability_report(self.params, self.values, self.fisher, self.covariance, self.local,
                                      self.mode, rel_tol, corr_tol)

    def summary(self) -> str:
        lines = [f"fit_slides ({self.method}, {self.mode} mode): {len(self.ids)} trials, status "
                 f"{RESULTS.name(self.status)} ({self.message}), "
                 f"{self.iterations} iterations, {self.seconds:.1f} s"]
        for k in self.params:
            lines.append(f"  {k:13s} = {self.values[k]:.6g} +- {self.stderr[k]:.2g}")
        if math.isfinite(self.sigma):
            lines.append(f"  residual sigma = {self.sigma * 1e3:.4g} mm")
        return "\n".join(lines)


def identifiability_report(params, values, fisher, cov, local, mode, rel_tol=0.1, corr_tol=0.98):
    P = len(params)
    fisher = np.asarray(fisher, float)
    warn = []
    if not np.all(np.isfinite(fisher)):
        return Identifiability(0, math.inf, {}, {k: False for k in params},
                               ("no Fisher information (the fit did not produce finite Jacobians)",))
    scale = np.array([abs(values[k]) if values[k] != 0 else 1.0 for k in params])
    rel_info = fisher * np.outer(scale, scale)  # information on relative changes
    # a parameter whose relative standard error alone would exceed 1e6 carries no information
    d = np.sqrt(np.maximum(np.diag(rel_info), 0.0))
    d = np.where(d > 1e-6, d, 0.0)
    dd = np.where(d > 0, d, 1.0)
    corr_form = rel_info / np.outer(dd, dd)
    corr_form[d == 0, :] = 0.0
    corr_form[:, d == 0] = 0.0
    ev, evec = np.linalg.eigh(corr_form)
    ev = np.maximum(ev, 0.0)
    rank = int(np.sum(ev > 1e-10 * max(ev.max(), 1e-300)))
    rank = min(rank, int(np.sum(d > 0)))
    cond = float(ev.max() / ev.min()) if ev.min() > 0 else math.inf
    weakest = {k: float(c) for k, c in zip(params, evec[:, 0])}
    with np.errstate(invalid="ignore", divide="ignore"):
        sd = np.sqrt(np.diag(cov))
        corr = cov / np.outer(sd, sd)
    corr = np.where(np.isfinite(corr), corr, 0.0)
    determined = {}
    for i, k in enumerate(params):
        rel = sd[i] / abs(values[k]) if values[k] != 0 else sd[i]
        ok = bool(d[i] > 0 and np.isfinite(rel) and rel < rel_tol)
        others = [j for j in range(P) if j != i]
        if ok and others and np.nanmax(np.abs(corr[i, others])) > corr_tol:
            ok = False
        determined[k] = ok
        if d[i] == 0:
            hint = ""
            if k == "torque_scale":
                hint = " (the trials do not rotate: pure translations fix mu but not the torque scale)"
            elif k == "rim_fraction":
                hint = " (the support distribution shows only in rotating trials)"
            elif k == "mu_r":
                hint = (" (every impact sticks: its impulse stays inside the striker's friction cone, so mu_r does "
                        "not enter; thesis section 6.1.2)")
            warn.append(f"{k} is not determined by these trials: zero information{hint}")
        elif not ok:
            if np.isfinite(rel) and rel >= rel_tol:
                hint = ""
                if k == "torque_scale":
                    hint = " (too little rotation in the trials; pure translations fix mu but not the torque scale)"
                warn.append(f"{k} is poorly determined: relative standard error {rel:.2g}{hint}")
            if others:
                j = others[int(np.nanargmax(np.abs(corr[i, others])))]
                if abs(corr[i, j]) > corr_tol and i < j:
                    warn.append(f"{k} and {params[j]} are nearly collinear (correlation {corr[i, j]:+.3f}): "
                                f"the trials fix a combination of them, not each")
    if rank < P:
        warn.append(f"Fisher information has rank {rank} < {P}: weakest combination "
                    + ", ".join(f"{c:+.2f} {k}" for k, c in weakest.items()))
    return Identifiability(rank, cond, weakest, determined, tuple(dict.fromkeys(warn)), rel_tol, corr_tol)




def thesis_result(trials, params, values, est, pose0, status, message, t_start, mode, known):
    P, N = len(params), len(trials)
    nanP = np.full((P, P), np.nan)
    return SlideFit(params, values, {k: math.nan for k in params}, nanP, nanP.copy(), nanP.copy(),
                    np.asarray(est.twist0, float), np.full((N, 3), np.nan), np.asarray(est.t_impact, float),
                    np.full(N, np.nan), pose0, {tid: math.nan for tid in trials.ids},
                    {tid: int(RESULTS.converged) for tid in trials.ids}, math.nan, math.nan, int(status), message, 0,
                    time.perf_counter() - t_start, trials.ids, "thesis", mode, dict(known))

