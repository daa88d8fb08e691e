"""Sensitivity of a tap to the striker -- thesis section 7.3.2: Eqs. 7.23-7.24 (the
Jacobians of the 20 mm / 6 deg and 10 mm / 3 deg taps of the aluminium disk), their
norms and products with the striker error vector, Fig. 7.18 (norm vs displacement), the
region of taps with norm < 1, Monte-Carlo of the tap under striker errors against the
linearisation, parameter covariance propagated to error ellipses against the assumed
error models (Eqs. 7.1-7.3), and the square and a pentagon (orientation dependence).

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
   printed numbers beta0, R + r, the B ratio and k -- and show that the printed theta row
   is about half what the printed x row and the stated 6 deg / 3 deg imply (the
   numerically estimated displacement Jacobian of the thesis; its x-row v_s0 ratio
   between the two taps is 1.47 instead of sqrt 2 = 1.41, a few per cent of noise).
3. Units in the y row: Eq. 7.20 gives da/di, da/dj in rad/mm but Eq. 7.10 multiplies by
   x_f pi/180 as if degrees: the printed dy/di, dy/dj are 180/pi too small.
4. Signs: the printed rotations are positive for a positive angle of incidence; in
   tapjax's right-handed frame a positive incidence on the back of the disk spins it
   clockwise.  Ours are mirrored (theta -> -theta, y -> -y, beta -> -beta, j -> -j) beside
   the printed matrices: the thesis's conventions are those of its figures, not stated.
   The norm does not depend on them.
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
MIRROR_OUT = np.array([1.0, -1.0, -1.0])
MIRROR_IN = np.array([1.0, -1.0, -1.0, 1.0])
R, M, MU, TS, E, MS, TIP = 0.048, 0.2455, 0.17, 3.64, 0.86, 0.1138, 0.0055
# Fig. 6.14 / Table 6.9: run means of the aluminium disk (measured v0 mm/s, w0 deg/s;
# distance mm, rotation deg); run A has no printed w0 (a pure translation)
RUNS = [(244.0, 0.0, 17.4, 0.5), (214.0, 90.9, 15.5, 4.7), (248.0, 83.0, 18.7, 4.2), (363.0, 106.4, 37.1, 7.6)]


def _fmt(m, w=9, p=4):
    return "\n".join("    [" + " ".join(f"{x:{w}.{p}g}" for x in row) + "]" for row in np.asarray(m))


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
            f"v_s0 = 2 x_f/(dx/dv_s0) = {vs0_x:.0f} mm/s but 2 theta_f/(dtheta/dv_s0) = {vs0_th:.0f}: the printed theta "
            f"row is {vs0_th / vs0_x:.2f}x too small for a {a:.0f} deg tap; k from the i column: {m['k_x']:.3f} (x row), "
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
                     f"dy/di, dy/dj; tapjax signs):\n"
                     f"{_fmt(Jth)}")
        lines.append(f"  tapjax (jacfwd through tap: rigid-body B, exact Fig. 7.16 geometry, same k), mirrored to the "
                     f"thesis's signs; nominal striker {1e3 * float(s.nominal.speed):.0f} mm/s at "
                     f"{abs(math.degrees(float(s.nominal.incidence))):.1f} deg ({tj.IMPACT_MODES[int(s.nominal.mode)]}):"
                     f"\n{_fmt(mirrored)}")
        lines.append(f"  same chain with rigid-body B = full tap to {agree:.1e} relative; without the y-row slip the "
                     f"chain's dy/dj is {Jth[1, 1] * 180 / math.pi:.2g} (printed {P[1, 1]:.2g})")
        pe, pt, po = P @ ERROR, Jth @ ERROR, mirrored @ ERROR
        lines.append(f"  norm: printed {PRINTED_NORMS[(d, a)]} (spectral norm of the printed matrix {nP:.4f}); thesis "
                     f"chain {nT:.4f} ({100 * (nT / PRINTED_NORMS[(d, a)] - 1):+.1f}%); tapjax rigid model {nO:.4f} "
                     f"({100 * (nO / PRINTED_NORMS[(d, a)] - 1):+.1f}%)")
        lines.append(f"  J [7.5 7.5 5 0]: printed {PRINTED_PRODUCTS[(d, a)]} (recomputed {np.round(pe, 3).tolist()}); "
                     f"thesis chain {np.round(pt, 3).tolist()}; tapjax {np.round(po, 3).tolist()} "
                     f"(|.| < the errors 7.5 mm / 5 deg in each: {bool(np.all(np.abs(po) < [7.5, 7.5, 5.0]))})")
        for r_, name in enumerate("x y theta".split()):
            rows.append([f"{d:.0f}mm_{a:.0f}deg", name, *P[r_], *Jth[r_], *mirrored[r_]])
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
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        for a_, Z, title in ((ax[0], ours, "tapjax (rigid-body impact)"), (ax[1], th_norm, "thesis chain (fitted B)")):
            cs = a_.contourf(X, T, Z, levels=20)
            a_.contour(X, T, Z, levels=[1.0], colors="w")
            fig.colorbar(cs, ax=a_)
            a_.set(xlabel="x_f (mm)", ylabel="theta_f (deg)", title=f"||J|| {title}")
        fig.tight_layout()
        fig.savefig(out / "fig_7_18.png", dpi=100)
        plt.close(fig)
        files.append("fig_7_18.png")
    except ImportError:  # pragma: no cover
        pass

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

    # ---------------------------------------------------------------- beyond disks
    if not quick:
        square = tj.rectangle(0.0762, 0.0762, 0.2051)
        pent = tj.polygon(0.045 * np.stack([np.cos(2 * np.pi * np.arange(5) / 5), np.sin(2 * np.pi * np.arange(5) / 5)],
                                           1), 0.2)
        ssurf = tj.Surface(0.21, torque_scale=2.17)
        ball = tj.Striker.sphere(0.0293, 0.0127)
        smodel = tj.ContactModel(0.2, 0.76)
        shape_rows = []
        for label, shape, thetas in (("square", square, (-0.15, 0.0, 0.15)), ("pentagon", pent, (math.pi - 0.1,
                                                                                                  math.pi, math.pi + 0.1))):
            fn = jax.jit(lambda th, shape=shape: tj.tap_sensitivity(shape, ssurf, ball, smodel, distance=0.02,
                                                                    rotation=math.radians(6.0), theta0=th,
                                                                    tip_radius=0.0127, physical=False))
            norms = []
            for th in thetas:
                s = fn(th)
                norms.append(float(s.norm))
                shape_rows.append([label, th, float(s.norm), int(s.status), *np.asarray(s.striker_thesis).ravel()])
            lines.append(f"{label} (wrecking ball, mu 0.21, torque scale 2.17), 20 mm / 6 deg tap at body orientations "
                         f"{', '.join(f'{math.degrees(t):.0f}' for t in thetas)} deg: norm "
                         f"{', '.join(f'{n:.3f}' for n in norms)} (orientation-dependent; a flat face makes "
                         "dtheta/dj large: the offset moves the contact along the face at a fixed normal)")
        write_csv(out / "shapes.csv", ["shape", "theta0", "norm", "status"] + [f"J{r}{c}" for r in range(3)
                                                                             for c in range(4)], shape_rows)
        files.append("shapes.csv")
    return {"name": NAME, "thesis": THESIS, "lines": lines, "files": files}


if __name__ == "__main__":
    from tapjax.experiments._common import cli

    cli(run, NAME)
