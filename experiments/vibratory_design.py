"""Design by optimisation (issue 13, beyond the thesis): the vibration that turns a disk
about a wanted centre.

Identical small taps compose to a rotation about one fixed point, the net centre of
rotation (thesis Sec. 8.2, Fig. 8.6), whose distance from the disk's centre depends on
where and how the striker hits.  Here the striker hits the rim at a fixed point, and the
unknown is its angle of incidence ``beta`` (0: through the centre, a pure translation,
the centre at infinity; at the friction cone's edge the impact starts to slide and the
centre stops moving inwards: Table 8.1's intermittent-tapping limit).  For a wanted
distance ``d*`` Newton's method solves ``1/d(beta) = 1/d*`` with the derivative from
``jax.jacfwd`` through the whole tap (the frictional impact and the slide to rest) --
``1/d`` is smooth through ``beta = 0`` where ``d`` is not.  Each designed tap is then
repeated (``tapjax.repeated_taps``) and the net centre of the simulated sequence is
compared with the target.
"""

from __future__ import annotations

from pathlib import Path

NAME = "vibratory-design"
THESIS = "Sec. 8.2 / Fig. 8.6 (net centre of rotation of repeated taps); the design itself is not in the thesis"
RADIUS, MASS, MU, E, SPEED = 0.05, 1.0, 0.25, 0.5, 0.05


def run(out: Path, quick: bool = False) -> dict:
    import jax
    import jax.numpy as jnp
    import numpy as np

    import tapjax as tj
    from tapjax.experiments._common import write_csv

    body, surface = tj.disk(RADIUS, MASS), tj.Surface(MU)
    striker, model = tj.Striker.fixed(), tj.ContactModel(MU, E)
    contact, normal = jnp.array([0.0, -RADIUS]), jnp.array([0.0, 1.0])

    def inverse_distance(beta):
        """1 / (net-COR distance) of identical taps at incidence ``beta`` [1/m]: one tap's
        rigid displacement (d, theta) has its centre at |d| / (2 sin(|theta|/2)); a positive
        incidence here turns the disk clockwise (theta < 0), so -2 sin(theta/2) / |d| is
        1/d, odd and smooth in beta."""
        r = tj.tap(body, surface, striker, model, contact=contact, normal=normal, speed=SPEED, incidence=beta)
        d = r.final_pose[:2]
        th = r.final_pose[2]
        return -2.0 * jnp.sin(0.5 * th) / jnp.sqrt(jnp.sum(d * d)), r.status

    f = jax.jit(inverse_distance)
    df = jax.jit(jax.jacfwd(lambda b: inverse_distance(b)[0]))
    limit = float(tj.limiting_cases(body, surface, MU).intermittent_cor)
    targets = [0.2] if quick else [0.1, 0.2, 0.5, 1.0]
    rows, lines = [], []
    for target in targets:
        beta, history = 0.1, []
        status = "not converged"
        for it in range(20):
            g, st = f(beta)
            res = float(g) - 1.0 / target
            history.append(res)
            if abs(res) * target < 1e-12:
                status = "converged" if int(st) == 0 else f"tap status {int(st)}"
                break
            beta = beta - res / float(df(beta))
        seq = tj.repeated_taps(body, surface, striker, model, contact=contact, normal=normal, speed=SPEED,
                               incidence=beta, taps=6)
        cor = float(seq.net_cor)
        rows.append((target, beta, it, cor, abs(cor / target - 1)))
        lines.append(f"wanted net COR {target:.3f} m: incidence {beta:.6f} rad after {it} Newton steps ({status}; "
                     f"residuals {', '.join(f'{abs(h):.1e}' for h in history[:4])}...); 6 repeated taps turn about "
                     f"{cor:.9f} m (relative error {abs(cor / target - 1):.1e})")
    lines.append(f"the inner limit: taps that slide at impact turn about {limit:.4f} m (Table 8.1's intermittent COR); "
                 "nearer centres are out of reach of rim taps")
    write_csv(out / "design.csv", ["target_m", "incidence_rad", "newton_steps", "simulated_cor_m", "relative_error"],
              rows)
    files = ["design.csv"]
    if not quick:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        betas = jnp.linspace(0.01, 0.6, 60)
        inv = np.asarray(jax.vmap(lambda b: inverse_distance(b)[0])(betas))
        fig, ax = plt.subplots(figsize=(5.5, 4))
        ax.plot(np.asarray(betas), 1.0 / inv, label="net COR distance of repeated taps")
        ax.axhline(limit, color="k", ls="--", lw=0.8, label="intermittent-tapping limit (Table 8.1)")
        ax.plot([r[1] for r in rows], [r[0] for r in rows], "o", label="designed (Newton, jacfwd)")
        ax.set(xlabel="incidence (rad)", ylabel="distance of the centre (m)", yscale="log",
               title=f"disk R = {RADIUS} m, mu = {MU}, e = {E}")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "design_cor_vs_incidence.png", dpi=110)
        plt.close(fig)
        files.append("design_cor_vs_incidence.png")
    return {"name": NAME, "thesis": THESIS, "lines": lines, "files": files}


if __name__ == "__main__":
    from tapjax.experiments._common import cli

    cli(run, NAME)
