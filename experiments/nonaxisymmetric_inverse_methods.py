"""Inverse sliding of a barbell and a square with the three nonaxisymmetric methods
(thesis section 2.2: Newton shooting 2.2.1, the practical method 2.2.3, and the
practical method followed by Newton).

Targets are forward slides of a grid of twists in the Figs. 2.9-2.11 setting
(v0 0.1-2.5 m/s along +x, omega0 0-1200 deg/s; barbell 0.1 m with 0.1 kg at each end on
mu = 0.2; the aluminium square of Table 6.1, 76.2 mm, 205.1 g, mu = 0.21), so each is
reachable.  Each method must return the twist whose slide meets the target to 1e-9;
the residual is checked by an independent tight forward slide.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

NAME = "nonaxisymmetric-inverse-methods"
THESIS = "Sec. 2.2.1-2.2.3, Figs. 2.9-2.11 setting"
METHODS = ("newton", "practical", "practical-newton")


def run(out: Path, quick: bool = False) -> dict:
    import jax
    import jax.numpy as jnp

    import tapjax as tj

    from tapjax.experiments._common import write_csv

    cases = [("barbell", tj.barbell(0.1, 0.1), tj.Surface(0.2)),
             ("square", tj.rectangle(0.0762, 0.0762, 0.2051), tj.Surface(0.21))]
    if quick:  # one small case: the barbell, two targets, every method
        cases = cases[:1]
    nv, nw = (1, 2) if quick else (6, 6)
    V, W = np.meshgrid(np.linspace(0.1, 2.5, nv), np.deg2rad(np.linspace(0.0, 1200.0, nw)), indexing="ij")
    twists = jnp.asarray(np.stack([V.ravel(), 0 * V.ravel(), W.ravel()], 1))
    rows, lines = [], []
    for name, body, surf in cases:
        fwd = tj.slide(body, surf, twists)
        ok = np.asarray(fwd.converged)
        tg = fwd.displacement[ok]
        check = jax.jit(jax.vmap(lambda w: tj.slide(body, surf, w, rtol=1e-12).displacement))
        for m in METHODS:
            solve = jax.jit(jax.vmap(lambda t: tj.solve_slide(body, surf, t, method=m)))
            jax.block_until_ready(solve(tg))
            t0 = time.perf_counter()
            res = jax.block_until_ready(solve(tg))
            dt = time.perf_counter() - t0
            conv = np.asarray(res.converged)
            err = np.max(np.abs(np.asarray(check(res.twist0)) - np.asarray(tg)), axis=1)
            it, ev = np.asarray(res.iterations), np.asarray(res.evaluations)
            for i in range(len(conv)):
                rows.append((name, m, *map(float, np.asarray(twists)[ok][i]), *map(float, np.asarray(tg)[i]),
                             bool(conv[i]), float(err[i]), int(it[i]), int(ev[i])))
            lines.append(f"{name} {m}: converged {int(conv.sum())}/{len(conv)}; residual (tight slide) median "
                         f"{np.median(err):.1e}, max {err.max():.1e}; iterations mean {it.mean():.1f}, forward "
                         f"integrations mean {ev.mean():.1f}; {len(conv) / dt:.1f} solves/s")
        if (~ok).any():
            lines.append(f"{name}: {int((~ok).sum())} grid twists whose forward slide did not converge were left out")
    lines.append("the thesis guarantees nothing for nonaxisymmetric bodies (existence and uniqueness are open); "
                 "every target here is reachable by construction and the flags above are checked by "
                 "independent slides")
    write_csv(out / "solves.csv", ["body", "method", "vx0", "vy0", "omega0", "dx_m", "dy_m", "dtheta_rad",
                                   "converged", "residual", "iterations", "integrations"], rows)
    return {"thesis": THESIS, "lines": lines, "files": ["solves.csv"]}


if __name__ == "__main__":
    from tapjax.experiments._common import cli

    cli(run, NAME)
