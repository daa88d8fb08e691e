"""Table 8.1 and Fig. 8.9 (thesis Sec. 8.4): the limiting cases of intermittent and
continuous tapping (= pushing), the impact cone and the eigendirection of a uniform disk
and a thin ring (R = 0.05 m, mu = mu_r = 0.25), beside the printed values."""

from __future__ import annotations

import math
from pathlib import Path

NAME = "vibratory-limiting-cases"
THESIS = "Table 8.1, Fig. 8.9, Eqs. 8.14-8.26"
R, MU, MU_R = 0.05, 0.25, 0.25
# Table 8.1 as printed (shared/data/huang1997/table_8_1_limiting_cases.csv): (omega/v, COR)
PRINTED = {"disk": dict(intermittent=(None, 0.080), continuous=(16.395, 0.061), cone=(9.704, 0.103),
                        eigen=(30.798, 0.032)),
           "ring": dict(intermittent=(None, 0.208), continuous=(8.951, 0.112), cone=(4.851, 0.206),
                        eigen=(20.000, 0.050))}


def run(out: Path, quick: bool = False) -> dict:
    import numpy as np

    import tapjax as tj
    from tapjax.experiments._common import write_csv

    surface = tj.Surface(MU)
    rows, lines, res = [], [], {}
    for name, body in (("disk", tj.disk(R, 1.0)), ("ring", tj.ring(R, 1.0))):
        lc = tj.limiting_cases(body, surface, MU_R)
        res[name] = lc
        ours = dict(intermittent=(None, float(lc.intermittent_cor)),
                    continuous=(float(lc.continuous_ratio), float(lc.continuous_cor)),
                    cone=(float(lc.cone_ratio), float(lc.cone_cor)), eigen=(float(lc.eigen_ratio), float(lc.eigen_cor)))
        for q in ("intermittent", "continuous", "cone", "eigen"):
            (rw, rc), (pw, pc) = ours[q], PRINTED[name][q]
            rows.append((name, q, "" if rw is None else rw, rc, "" if pw is None else pw, pc))
            pr = f"omega/v {rw:.4f} (printed {pw:.3f}), " if rw is not None else ""
            lines.append(f"{name} {q}: {pr}COR {rc:.5f} m (printed {pc:.3f})")
    write_csv(out / "table_8_1.csv", ["body", "quantity", "omega_over_v_rad_m", "cor_m", "printed_omega_over_v",
                                      "printed_cor_m"], rows)
    lines.append("differences: the disk eigendirection is 30.628 rad/m (the root of the exact balance B(q) = 0, "
                 "checked by independent quadrature in tests/test_vibratory.py); the printed 30.798 is 0.55 % high, "
                 "larger than the thesis's other numerical deviations (continuous 16.395 vs 16.415, 0.12 %). The ring's "
                 "intermittent COR is 0.1564 m (independent scipy slide: the same to 1e-4): below the eigendirection "
                 "omega/v grows during every slide, so the net COR must be closer than the impact cone's 0.2062 m; the "
                 "printed 0.208 > 0.206 contradicts the thesis's own vector-field properties (Sec. 8.2.2).")
    # simulated intermittent tapping (Sec. 8.2, Fig. 8.6): identical sliding rim taps on the disk, each slide to
    # rest, composed by tapjax.repeated_taps; the net COR tends to the limiting case as the tap shrinks
    import jax
    import jax.numpy as jnp

    disk = tj.disk(R, 1.0)
    speeds = jnp.array([0.3, 0.03] if quick else [0.4, 0.2, 0.1, 0.05, 0.025])
    n_taps = 3 if quick else 8
    seq = jax.jit(jax.vmap(lambda v: tj.repeated_taps(disk, surface, tj.Striker.fixed(), tj.ContactModel(MU_R, 0.5),
                                                      contact=jnp.array([0.0, -R]), normal=jnp.array([0.0, 1.0]),
                                                      speed=v, incidence=1.0, taps=n_taps)))(speeds)
    ic = float(res["disk"].intermittent_cor)
    conv = ", ".join(f"{float(v):g} m/s: {float(c):.6f} m ({float(c) / ic - 1:+.1e}, rotation/tap "
                     f"{abs(float(p[1, 2] - p[0, 2])):.3g} rad)" for v, c, p in zip(speeds, seq.net_cor, seq.poses))
    lines.append(f"simulated intermittent tapping, disk, {n_taps} identical sliding rim taps (incidence 1 rad, e 0.5): "
                 f"net COR by tap speed {conv}; limiting case {ic:.6f} m "
                 f"(all converged: {bool(np.all(np.asarray(seq.status) == tj.RESULTS.converged))})")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
    box = 0.2
    xx, yy = np.meshgrid(np.linspace(-box, box, 401), np.linspace(-box / 4, box, 301))
    for ax, name in zip(axes, ("disk", "ring")):
        lc = res[name]
        for c, col, lab in ((float(lc.intermittent_cor), "C0", "intermittent LC"),
                            (float(lc.continuous_cor), "C1", "continuous LC / pushing")):
            # start at the origin heading +x: reachable by paths of curvature <= 1/c
            # (forward arcs): everything outside the two tangent circles of radius c
            outside = (np.hypot(xx, yy - c) >= c) & (np.hypot(xx, yy + c) >= c) & (yy >= 0)
            ax.contourf(xx * 100, yy * 100, outside, levels=[0.5, 1.5], colors=[col], alpha=0.25)
            ax.add_patch(plt.Circle((0, c * 100), c * 100, fill=False, color=col, label=f"{lab}: c_min {c * 100:.1f} cm"))
            ax.plot([0], [c * 100], "o", color=col)
        ax.add_patch(plt.Circle((0, 0), R * 100, color="k", alpha=0.5))
        ax.set(aspect="equal", xlim=(-box * 100, box * 100), ylim=(-box * 25, box * 100), xlabel="cm",
               title=f"{name}, R = {R * 100:.0f} cm, mu = mu_r = {MU}")
        ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "fig_8_9_reachable_regions.png", dpi=110)
    plt.close(fig)
    return {"name": NAME, "thesis": THESIS, "lines": lines, "files": ["table_8_1.csv", "fig_8_9_reachable_regions.png"]}


if __name__ == "__main__":
    from tapjax.experiments._common import cli

    cli(run, NAME)
