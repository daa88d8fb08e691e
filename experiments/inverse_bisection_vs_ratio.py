"""The thesis's rectangle-elimination bisection (Fig. 2.7) against the 1-D ratio method
on the plexiglas-disk single-tap displacements (thesis section 2.1.5, Table 6.2).

The thesis reports, for "an experiment with 70 trials", 8.6 iterations and 26 forward
integrations per solve on average (about 3 s on a SPARC 5) to 0.05 mm / 0.057 deg.  The
plexiglas-disk experiment has 7 runs of about 10 trials (Table 6.2); its trials are
not printed, so 70 targets are drawn (fixed seed) from each run's printed mean and
standard deviation of translation and rotation.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

NAME = "inverse-bisection-vs-ratio"
THESIS = "Sec. 2.1.5, Fig. 2.7 (bisection statistics); Table 6.1-6.2 (plexiglas disk)"

# Table 6.2: average measured translation [mm], sd, average measured rotation [deg], sd
TABLE_6_2 = {
    "A": (27.8, 1.53, -0.8, 0.43), "B": (26.8, 1.17, 2.3, 0.62), "C": (25.4, 1.18, 4.1, 0.88),
    "D": (27.2, 0.96, 5.9, 1.15), "E": (20.9, 0.93, 4.1, 0.61), "F": (44.4, 2.48, 6.2, 1.57),
    "G": (52.9, 1.47, 7.7, 1.67),
}
# Table 6.1: plexiglas disk 52.5 g, radius 49 mm, on aluminium, mu = 0.19
MASS, RADIUS, MU = 0.0525, 0.049, 0.19


def targets(per_run):
    rng = np.random.default_rng(1997)
    rows = []
    for run, (d, dsd, th, thsd) in TABLE_6_2.items():
        dd = rng.normal(d, dsd, per_run) * 1e-3
        tt = np.deg2rad(rng.normal(th, thsd, per_run))
        ang = rng.uniform(-np.pi, np.pi, per_run)
        rows += [(run, x * np.cos(a), x * np.sin(a), t) for x, t, a in zip(dd, tt, ang)]
    return rows


def run(out: Path, quick: bool = False) -> dict:
    import jax
    import jax.numpy as jnp

    import tapjax as tj

    from tapjax.experiments._common import write_csv

    body, surf = tj.disk(RADIUS, MASS), tj.Surface(MU)
    rows = targets(1 if quick else 10)
    tg = np.array([r[1:] for r in rows])
    tj.thesis_bisection(body, surf, tg[0])  # compile the forward slide
    bis, t_bis = [], []
    for t in tg:
        t0 = time.perf_counter()
        bis.append(tj.thesis_bisection(body, surf, t))
        t_bis.append(time.perf_counter() - t0)
    solve = jax.jit(jax.vmap(lambda t: tj.solve_slide(body, surf, t, method="ratio")))
    jax.block_until_ready(solve(jnp.asarray(tg)))
    t0 = time.perf_counter()
    rat = jax.block_until_ready(solve(jnp.asarray(tg)))
    t_rat = (time.perf_counter() - t0) / len(tg)
    # both checked by the same independent tight forward slide
    check = jax.jit(jax.vmap(lambda w: tj.slide(body, surf, w, rtol=1e-12).displacement))
    d_bis = np.asarray(check(jnp.asarray(np.stack([b.twist0 for b in bis]))))
    d_rat = np.asarray(check(rat.twist0))
    err = lambda d: (np.hypot(*(d[:, :2] - tg[:, :2]).T), np.abs(d[:, 2] - tg[:, 2]))  # noqa: E731
    eb, er = err(d_bis), err(d_rat)
    it_b = np.array([b.iterations for b in bis])
    ev_b = np.array([b.evaluations for b in bis])
    it_r = np.asarray(rat.iterations)
    ev_r = np.asarray(rat.evaluations)
    # the starting rectangle matters (the thesis does not state its own)
    other = {}
    for sc in () if quick else (1.0, 1.5):
        bb = [tj.thesis_bisection(body, surf, t, bound_scale=sc) for t in tg]
        other[sc] = (np.mean([b.iterations for b in bb]), np.mean([b.evaluations for b in bb]),
                     np.mean([b.rectangles for b in bb]), sum(b.converged for b in bb))
    write_csv(out / "solves.csv",
              ["run", "dx_m", "dy_m", "dtheta_rad", "bisection_iterations", "bisection_integrations",
               "bisection_time_s", "bisection_err_m", "bisection_err_rad", "ratio_iterations",
               "ratio_integrations", "ratio_err_m", "ratio_err_rad", "ratio_converged"],
              [(r[0], *map(float, r[1:]), int(b.iterations), int(b.evaluations), float(tb), float(eb[0][i]),
                float(eb[1][i]), int(it_r[i]), int(ev_r[i]), float(er[0][i]), float(er[1][i]),
                bool(rat.converged[i])) for i, (r, b, tb) in enumerate(zip(rows, bis, t_bis))])
    n = len(rows)
    lines = [
        f"{n} targets from the plexiglas-disk runs A-G of Table 6.2 (disk 52.5 g, r = 49 mm, mu = 0.19)",
        f"thesis bisection (Fig. 2.7, to 0.05 mm / 0.057 deg): converged {sum(b.converged for b in bis)}/{n}; "
        f"iterations mean {it_b.mean():.1f} (thesis 8.6), forward integrations mean {ev_b.mean():.1f} "
        f"(thesis 26), live rectangles at the end mean {np.mean([b.rectangles for b in bis]):.1f} (thesis 1.2); "
        f"{1e3 * np.mean(t_bis):.1f} ms per solve here (thesis about 3 s on a SPARC 5)",
        f"bisection accuracy (independent slide): max {1e3 * eb[0].max():.3f} mm, {np.rad2deg(eb[1].max()):.4f} deg",
        f"ratio method (tol 1e-9): converged {int(np.sum(np.asarray(rat.converged)))}/{n}; iterations mean "
        f"{it_r.mean():.1f}, forward integrations mean {ev_r.mean():.1f}; {1e3 * t_rat:.2f} ms per solve "
        f"(jit(vmap) batch); accuracy max {er[0].max():.1e} m, {er[1].max():.1e} rad",
        f"the ratio method needs {ev_b.mean() / ev_r.mean():.1f}x fewer integrations for an answer "
        f"{min(eb[0].max() / max(er[0].max(), 1e-300), 1e12):.0e}x more accurate in translation",
        "starting rectangle 1.25 x [0, v of the pure translation] x [0, omega of the pure spin] (default); "
        + "; ".join(f"with scale {sc}: iterations {o[0]:.1f}, integrations {o[1]:.1f}, rectangles {o[2]:.1f}, "
                    f"converged {o[3]}/{n}" for sc, o in other.items())
        + " -- at scale 1 the solution hugs the edge v = v_T (small spin adds little translation), few "
          "centres fall on the thin far side of the x_f curve, and rectangles below both curves keep three "
          "quadrants alive",
    ]
    return {"thesis": THESIS, "lines": lines, "files": ["solves.csv"]}


if __name__ == "__main__":
    from tapjax.experiments._common import cli

    cli(run, NAME)
