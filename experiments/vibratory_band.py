"""Fig. 8.4 (thesis Sec. 8.1.3): the striker amplitudes of stable period-one tapping
(e = 0.8, mu = 0.25) -- high-bounce and exact bands, and the band found by direct
event-driven simulation (bisection on the amplitude at each frequency) -- and the
bifurcation diagram of the impact phase against the amplitude."""

from __future__ import annotations

import math
from pathlib import Path

NAME = "vibratory-band"
THESIS = "Fig. 8.4, Eqs. 8.7-8.8 (A > 0.856/omega^2 for n = 1)"
E, MU, G = 0.8, 0.25, 9.81


def run(out: Path, quick: bool = False) -> dict:
    import jax
    import jax.numpy as jnp
    import numpy as np

    import tapjax as tj
    from tapjax.experiments._common import write_csv

    freqs = np.array([2.0, 8.0, 14.0]) if quick else np.arange(2.0, 14.01, 2.0)
    w = 2 * math.pi * freqs
    hb = tj.stable_tapping_band(E, MU, jnp.asarray(w))
    ex_max = np.array([float(tj.stable_tapping_band(E, MU, float(wi), method="exact").a_max) for wi in w[:1]])
    gam_ex = ex_max[0] * w[0] ** 2 / (MU * G)  # the exact band is A omega^2 / (mu g) = const
    n_imp = 300 if quick else 500

    @jax.jit
    @jax.vmap
    def period(A, w):
        v = tj.continuous_tapping_speed(MU, w)
        ph = jnp.arccos(jnp.clip((1 - E) * v / ((1 + E) * A * w), -1, 1))
        st = tj.StrikerMotion(A, w, 3 * v, ph)
        return tj.periodicity(tj.simulate_tapping(st, MU, E, n_impacts=n_imp, velocity0=3 * v + 1.001 * v), tail=16)

    def edge(lo, hi, inside_above):
        """bisection on the amplitude where the period-one classification changes:
        inside_above -- the lower edge (pushed below, period one above); else the upper"""
        lo, hi = np.array(lo), np.array(hi)
        for _ in range(8 if quick else 14):
            mid = 0.5 * (lo + hi)
            ok = np.asarray(period(jnp.asarray(mid), jnp.asarray(w))) == 1
            move_hi = ok if inside_above else ~ok
            lo, hi = np.where(move_hi, lo, mid), np.where(move_hi, mid, hi)
        return 0.5 * (lo + hi)

    a_min_hb, a_max_hb = np.asarray(hb.a_min), np.asarray(hb.a_max)
    a_max_ex = gam_ex * MU * G / w ** 2
    sim_min = edge(0.9 * a_min_hb, 1.1 * a_min_hb, True)
    sim_max = edge(0.95 * a_max_ex, 1.05 * a_max_ex, False)
    rows = [(float(f), float(a), float(b), float(c), float(d), float(x)) for f, a, b, c, d, x in
            zip(freqs, a_min_hb * 1e3, a_max_hb * 1e3, a_max_ex * 1e3, sim_min * 1e3, sim_max * 1e3)]
    write_csv(out / "band.csv", ["freq_hz", "a_min_mm", "a_max_high_bounce_mm", "a_max_exact_mm", "sim_a_min_mm",
                                 "sim_a_max_mm"], rows)
    err_min = np.max(np.abs(sim_min / a_min_hb - 1))
    err_max = np.max(np.abs(sim_max / a_max_ex - 1))
    err_max_hb = np.max(np.abs(sim_max / a_max_hb - 1))
    lines = [f"A_min omega^2 = {float(a_min_hb[0] * w[0] ** 2):.4f} m/s^2 (printed example 0.856: Eq. 8.8 "
             "n pi mu g (1-e)/(1+e), the pi lost in extraction)",
             f"A_max omega^2: high bounce {float(a_max_hb[0] * w[0] ** 2):.4f}, exact {gam_ex * MU * G:.4f} m/s^2",
             f"simulated band edges vs analytic, {len(freqs)} frequencies {freqs[0]:g}-{freqs[-1]:g} Hz: lower edge max "
             f"error {100 * err_min:.2f} %, upper edge vs exact {100 * err_max:.2f} % (vs high bounce "
             f"{100 * err_max_hb:.2f} %); issue's target 2 %"]
    # bifurcation diagram at 5 Hz: the last 32 impact phases against A omega^2 / (mu g)
    wb = 2 * math.pi * 5
    gam = np.linspace(0.3, 1.6, 60 if quick else 300)
    amps = gam * MU * G / wb ** 2
    n_b = 200 if quick else 600

    @jax.jit
    @jax.vmap
    def phases(A):
        v = tj.continuous_tapping_speed(MU, wb)
        ph = jnp.arccos(jnp.clip((1 - E) * v / ((1 + E) * A * wb), -1, 1))
        st = tj.StrikerMotion(A, wb, 6 * v, ph)
        r = tj.simulate_tapping(st, MU, E, n_impacts=n_b, velocity0=6 * v + 1.01 * v)
        return r.impact_phase[-32:], r.count, r.in_contact

    ph, count, contact = (np.asarray(x) for x in phases(jnp.asarray(amps)))
    write_csv(out / "bifurcation.csv", ["gamma"] + [f"phase_{i}" for i in range(32)],
              [(float(g_),) + tuple(float(p) for p in row) for g_, row in zip(gam, ph)])
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    ff = np.linspace(1.5, 14.5, 200)
    bw = tj.stable_tapping_band(E, MU, jnp.asarray(2 * math.pi * ff))
    ax[0].fill_between(ff, np.asarray(bw.a_min) * 1e3, np.asarray(bw.a_max) * 1e3, alpha=0.3, label="high bounce (Eq. 8.8)")
    ax[0].plot(ff, gam_ex * MU * G / (2 * math.pi * ff) ** 2 * 1e3, "k--", label="exact period doubling")
    ax[0].plot(freqs, sim_min * 1e3, "v", label="simulated lower edge")
    ax[0].plot(freqs, sim_max * 1e3, "^", label="simulated upper edge")
    ax[0].set(xlabel="frequency (Hz)", ylabel="amplitude (mm)", ylim=(0, 10), title="Fig. 8.4: e = 0.8, mu = 0.25")
    ax[0].legend(fontsize=8)
    for g_, row, c in zip(gam, ph, contact):
        if not c:
            ax[1].plot(np.full(row.shape, g_), row, ",k")
    ax[1].axvline(float(a_min_hb[0] * w[0] ** 2) / (MU * G), color="C0", lw=0.8)
    ax[1].axvline(gam_ex, color="C1", lw=0.8)
    ax[1].set(xlabel="A omega^2 / (mu g)", ylabel="impact phase (rad)", title="bifurcation diagram (5 Hz, V = 6 v*)")
    fig.tight_layout()
    fig.savefig(out / "fig_8_4_band_and_bifurcation.png", dpi=110)
    plt.close(fig)
    return {"name": NAME, "thesis": THESIS, "lines": lines,
            "files": ["band.csv", "bifurcation.csv", "fig_8_4_band_and_bifurcation.png"]}


if __name__ == "__main__":
    from tapjax.experiments._common import cli

    cli(run, NAME)
