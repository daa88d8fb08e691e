"""Displacement functions x_f(v0, w0), theta_f(v0, w0) of a sliding disk and their
level curves -- thesis Figs. 2.2 and 2.3 (disk R = 0.05 m, M = 0.1 kg, mu = 0.25)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

NAME = "disk-displacement-functions"
THESIS = "Figs. 2.2-2.3"


def run(out: Path, quick: bool = False) -> dict:
    import jax
    import jax.numpy as jnp

    import tapjax as tj

    from tapjax.experiments._common import write_csv

    body, surf = tj.disk(0.05, 0.1), tj.Surface(0.25)
    nv, nw = (6, 5) if quick else (40, 41)
    v0 = np.linspace(0.05, 2.0, nv)
    w0 = np.linspace(0.0, 50.0, nw)
    V, W = np.meshgrid(v0, w0, indexing="ij")
    tw = jnp.asarray(np.stack([V.ravel(), 0 * V.ravel(), W.ravel()], 1))
    res = jax.jit(jax.vmap(lambda t: tj.slide(body, surf, t)))(tw)
    xf = np.asarray(res.displacement[:, 0]).reshape(V.shape)
    thf = np.asarray(res.displacement[:, 2]).reshape(V.shape)
    conv = np.asarray(res.converged)
    write_csv(out / "disk_displacements.csv", ["v0_m_s", "w0_rad_s", "xf_m", "thetaf_rad", "converged"],
              [(float(a), float(b), float(c), float(d), bool(e)) for a, b, c, d, e in
               zip(V.ravel(), W.ravel(), xf.ravel(), thf.ravel(), conv)])
    # checks of the thesis's statements
    closed_x = v0**2 / (2 * 0.25 * 9.81)
    err_x = np.max(np.abs(xf[:, 0] - closed_x) / closed_x)
    mono_v = bool(np.all(np.diff(xf, axis=0) > 0) and np.all(np.diff(thf[:, 1:], axis=0) > 0))
    mono_w = bool(np.all(np.diff(xf, axis=1) > 0) and np.all(np.diff(thf, axis=1) > 0))
    w_star, _ = tj.eigendirection(body, surf)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    c1 = ax[0].contour(V, W, xf, levels=np.linspace(0.1, xf.max(), 9))
    ax[0].clabel(c1, fontsize=7)
    ax[0].set(xlabel="v0 (m/s)", ylabel="w0 (rad/s)", title="x_f level curves (m)")
    c2 = ax[1].contour(V, W, thf, levels=np.linspace(1, thf.max(), 9))
    ax[1].clabel(c2, fontsize=7)
    ax[1].set(xlabel="v0 (m/s)", ylabel="w0 (rad/s)", title="theta_f level curves (rad)")
    fig.tight_layout()
    fig.savefig(out / "disk_level_curves.png", dpi=110)
    plt.close(fig)
    lines = [
        f"grid {nv} x {nw}, all converged: {bool(conv.all())}",
        f"x_f(2.0 m/s, 0) = {xf[-1, 0]:.4f} m (closed form v0^2/(2 mu g) = {closed_x[-1]:.4f}; max rel. err {err_x:.1e})",
        f"max x_f = {xf.max():.3f} m, max theta_f = {thf.max():.2f} rad over v0<=2 m/s, w0<=50 rad/s "
        "(thesis Fig. 2.2 axes: x_f to about 1 m, theta_f to about 30 rad)",
        f"x_f, theta_f increase with v0 (Eqs. 2.16-2.17): {mono_v}; with w0 (2.18-2.19): {mono_w} "
        "-> level curves decrease monotonically as in Fig. 2.3",
        f"eigendirection: slides end with v/(R w) = {1 / (float(w_star) * 0.05):.4f} (literature 0.653)",
    ]
    return {"name": NAME, "thesis": THESIS, "lines": lines, "files": ["disk_displacements.csv", "disk_level_curves.png"]}


if __name__ == "__main__":
    from tapjax.experiments._common import cli

    cli(run, NAME)
