"""The thesis's procedure as a fit (layer 4): :func:`tapjax.fit_slides` with
``method="thesis"`` (a baseline to measure the trajectory-level fit against).

Thesis §6.1-6.4: ``mu`` from the slopes of lines fitted to the first-difference speed
profiles of the pure translations (:func:`tapjax.thesis_estimates`); the initial twists
as the maxima of the first-difference profiles; the torque scale by the displacement
metric (:func:`tapjax.fit_summary`: the measured initial twists slid forward against the
measured net displacements); ``e`` from the pure translations' speed ratio ``v0 / v_s
= (1 + e) m_s / (m_s + M)`` (a central hit; ``v_s`` the striker's largest
first-difference speed before the impact; ``m_s = inf`` for a fixed striker).  No
standard errors (the procedure has none): they are NaN.
"""

from __future__ import annotations

import math

import numpy as np

from .._core.status import RESULTS
from .._sliding.surface import Surface
from .fit_result import thesis_result
from .summary_fit import fit_summary
from .thesis_procedure import thesis_estimates

__all__ = ["thesis_fit"]


def _striker_speed(trial, t_impact):
    s = trial.striker
    sel = np.isfinite(s[:, 0]) & (trial.t <= t_impact)
    idx = np.nonzero(sel)[0]
    if idx.size < 2:
        return math.nan
    idx = idx[-min(idx.size, 10):]
    d = np.diff(s[idx], axis=0)
    dt = np.diff(trial.t[idx])
    ok = np.diff(idx) == 1
    if not np.any(ok):
        return math.nan
    return float(np.max(np.hypot(d[ok, 0], d[ok, 1]) / dt[ok]))


def thesis_fit(trials, params, body, known, mode, striker, t_start):
    est = thesis_estimates(trials, length=float(body.radius_of_gyration))
    values, messages, status = {}, [], RESULTS.converged
    mu = known.get("mu", math.nan)
    if "mu" in params:
        mu = float(est.mu)
        if not math.isfinite(mu):
            status = RESULTS.not_converged
            messages.append(f"mu: {est.reason}")
        values["mu"] = mu
    pose0 = np.stack([tr.pose[0] for tr in trials])
    final = np.stack([tr.pose[-1] for tr in trials])
    disp = final - pose0
    if "torque_scale" in params:
        if math.isfinite(mu):
            sf = fit_summary(body, est.twist0, disp, params=("torque_scale",),
                             surface=Surface(mu, known.get("g", 9.81), 1.0), metric="displacement",
                             theta0=pose0[:, 2])
            values["torque_scale"] = float(sf.values["torque_scale"])
            if not sf.converged:
                status = sf.status
                messages.append(f"torque_scale: {sf.message}")
        else:
            values["torque_scale"] = math.nan
    if "e" in params:
        es = []
        ms = math.inf if striker is None else float(np.asarray(striker.mass))
        ratio = 1.0 if math.isinf(ms) else ms / (ms + float(body.mass))
        for i, tr in enumerate(trials):
            if est.is_translation[i] and tr.has_striker:
                vs = _striker_speed(tr, est.t_impact[i])
                if math.isfinite(vs) and vs > 0:
                    es.append(est.v0[i] / (ratio * vs) - 1.0)
        values["e"] = float(np.mean(es)) if es else math.nan
        if not es:
            status = RESULTS.not_converged
            messages.append("e: no pure translation with a striker track")
    for k in params:
        if k not in values:
            values[k] = math.nan
            status = RESULTS.not_converged
            messages.append(f"{k}: the thesis's procedure does not estimate it")
    return thesis_result(trials, params, values, est, pose0, status,
                          "; ".join(messages) or "thesis procedure (no error bars)", t_start, mode, known)
