"""Directed velocity ratio mappings K (thesis Fig. 3.2, Eqs. 3.7-3.9) for a circle and a
square, the impact-cone bounds of Table 8.1, and the full geometric inverse (wanted
initial twist -> where and how to strike -> strike) as a round trip."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

NAME = "impact-cones"
THESIS = "Fig. 3.2, Eqs. 3.3-3.9, Table 8.1 (impact-cone row)"
MU_R = 0.25
R = 0.05  # circle radius [m] (the Fig. 2.2 / Table 8.1 disk)
SIDE = 0.1  # square side [m]


def run(out: Path, quick: bool = False) -> dict:
    import jax
    import jax.numpy as jnp

    import tapjax as tj

    from tapjax.experiments._common import write_csv

    disk, ring, square = tj.disk(R, 1.0), tj.ring(R, 1.0), tj.rectangle(SIDE, SIDE, 1.0)
    eta = jnp.linspace(0.0, 2 * math.pi, 181 if quick else 1441)
    kd = tj.directed_ratio_set(disk, eta, MU_R)
    ks = tj.directed_ratio_set(square, eta, MU_R)
    write_csv(out / "directed_ratio_sets.csv", ["eta_rad", "circle_lower", "circle_upper", "square_lower", "square_upper"],
              [tuple(float(x) for x in r) for r in zip(eta, kd.lower, kd.upper, ks.lower, ks.upper)])
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    ax[0].fill_between(eta, kd.lower, kd.upper, alpha=0.4)
    ax[0].set(title=f"circle, R = {R} m, mu_r = {MU_R}", xlabel="direction of v0 (rad)", ylabel="w0/|v0| (rad/m)",
              ylim=(-10, 10))
    sl, su = np.asarray(ks.lower), np.asarray(ks.upper)
    ax[1].fill_between(eta, np.where(np.isfinite(sl), sl, 0), np.where(np.isfinite(su), su, 0),
                       where=np.isfinite(sl), alpha=0.4)
    ax[1].set(title=f"square, side {SIDE} m, mu_r = {MU_R}", xlabel="direction of v0 (rad)", ylim=(-40, 40))
    fig.tight_layout()
    fig.savefig(out / "fig_3_2_directed_ratio_mappings.png", dpi=110)
    plt.close(fig)

    rd = tj.directed_ratio_set(disk, 0.0, MU_R)
    rr = tj.directed_ratio_set(ring, 0.0, MU_R)
    frac = float(np.mean(np.asarray(ks.feasible)))
    lines = [
        f"circle (Eq. 3.7): K = [{float(rd.lower):.4f}, {float(rd.upper):.4f}] rad/m for every direction; ring "
        f"[{float(rr.lower):.4f}, {float(rr.upper):.4f}] (Table 8.1 impact-cone row, mu_r 0.25, R 0.05 m: "
        "disk 9.704, ring 4.851; the disk value printed there is 2 x 4.851 = 9.702 to rounding, ours 9.7014)",
        f"square (Eq. 3.9): max |K| {float(np.nanmax(np.abs(su))):.3f} rad/m; K is nonempty for "
        f"{100 * frac:.1f}% of the sampled directions (within atan(mu_r) = {math.degrees(math.atan(MU_R)):.2f} deg of an edge "
        "normal: 4 x 2 x 14.04 / 360 = 31.2%)",
    ]
    # geometric inverse round trip: wanted twist -> contact (Eq. 3.6) -> striker setting -> strike
    ball = tj.Striker.sphere(0.03, 0.01)
    rng = np.random.default_rng(3)
    n = 50 if quick else 400
    for body, label in ((disk, "circle"), (square, "square")):
        et = rng.uniform(0, 2 * math.pi, 8 * n)
        k = tj.directed_ratio_set(body, et, MU_R)
        ok = np.flatnonzero(np.asarray(k.feasible))[:n]
        et = et[ok]
        ratio = rng.uniform(np.asarray(k.lower)[ok], np.asarray(k.upper)[ok])
        v = rng.uniform(0.1, 1.0, ok.size)
        twist = jnp.asarray(np.stack([v * np.cos(et), v * np.sin(et), ratio * v], 1))

        def chain(tw, ratio, et, body=body):
            c = tj.contact_point_mapping(body, ratio, et, MU_R)
            st = tj.strike_for_twist(body, ball, contact=c.point, normal=c.normal, twist=tw, mu_r=MU_R, e=0.6)
            r = tj.strike(body, ball, contact=c.point, normal=c.normal, speed=st.speed, incidence=st.incidence,
                          mu_r=MU_R, e=0.6)
            return c.found & st.feasible, jnp.max(jnp.abs(r.twist - tw))

        found, err = jax.jit(jax.vmap(chain))(twist, jnp.asarray(ratio), jnp.asarray(et))
        err = np.asarray(err) / v
        lines.append(f"{label}: wanted twist -> contact_point_mapping -> strike_for_twist -> strike, {ok.size} random "
                     f"twists inside the impact cone: {int(np.sum(found))}/{ok.size} found, max relative twist error "
                     f"{float(np.max(err)):.2e}")
    return {"name": NAME, "thesis": THESIS, "lines": lines,
            "files": ["directed_ratio_sets.csv", "fig_3_2_directed_ratio_mappings.png"]}


if __name__ == "__main__":
    from tapjax.experiments._common import cli

    cli(run, NAME)
