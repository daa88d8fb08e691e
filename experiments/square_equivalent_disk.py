"""The equivalent disk of a square (thesis Eq. 6.1) and the friction force and torque
of the aluminium square against its equivalent disk (Fig. 6.11)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

NAME = "square-equivalent-disk"
THESIS = "Eq. 6.1, Fig. 6.11"


def equivalent_radius(side):
    """Disk with the square's pure-spin torque: (2/3) R = (s/6)(sqrt 2 + ln(1 + sqrt 2))."""
    return side / 4.0 * (math.sqrt(2.0) + math.log(1.0 + math.sqrt(2.0)))


def run(out: Path, quick: bool = False) -> dict:
    import jax
    import jax.numpy as jnp

    import tapjax as tj

    from tapjax.experiments._common import write_csv

    s, mass, mu = 0.0762, 0.2051, 0.21  # Table 6.1, aluminium square
    r_eq = equivalent_radius(s)
    sq, dk = tj.rectangle(s, s, mass), tj.disk(r_eq, mass)
    surf = tj.Surface(mu)
    ratios = np.linspace(0.0, 25.0, 11 if quick else 101)
    tw = jnp.asarray(np.stack([np.ones_like(ratios), 0 * ratios, ratios], 1))
    f = jax.jit(jax.vmap(lambda b, t: tj.friction_wrench(b, surf, t), in_axes=(None, 0)))
    wsq, wdk = np.asarray(f(sq, tw)), np.asarray(f(dk, tw))
    force_sq, force_dk = np.hypot(wsq[:, 0], wsq[:, 1]), np.hypot(wdk[:, 0], wdk[:, 1])
    torque_sq, torque_dk = -wsq[:, 2], -wdk[:, 2]
    write_csv(out / "square_vs_disk_loads.csv",
              ["w_over_v", "force_square_N", "force_disk_N", "torque_square_Nm", "torque_disk_Nm", "torque_square_x2.17_Nm"],
              [tuple(float(x) for x in row) for row in
               zip(ratios, force_sq, force_dk, torque_sq, torque_dk, 2.17 * torque_sq)])
    band = (ratios >= 15) & (ratios <= 20)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].plot(ratios, force_sq, label="square")
    ax[0].plot(ratios, force_dk, "--", label="equivalent disk")
    ax[0].set(xlabel="w/v (rad/m)", ylabel="N", title="force on square")
    ax[1].plot(ratios, torque_sq, label="square")
    ax[1].plot(ratios, torque_dk, "--", label="equivalent disk")
    ax[1].plot(ratios, 2.17 * torque_sq, ":", label="scaled x2.17")
    ax[1].set(xlabel="w/v (rad/m)", ylabel="N m", title="torque on square")
    for a in ax:
        a.legend()
    fig.tight_layout()
    fig.savefig(out / "square_vs_disk_loads.png", dpi=110)
    plt.close(fig)
    rel_f = np.max(np.abs(force_sq - force_dk)[band] / force_sq[band])
    rel_t = np.max(np.abs(torque_sq - torque_dk)[band] / torque_sq[band])
    lines = [
        f"equivalent disk of the s = 76.2 mm square: R = {1e3 * r_eq:.2f} mm (thesis: 43.7 mm, diameter 87.4 mm)",
        f"force at w/v = 0: square {force_sq[0]:.4f} N, disk {force_dk[0]:.4f} N (mu M g = {mu * mass * 9.81:.4f}; "
        "Fig. 6.11 starts near 0.42 N)",
        f"force at w/v = 25: square {force_sq[-1]:.4f} N, disk {force_dk[-1]:.4f} N; torque square {torque_sq[-1]:.5f}, "
        f"disk {torque_dk[-1]:.5f} N m (Fig. 6.11 axes: force 0.32-0.44 N, torque to 0.015 N m)",
        f"in the relevant band 15 <= w/v <= 20 the disk differs by at most {100 * rel_f:.2f}% in force and "
        f"{100 * rel_t:.2f}% in torque ('fairly small', Sec. 6.3)",
    ]
    return {"name": NAME, "thesis": THESIS, "lines": lines, "files": ["square_vs_disk_loads.csv", "square_vs_disk_loads.png"]}


if __name__ == "__main__":
    from tapjax.experiments._common import cli

    cli(run, NAME)
