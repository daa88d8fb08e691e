"""Figures of a slide fit (``tapjax fit-slides --plot DIR``), matplotlib without pyplot
(an Agg canvas per figure: no global backend state is touched).

* ``velocity_profiles.png`` -- per trial the translational speed and the rotational
  velocity against the time since the fitted impact: measured as first differences of
  the logged poses (dots, :func:`tapjax.fitting.velocity_profiles`, as the thesis
  computed them) and the fitted model's twist on a dense grid (lines); thesis Figs.
  6.7-6.9, 6.13, 6.15.
* ``residuals.png`` -- per trial the logged minus the fitted pose at the samples: ``x``,
  ``y`` and ``R_g theta`` [mm] (``R_g`` the body's radius of gyration).
* ``rms_residuals.png`` -- the per-trial RMS residual [mm] (the fit's own, of the
  coordinates it fitted: markers or scaled poses), with the residual sigma.

Up to ``per_page`` (12) trials per figure; more go to ``name_1.png``, ``name_2.png``, ...
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ["fit_figures", "model_curves"]

_DENSE = 600


def _new_figure(width, height):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _grid(trials, t_impact, dense):
    """Per trial: the union of the logged times, a dense grid over the log and the two
    instants around the impact (the twist jumps there); and where the logged times sit."""
    out = []
    for tr, t0 in zip(trials, t_impact):
        extra = [np.linspace(tr.t[0], tr.t[-1], dense)]
        if math.isfinite(t0):
            extra.append(np.array([t0 - 1e-9, t0]))
        t = np.union1d(tr.t, np.concatenate(extra))
        out.append((t, np.searchsorted(t, tr.t)))
    return out


def model_curves(fit, trials, dense=_DENSE):
    """``{trial id: (times (K,), poses (K, 3), twists (K, 3), logged index (n,))}`` of the
    fitted model on a dense grid that contains the logged sample times (``times[logged
    index] == trial.t``).  From ``fit.predict`` (trajectory fits); fits without it (the
    thesis method) are slid forward with :func:`tapjax.slide_trajectory` from their
    ``twist0``, ``t_impact`` and ``pose0`` on the fitted surface."""
    import tapjax as tj

    order = [trials[tid] for tid in fit.ids]
    grids = _grid(order, [float(x) for x in fit.t_impact], dense)
    if fit.predict is not None:
        pred = fit.predict({tr.id: g[0] for tr, g in zip(order, grids)})
        return {tr.id: (*pred[tr.id], g[1]) for tr, g in zip(order, grids)}
    body = trials.body
    surface = fit.surface
    K = max(g[0].shape[0] for g in grids)
    out = {}
    for i, (tr, (t, idx)) in enumerate(zip(order, grids)):
        t0 = float(fit.t_impact[i])
        pose0 = np.asarray(fit.pose0[i], float)
        tw0 = np.asarray(fit.twist0[i], float)
        if not (math.isfinite(t0) and np.all(np.isfinite(tw0)) and math.isfinite(surface.mu)):
            nan = np.full((t.shape[0], 3), np.nan)
            out[tr.id] = (t, nan, nan.copy(), idx)
            continue
        tt = np.concatenate([t, np.full(K - t.shape[0], t[-1])]) - t0  # one shape: one compilation
        traj = tj.slide_trajectory(body, surface, tw0, pose0[2], times=tt)
        poses = np.asarray(traj.poses)[: t.shape[0]].copy()
        poses[:, :2] += pose0[:2]
        out[tr.id] = (t, poses, np.asarray(traj.twists)[: t.shape[0]], idx)
    return out


def _pages(ids, per_page):
    return [ids[i:i + per_page] for i in range(0, len(ids), per_page)] or [[]]


def _page_grid(n, max_cols):
    """``(rows, columns)`` of a page of ``n`` panels, at most ``max_cols`` wide."""
    ncol = min(n, max_cols) or 1
    return -(-n // ncol) or 1, ncol


def _page_name(out, stem, k, n):
    return out / (f"{stem}.png" if n == 1 else f"{stem}_{k + 1}.png")


def _title(fit, tid, i):
    tw = fit.twist0[i]
    return f"trial {tid}: |v0| = {math.hypot(tw[0], tw[1]):.3g} m/s, \u03c90 = {tw[2]:.3g} rad/s"


def _param_text(fit):
    parts = []
    for k in fit.params:
        v, s = fit.values[k], fit.stderr[k]
        parts.append(f"{k} = {v:.4g}" + (f" \u00b1 {s:.2g}" if math.isfinite(s) else ""))
    return ", ".join(parts)


def velocity_figures(fit, trials, curves, out, per_page=12):
    import tapjax as tj

    index = {tid: i for i, tid in enumerate(fit.ids)}
    pages = _pages(list(fit.ids), per_page)
    files = []
    for k, ids in enumerate(pages):
        nrow, ncol = _page_grid(len(ids), 3)
        fig = _new_figure(max(4.2 * ncol, 6.0), 4.4 * nrow + 0.3)
        axes = fig.subplots(2 * nrow, ncol, squeeze=False, sharex=False)
        for j in range(nrow * ncol):
            r, c = divmod(j, ncol)
            a_v, a_w = axes[2 * r, c], axes[2 * r + 1, c]
            if j >= len(ids):
                a_v.set_visible(False)
                a_w.set_visible(False)
                continue
            tid = ids[j]
            i = index[tid]
            tr = trials[tid]
            t0 = float(fit.t_impact[i])
            ref = t0 if math.isfinite(t0) else float(tr.t[0])
            tm, speed, omega = tj.fitting.velocity_profiles(tr)
            t, _, tw, _ = curves[tid]
            a_v.plot(tm - ref, speed, ".", ms=3, color="0.35", label="measured (first differences)")
            a_v.plot(t - ref, np.hypot(tw[:, 0], tw[:, 1]), "-", lw=1.4, color="C0", label="fitted model")
            a_w.plot(tm - ref, omega, ".", ms=3, color="0.35")
            a_w.plot(t - ref, tw[:, 2], "-", lw=1.4, color="C3")
            a_v.set_title(_title(fit, tid, i), fontsize=9)
            a_v.set_ylabel("speed [m/s]")
            a_w.set_ylabel("\u03c9 [rad/s]")
            a_w.set_xlabel("time since impact [s]")
            a_w.sharex(a_v)
            for a in (a_v, a_w):
                a.grid(alpha=0.3)
                a.tick_params(labelsize=8)
            if j == 0:
                a_v.legend(fontsize=7, loc="upper right")
        fig.suptitle(f"Velocity profiles, measured vs fitted ({fit.method})\n{_param_text(fit)}", fontsize=10)
        path = _page_name(out, "velocity_profiles", k, len(pages))
        fig.savefig(path, dpi=110)
        files.append(path)
    return files


def residual_figures(fit, trials, curves, out, per_page=12):
    index = {tid: i for i, tid in enumerate(fit.ids)}
    length = float(trials.body.radius_of_gyration) if trials.body is not None else 1.0
    pages = _pages(list(fit.ids), per_page)
    files = []
    for k, ids in enumerate(pages):
        nrow, ncol = _page_grid(len(ids), 4)
        fig = _new_figure(max(3.8 * ncol, 6.0), 2.8 * nrow + 0.3)
        axes = fig.subplots(nrow, ncol, squeeze=False)
        for j in range(nrow * ncol):
            a = axes[divmod(j, ncol)]
            if j >= len(ids):
                a.set_visible(False)
                continue
            tid = ids[j]
            i = index[tid]
            tr = trials[tid]
            _, poses, _, idx = curves[tid]
            d = tr.pose - poses[idx]
            t0 = float(fit.t_impact[i])
            tt = tr.t - (t0 if math.isfinite(t0) else float(tr.t[0]))
            a.plot(tt, 1e3 * d[:, 0], ".", ms=3, label="x")
            a.plot(tt, 1e3 * d[:, 1], ".", ms=3, label="y")
            a.plot(tt, 1e3 * length * d[:, 2], ".", ms=3, label="R_g \u03b8")
            a.axhline(0.0, color="k", lw=0.5)
            a.set_title(f"trial {tid}", fontsize=9)
            a.set_xlabel("time since impact [s]", fontsize=8)
            a.set_ylabel("logged \u2212 fitted [mm]", fontsize=8)
            a.tick_params(labelsize=8)
            a.grid(alpha=0.3)
            if j == 0:
                a.legend(fontsize=7)
        fig.suptitle(f"Position residuals ({fit.method}; R_g = {length * 1e3:.3g} mm)", fontsize=10)
        path = _page_name(out, "residuals", k, len(pages))
        fig.savefig(path, dpi=110)
        files.append(path)
    return files


def rms_figure(fit, trials, curves, out):
    import tapjax as tj

    ids = list(fit.ids)
    rms = np.array([fit.residuals[t] for t in ids], float)
    own = np.all(np.isfinite(rms))
    if not own:  # no residuals from the fit (the thesis method): those of the plotted model's poses
        length = float(trials.body.radius_of_gyration) if trials.body is not None else 1.0
        rms = []
        for tid in ids:
            _, poses, _, idx = curves[tid]
            d = trials[tid].pose - poses[idx]
            d[:, 2] *= length
            rms.append(math.sqrt(float(np.mean(d**2))))
        rms = np.array(rms)
    ok = np.array([fit.trial_status[t] == tj.RESULTS.converged for t in ids])
    fig = _new_figure(max(5.5, 0.45 * len(ids) + 2.0), 3.6)
    a = fig.subplots()
    x = np.arange(len(ids))
    a.bar(x, 1e3 * rms, color=np.where(ok, "C0", "C3"))
    if math.isfinite(fit.sigma):
        a.axhline(1e3 * fit.sigma, color="k", ls="--", lw=0.8, label=f"sigma = {fit.sigma * 1e3:.3g} mm")
        a.legend(fontsize=8)
    a.set_xticks(x, ids, rotation=90 if len(ids) > 12 else 0, fontsize=8)
    a.set_xlabel("trial")
    a.set_ylabel("RMS residual [mm]")
    a.grid(alpha=0.3, axis="y")
    what = "" if own else ", of the pose (x, y, R_g \u03b8)"
    bad = "" if ok.all() else "; red: simulation failed"
    a.set_title(f"Per-trial RMS residual ({fit.method}{what})\n{_param_text(fit)}{bad}", fontsize=9)
    path = out / "rms_residuals.png"
    fig.savefig(path, dpi=110)
    return [path]


def fit_figures(fit, trials, out_dir, *, per_page=12, dense=_DENSE):
    """Write the figures of ``fit`` (a :class:`tapjax.SlideFit` of ``trials``) to
    ``out_dir`` (created) and return their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    curves = model_curves(fit, trials, dense)
    files = velocity_figures(fit, trials, curves, out, per_page)
    files += residual_figures(fit, trials, curves, out, per_page)
    files += rms_figure(fit, trials, curves, out)
    return files
