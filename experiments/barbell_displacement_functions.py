"""Displacement functions of a two-dimensional barbell -- thesis Figs. 2.9-2.11
(rod 0.1 m, 0.1 kg at each end, mu = 0.2; velocity along +x, barbell along x)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

NAME = "barbell-displacement-functions"
THESIS = "Figs. 2.9-2.11, Sec. 2.2.3"


def run(out: Path, quick: bool = False) -> dict:
    import jax
    import jax.numpy as jnp

    import tapjax as tj

    from tapjax.experiments._common import write_csv

    body, surf = tj.barbell(0.1, 0.1), tj.Surface(0.2)
    nv, nw = (5, 4) if quick else (26, 25)
    v0 = np.linspace(0.1, 2.5, nv)
    w0_deg = np.linspace(0.0, 1200.0, nw)
    V, W = np.meshgrid(v0, w0_deg, indexing="ij")
    tw = jnp.asarray(np.stack([V.ravel(), 0 * V.ravel(), np.deg2rad(W.ravel())], 1))
    res = jax.jit(jax.vmap(lambda t: tj.slide(body, surf, t)))(tw)
    d = np.asarray(res.displacement)
    conv = np.asarray(res.converged)
    xf, yf, thf = (d[:, i].reshape(V.shape) for i in range(3))
    write_csv(out / "barbell_displacements.csv",
              ["v0_m_s", "w0_deg_s", "xf_m", "yf_m", "thetaf_deg", "converged"],
              [(float(a), float(b), float(c), float(e), float(np.rad2deg(f)), bool(g)) for a, b, c, e, f, g in
               zip(V.ravel(), W.ravel(), xf.ravel(), yf.ravel(), thf.ravel(), conv)])
    ratio = np.abs(yf) / xf
    # statistics over converged slides only; the count left out is printed
    spinning = (W > 0) & conv.reshape(V.shape)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(14, 4))
    for a, z, t in zip(ax, (xf, np.rad2deg(thf), 1e3 * yf), ("x_f (m)", "theta_f (deg)", "y_f (mm)")):
        c = a.contour(V, W, z, levels=10)
        a.clabel(c, fontsize=7)
        a.set(xlabel="v0 (m/s)", ylabel="w0 (deg/s)", title=f"{t} level curves")
    fig.tight_layout()
    fig.savefig(out / "barbell_level_curves.png", dpi=110)
    plt.close(fig)
    lines = [
        f"grid {nv} x {nw}, converged {int(conv.sum())}/{conv.size} (non-converged slides are flagged in the CSV "
        f"and left out of the statistics below: {int(conv.size - conv.sum())})",
        f"largest |y_f|/x_f = {ratio[spinning].max():.3f} (thesis: 'nearly 32%' for small displacements)",
        f"mean |y_f|/x_f = {ratio[spinning].mean():.4f} (thesis: 0.0261, i.e. 1.5 deg)",
        f"max x_f = {xf.max():.3f} m (thesis Fig. 2.9 axis to 2 m), max theta_f = {np.rad2deg(thf).max():.0f} deg "
        "(Fig. 2.10 axis to about 1000 deg)",
    ]
    return {"name": NAME, "thesis": THESIS, "lines": lines, "files": ["barbell_displacements.csv", "barbell_level_curves.png"]}


if __name__ == "__main__":
    from tapjax.experiments._common import cli

    cli(run, NAME)
