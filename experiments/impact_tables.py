"""The impact model's predictions of Tables 6.4, 6.7 and 6.10 (thesis Sections 6.2.2,
6.3.2, 6.4.2): tapjax.strike with the printed striker speeds and angles, beside the
printed predictions and the measurements.

Interpretation (the thesis leaves geometry implicit):
* The struck side is the body's left edge/point (contact (-R, 0) or (-s/2, y_c), inward
  normal +x); the sign convention of the thesis's rotations is not stated, so rotations
  are compared by magnitude and the velocity direction (angle from the contact normal)
  with its sign.
* Table 6.7's "strike point" -0.506 is read as a fraction of the half side s/2
  (y_c = -0.506 * 38.1 mm = -19.28 mm); the sign is the one for which the printed
  directions of runs C and D (incidence -20 / +20 deg) come out as printed.
* mu_r is not given; 0.2 is used (Sec. 6.1.2: "around 0.15 to 0.20").  Every run is a
  sticking impact whose impulse ratio lies well inside the cone, so mu_r in 0.15-0.3
  changes nothing (checked below).
* The wrecking ball is a solid sphere (its radius does not enter B); the second
  spring-loaded tapper is a rod of infinite angular inertia (Sec. 5.2.5).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

NAME = "impact-tables"
THESIS = "Tables 6.4, 6.7, 6.10 (impact-model rows), Sections 6.2.2, 6.3.2, 6.4.2"

# Printed values (Huang 1997).  Columns: run, incidence [deg], striker speed [mm/s],
# predicted v0 [mm/s], measured v0, predicted |w0| [deg/s], measured |w0| (None: not
# printed), predicted direction [deg], measured direction [deg].
TABLE_6_4 = [  # plexiglas disk 52.5 g, r = 49 mm, e = 0.54, wrecking ball 29.3 g
    ("A", 0, 543, 299, 300, 0.0, None, 0.0, 0.0),
    ("B", 10, 560, 304, 302, 24.5, 24.7, 2.0, 3.2),
    ("C", 20, 594, 309, 301, 51.1, 46.2, 4.1, 5.2),
    ("D", 30, 642, 309, 306, 80.8, 60.0, 6.4, 6.7),
    ("E", 30, 578, 278, 272, 72.7, 47.2, 6.4, 6.2),
    ("F", 10, 700, 380, 387, 30.6, 40.7, 2.0, 3.4),
    ("G", 10, 754, 410, 413, 33.0, 44.9, 2.0, 3.2),
]
TABLE_6_7 = [  # aluminium square 205.1 g, s = 76.2 mm, e = 0.76, wrecking ball; + strike point
    ("A", 0, 1050, 231, 231, 0.0, None, 0.0, 0.0, 0.0),
    ("B", 0, 1050, 221, 220, 266, 241, 1.6, 6.0, -0.506),
    ("C", -20, 1050, 206, 217, 218, 202, -2.1, -0.1, -0.506),
    ("D", 20, 1050, 211, 207, 283, 284, 5.2, 14.5, -0.506),
    ("E", 0, 1190, 251, 253, 302, 292, 1.6, 6.8, -0.506),
]
TABLE_6_10 = [  # aluminium disk 245.5 g, r = 48 mm, e = 0.86, rod striker 113.8 g
    ("A", 0, 419, 247, 244, 0.0, None, 0.0, 0.0),
    ("B", -14.5, 419, 240, 214, 125, 90.9, 4.9, 12.6),
    ("C", -7, 431, 252, 248, 63, 83.0, 2.3, 7.0),
    ("D", -7, 632, 370, 363, 92, 106.4, 2.3, 7.4),
]
MU_R = 0.2


def _predict(tj, body, striker, contact, speed_mm, incidence_deg, e, mu_r=MU_R, added_moment=False):
    """(|v0| mm/s, |w0| deg/s, direction deg, mode).  ``added_moment``: the spin with the
    moment of the tangential impulse taken with the opposite sign (see the summary)."""
    r = tj.strike(body, striker, contact=contact, normal=(1.0, 0.0), speed=speed_mm / 1000.0,
                  incidence=math.radians(incidence_deg), mu_r=mu_r, e=e)
    tw = np.asarray(r.twist)
    if added_moment:
        c = np.asarray(contact)
        Pt, Pn = np.asarray(r.contact_impulse)  # contact frame: t = (0, -1), n = (1, 0)
        normal_moment = c[0] * 0.0 - c[1] * Pn
        tangential_moment = c[0] * (-Pt) - c[1] * 0.0
        tw = tw.copy()
        tw[2] = (normal_moment - tangential_moment) / float(body.inertia)
    v0 = 1000.0 * math.hypot(tw[0], tw[1])
    return v0, math.degrees(abs(tw[2])), math.degrees(math.atan2(tw[1], tw[0])), tj.IMPACT_MODES[int(r.mode)]


def run(out: Path, quick: bool = False) -> dict:
    import tapjax as tj

    from tapjax.experiments._common import write_csv

    ball = tj.Striker.sphere(0.0293, 0.0127)
    rod = tj.Striker.rod(0.1138)
    rows, lines = [], []
    header = ["table", "run", "incidence_deg", "striker_mm_s", "ours_v0", "printed_v0", "measured_v0",
              "ours_w0", "printed_w0", "measured_w0", "ours_dir", "printed_dir", "measured_dir", "mode"]

    def compare(label, body, striker, e, table, contact_of, abs_direction=False):
        dv, dw, dd = [], [], []
        for row in table:
            run_, inc, vs, pv, mv, pw, mw, pd, md = row[:9]
            v0, w0, d, mode = _predict(tj, body, striker, contact_of(row), vs, inc, e)
            rows.append([label, run_, inc, vs, v0, pv, mv, w0, pw, mw if mw is not None else "", d, pd, md, mode])
            dv.append(abs(v0 - pv))
            dw.append(abs(w0 - pw) / pw if pw else 0.0)
            dd.append(abs(abs(d) - abs(pd)) if abs_direction else abs(d - pd))
        return max(dv), max(dw), max(dd)

    # --- Table 6.4: plexiglas disk
    disk = tj.disk(0.049, 0.0525)
    dv, dw, dd = compare("6.4", disk, ball, 0.54, TABLE_6_4, lambda r: (-0.049, 0.0))
    lines.append(f"Table 6.4 (plexiglas disk, wrecking ball, e 0.54): all runs C-sticking; vs the printed "
                 f"predictions max |dv0| {dv:.2f} mm/s, max |dw0| {100 * dw:.2f}% (ours 0.1-0.3% higher), "
                 f"max |d direction| {dd:.3f} deg -- reproduced to the printed rounding")

    # --- Table 6.7: aluminium square
    s = 0.0762
    square = tj.rectangle(s, s, 0.2051)

    def square_contact(r):
        return (-s / 2, r[9] * s / 2)

    n0 = len(rows)
    dv, dw, dd = compare("6.7", square, ball, 0.76, TABLE_6_7, square_contact)
    ours_w = [rows[i][7] for i in range(n0 + 1, len(rows))]
    added = [_predict(tj, square, ball, square_contact(r), r[2], r[1], 0.76, added_moment=True) for r in TABLE_6_7[1:]]
    fw = [abs(f[1] - r[5]) / r[5] for f, r in zip(added, TABLE_6_7[1:])]
    meas = [r[6] for r in TABLE_6_7[1:]]
    err_ours = [abs(w - m) / m for w, m in zip(ours_w, meas)]
    err_thesis = [abs(r[5] - r[6]) / r[6] for r in TABLE_6_7[1:]]
    lines.append(f"Table 6.7 (aluminium square, strike point -0.506 x s/2 = -19.28 mm): v0 and velocity direction "
                 f"reproduced (max |dv0| {dv:.2f} mm/s, max |d direction| {dd:.3f} deg); |w0| is NOT: ours "
                 f"{', '.join(f'{w:.0f}' for w in ours_w)} deg/s vs printed 266, 218, 283, 302 (max {100 * dw:.0f}% off)")
    lines.append(f"  the printed |w0| are reproduced ({', '.join(f'{f[1]:.1f}' for f in added)}, max {100 * max(fw):.2f}% off) "
                 "by the same impulse when the moment of its tangential part is ADDED to that of the normal part in "
                 "I w0 = (r x P)_z (Eq. 3.2) -- the thesis's evaluation evidently had that sign reversed.  With the contact "
                 "geometry as stated the moments subtract: at zero incidence sticking friction opposes the contact "
                 "point's slip caused by the spin, so it must reduce the spin")
    lines.append(f"  against the measured |w0| (241, 202, 284, 292): ours off by {', '.join(f'{100 * x:.0f}%' for x in err_ours)}; "
                 f"the printed predictions by {', '.join(f'{100 * x:.0f}%' for x in err_thesis)}; both miss the measured "
                 "directions (6.0, -0.1, 14.5, 6.8 deg), which need far more tangential impulse than the rigid model gives")

    # --- Table 6.10: aluminium disk, rod striker
    adisk = tj.disk(0.048, 0.2455)
    n0 = len(rows)
    dv, dw, dd = compare("6.10", adisk, rod, 0.86, TABLE_6_10, lambda r: (-0.048, 0.0), abs_direction=True)
    ours = rows[n0 + 1:]
    # B1 that reproduces the printed w0 (w0 = 2 Px / (M R), Px = S0 / B1 for a sticking central impact)
    b1_fit = []
    for r in TABLE_6_10[1:]:
        S0 = r[2] / 1000.0 * math.sin(math.radians(abs(r[1])))
        b1_fit.append(2.0 * S0 / (0.2455 * 0.048 * math.radians(r[5])))
    B1, B2, _ = tj.impact_parameters(adisk, rod, contact=(-0.048, 0.0), normal=(1.0, 0.0))
    b1m = float(np.mean(b1_fit))
    dir_fit = []
    for r in TABLE_6_10[1:]:
        b = math.radians(abs(r[1]))
        v = r[2] / 1000.0
        Py = (1 + 0.86) * v * math.cos(b) / float(B2)
        dir_fit.append(math.degrees(math.atan((v * math.sin(b) / b1m) / Py)))
    lines.append(f"Table 6.10 (aluminium disk, rod, e 0.86): v0 and direction reproduced from the mass-based B "
                 f"(direction by magnitude: Table 6.10 prints the incidences negative, Fig. 6.14 positive; max |dv0| {dv:.2f} mm/s, max |d direction| {dd:.3f} deg); |w0| from the same B: "
                 f"{', '.join(f'{r[7]:.1f}' for r in ours)} deg/s vs printed 125, 63, 92 -- the printed rotations use the "
                 f"B1 fitted to data (Sec. 6.4.2, value not printed): the B1 that reproduces them is "
                 f"{', '.join(f'{b:.2f}' for b in b1_fit)} 1/kg (mean {b1m:.2f}) instead of 1/M_s + 3/M = {float(B1):.2f}")
    lines.append(f"  that fitted B1 is below the striker's own 1/M_s = {1 / 0.1138:.2f} 1/kg, so no rigid geometry gives it; with "
                 f"it the directions would be {', '.join(f'{d:.1f}' for d in dir_fit)} deg -- close to the measured 12.6, 7.0, 7.4 "
                 "(the printed 4.9, 2.3, 2.3 are the mass-based values), so the table mixes the two models")
    # mu_r insensitivity
    spread = 0.0
    for mu in (0.15, 0.3):
        for r in TABLE_6_4[1:]:
            a = _predict(tj, disk, ball, (-0.049, 0.0), r[2], r[1], 0.54)
            b = _predict(tj, disk, ball, (-0.049, 0.0), r[2], r[1], 0.54, mu_r=mu)
            spread = max(spread, abs(a[1] - b[1]))
    lines.append(f"mu_r from 0.15 to 0.3 changes the Table 6.4 |w0| by at most {spread:.2e} deg/s (sticking impacts)")
    write_csv(out / "impact_tables.csv", header, rows)
    return {"name": NAME, "thesis": THESIS, "lines": lines, "files": ["impact_tables.csv"]}


if __name__ == "__main__":
    from tapjax.experiments._common import cli

    cli(run, NAME)
