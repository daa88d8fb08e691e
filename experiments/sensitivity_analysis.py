"""Sensitivity of a tap to the striker -- thesis section 7.3.2: Eqs. 7.23-7.24 (the
Jacobians of the 20 mm / 6 deg and 10 mm / 3 deg taps of the aluminium disk), their
norms and products with the striker error vector, Fig. 7.18 (norm vs displacement), the
region of taps with norm < 1, Monte-Carlo of the tap under striker errors against the
linearisation, parameter covariance propagated to error ellipses against the assumed
error models (Eqs. 7.1-7.3), and the square and a random convex heptagon (norm vs orientation).

Set-up (thesis Sections 5.2.5, 6.4, 7.1): aluminium disk R = 48 mm, M = 245.5 g on
formica, mu = 0.17, torque scale 3.64; the second spring-loaded tapper, a rod of
infinite angular inertia, 113.8 g, e = 0.86, a ball tip (radius 5.5 mm: Fig. 5.6's
11 mm diameter, and what the printed ratio of the j and beta columns gives, below).
mu_r is not given for this pair; 0.5 keeps every impact here sticking (the thesis's
assumed mode; with 0.2 the nominal impacts are R-sticking with the same impulse).  The
deceleration k of the striker in its bearings is not printed; it is estimated from the
printed i column.

What differs from the printed matrices, and why (each shown in the output):
1. The impact model.  The printed matrices use B1, B2 fitted to the measured impacts
   (Sec. 6.4.2): their y row gives B2 / ((1 + e) B1) = 1.01 (the impulse leaves almost
   along the striker, as measured in Table 6.10); the rigid-body B (1/M_s + 3/M = 21.0,
   1/M_s + 1/M = 12.9 1/kg) give 0.33, a nominal incidence three times larger and a
   different matrix.  Our matrix is jacfwd through tapjax.tap with the rigid-body B; the
   thesis's chain with its B ratio is :func:`tapjax.central_impact_sensitivity` (equal to
   the full tap for rigid-body B: checked here and in the tests).
2. Identities any model of this chain satisfies (i, j enter through the incidence only,
   plus the speed for i; x_f, theta_f scale with v_s0^2 at a fixed angle) recover from the
   printed numbers beta0, R + r, the B ratio and k.  They also locate the disagreement:
   the printed y row (dy = x_f da, no displacement Jacobian) is the chain's to three
   digits, while the x and theta rows -- the only part the thesis estimated numerically,
   D = d(x_f, theta_f)/d(v0, omega0) -- are not: their j and beta columns (through the
   incidence only, free of the B magnitudes, k and v_s0) are about 7x (x) and 1/12 (theta)
   the chain's, and the D that the printed rows imply breaks the degree-2 homogeneity of a
   Coulomb slide (D (v0, omega0) = 2 (x_f, theta_f)).  The printed theta row is not a
   uniform factor off; "half" holds for its v_s0 entry only ((dtheta/dv_s0)/(dx/dv_s0) is
   0.50 / 0.48 of theta_f/x_f).
3. Units in the y row: Eq. 7.20 gives da/di, da/dj in rad/mm but Eq. 7.10 multiplies by
   x_f pi/180 as if degrees: the printed dy/di, dy/dj are 180/pi too small.
4. Signs: the printed dtheta/dv_s0 > 0 says the printed taps turn positively (theta_f
   scales with v_s0^2), at a positive angle of incidence; in tapjax's right-handed frame a
   positive rotation needs a negative incidence.  Beside the printed matrices ours are
   shown with y, beta and j mirrored and theta kept (the convention under which the
   printed rows fit the chain's structure best: tested in displacement_jacobian_implied);
   the thesis's conventions are those of its figures, not stated.  The norm does not
   depend on them.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

NAME = "sensitivity-analysis"
THESIS = "Section 7.3.2, Eqs. 7.4-7.24, Figs. 7.16-7.18; Eqs. 7.1-7.3"

PRINTED = {  # Eqs. 7.23, 7.24 (rows x, y, theta; columns i, j, beta, v_s0), mm, deg, mm/s
    (20.0, 6.0): np.array([[-0.0426, 0.26, 0.243, 0.0764], [-9.39e-6, -0.000052, 0.352, 0.0],
                           [-0.00434, 0.0507, 0.0473, 0.0115]]),
    (10.0, 3.0): np.array([[-0.0689, 0.135, 0.126, 0.0562], [-4.7e-6, -0.000026, 0.176, 0.0],
                           [-0.0088, 0.0251, 0.0234, 0.00803]]),
}
PRINTED_NORMS = {(20.0, 6.0): 0.468, (10.0, 3.0): 0.246}
PRINTED_PRODUCTS = {(20.0, 6.0): [2.85, 1.76, 0.584], (10.0, 3.0): [1.13, 0.879, 0.239]}
ERROR = np.array([7.5, 7.5, 5.0, 0.0])  # the 15 mm / 10 deg rounding of Sec. 7.3.1
MIRROR_OUT = np.array([1.0, -1.0, 1.0])
MIRROR_IN = np.array([1.0, -1.0, -1.0, 1.0])
R, M, MU, TS, E, MS, TIP = 0.048, 0.2455, 0.17, 3.64, 0.86, 0.1138, 0.0055
# Fig. 6.14 / Table 6.9: run means of the aluminium disk (measured v0 mm/s, w0 deg/s;
# distance mm, rotation deg); run A has no printed w0 (a pure translation)
RUNS = [(244.0, 0.0, 17.4, 0.5), (214.0, 90.9, 15.5, 4.7), (248.0, 83.0, 18.7, 4.2), (363.0, 106.4, 37.1, 7.6)]


def _fmt(m, w=9, p=4):
    return "\n".join("    [" + " ".join(f"{x:{w}.{p}g}" for x in row) + "]" for row in np.asarray(m))


def displacement_jacobian_implied(P, chain_result, chain_thesis_form):
    """What the printed matrix ``P`` (thesis units and signs) implies for the thesis's
    numerically estimated displacement Jacobian ``D = d(x_f, theta_f)/d(v0, omega0)``.

    Eqs. 7.10-7.12: the x and theta rows are ``D[row] @ C`` with ``C = d(v0, omega0)/d(i, j,
    beta, v_s0)`` (rank 2) from the impact chain, whose parameters the printed y row and
    column ratios fix (``chain_result``: :func:`tapjax.central_impact_sensitivity` at
    those parameters).  Least squares of each printed row on ``C`` gives the ``D`` the
    thesis used; the residual says how well the printed rows fit that structure under
    each sign convention (j and beta mirrored or not).  ``chain_thesis_form``: the chain's
    matrix in thesis units with the y-row slip (tapjax signs), whose y row completes the
    matrix rebuilt with the implied D (``norm_rebuilt``)."""
    D = np.asarray(chain_result.displacement_jacobian)
    C = np.asarray(chain_result.impact_jacobian)[:2]
    V = np.asarray(chain_result.twist0)[[0, 2]]
    # 2 (x_f, theta_f) [m, rad]: the chain's exact v_s0 column times the speed (Euler)
    target = np.asarray(chain_result.striker)[[0, 2], 3] * float(np.asarray(chain_result.speed))
    out_s = np.array([1e3, 180 / math.pi])
    in_s = np.array([1e3, 1e3, 180 / math.pi, 1e3])

    def fit(sj, sb, sth):
        rows = []
        for r_, o_, sgn in ((0, out_s[0], 1.0), (2, out_s[1], sth)):
            J = sgn * P[r_] * np.array([1.0, sj, sb, 1.0]) * in_s / o_
            d_, *_ = np.linalg.lstsq(C.T, J, rcond=None)
            rows.append((d_, np.linalg.norm(C.T @ d_ - J) / np.linalg.norm(J),
                         sgn * (C.T @ d_) * o_ / in_s * np.array([1.0, sj, sb, 1.0])))
        return rows

    best = fit(-1.0, -1.0, 1.0)  # the mirror used for the tables (y, j, beta change sign; theta does not)
    others = [max(r[1] for r in fit(sj, sb, 1.0)) for sj, sb in ((1, 1), (1, -1), (-1, 1))]
    Di = np.stack([best[0][0], best[1][0]])
    Pm = MIRROR_OUT[:, None] * P * MIRROR_IN[None, :]
    Jc = np.asarray(chain_result.striker_thesis)
    rebuilt = np.stack([best[0][2], MIRROR_OUT[1] * np.asarray(chain_thesis_form)[1] * MIRROR_IN, best[1][2]])
    return dict(D=Di, ratio=Di / D, resid=max(best[0][1], best[1][1]), resid_other=min(others),
                norm_rebuilt=float(np.linalg.norm(rebuilt, 2)),
                euler=(Di @ V) / target, b_ratio=np.array([Pm[0, 2] / Jc[0, 2], Pm[2, 2] / Jc[2, 2]]))


def _plot(out, files, name, draw, **subplots):
    """``draw(fig, ax)`` on ``plt.subplots(**subplots)``, saved as ``out / name`` and listed
    in ``files`` (skipped without matplotlib)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:  # pragma: no cover
        return
    fig, ax = plt.subplots(**subplots)
    draw(fig, ax)
    fig.tight_layout()
    fig.savefig(out / name, dpi=100)
    plt.close(fig)
    files.append(name)


def random_convex_polygon(n, radius, seed=0):
    """Vertices of a random convex ``n``-gon inscribed in a circle of ``radius`` [m]:
    sorted random angles (no two closer than a tenth of the mean spacing)."""
    rng = np.random.default_rng(seed)
    gaps = rng.uniform(0.1, 1.0, n)
    ang = np.cumsum(gaps / gaps.sum() * 2 * np.pi)
    return radius * np.stack([np.cos(ang), np.sin(ang)], 1)


def run(out: Path, quick: bool = False) -> dict:
    import jax
    import jax.numpy as jnp
    from scipy.optimize import least_squares

    import tapjax as tj

    from tapjax.experiments._common import write_csv

    out.mkdir(parents=True, exist_ok=True)
    lines, files = [], []
    body, surf = tj.disk(R, M), tj.Surface(MU, torque_scale=TS)
    rod = tj.Striker.rod(MS)
    model = tj.ContactModel(0.5, E)
    B1r, B2r, _ = (float(b) for b in tj.impact_parameters(body, rod, contact=(-R, 0.0), normal=(1.0, 0.0)))
    table = tj.axisymmetric_table(body, surf)

    # ---------------------------------------------------------------- what the printed matrices imply
    # Identities of the chain (Eqs. 7.4-7.22) that hold whatever B, e, mu: i and j enter
    # through the incidence beta - upsilon only (coefficients tan(beta0)/(R + r) and 1/(R + r)),
    # i also through the speed (-k / (v_s0 cos beta0)); at a fixed angle x_f and theta_f
    # scale with v_s0^2 (trajectory scaling), so dx/dv_s0 = 2 x_f / v_s0 and
    # dtheta/dv_s0 = 2 theta_f / v_s0; dy/dbeta = x_f (pi/180) dphi/dbeta.
    implied = {}
    for (d, a), P in PRINTED.items():
        tan_b0 = P[1, 0] / P[1, 1]
        r_plus_R = (180 / math.pi) * P[0, 2] / P[0, 1]
        r_plus_R_th = (180 / math.pi) * P[2, 2] / P[2, 1]
        dphi = P[1, 2] / (d * math.pi / 180)
        q = np.roots([dphi * tan_b0**2, -(1 + tan_b0**2), dphi]).real.min()  # dphi = q(1+t^2)/(1+q^2 t^2)
        vs0_x, vs0_th = 2 * d / P[0, 3], 2 * a / P[2, 3]
        k_x = (tan_b0 * P[0, 1] - P[0, 0]) * vs0_x * math.cos(math.atan(tan_b0)) / P[0, 3]
        k_th = (tan_b0 * P[2, 1] - P[2, 0]) * vs0_x * math.cos(math.atan(tan_b0)) / P[2, 3]
        implied[(d, a)] = dict(beta0=math.degrees(math.atan(tan_b0)), R_r=r_plus_R, R_r_th=r_plus_R_th, q=q,
                               vs0_x=vs0_x, vs0_th=vs0_th, k_x=k_x / 1e3, k_th=k_th / 1e3,
                               slip=(P[1, 1] * 180 / math.pi) / (d * (1 - dphi) / r_plus_R))
        m = implied[(d, a)]
        lines.append(
            f"What Eq. {'7.23' if d == 20 else '7.24'} implies (identities of the chain, independent of the impact model): "
            f"beta0 = atan(dy/di / dy/dj) = {m['beta0']:.2f} deg; R + r = (180/pi) dx/dbeta / dx/dj = {m['R_r']:.1f} mm "
            f"(theta row {m['R_r_th']:.1f}; R = 48 -> tip radius {m['R_r'] - 48:.1f} mm, Fig. 5.6's 11 mm diameter); "
            f"dphi/dbeta = {dphi:.4f} -> B2/((1+e)B1) = {q:.3f} (rigid-body B: {B2r / ((1 + E) * B1r):.3f}); "
            f"v_s0 = 2 x_f/(dx/dv_s0) = {vs0_x:.0f} mm/s but 2 theta_f/(dtheta/dv_s0) = {vs0_th:.0f}: the printed "
            f"dtheta/dv_s0 is {vs0_x / vs0_th:.2f} of what the x row implies for a {a:.0f} deg tap; k from the i column: {m['k_x']:.3f} (x row), "
            f"{m['k_th']:.3f} (theta row) m/s^2; dy/dj is {m['slip']:.3f} of (the value with da/dj in degrees) x pi/180 "
            f"-- the rad-for-deg slip of Eq. 7.20")
    k_est = float(np.mean([m["k_x"] for m in implied.values()] + [m["k_th"] for m in implied.values()]))
    q_est = float(np.mean([m["q"] for m in implied.values()]))
    tip_est = float(np.mean([m["R_r"] for m in implied.values()])) / 1e3 - R
    thesis_params = np.array([B2r / ((1 + E) * q_est), B2r, tip_est, k_est])
    lines.append(f"  -> the thesis's model, as far as the printed numbers fix it: B2/((1+e)B1) = {q_est:.3f} (B1 = "
                 f"{thesis_params[0]:.2f} with the rigid-body B2 = {B2r:.2f} 1/kg; impact-tables finds 8.1 from Table "
                 f"6.10's rotations), tip radius {1e3 * tip_est:.2f} mm, k = {k_est:.3f} m/s^2")

    @jax.jit
    def chain(p, d, rot):
        return tj.central_impact_sensitivity(body, surf, B1=p[0], B2=p[1], e=E, distance=d, rotation=rot,
                                             tip_radius=p[2], deceleration=p[3], table=table)

    def thesis_form(c, d_mm):
        """The chain's matrix with the thesis's rad-for-deg slip in dy/di and dy/dj."""
        J = np.array(c.striker_thesis)
        J[1, :2] *= math.pi / 180
        return J

    # ---------------------------------------------------------------- ours: full tap
    sens_fn = jax.jit(lambda d, rot, k: tj.tap_sensitivity(body, surf, rod, model, distance=d, rotation=rot,
                                                           tip_radius=TIP, deceleration=k))
    rows = []
    for (d, a), P in PRINTED.items():
        s = sens_fn(d / 1e3, math.radians(a), k_est)
        Jt = np.asarray(s.striker_thesis)
        mirrored = MIRROR_OUT[:, None] * Jt * MIRROR_IN[None, :]
        c_rigid = chain(jnp.array([B1r, B2r, TIP, k_est]), d / 1e3, math.radians(a))
        agree = float(np.max(np.abs(np.asarray(c_rigid.striker_thesis) - Jt)) / np.max(np.abs(Jt)))
        c_th = chain(jnp.asarray(thesis_params), d / 1e3, math.radians(a))
        Jth = thesis_form(c_th, d)
        nP, nO, nT = np.linalg.norm(P, 2), float(s.norm), np.linalg.norm(Jth, 2)
        lines.append(f"{d:.0f} mm / {a:.0f} deg tap (Eq. {'7.23' if d == 20 else '7.24'}):")
        lines.append(f"  printed:\n{_fmt(P)}")
        lines.append(f"  thesis chain (central_impact_sensitivity with the implied B ratio, r and k; rad/deg slip in "
                     f"dy/di, dy/dj; mirrored to the thesis's signs like ours below):\n"
                     f"{_fmt(MIRROR_OUT[:, None] * Jth * MIRROR_IN[None, :])}")
        lines.append(f"  tapjax (jacfwd through tap: rigid-body B, exact Fig. 7.16 geometry, same k), mirrored to the "
                     f"thesis's signs; nominal striker {1e3 * float(s.nominal.speed):.0f} mm/s at "
                     f"{abs(math.degrees(float(s.nominal.incidence))):.1f} deg ({tj.IMPACT_MODES[int(s.nominal.mode)]}):"
                     f"\n{_fmt(mirrored)}")
        lines.append(f"  same chain with rigid-body B = full tap to {agree:.1e} relative; without the y-row slip the "
                     f"chain's dy/dj is {Jth[1, 1] * 180 / math.pi:.2g} (printed {P[1, 1]:.2g})")
        dx = displacement_jacobian_implied(P, c_th, Jth)
        lines.append(f"  where the printed x and theta rows part from the chain: the j and beta columns (through the "
                     f"incidence only; independent of the B magnitudes, k and v_s0) are {dx['b_ratio'][0]:.2f}x (x) and "
                     f"{dx['b_ratio'][1]:.3f}x (theta) the chain's, whose y row they match; the printed matrix fits the "
                     f"chain's column structure (rank 2: d(v0, w0)/d(i, j, beta, v_s0)) to {100 * dx['resid']:.1f}% in the "
                     f"tapjax-mirrored signs (other conventions for j and beta: >= {100 * dx['resid_other']:.0f}%), with a "
                     f"displacement Jacobian d(x_f, theta_f)/d(v0, w0) of {np.round(dx['ratio'][0], 2).tolist()} (x row) and "
                     f"{np.round(dx['ratio'][1], 3).tolist()} (theta row) times the slide's; the chain with that D has the norm "
                     f"{dx['norm_rebuilt']:.3f} (printed {PRINTED_NORMS[(d, a)]}); that D breaks the degree-2 homogeneity "
                     f"every Coulomb slide obeys (D (v0, w0) = 2 (x_f, theta_f)): {dx['euler'][0]:.2f} (x) and "
                     f"{dx['euler'][1]:.2f} (theta) of it at the chain's nominal speed.  The printed theta row is not a "
                     f"uniform factor off: 'half' holds for its v_s0 entry only ((dtheta/dv_s0)/(dx/dv_s0) = "
                     f"{P[2, 3] / P[0, 3]:.4f} deg/mm, theta_f/x_f = {a / d:.2f}: {P[2, 3] / P[0, 3] / (a / d):.3f}x)")
        Jth_m = MIRROR_OUT[:, None] * Jth * MIRROR_IN[None, :]
        pe, pt, po = P @ ERROR, Jth_m @ ERROR, mirrored @ ERROR
        worst = [np.abs(m_) @ ERROR for m_ in (P, Jth, Jt)]  # over the whole error box: sign-free
        lines.append(f"  norm: printed {PRINTED_NORMS[(d, a)]} (spectral norm of the printed matrix {nP:.4f}); thesis "
                     f"chain {nT:.4f} ({100 * (nT / PRINTED_NORMS[(d, a)] - 1):+.1f}%); tapjax rigid model {nO:.4f} "
                     f"({100 * (nO / PRINTED_NORMS[(d, a)] - 1):+.1f}%)")
        lines.append(f"  J [7.5 7.5 5 0]: printed {PRINTED_PRODUCTS[(d, a)]} (recomputed {np.round(pe, 3).tolist()}); "
                     f"thesis chain {np.round(pt, 3).tolist()}; tapjax {np.round(po, 3).tolist()} "
                     f"(|.| < the errors 7.5 mm / 5 deg in each: {bool(np.all(np.abs(po) < [7.5, 7.5, 5.0]))}); the "
                     f"worst case over the error box, sum_j |J_ij| e_j (independent of sign conventions): printed "
                     f"{np.round(worst[0], 3).tolist()}, thesis chain {np.round(worst[1], 3).tolist()}, tapjax "
                     f"{np.round(worst[2], 3).tolist()} -- below (7.5, 7.5, 5) in each: "
                     f"{', '.join(str(bool(np.all(w_ < [7.5, 7.5, 5.0]))) for w_ in worst)}")
        for r_, name in enumerate("x y theta".split()):
            rows.append([f"{d:.0f}mm_{a:.0f}deg", name, *P[r_], *Jth_m[r_], *mirrored[r_]])
    write_csv(out / "eq_7_23_7_24.csv", ["tap", "row"] + [f"{w}_{c}" for w in ("printed", "thesis_chain", "tapjax")
                                                           for c in ("i", "j", "beta", "vs0")], rows)
    files.append("eq_7_23_7_24.csv")
    if quick:  # the printed taps only: every later section compiles programs of its own (minutes on 2 cores)
        lines.append("(--quick: Fig. 7.18, the norm < 1 region, the Monte-Carlo check, the error ellipses and the "
                     "other shapes are in the full run)")
        return {"name": NAME, "thesis": THESIS, "lines": lines, "files": files}

    # ---------------------------------------------------------------- Fig. 7.18 and the norm < 1 region
    nx, nt = (5, 4) if quick else (35, 21)
    xs = np.linspace(1.7, 35.0, nx)  # Sec. 7.1.1: 1.7 mm .. 35 mm
    ths = np.linspace(0.0, 10.0, nt)
    X, T = np.meshgrid(xs, ths, indexing="ij")
    grid_fn = jax.jit(jax.vmap(lambda d, rot: tj.tap_sensitivity(body, surf, rod, model, distance=d, rotation=rot,
                                                                 tip_radius=TIP, deceleration=k_est, table=table,
                                                                 physical=False)))
    t0 = time.perf_counter()
    g = grid_fn(jnp.asarray(X.ravel() / 1e3), jnp.asarray(np.radians(T.ravel())))
    jax.block_until_ready(g.norm)
    t_grid = time.perf_counter() - t0
    conv = np.asarray(g.status).reshape(X.shape) == 0
    ours = np.where(conv, np.asarray(g.norm).reshape(X.shape), np.nan)
    th_norm = []
    for x, t in zip(X.ravel(), T.ravel()):
        c = chain(jnp.asarray(thesis_params), x / 1e3, math.radians(t))
        th_norm.append(np.linalg.norm(thesis_form(c, x), 2) if int(c.status) == 0 else np.nan)
    th_norm = np.where(conv, np.array(th_norm).reshape(X.shape), np.nan)
    write_csv(out / "fig_7_18_norms.csv", ["x_f_mm", "theta_f_deg", "norm_tapjax", "norm_thesis_chain", "converged"],
              [(float(a), float(b), float(c), float(d), bool(e)) for a, b, c, d, e in
               zip(X.ravel(), T.ravel(), ours.ravel(), th_norm.ravel(), conv.ravel())])
    files.append("fig_7_18_norms.csv")
    below = ours < 1
    grows = bool(np.all(np.nan_to_num(np.diff(ours, axis=0), nan=0.0) > -1e-9))
    lines.append(f"Fig. 7.18 ({nx} x {nt} taps, x_f 1.7-35 mm, theta_f 0-10 deg, {t_grid:.2f} s incl. compilation, "
                 f"{int(conv.sum())}/{conv.size} converged): tapjax norm {np.nanmin(ours):.3f}..{np.nanmax(ours):.3f}, "
                 f"thesis chain {np.nanmin(th_norm):.3f}..{np.nanmax(th_norm):.3f} (printed figure: about 0 to 1; the "
                 f"{int((~conv).sum())} others need a spin the friction cone of mu_r cannot give)")
    lines.append(f"  norm < 1 for {100 * below[conv].mean():.0f}% of the reachable taps (thesis chain: "
                 f"{100 * (th_norm[conv] < 1).mean():.0f}%); the norm grows with the distance at every rotation: "
                 f"{grows} (the thesis: smaller taps have smaller norms)")
    for a_idx in (0, nt - 1):
        lim = xs[below[:, a_idx]].max() if below[:, a_idx].any() else float("nan")
        lines.append(f"  theta_f = {ths[a_idx]:.1f} deg: tapjax norm < 1 up to x_f = {lim:.1f} mm")
    def draw_fig_7_18(fig, ax):
        for a_, Z, title in ((ax[0], ours, "tapjax (rigid-body impact)"), (ax[1], th_norm, "thesis chain (fitted B)")):
            cs = a_.contourf(X, T, Z, levels=20)
            a_.contour(X, T, Z, levels=[1.0], colors="w")
            fig.colorbar(cs, ax=a_)
            a_.set(xlabel="x_f (mm)", ylabel="theta_f (deg)", title=f"||J|| {title}")

    _plot(out, files, "fig_7_18.png", draw_fig_7_18, ncols=2, figsize=(10, 4))

    # ---------------------------------------------------------------- Monte-Carlo vs linearisation
    nmc = 200 if quick else 4000
    rng = np.random.default_rng(0)
    nom = tj.nominal_tap(body, surf, rod, model, distance=0.02, rotation=math.radians(6.0), tip_radius=TIP,
                         deceleration=k_est, table=table)
    mc_fn = jax.jit(jax.vmap(lambda dev: tj.offset_tap(body, surf, rod, model, nom, dev, table=table).final_pose))
    nom_pose = np.asarray(tj.offset_tap(body, surf, rod, model, nom, jnp.zeros(4), table=table).final_pose)
    J_si = np.asarray(grid_fn(jnp.array([0.02]), jnp.array([math.radians(6.0)])).striker[0])
    steps = np.array([1e-5, 1e-5, 1e-5, 1e-4])
    fd_pts = np.concatenate([np.diag(steps), -np.diag(steps)])
    fd_poses = np.asarray(mc_fn(jnp.asarray(fd_pts)))
    J_fd = ((fd_poses[:4] - fd_poses[4:]) / (2 * steps[:, None])).T
    fd_rel = float(np.max(np.abs(J_si - J_fd)) / np.max(np.abs(J_si)))
    lines.append(f"jacfwd vs float64 central differences of offset_tap (20 mm / 6 deg, on the table): max difference "
                 f"{fd_rel:.1e} of the largest entry (direct integration: tests/test_sensitivity.py)")
    half = np.array([7.5e-3, 7.5e-3, math.radians(5.0), 0.0])
    mc_rows = []
    for scale in (0.05, 0.25, 1.0):
        dev = rng.uniform(-1, 1, (nmc, 4)) * half * scale
        poses = np.asarray(mc_fn(jnp.asarray(dev)))
        ok = np.all(np.isfinite(poses), 1)
        err = poses[ok] - nom_pose
        lin = dev[ok] @ J_si.T
        cov_mc = np.cov(err.T)
        cov_lin = J_si @ np.diag((half * scale) ** 2 / 3) @ J_si.T
        sd_ratio = np.sqrt(np.diag(cov_mc) / np.diag(cov_lin))
        nl = np.max(np.linalg.norm(err - lin, axis=1)) / np.max(np.linalg.norm(err, axis=1))
        mc_rows.append([scale, int(ok.sum()), *sd_ratio, nl])
        lines.append(f"Monte-Carlo, 20 mm / 6 deg, uniform errors x {scale:g} of (7.5 mm, 7.5 mm, 5 deg), {ok.sum()} "
                     f"taps: sd(MC)/sd(linear) x {sd_ratio[0]:.3f}, y {sd_ratio[1]:.3f}, theta {sd_ratio[2]:.3f}; "
                     f"worst |error - J dev| / worst |error| {nl:.3f}")
    write_csv(out / "monte_carlo.csv", ["scale", "n", "sd_ratio_x", "sd_ratio_y", "sd_ratio_theta", "nonlinearity"],
              mc_rows)
    files.append("monte_carlo.csv")
    lines.append("  -> the linearisation holds for errors of a few mm / a degree; at the full 15 mm / 10 deg rounding "
                 "the quadratic terms (the incidence enters through tan and cos) are visible")
    # where it breaks across the tap space: the full rounding at taps over the Fig. 7.18 range
    nom_fn = jax.jit(jax.vmap(lambda d, rot: tj.nominal_tap(body, surf, rod, model, distance=d, rotation=rot,
                                                            tip_radius=TIP, deceleration=k_est, table=table)))
    mc_any = jax.jit(jax.vmap(jax.vmap(lambda nm, dev: tj.offset_tap(body, surf, rod, model, nm, dev,
                                                                     table=table).final_pose, in_axes=(None, 0)),
                              in_axes=(0, None)))
    taps_mc = [(x_, t_) for x_ in (5.0, 10.0, 20.0, 30.0) for t_ in (0.0, 3.0, 6.0, 9.0)]
    dmc, tmc = np.array([t[0] for t in taps_mc]) / 1e3, np.radians([t[1] for t in taps_mc])
    pad = X.size - len(taps_mc)  # the Fig. 7.18 batch shape: no new compilation
    gmc = grid_fn(jnp.asarray(np.concatenate([dmc, np.full(pad, 0.02)])),
                  jnp.asarray(np.concatenate([tmc, np.full(pad, 0.1)])))
    noms = nom_fn(jnp.asarray(dmc), jnp.asarray(tmc))
    dev_full = rng.uniform(-1, 1, (nmc, 4)) * half
    dev_all = jnp.asarray(np.concatenate([np.zeros((1, 4)), dev_full]))
    poses_all = np.asarray(mc_any(noms, dev_all))
    space_rows = []
    for n_, (x_, t_) in enumerate(taps_mc):
        if int(np.asarray(gmc.status)[n_]) != 0 or int(np.asarray(noms.status)[n_]) != 0:
            space_rows.append([x_, t_, 0, np.nan, np.nan, np.nan, np.nan, np.nan])
            continue
        Jn = np.asarray(gmc.striker)[n_]
        p0n, pn = poses_all[n_, 0], poses_all[n_, 1:]
        okn = np.all(np.isfinite(pn), 1)
        errn = pn[okn] - p0n
        cov_lin = Jn @ np.diag(half ** 2 / 3) @ Jn.T
        sdr = np.sqrt(np.diag(np.cov(errn.T)) / np.diag(cov_lin))
        nln = np.max(np.linalg.norm(errn - dev_full[okn] @ Jn.T, axis=1)) / np.max(np.linalg.norm(errn, axis=1))
        space_rows.append([x_, t_, int(okn.sum()), *sdr, nln, float(np.asarray(gmc.norm)[n_])])
    write_csv(out / "monte_carlo_tap_space.csv", ["x_f_mm", "theta_f_deg", "n", "sd_ratio_x", "sd_ratio_y",
                                                   "sd_ratio_theta", "nonlinearity", "norm"], space_rows)
    files.append("monte_carlo_tap_space.csv")
    sp = np.array(space_rows, float)
    good = np.isfinite(sp[:, 6])
    worst = np.nanmax(np.abs(sp[good, 3:6] - 1), 1)
    lines.append(f"Monte-Carlo at the full rounding (+-7.5 mm, +-7.5 mm, +-5 deg, {nmc} taps each) over {int(good.sum())}"
                 f"/{len(taps_mc)} reachable taps (x_f 5-30 mm, theta_f 0-9 deg): worst |sd(MC)/sd(linear) - 1| "
                 f"{worst.min():.3f}..{worst.max():.3f}, worst-case nonlinearity {np.nanmin(sp[good, 6]):.3f}.."
                 f"{np.nanmax(sp[good, 6]):.3f}; taps whose sd ratios stay within 10%: "
                 + ", ".join(f"{a:.0f}/{b:.0f}" for a, b, w in zip(sp[good, 0], sp[good, 1], worst) if w < 0.1)
                 + "; beyond 10%: " + (", ".join(f"{a:.0f}/{b:.0f} ({w:.2f})" for a, b, w in
                                                  zip(sp[good, 0], sp[good, 1], worst) if w >= 0.1) or "none")
                 + " (mm/deg): the linearisation breaks at the taps next to the unreachable ones (the edge of the "
                 "friction cone of mu_r, where a striker error can change the impact mode)")

    # ---------------------------------------------------------------- parameter covariance -> error ellipses
    slide_fn = jax.jit(lambda p, tw: tj.slide(body, tj.Surface(p[0], torque_scale=p[1]), tw).displacement)

    def fit_res(p):
        res = []
        for v0, w0, dist, rot in RUNS:
            dd = slide_fn(jnp.asarray(p), jnp.array([v0 / 1e3, 0.0, math.radians(w0)]))
            res += [float(dd[0]) - dist / 1e3, R * (float(dd[2]) - math.radians(rot))]
        return np.array(res)

    pf = least_squares(fit_res, [MU, TS], x_scale=[0.01, 0.1], diff_step=1e-6)
    Jr = pf.jac
    s2 = float(np.sum(pf.fun ** 2) / (len(pf.fun) - 2))
    cov_p = s2 * np.linalg.inv(Jr.T @ Jr)
    rho = cov_p[0, 1] / math.sqrt(cov_p[0, 0] * cov_p[1, 1])
    lines.append(f"(mu, torque scale) fitted to the thesis's four aluminium-disk runs (Fig. 6.14 displacements from the "
                 f"Table 6.9 measured v0, w0): {pf.x[0]:.4f} +- {math.sqrt(cov_p[0, 0]):.4f}, {pf.x[1]:.3f} +- "
                 f"{math.sqrt(cov_p[1, 1]):.3f}, correlation {rho:+.2f} (thesis: 0.17 and 3.64 by its two-stage fit)")
    cov4 = np.zeros((4, 4))
    cov4[:2, :2] = cov_p
    nxe, nte = (3, 3) if quick else (8, 6)
    xe, te = np.linspace(10.0, 35.0, nxe), np.linspace(0.0, 8.0, nte)
    XE, TE = np.meshgrid(xe, te, indexing="ij")
    phys = [sens_fn(float(x) / 1e3, math.radians(float(t)), k_est) for x, t in zip(XE.ravel(), TE.ravel())]
    ge = jax.tree_util.tree_map(lambda *a: jnp.stack(a), *phys)
    unc = jax.vmap(lambda J: tj.pose_uncertainty(J, jnp.asarray(cov4)))(ge.physical)
    strike_cov = np.diag((half / math.sqrt(3)) ** 2)
    unc_s = jax.vmap(lambda J: tj.pose_uncertainty(J, jnp.asarray(strike_cov)))(ge.striker)
    okE = np.asarray(ge.status) == 0
    sx = np.sqrt(np.asarray(unc.covariance)[:, 0, 0]) * 1e3
    sth = np.degrees(np.asarray(unc.sigma_theta))
    A = np.stack([XE.ravel(), TE.ravel()], 1)[okE]
    sx, sth = sx[okE], sth[okE]
    e_model, *_ = np.linalg.lstsq(A, np.stack([sx, sth], 1), rcond=None)
    pred = A @ e_model
    r2 = 1 - np.sum((np.stack([sx, sth], 1) - pred) ** 2, 0) / np.sum((np.stack([sx, sth], 1) -
                                                                        np.stack([sx, sth], 1).mean(0)) ** 2, 0)
    ell_rows = [[float(a), float(b), float(c), float(d), float(e), float(f)] for a, b, c, d, e, f in
                zip(XE.ravel()[okE], TE.ravel()[okE], sx, sth, 1e3 * np.asarray(unc_s.axes)[okE, 0],
                    np.degrees(np.asarray(unc_s.sigma_theta))[okE])]
    write_csv(out / "error_ellipses.csv", ["x_f_mm", "theta_f_deg", "sd_x_params_mm", "sd_theta_params_deg",
                                           "ellipse_major_striker_mm", "sd_theta_striker_deg"], ell_rows)
    files.append("error_ellipses.csv")
    lines.append(f"Error radii from that covariance over {int(okE.sum())} reachable taps fitted by Eq. 7.1's linear model "
                 f"[r_x, r_theta] = E [x_f, |theta_f|]: E = [[{e_model[0, 0]:.4f}, {e_model[1, 0]:.4f}], "
                 f"[{e_model[0, 1]:.4f}, {e_model[1, 1]:.4f}]] (mm/mm, mm/deg; deg/mm, deg/deg), R^2 {r2[0]:.3f} / "
                 f"{r2[1]:.3f}")
    lines.append(f"  -> (mu, torque scale) errors give a nearly diagonal error matrix: a translational radius "
                 f"{100 * e_model[0, 0]:.1f}% of x_f (from mu; Eqs. 7.2-7.3 set it to 0) and a rotational radius "
                 f"{100 * e_model[1, 1]:.0f}% of |theta_f| (Eq. 7.2's form) with e_theta-x = {e_model[0, 1]:.4f} deg/mm "
                 f"(Eq. 7.3 keeps only that term: not what parameter errors produce)")
    lines.append(f"  striker rounding (uniform +-7.5 mm, +-5 deg) instead: 1-sigma ellipse major axis "
                 f"{np.min(ell_rows, 0)[4]:.2f}..{np.max(ell_rows, 0)[4]:.2f} mm, sd theta "
                 f"{np.min(ell_rows, 0)[5]:.2f}..{np.max(ell_rows, 0)[5]:.2f} deg over the same taps")
    sxs = np.sqrt(np.asarray(unc_s.covariance)[okE, 0, 0]) * 1e3
    sths = np.degrees(np.asarray(unc_s.sigma_theta))[okE]
    Ys = np.stack([sxs, sths], 1)
    e_str, *_ = np.linalg.lstsq(A, Ys, rcond=None)
    r2s = 1 - np.sum((Ys - A @ e_str) ** 2, 0) / np.sum((Ys - Ys.mean(0)) ** 2, 0)
    lines.append(f"  the same linear model for the striker rounding: E = [[{e_str[0, 0]:.4f}, {e_str[1, 0]:.4f}], "
                 f"[{e_str[0, 1]:.4f}, {e_str[1, 1]:.4f}]], R^2 {r2s[0]:.3f} / {r2s[1]:.3f} -- striker errors give the "
                 f"full-rank error matrix of Eq. 7.1 (a translation alone produces rotational error: e_theta-x "
                 f"{e_str[0, 1]:.4f} deg/mm, the term Eq. 7.3 keeps), parameter errors the diagonal of Eq. 7.2")

    # ---------------------------------------------------------------- beyond disks
    # A polygon's Jacobian depends on its orientation relative to the tap direction (a
    # disk's does not: checked below); by the rotational invariance of the mechanics,
    # sweeping the body's orientation theta0 at a fixed tap direction is the same as
    # sweeping the direction at a fixed orientation (checked at one tap).
    square = tj.rectangle(0.0762, 0.0762, 0.2051)  # the thesis's plexiglas square (Sec. 6.3)
    poly = tj.polygon(random_convex_polygon(7, 0.045, seed=12), 0.2)
    ssurf = tj.Surface(0.21, torque_scale=2.17)
    ball = tj.Striker.sphere(0.0293, 0.0127)
    smodel = tj.ContactModel(0.2, 0.76)
    n_or = 36
    shape_rows, shapes_plot = [], []
    for label, shape, span in (("square", square, math.pi / 2), ("polygon", poly, 2 * math.pi)):
        fn = jax.jit(jax.vmap(lambda th, dr, shape=shape: tj.tap_sensitivity(
            shape, ssurf, ball, smodel, distance=0.02, rotation=math.radians(6.0), theta0=th, direction=dr,
            tip_radius=0.0127, physical=False)))
        thetas = np.linspace(0.0, span, n_or, endpoint=False)
        # the sweep, then the same relative orientations with the direction turned by 1 rad
        # (and for the square the sweep turned by a quarter turn: its symmetry)
        th_all = np.concatenate([thetas, thetas + 1.0, thetas + math.pi / 2])
        dr_all = np.concatenate([np.zeros(n_or), np.ones(n_or), np.zeros(n_or)])
        t0 = time.perf_counter()
        s = fn(jnp.asarray(th_all), jnp.asarray(dr_all))
        jax.block_until_ready(s.norm)
        t_shape = time.perf_counter() - t0
        nrm = np.where(np.asarray(s.status) == 0, np.asarray(s.norm), np.nan)
        base, turned, quarter = nrm[:n_or], nrm[n_or:2 * n_or], nrm[2 * n_or:]
        ok = np.isfinite(base)
        both = ok & np.isfinite(turned)
        inv = float(np.max(np.abs(base[both] - turned[both]) / base[both])) if both.any() else float("nan")
        for n_ in range(n_or):
            shape_rows.append([label, float(thetas[n_]), float(base[n_]), int(np.asarray(s.status)[n_]),
                               *np.asarray(s.striker_thesis)[n_].ravel()])
        argmin, argmax = np.nanargmin(base), np.nanargmax(base)
        msg = (f"{label} (wrecking ball, mu 0.21, torque scale 2.17), 20 mm / 6 deg tap, {n_or} body orientations over "
               f"{math.degrees(span):.0f} deg ({t_shape:.1f} s incl. compilation): {int(ok.sum())}/{n_or} reachable, "
               f"norm {np.nanmin(base):.3f} (theta0 = {math.degrees(thetas[argmin]):.0f} deg) .. {np.nanmax(base):.3f} "
               f"(theta0 = {math.degrees(thetas[argmax]):.0f} deg), {100 * np.mean(base[ok] < 1):.0f}% below 1; direction "
               f"turned by 1 rad with the body: norms equal to {inv:.1e} relative")
        if label == "square":
            bq = ok & np.isfinite(quarter)
            sym = float(np.max(np.abs(base[bq] - quarter[bq]) / base[bq]))
            msg += f"; a quarter turn of the square (its symmetry): {sym:.1e}"
        lines.append(msg)
        shapes_plot.append((label, thetas, base))
    write_csv(out / "shapes.csv", ["shape", "theta0", "norm", "status"] + [f"J{r}{c}" for r in range(3)
                                                                         for c in range(4)], shape_rows)
    files.append("shapes.csv")
    lines.append("  -> orientation-dependent: on a flat face the striker offset j slides the contact along the face at "
                 "a fixed normal (the disk's normal turns, Eq. 7.4), and which face and how far from its centre the "
                 "nominal contact lies changes with the body's orientation relative to the tap")
    def draw_shapes(fig, ax):
        for label, th_, nr_ in shapes_plot:
            ax.plot(np.degrees(th_), nr_, "o-", ms=3, label=label)
        ax.axhline(1.0, color="k", lw=0.5)
        ax.set(xlabel="body orientation theta0 (deg), tap direction 0", ylabel="||J|| (thesis units)",
               title="20 mm / 6 deg tap: norm vs orientation")
        ax.legend()

    _plot(out, files, "shapes_norm_vs_orientation.png", draw_shapes, figsize=(5, 3.5))
    return {"name": NAME, "thesis": THESIS, "lines": lines, "files": files}


if __name__ == "__main__":
    from tapjax.experiments._common import cli

    cli(run, NAME)
