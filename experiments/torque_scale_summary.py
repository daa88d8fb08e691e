"""The torque scaling factors of thesis Sections 6.3 and 6.4 fitted again from the
published run averages: the aluminium square's 2.14 (displacement metric), 2.20
(velocity metric) and 2.17, and the aluminium disk's mu = 0.17 (translational-velocity
metric) followed by the torque scale 3.64 (rotational-velocity metric).

Data: ``shared/data/huang1997`` (``$TAPJAX_HUANG1997_DATA`` overrides; skipped with a
message when absent), read in place.  Tables in mm, deg, mm/s, deg/s, converted to SI.

Reconstruction of the measurements (the thesis publishes run averages and standard
deviations only -- about 10 trials per run, Sec. 6.1 -- no per-trial values):

* **one pseudo-trial per run** (its averages), grouped by run, so the objective is the
  thesis's "differences averaged over each run, squared and summed over the runs" --
  except that the thesis averaged per-trial differences, mean_i(y_i - f(x_i)), and we
  can only form mean(y) - f(mean(x)).  The full run estimates that gap (Jensen's
  inequality) by replacing each run with sigma points at +-sqrt(n) s.d. per measured
  quantity (independent normal scatter assumed: the correlations are not published).
* **frame**: the struck side faces -x and the contact normal is +x; the square's sides are
  along the axes (theta0 = 0).  The initial velocity is ``|v0| (cos phi, sin phi)`` with
  ``|v0|`` from Table 6.6 / 6.9 and ``phi`` the measured velocity direction relative to
  the contact normal (Table 6.7 / 6.10).  The measured omega0 of the pure-translation
  runs A is blank; it is 0 (the printed omega0 differences of run A are 0 - calculated).
* **displacement**: the distance and rotation of Fig. 6.10 / 6.14 (one decimal; Table
  6.8 rounds the disk's distances to whole mm).  Its direction is not published; it is
  taken along the initial velocity -- exact for the axisymmetric model, which translates
  along v0, and used by the metrics only through ``|d|`` (the thesis compares distances
  and rotations, Tables 6.5 / 6.8) except as the target direction of the real square's
  inverse solves.
* **signs**: the thesis prints the square's rotations and omega0 negative and the disk's
  positive, with positive velocity directions for both.  The impact mechanics fix the
  relative sign (experiments/impact_tables.py): an offset strike on the square gives
  phi and omega of the same sign, an oblique strike on the disk opposite signs, so the
  printed rotations are clockwise-positive relative to the printed directions; they are
  negated into tapjax's counter-clockwise frame.  A mirrored geometry gives the same
  torque scale (the axisymmetric model and the square at theta0 = 0 are mirror
  symmetric); only the relative sign of phi and omega matters, and only for the square.
* **model**: Sec. 6.3 models the square by "the axisymmetric mechanics" with the disk of
  the same pure-spin torque (Eq. 6.1, R = 43.7 mm).  Its moment of inertia is evidently
  the square's, M s^2 / 6 (1.2% above the disk's M R^2 / 2): with it our calculated
  rotations reproduce Table 6.5 and our optima reproduce 2.14 and 2.20; with the disk's
  own inertia they come out 1.2% low.  Only torque_scale / I enters the axisymmetric
  equations, so we fit the plain disk (``tapjax.disk(R, M)``) and report
  ``torque_scale * I_square / I_disk`` (the ratio is what ``tapjax.equivalent_disk``
  folds into its surface).  The full run also fits the real square
  (``tapjax.rectangle``, nonaxisymmetric mechanics).
* **weighting**: translation and rotation differences are added as mm and degrees (and
  mm/s and deg/s), "taken to be equivalent" as in the thesis (Sec. 7.3.2): rotations are
  turned into metres with ``length = 1 mm/deg = 0.18/pi m``.  The full run shows the
  effect of the radius of gyration instead.
* **disk steps**: mu first, with the unscaled torque (torque scale 1), by the
  translational-velocity metric; then the torque scale by the rotational-velocity
  metric at the thesis's rounded mu = 0.17 and at our unrounded mu.

Findings (quick and full runs): square 2.133 (displacement; thesis 2.14), 2.203
(velocity; 2.20), mean 2.168 (2.17 -- the thesis's 2.17 is the mean of its two optima);
disk mu 0.1722 (0.17 as printed, rounded), then 3.638 at mu = 0.17 (3.64; 3.602 at the
unrounded 0.1722).  What moves them: the inertia of the square's disk model (the disk's
own M R^2 / 2 gives 2.107 / 2.176), the rotation weighting (the radius of gyration
instead of 1 mm/deg gives 2.09 for the displacement metric), the mechanics (the real
square needs about 2.02 / 2.07) and, for the real square only, the relative sign of phi
and omega (2.05 with the printed signs taken literally).  Run averaging instead of
per-trial averaging moves the fits by less than 0.01 (sigma-point estimate), well inside
their standard errors (0.08-0.13 for the square, 0.26 for the disk).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

NAME = "torque-scale-summary"
THESIS = ("Sec. 6.3 (torque scale 2.14 displacement / 2.20 velocity metric / 2.17, aluminium square), "
          "Sec. 6.4 (mu 0.17, torque scale 3.64, aluminium disk); Tables 6.5-6.10")

G = 9.81
MM, DEG = 1e-3, math.pi / 180.0
LENGTH_MM_DEG = MM / DEG  # 1 mm per degree: millimetres and degrees weighed equally
THESIS_VALUES = {"square_displacement": 2.14, "square_velocity": 2.20, "square_combined": 2.17,
                 "disk_mu": 0.17, "disk_torque_scale": 3.64}


# ------------------------------------------------------------------------ the data


def default_data_path() -> Path:
    """``$TAPJAX_HUANG1997_DATA`` or ``shared/data/huang1997`` beside the checkout."""
    import tapjax

    return tapjax.fitting.shared_data_path("huang1997", "TAPJAX_HUANG1997_DATA")


def read_table(path: Path, stem: str) -> dict:
    """``{run: {column: float or None}}`` of one transcribed table (blank cells -> None)."""
    files = sorted(Path(path).glob(stem + "*.csv"))
    if not files:
        raise FileNotFoundError(f"no {stem}*.csv in {path}")
    rows = {}
    with open(files[0], newline="") as f:
        for row in csv.DictReader(f):
            key = row.pop(next(iter(row)))
            vals = {}
            for k, v in row.items():
                try:
                    vals[k] = float(v) if v.strip() else None
                except ValueError:
                    vals[k] = v
            rows[key] = vals
    return rows


def _runs(path, displacement_stem, velocity_stem, direction_stem):
    """Run averages (SI, tapjax's counter-clockwise frame; see the module docstring)."""
    disp = read_table(path, displacement_stem)
    vel = read_table(path, velocity_stem)
    direc = read_table(path, direction_stem)
    labels = list(disp)
    v0 = np.array([vel[r]["measured_v0_mm_s"] for r in labels]) * MM
    w_print = np.array([vel[r]["measured_w0_deg_s"] or 0.0 for r in labels]) * DEG
    phi = np.array([direc[r]["measured_direction_deg"] for r in labels]) * DEG
    dist = np.array([disp[r]["distance_mm"] for r in labels]) * MM
    rot_print = np.array([disp[r]["rotation_deg"] for r in labels]) * DEG
    # clockwise-positive rotations (relative to the printed directions) -> counter-clockwise
    w0, rot = -w_print, -rot_print
    if np.any(np.sign(w0[w0 != 0]) != np.sign(rot[w0 != 0])):
        raise ValueError(f"{displacement_stem}: omega0 and rotation signs disagree")
    twists = np.stack([v0 * np.cos(phi), v0 * np.sin(phi), w0], 1)
    disps = np.stack([dist * np.cos(phi), dist * np.sin(phi), rot], 1)
    sd = dict(v0=np.array([vel[r]["measured_v0_sd_mm_s"] for r in labels]) * MM,
              w0=np.array([vel[r]["measured_w0_sd_deg_s"] or 0.0 for r in labels]) * DEG,
              phi=np.array([direc[r]["measured_direction_sd_deg"] for r in labels]) * DEG,
              dist=np.array([disp[r]["distance_sd_mm"] for r in labels]) * MM,
              rot=np.array([disp[r]["rotation_sd_deg"] for r in labels]) * DEG)
    return dict(labels=labels, twists=twists, displacements=disps, sd=sd, v0=v0, w0=w0, phi=phi, dist=dist, rot=rot)


def load(path=None) -> dict:
    """The aluminium square and aluminium disk experiments (``FileNotFoundError`` when the
    data is absent)."""
    path = Path(path) if path is not None else default_data_path()
    if not path.is_dir():
        raise FileNotFoundError(f"Huang (1997) tables not found at {path} (set TAPJAX_HUANG1997_DATA)")
    mat = read_table(path, "table_6_1_materials")
    sq = _runs(path, "fig_6_10_square_runs", "table_6_6_square_sliding_velocities", "table_6_7_square_impact_velocities")
    dk = _runs(path, "fig_6_14_aldisk_runs", "table_6_9_aldisk_sliding_velocities", "table_6_10_aldisk_impact_velocities")
    sq.update(mass=mat["aluminum square"]["mass_g"] * 1e-3, side=mat["aluminum square"]["size_mm"] * MM,
              mu=mat["aluminum square"]["mu"], calc=read_table(path, "table_6_5_square_displacements"),
              vel_table=read_table(path, "table_6_6_square_sliding_velocities"))
    dk.update(mass=mat["aluminum disk"]["mass_g"] * 1e-3, radius=mat["aluminum disk"]["size_mm"] * MM,
              mu=mat["aluminum disk"]["mu"], calc=read_table(path, "table_6_8_aldisk_displacements"),
              vel_table=read_table(path, "table_6_9_aldisk_sliding_velocities"))
    return {"square": sq, "disk": dk, "path": path}


def sigma_points(data, which):
    """Pseudo-trials at +-sqrt(n) s.d. of each measured input (independent scatter):
    ``which="twists"`` varies |v0|, omega0, phi (for forward slides), ``"displacements"``
    the distance and rotation (for inverse slides).  Returns (twists, displacements,
    groups)."""
    v0, w0, phi, dist, rot, sd = (data[k] for k in ("v0", "w0", "phi", "dist", "rot", "sd"))
    tws, dss, grp = [], [], []
    keys = ("v0", "w0", "phi") if which == "twists" else ("dist", "rot")
    k = math.sqrt(len(keys))
    for i, lab in enumerate(data["labels"]):
        for key in keys:
            for sgn in (1.0, -1.0):
                x = dict(v0=v0[i], w0=w0[i], phi=phi[i], dist=dist[i], rot=rot[i])
                x[key] = x[key] + sgn * k * sd[key][i]
                tws.append([x["v0"] * math.cos(x["phi"]), x["v0"] * math.sin(x["phi"]), x["w0"]])
                dss.append([x["dist"] * math.cos(x["phi"]), x["dist"] * math.sin(x["phi"]), x["rot"]])
                grp.append(lab)
    return np.array(tws), np.array(dss), grp


# ------------------------------------------------------------------------ the run


def _calculated(tj, body, mu, torque_scale, data):
    """Forward displacements of the measured twists and inverse twists of the measured
    displacements at given parameters (one table; strongly typed leaves, so the programs
    compiled by the fits are reused)."""
    import jax
    import jax.numpy as jnp

    strong = lambda x: jnp.asarray(x, float)  # noqa: E731
    body = jax.tree_util.tree_map(strong, body)
    surface = tj.Surface(strong(mu), g=strong(G), torque_scale=strong(torque_scale))
    table = tj.axisymmetric_table(body, surface)
    d = tj.slide(body, surface, jnp.asarray(data["twists"], float), table=table).displacement
    w = tj.solve_slide(body, surface, jnp.asarray(data["displacements"], float), table=table).twist0
    return np.asarray(d), np.asarray(w)


def _agree(ours, thesis):
    return f"{100 * (ours / thesis - 1):+.1f}%"


def run(out: Path, quick: bool = False, path=None) -> dict:
    import time

    import tapjax as tj

    from tapjax.experiments._common import write_csv

    fit_summary = tj.fit_summary

    try:
        data = load(path)
    except FileNotFoundError as exc:
        return {"name": NAME, "thesis": THESIS, "lines": [f"skipped: {exc}"], "files": []}
    t_start = time.perf_counter()
    T = THESIS_VALUES
    L = LENGTH_MM_DEG
    lines, rows = [], []

    def record(case, model, fit, thesis=None, scale=1.0):
        for name, v in fit.values.items():
            rows.append([case, model, name, "+".join(np.atleast_1d(fit.metric)), fit.length, v * scale,
                         fit.stderr[name] * scale, "" if thesis is None else thesis, tj.RESULTS.name(fit.status),
                         fit.cost, fit.nfev])
        return fit

    # ------------------------------------------------------------ aluminium square
    sq = data["square"]
    side, mass = sq["side"], sq["mass"]
    square = tj.rectangle(side, side, mass)
    eq_disk, _ = tj.equivalent_disk(square, tj.Surface(sq["mu"]))
    inertia_ratio = float(square.inertia / eq_disk.inertia)  # thesis model: disk friction, square inertia
    surf = tj.Surface(sq["mu"], g=G)
    kw = dict(groups=sq["labels"], length=L)
    n_runs = len(sq["labels"])
    lines.append(f"data: {data['path']} -- run averages only ({n_runs} square runs, {len(data['disk']['labels'])} disk "
                 "runs, ~10 trials each; no per-trial values are published): one pseudo-trial per run, the "
                 "objective sums the squared run differences (mm and deg, mm/s and deg/s weighed equally)")
    fd = record("square", "equivalent disk, square inertia", fit_summary(eq_disk, sq["twists"], sq["displacements"],
                surface=surf, metric="displacement", **kw), T["square_displacement"], inertia_ratio)
    fv = record("square", "equivalent disk, square inertia", fit_summary(eq_disk, sq["twists"], sq["displacements"],
                surface=surf, metric="velocity", **kw), T["square_velocity"], inertia_ratio)
    ts_d = fd.values["torque_scale"] * inertia_ratio
    ts_v = fv.values["torque_scale"] * inertia_ratio
    ts_m = 0.5 * (ts_d + ts_v)
    rows.append(["square", "equivalent disk, square inertia", "torque_scale", "mean of displacement and velocity optima",
                 L, ts_m, "", T["square_combined"], "", "", ""])
    lines.append(f"aluminium square (Sec. 6.3; equivalent disk R = {1e3 * float(eq_disk.radius):.2f} mm of Eq. 6.1 with "
                 f"the square's inertia, mu = {sq['mu']}):")
    lines.append(f"  torque scale, displacement metric (run-mean distance and rotation differences): ours "
                 f"{ts_d:.3f} +- {fd.stderr['torque_scale'] * inertia_ratio:.2f}, thesis {T['square_displacement']} "
                 f"({_agree(ts_d, T['square_displacement'])}) [{tj.RESULTS.name(fd.status)}]")
    lines.append(f"  torque scale, velocity metric (inverse slides; run-mean |v0| and omega0 differences): ours "
                 f"{ts_v:.3f} +- {fv.stderr['torque_scale'] * inertia_ratio:.2f}, thesis {T['square_velocity']} "
                 f"({_agree(ts_v, T['square_velocity'])}) [{tj.RESULTS.name(fv.status)}]")
    fc = record("square", "equivalent disk, square inertia", fit_summary(eq_disk, sq["twists"], sq["displacements"],
                surface=surf, metric=("displacement", "velocity"), **kw), None, inertia_ratio)
    lines.append(f"  combined: mean of the two optima ours {ts_m:.3f}, thesis {T['square_combined']} "
                 f"({_agree(ts_m, T['square_combined'])}; 2.17 is the mean of 2.14 and 2.20); one stacked objective "
                 f"(displacement + velocity residuals, mm + mm/s) gives {fc.values['torque_scale'] * inertia_ratio:.3f} "
                 "-- the velocity terms dominate it")
    # model check at the thesis's 2.17 (Tables 6.5 and 6.6)
    d_calc, w_calc = _calculated(tj, eq_disk, sq["mu"], T["square_combined"] / inertia_ratio, sq)
    calc_t = np.hypot(d_calc[:, 0], d_calc[:, 1]) / MM
    calc_r = -d_calc[:, 2] / DEG  # back to the thesis's sign
    dv = (sq["v0"] - np.hypot(w_calc[:, 0], w_calc[:, 1])) / MM
    dw = -(sq["w0"] - w_calc[:, 2]) / DEG
    c, vt = sq["calc"], sq["vel_table"]
    th_t = [c[r]["calculated_translation_mm"] for r in sq["labels"]]
    th_r = [c[r]["calculated_rotation_deg"] for r in sq["labels"]]
    th_dv = [vt[r]["v0_difference_mm_s"] for r in sq["labels"]]
    th_dw = [vt[r]["w0_difference_deg_s"] for r in sq["labels"]]
    fmt = lambda a: " ".join(f"{x:.1f}" for x in a)  # noqa: E731
    lines.append(f"  check at 2.17, runs {''.join(sq['labels'])}: calculated translation {fmt(calc_t)} mm (Table 6.5: "
                 f"{fmt(th_t)}), rotation {fmt(calc_r)} deg ({fmt(th_r)}); v0 difference {fmt(dv)} mm/s (Table 6.6: "
                 f"{fmt(th_dv)}), omega0 difference {fmt(dw)} deg/s ({fmt(th_dw)})")
    run_rows = [["square", r, calc_t[i], th_t[i], calc_r[i], th_r[i], dv[i], th_dv[i], dw[i], th_dw[i]]
                for i, r in enumerate(sq["labels"])]
    gap = lambda a, b: np.max(np.abs(np.asarray(a) - np.asarray(b)))  # noqa: E731
    lines.append(f"  largest gaps to the printed values: {gap(calc_t, th_t):.2f} mm, {gap(calc_r, th_r):.2f} deg, "
                 f"{gap(dv, th_dv):.1f} mm/s, {gap(dw, th_dw):.1f} deg/s -- the thesis slid every trial and averaged "
                 "(mean f(x_i)), we slide the run means (f(mean x)) of inputs printed to 0.1 mm, 0.1 deg, 1 mm/s, 1 deg/s")
    # the disk's own inertia (what a plain tapjax.disk gives)
    lines.append(f"  with the disk's own inertia M R^2/2 instead (a plain tapjax.disk): {fd.values['torque_scale']:.3f} "
                 f"and {fv.values['torque_scale']:.3f} -- {100 * (inertia_ratio - 1):.2f}% lower, below the printed values; "
                 "the square's inertia reproduces them and Table 6.5's rotations")

    # ------------------------------------------------------------ aluminium disk
    dd = data["disk"]
    disk = tj.disk(dd["radius"], dd["mass"])
    kwd = dict(groups=dd["labels"], length=L)
    fmu = record("disk", "disk", fit_summary(disk, dd["twists"], dd["displacements"], params="mu",
                 surface=tj.Surface(0.19, g=G, torque_scale=1.0), metric="translational_velocity", bounds=(0.05, 0.5),
                 **kwd), T["disk_mu"])
    mu = fmu.values["mu"]
    fts = record("disk", "disk, mu = 0.17", fit_summary(disk, dd["twists"], dd["displacements"],
                 surface=tj.Surface(T["disk_mu"], g=G), metric="rotational_velocity", **kwd), T["disk_torque_scale"])
    fts2 = record("disk", "disk, mu fitted", fit_summary(disk, dd["twists"], dd["displacements"],
                  surface=tj.Surface(mu, g=G), metric="rotational_velocity", **kwd), T["disk_torque_scale"])
    ts = fts.values["torque_scale"]
    fmu2 = record("disk", "disk, torque scale fitted", fit_summary(disk, dd["twists"], dd["displacements"], params="mu",
                  surface=tj.Surface(0.19, g=G, torque_scale=fts2.values["torque_scale"]),
                  metric="translational_velocity", bounds=(0.05, 0.5), **kwd))
    lines.append(f"aluminium disk (Sec. 6.4; r = {dd['radius'] / MM:.0f} mm, M = {dd['mass'] * 1e3:.1f} g):")
    lines.append(f"  mu, translational-velocity metric (inverse slides, unscaled torque): ours {mu:.4f} +- "
                 f"{fmu.stderr['mu']:.4f}, thesis {T['disk_mu']} ({_agree(mu, T['disk_mu'])}; "
                 f"{'rounds' if round(mu, 2) == T['disk_mu'] else 'does NOT round'} to the printed 0.17) "
                 f"[{tj.RESULTS.name(fmu.status)}]; at the fitted torque scale it is {fmu2.values['mu']:.4f} (mu barely "
                 "depends on the torque scale)")
    lines.append(f"  torque scale, rotational-velocity metric: ours {ts:.3f} +- {fts.stderr['torque_scale']:.2f} at the "
                 f"thesis's mu = 0.17, thesis {T['disk_torque_scale']} ({_agree(ts, T['disk_torque_scale'])}) "
                 f"[{tj.RESULTS.name(fts.status)}]; {fts2.values['torque_scale']:.3f} at our unrounded mu = {mu:.4f}")
    d_calc, w_calc = _calculated(tj, disk, T["disk_mu"], T["disk_torque_scale"], dd)
    calc_t = np.hypot(d_calc[:, 0], d_calc[:, 1]) / MM
    calc_r = -d_calc[:, 2] / DEG
    calc_v = np.hypot(w_calc[:, 0], w_calc[:, 1]) / MM
    calc_w = -w_calc[:, 2] / DEG
    c, vt = dd["calc"], dd["vel_table"]
    th_t = [c[r]["calculated_translation_mm"] for r in dd["labels"]]
    th_r = [c[r]["calculated_rotation_deg"] for r in dd["labels"]]
    th_v = [vt[r]["calculated_v0_mm_s"] for r in dd["labels"]]
    th_w = [vt[r]["calculated_w0_deg_s"] for r in dd["labels"]]
    lines.append(f"  check at mu 0.17, scale 3.64, runs {''.join(dd['labels'])}: calculated translation {fmt(calc_t)} mm "
                 f"(Table 6.8: {fmt(th_t)}), rotation {fmt(calc_r)} deg ({fmt(th_r)}); calculated v0 {fmt(calc_v)} mm/s "
                 f"(Table 6.9: {fmt(th_v)}), omega0 {fmt(calc_w)} deg/s ({fmt(th_w)})")
    lines.append(f"  largest gaps to the printed values: {gap(calc_r, th_r):.2f} deg, {gap(calc_v, th_v):.1f} mm/s, "
                 f"{gap(calc_w, th_w):.1f} deg/s (Table 6.8 prints whole-mm translations); the exact match of the "
                 "calculated v0 shows the thesis used mu = 0.17 itself after its fit")
    for i, r in enumerate(dd["labels"]):
        run_rows.append(["disk", r, calc_t[i], th_t[i], calc_r[i], th_r[i], calc_v[i], th_v[i], calc_w[i], th_w[i]])

    files = ["fits.csv", "runs.csv"]
    if not quick:
        lines.append("sensitivity (full run):")
        # joint fit of the disk
        fj = record("disk", "disk, joint", fit_summary(disk, dd["twists"], dd["displacements"],
                    params=("mu", "torque_scale"), metric="velocity", bounds=[(0.05, 0.5), (0.05, 20.0)], **kwd))
        lines.append(f"  disk, mu and torque scale jointly by the velocity metric: mu {fj.values['mu']:.4f}, scale "
                     f"{fj.values['torque_scale']:.3f} [{tj.RESULTS.name(fj.status)}] (the sequential fit's values)")
        # radius of gyration as the rotation length
        k = float(eq_disk.radius_of_gyration)
        a = fit_summary(eq_disk, sq["twists"], sq["displacements"], surface=surf, metric="displacement",
                        groups=sq["labels"], length=k)
        b = fit_summary(eq_disk, sq["twists"], sq["displacements"], surface=surf, metric="velocity",
                        groups=sq["labels"], length=k)
        record("square", "equivalent disk, square inertia, length k", a, T["square_displacement"], inertia_ratio)
        record("square", "equivalent disk, square inertia, length k", b, T["square_velocity"], inertia_ratio)
        lines.append(f"  square, rotations weighed by the radius of gyration ({1e3 * k:.1f} mm) instead of 1 mm/deg: "
                     f"{a.values['torque_scale'] * inertia_ratio:.3f} (displacement), "
                     f"{b.values['torque_scale'] * inertia_ratio:.3f} (velocity)")
        # per-trial averaging (Jensen) estimated with sigma points
        tw_s, ds_s, g_s = sigma_points(sq, "twists")
        a = fit_summary(eq_disk, tw_s, np.repeat(sq["displacements"], len(g_s) // n_runs, 0), surface=surf,
                        metric="displacement", groups=g_s, length=L)
        tw_s2, ds_s2, g_s2 = sigma_points(sq, "displacements")
        b = fit_summary(eq_disk, np.repeat(sq["twists"], len(g_s2) // n_runs, 0), ds_s2, surface=surf,
                        metric="velocity", groups=g_s2, length=L)
        record("square", "equivalent disk, square inertia, sigma points", a, T["square_displacement"], inertia_ratio)
        record("square", "equivalent disk, square inertia, sigma points", b, T["square_velocity"], inertia_ratio)
        tw_d, _, g_d = sigma_points(dd, "twists")
        _, ds_d, g_d2 = sigma_points(dd, "displacements")
        nd = len(dd["labels"])
        c1 = fit_summary(disk, np.repeat(dd["twists"], len(g_d2) // nd, 0), ds_d, params="mu",
                         surface=tj.Surface(0.19, g=G), metric="translational_velocity", groups=g_d2, length=L,
                         bounds=(0.05, 0.5))
        c2 = fit_summary(disk, np.repeat(dd["twists"], len(g_d2) // nd, 0), ds_d, surface=tj.Surface(0.17, g=G),
                         metric="rotational_velocity", groups=g_d2, length=L)
        record("disk", "disk, sigma points", c1, T["disk_mu"])
        record("disk", "disk, mu = 0.17, sigma points", c2, T["disk_torque_scale"])
        lines.append(f"  per-trial averaging (sigma points at +-sqrt(n) s.d., independent scatter): square "
                     f"{a.values['torque_scale'] * inertia_ratio:.3f} (displacement), "
                     f"{b.values['torque_scale'] * inertia_ratio:.3f} (velocity); disk mu {c1.values['mu']:.4f}, "
                     f"scale {c2.values['torque_scale']:.3f} -- run averaging moves the fits by less than their "
                     "standard errors")
        # the real square (nonaxisymmetric mechanics)
        t0 = time.perf_counter()
        a = fit_summary(square, sq["twists"], sq["displacements"], surface=surf, metric="displacement",
                        groups=sq["labels"], length=L, bounds=(1.0, 4.0), grid=7)
        b = fit_summary(square, sq["twists"], sq["displacements"], surface=surf, metric="velocity",
                        groups=sq["labels"], length=L, bounds=(1.0, 4.0), grid=7)
        record("square", "square (rectangle)", a, T["square_displacement"])
        record("square", "square (rectangle)", b, T["square_velocity"])
        mirror = np.array([1.0, 1.0, -1.0])  # the printed signs taken literally: phi and omega opposite
        c = fit_summary(square, sq["twists"] * mirror, sq["displacements"] * mirror, surface=surf,
                        metric="displacement", groups=sq["labels"], length=L, bounds=(1.0, 4.0), grid=7)
        record("square", "square (rectangle), printed signs", c, T["square_displacement"])
        lines.append(f"  the real square (tapjax.rectangle, nonaxisymmetric mechanics, theta0 = 0): "
                     f"{a.values['torque_scale']:.3f} +- {a.stderr['torque_scale']:.2f} (displacement) "
                     f"[{tj.RESULTS.name(a.status)}], {b.values['torque_scale']:.3f} +- {b.stderr['torque_scale']:.2f} "
                     f"(velocity) [{tj.RESULTS.name(b.status)}] ({time.perf_counter() - t0:.0f} s) -- the square "
                     "needs a smaller scale than its equivalent disk; with the printed signs taken literally (phi "
                     f"and omega of opposite signs, which the impact mechanics rule out) {c.values['torque_scale']:.3f} "
                     "(displacement): the real square is not symmetric under that flip, its disk model is")
    write_csv(out / "fits.csv", ["experiment", "model", "parameter", "metric", "length_m", "ours", "stderr", "thesis",
                                 "status", "cost", "evaluations"], rows)
    write_csv(out / "runs.csv", ["experiment", "run", "ours_translation_mm", "thesis_translation_mm",
                                 "ours_rotation_deg", "thesis_rotation_deg", "ours_v0_quantity_mm_s",
                                 "thesis_v0_quantity_mm_s", "ours_w0_quantity_deg_s", "thesis_w0_quantity_deg_s"],
              run_rows)
    lines.append(f"runs.csv: square rows at scale 2.17 (v0/omega0 columns are the Table 6.6 differences, thesis sign), "
                 f"disk rows at mu 0.17 / scale 3.64 (Table 6.8 / 6.9 calculated values); {time.perf_counter() - t_start:.1f} s")
    return {"name": NAME, "thesis": THESIS, "lines": lines, "files": files}


if __name__ == "__main__":
    from tapjax.experiments._common import cli

    cli(run, NAME)
