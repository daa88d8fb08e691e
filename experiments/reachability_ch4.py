"""Planning and controllability -- thesis Ch. 4: the reachable displacement cone and its
backprojection (section 4.1, Figs. 4.1, 4.4-4.5), every configuration in two taps
(Fig. 4.1), small-time local controllability (Fig. 4.2), and the spiral staircase of
one-direction taps of a nearly axisymmetric body (section 4.2.1, Eq. 4.1, Figs.
4.6-4.9).

Set-up: the thesis's positioning set-up (the aluminium disk on formica and the rod
tapper, :func:`tapjax.thesis_setup`; section 7.1) for section 4.1, with its device
limits (1.7-35 mm central taps) and without them (the thesis's Ch. 4 has no device
limits); the wooden square of Ch. 6 (76.2 mm, 205.1 g, mu 0.21, torque scale 2.17) as
the nearly axisymmetric body of section 4.2: its outline for the impact (``K(eta)``)
and its equivalent disk (Eq. 6.1, :func:`tapjax.equivalent_disk`) for the sliding.

Ch. 4 prints no numbers; what it states is checked:
* "any configuration can be reached with at most two taps" (4.1.1): the two-tap region
  (the cone at the start intersected with the goal's backprojection) is nonempty for
  random goals -- within the device's reach; with its 35 mm limit a goal needing more
  rotation than two maximal taps give is not (reported);
* the backprojection is the reflection of the cone: a start drawn from it, tapped with
  the nominal strike by :func:`tapjax.tap` (direct integration), lands on the goal;
* Fig. 4.2: tapping +x then -x inside a neighbourhood reaches a smaller neighbourhood
  of the start, for every size without speed limits (STLC); with the device's minimum
  tap only above that tap's length;
* Eq. 4.1 / Fig. 4.7: the staircase's inner edge and the spanning distance ``2 pi /
  (s_hi - s_lo)``; Figs. 4.8-4.9: two one-direction taps found for random start/goal
  pairs, each executed (:func:`tapjax.solve_slide` on the equivalent disk, the ratio
  checked inside the square's ``K(eta)``, :func:`tapjax.slide`) to land on the goal.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

NAME = "reachability-ch4"
THESIS = "Ch. 4: Figs. 4.1-4.2, 4.4-4.9, Eq. 4.1"


def run(out: Path, quick: bool = False) -> dict:
    import jax
    import jax.numpy as jnp

    import tapjax as tj
    from tapjax.experiments._common import write_csv

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lines, files = [], []
    rng = np.random.default_rng(4)
    S = tj.thesis_setup()
    body, surf, model, dev = S.body, S.surface, S.contact_model, S.device
    table = tj.axisymmetric_table(body, surf)
    free = dev.replace(speed_min=jnp.asarray(0.0), speed_max=jnp.asarray(100.0))  # no device limits
    make_cone = jax.jit(lambda d: tj.reachable_cone(body, surf, d, model, table=table))
    cone, cone_free = make_cone(dev), make_cone(free)
    c = float(cone.c)
    lo0, hi0 = (float(v) for v in cone.translation_range(0.0))
    lo1, hi1 = (float(v) for v in cone.translation_range(0.9 * c))
    lines.append(f"reachable displacement cone (Figs. 4.4-4.5): |theta| <= c x, c = {math.degrees(c) / 1000:.4f} deg/mm "
                 f"(mu_r = {float(model.mu_r)}); device translation range {lo0 * 1e3:.2f}-{hi0 * 1e3:.2f} mm for a pure "
                 f"translation (thesis 1.7-35 mm), {lo1 * 1e3:.2f}-{hi1 * 1e3:.2f} mm at 0.9 c")

    # ---- backprojection round trip: start = goal - d, d in the cone, tapped with tapjax.tap
    n_bp = 4 if quick else 40
    ratio = rng.uniform(-0.95, 0.95, n_bp) * c
    lo, hi = (np.asarray(v) for v in cone.translation_range(jnp.asarray(np.abs(ratio))))
    x = lo + rng.uniform(0.05, 0.95, n_bp) * (hi - lo)
    phi = rng.uniform(-math.pi, math.pi, n_bp)
    d = np.stack([x * np.cos(phi), x * np.sin(phi), ratio * x], 1)
    goal = np.stack([rng.uniform(-0.1, 0.1, n_bp), rng.uniform(-0.1, 0.1, n_bp), rng.uniform(-3, 3, n_bp)], 1)
    start = goal - d
    back = np.asarray(jax.vmap(cone.backprojects)(jnp.asarray(start), jnp.asarray(goal)))
    reach = jax.jit(jax.vmap(lambda dd, th: tj.one_tap_reachable(body, surf, dev, model, dd, theta0=th, table=table)))(
        jnp.asarray(d), jnp.asarray(start[:, 2]))
    errs, rows = [], []
    for i in range(n_bp):
        nom = jax.tree_util.tree_map(lambda a: a[i], reach.nominal)
        t = tj.tap(body, surf, dev.striker, model, pose=jnp.asarray(start[i]), contact=nom.contact, normal=nom.normal,
                   speed=nom.speed, incidence=nom.incidence, rtol=1e-12)
        err = np.asarray(t.final_pose) - goal[i]
        errs.append(max(float(np.hypot(err[0], err[1])), abs(float(err[2])) * body.boundary_radius))
        rows.append([*start[i], *goal[i], bool(back[i]), bool(reach.reachable[i]), errs[-1]])
    write_csv(out / "backprojection_round_trip.csv", ["x0", "y0", "th0", "xg", "yg", "thg", "in_backprojection",
                                                        "one_tap_reachable", "landing_error_m"], rows)
    files.append("backprojection_round_trip.csv")
    lines.append(f"backprojection = reflected cone: {int(back.sum())}/{n_bp} starts drawn from the goal's backprojection "
                 f"are in it, {int(np.sum(np.asarray(reach.reachable)))}/{n_bp} one-tap reachable, tapped with "
                 f"tapjax.tap they land on the goal to {max(errs):.1e} m (rotation as rim arc)")

    # ---- two taps (Fig. 4.1): the region for the thesis's task, and random goals
    task = jnp.array([0.010, 0.0, math.radians(10.0)])
    x1 = jnp.linspace(-0.045, 0.055, 201)
    th1 = jnp.linspace(-0.6, 0.6, 241)
    region = np.asarray(tj.two_tap_region(cone, task, x1, th1))
    sub = tj.two_tap_subgoal(body, surf, dev, model, task, table=table)
    sx, sth = (float(v) for v in sub.line)
    cell = float((x1[1] - x1[0]) * (th1[1] - th1[0]))
    lines.append(f"Fig. 4.1, the 10 mm / 10 deg task: two-tap region (cone at the start x backprojection of the goal) "
                 f"{region.sum()} raster cells ({region.sum() * cell * 1e3:.3f} mm rad); the closest feasible subgoal "
                 f"(two_tap_subgoal) x1 = {sx * 1e3:.2f} mm, theta1 = {math.degrees(sth):.2f} deg lies in it: "
                 f"{bool(tj.two_tap_region(cone, task, jnp.array([sx]), jnp.array([sth]))[0, 0])}")
    n_goal = 12 if quick else 200
    D = rng.uniform(0.002, 0.060, n_goal)
    A = rng.uniform(-math.radians(40), math.radians(40), n_goal)
    xs = jnp.linspace(-0.07, 0.13, 401)
    ths = jnp.linspace(-0.8, 0.8, 321)
    nonempty, nonempty_free = [], []
    for Di, Ai in zip(D, A):
        dd = jnp.array([Di, 0.0, Ai])
        nonempty.append(bool(jnp.any(tj.two_tap_region(cone, dd, xs, ths))))
        nonempty_free.append(bool(jnp.any(tj.two_tap_region(cone_free, dd, xs, ths))))
    goals = jnp.asarray(np.stack([D, np.zeros_like(D), A], 1))
    if quick:  # (one more compiled program: full mode)
        found = np.zeros(n_goal, bool)
    else:
        found = np.asarray(jax.jit(jax.vmap(
            lambda g: tj.two_tap_subgoal(body, surf, dev, model, g, table=table).found))(goals))
    lines.append(f"every configuration in two taps (section 4.1.1): random goals D in 2-60 mm, |A| <= 40 deg: "
                 f"{sum(nonempty_free)}/{n_goal} have a two-tap region without device limits (thesis: all, it has no "
                 f"device limits); with the 1.7-35 mm device {sum(nonempty)}/{n_goal} (the longest tap shrinks with "
                 f"the ratio: {hi0 * 1e3:.1f} mm at 0, {hi1 * 1e3:.1f} mm at 0.9 c); two_tap_subgoal (equal-ratio "
                 f"candidates, an independent search) "
                 + ("is checked against it in full mode" if quick else
                    f"finds a subgoal for {int(found.sum())}, all inside a nonempty region: "
                    f"{bool(np.all(np.asarray(nonempty)[found]))}"))
    write_csv(out / "two_tap_goals.csv", ["D_m", "A_rad", "region_nonempty_device", "region_nonempty_free",
                                          "two_tap_subgoal_found"],
              [[float(a), float(b), p, q, bool(f)] for a, b, p, q, f in zip(D, A, nonempty, nonempty_free, found)])
    files.append("two_tap_goals.csv")

    # ---- small-time local controllability (Fig. 4.2)
    stlc_rows = []
    for eps_mm in ((0.5, 2.0, 5.0) if quick else (0.5, 1.0, 1.7, 2.0, 5.0, 10.0, 20.0)):
        eps = eps_mm * 1e-3
        xg = jnp.linspace(-eps, eps, 41)
        tg = jnp.linspace(-2.5 * c * eps, 2.5 * c * eps, 81)
        for label, cn in (("device", cone), ("no limits", cone_free)):
            st = np.asarray(tj.local_two_tap_set(cn, eps, xg, tg))
            # the largest centred box |x| <= a eps, |theta| <= a c eps inside the set
            frac = 0.0
            for f in np.linspace(0.05, 1.0, 20):
                box = (np.abs(np.asarray(xg))[:, None] <= f * eps * 0.999) & (
                    np.abs(np.asarray(tg))[None, :] <= f * c * eps * 0.999)
                if box.sum() > 1 and np.all(st[box]):  # (a box of the start cell alone says nothing)
                    frac = float(f)
            stlc_rows.append([eps_mm, label, int(st.sum()), frac])
    write_csv(out / "stlc.csv", ["eps_mm", "limits", "cells", "box_fraction"], stlc_rows)
    files.append("stlc.csv")
    free_fr = [r[3] for r in stlc_rows if r[1] == "no limits"]
    x_short = float(jnp.min(cone.translation_range(cone.ratios)[0]))
    dev_fr = {r[0]: r[3] for r in stlc_rows if r[1] == "device"}
    lines.append(f"Fig. 4.2 (STLC): +x then -x inside |x| <= eps reaches the box |x|, |theta|/c <= f eps with f = "
                 f"{min(free_fr):.2f}-{max(free_fr):.2f} for every eps without speed limits (thesis: a smaller "
                 f"neighbourhood, STLC); with the thesis device f = " + ", ".join(
                     f"{v:.2f} at {k:g} mm" for k, v in dev_fr.items()) + f" (its shortest tap, at the cone's edge, is "
                 f"{x_short * 1e3:.2f} mm: inside a smaller neighbourhood only the start; STLC down to that scale)")

    # ---- the spiral staircase (section 4.2.1): the square, tapped along one body direction
    square = tj.rectangle(0.0762, 0.0762, 0.2051)
    sq_surf = tj.Surface(0.21, torque_scale=2.17)
    eq_disk, eq_surf = tj.equivalent_disk(square, sq_surf)
    mu_r, eta = 0.3, 0.15
    dc = tj.directional_cone(square, eq_disk, eq_surf, mu_r, eta)
    span = float(tj.spanning_distance(dc))
    thetas = np.linspace(-2 * math.pi, 0.0, 9)
    dist = np.asarray(tj.staircase_distance(dc, jnp.asarray(thetas)))
    lines.append(f"spiral staircase (Eq. 4.1): the square (outline) sliding as its equivalent disk (R = "
                 f"{float(eq_disk.radius) * 1e3:.1f} mm), taps along eta = {eta} rad: K(eta) = "
                 f"[{float(dc.ratio_lo):.2f}, {float(dc.ratio_hi):.2f}] rad/m -> cone slopes [{float(dc.slope_lo):.3f}, "
                 f"{float(dc.slope_hi):.3f}] rad/m (asymmetric); spanning distance 2 pi / (s_hi - s_lo) = "
                 f"{span * 1e3:.0f} mm (Fig. 4.7); inner edge d(theta) at theta = -2pi..0: "
                 + ", ".join(f"{v * 1e3:.0f}" for v in dist) + " mm")
    write_csv(out / "staircase_edge.csv", ["theta_rad", "min_distance_m"],
              [[float(a), float(b)] for a, b in zip(thetas, dist)])
    files.append("staircase_edge.csv")
    eq_table = tj.axisymmetric_table(eq_disk, eq_surf)
    plan = jax.jit(lambda s, g: tj.staircase_two_tap(dc, s, g, max_distance=4.0 * span))
    n_st = 3 if quick else 30
    st_err, st_cone, found, st_rows = [], [], 0, []
    for _ in range(n_st):
        s0 = jnp.asarray([*rng.uniform(-0.2, 0.2, 2), rng.uniform(-math.pi, math.pi)])
        g0 = jnp.asarray([*rng.uniform(-0.2, 0.2, 2), rng.uniform(-math.pi, math.pi)])
        p = plan(s0, g0)
        if not bool(p.found):
            continue
        found += 1
        pose = s0
        flags = []
        for tapd in (p.first, p.second):
            if float(jnp.hypot(tapd[0], tapd[1])) == 0.0:
                continue
            sol = tj.solve_slide(eq_disk, eq_surf, tapd, pose[2], table=eq_table, tol=1e-11)
            tw_b = sol.twist0_body
            flags.append(bool(tj.in_impact_cone(square, tw_b, mu_r)) and
                         abs(math.atan2(float(tw_b[1]), float(tw_b[0])) - eta) < 1e-6)
            moved = tj.slide(eq_disk, eq_surf, sol.twist0, pose[2], rtol=1e-12)
            pose = pose + moved.displacement
        err = np.asarray(pose - g0)
        st_err.append(max(float(np.hypot(err[0], err[1])),
                          abs(float(np.angle(np.exp(1j * err[2])))) * float(eq_disk.radius)))
        st_cone.extend(flags)
        st_rows.append([*np.asarray(s0), *np.asarray(g0), float(p.distance), all(flags), st_err[-1]])
    write_csv(out / "staircase_plans.csv", ["x0", "y0", "th0", "xg", "yg", "thg", "first_tap_m",
                                            "taps_along_eta_in_K", "landing_error_m"], st_rows)
    files.append("staircase_plans.csv")
    lines.append(f"Figs. 4.8-4.9: {found}/{n_st} random start/goal pairs (within 0.4 m, any orientations) get two "
                 f"one-direction taps from the staircase; every tap along eta in the body frame with its ratio inside "
                 f"the square's K(eta): {all(st_cone)}; executed (solve_slide on the equivalent disk, slide) they "
                 f"land on the goal to {max(st_err) if st_err else float('nan'):.1e} m")

    # ---- beyond the thesis: positioning the square itself (full mode): staircase plans on the
    # equivalent-disk model over a few tap directions, each tap executed as the square's exact
    # strike (one_tap_reachable_general: solve_slide on the square, K(eta), strike_for_twist)
    # by tapjax.tap, replanned after every tap, to 1 mm / 1 deg
    if not quick:
        lines.append(_square_positioning(tj, jax, jnp, square, sq_surf, eq_disk, eq_surf, mu_r, rng))

    # ---- figures
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    X, T = np.meshgrid(np.asarray(x1) * 1e3, np.degrees(np.asarray(th1)), indexing="ij")
    ax[0].contourf(X, T, region.astype(float), levels=[0.5, 1.5], colors=["tab:green"], alpha=0.5)
    xx = np.linspace(0, 45, 50)
    for s in (1, -1):
        ax[0].plot(xx, s * math.degrees(c) / 1e3 * xx, "k-", lw=0.8)
        ax[0].plot(10 - xx, 10 + s * math.degrees(c) / 1e3 * xx, "b-", lw=0.8)
        ax[0].plot(10 + xx, 10 + s * math.degrees(c) / 1e3 * xx, "b--", lw=0.8)
    ax[0].plot([0, 10], [0, 10], "ko")
    ax[0].plot(sx * 1e3, math.degrees(sth), "r*", ms=10)
    ax[0].set(xlabel="x along start-goal line [mm]", ylabel="theta [deg]", xlim=(-45, 55), ylim=(-35, 35),
              title="Fig. 4.1: cone at start (black), backprojection of goal (blue), two-tap region")
    eps = 5e-3
    xg = jnp.linspace(-eps, eps, 81)
    tg = jnp.linspace(-2.2 * c * eps, 2.2 * c * eps, 81)
    for cn, col, lab in ((cone_free, "tab:orange", "no limits"), (cone, "tab:blue", "device")):
        st = np.asarray(tj.local_two_tap_set(cn, eps, xg, tg))
        ax[1].contour(np.asarray(xg) * 1e3, np.degrees(np.asarray(tg)), st.T.astype(float), levels=[0.5], colors=col)
        ax[1].plot([], [], color=col, label=lab)
    ax[1].legend()
    ax[1].set(xlabel="x [mm]", ylabel="theta [deg]", title="Fig. 4.2: +x then -x within |x| <= 5 mm")
    th_fine = np.linspace(-2 * math.pi, 0, 400)
    dfine = np.asarray(tj.staircase_distance(dc, jnp.asarray(th_fine)))
    ang = th_fine + eta
    ax[2].plot(-dfine * np.cos(ang) * 1e3, -dfine * np.sin(ang) * 1e3, "k-", lw=1)
    for th in np.linspace(-2 * math.pi, 0, 17):
        dd = float(tj.staircase_distance(dc, th))
        ax[2].plot([-dd * math.cos(th + eta) * 1e3, -(dd + 0.3) * math.cos(th + eta) * 1e3],
                   [-dd * math.sin(th + eta) * 1e3, -(dd + 0.3) * math.sin(th + eta) * 1e3], "b-", lw=0.5)
    ax[2].plot(0, 0, "r*")
    ax[2].set(aspect="equal", xlabel="x [mm]", ylabel="y [mm]",
              title="Fig. 4.8: staircase of the goal projected (inner edge, rays)")
    fig.tight_layout()
    fig.savefig(out / "fig_4_1_4_2_4_8.png", dpi=100)
    plt.close(fig)
    files.append("fig_4_1_4_2_4_8.png")
    return {"name": NAME, "thesis": THESIS, "lines": lines, "files": files}


def _square_positioning(tj, jax, jnp, square, surf, eq_disk, eq_surf, mu_r, rng, runs=5, max_taps=8):
    """Closed-loop positioning of the square (see the call)."""
    etas = np.linspace(-0.25, 0.25, 5)  # inside atan(mu_r) of the face normal (K(eta) nonempty)
    cones = [tj.directional_cone(square, eq_disk, eq_surf, mu_r, float(e)) for e in etas]
    plan = jax.jit(lambda c, s, g: tj.staircase_two_tap(c, s, g, max_distance=0.3))
    ball = tj.Striker.sphere(0.0293, 0.0127)
    dev = tj.Device(ball, 1e-3, 10.0)
    model = tj.ContactModel(mu_r, 0.76)
    taps, ok = [], 0
    for _ in range(runs):
        pose = jnp.asarray([0.0, 0.0, rng.uniform(-math.pi, math.pi)])
        goal = pose + jnp.asarray([0.010 * math.cos(1.0), 0.010 * math.sin(1.0), math.radians(10.0)])
        n = 0
        for n in range(1, max_taps + 1):
            best = None
            for face in range(4):  # the four faces: eta + k pi / 2 (the square's symmetry)
                for c in cones:
                    # 5 % inside the model's cone: the square's own K(eta) differs a little
                    c = c.replace(eta=c.eta + face * math.pi / 2, slope_lo=0.95 * c.slope_lo,
                                  slope_hi=0.95 * c.slope_hi)
                    p = plan(c, pose, goal)
                    if bool(p.found):
                        total = float(jnp.hypot(*p.first[:2]) + jnp.hypot(*p.second[:2]))
                        if best is None or total < best[0]:
                            best = (total, p)
            if best is None:
                break
            r = tj.one_tap_reachable_general(square, surf, dev, model, best[1].first, theta0=pose[2], forward=True)
            if not bool(r.reachable):
                break
            # (nominal.final_pose is the rest pose of the tap from (0, 0, theta0))
            pose = pose.at[:2].add(r.nominal.final_pose[:2]).at[2].set(r.nominal.final_pose[2])
            err = np.asarray(goal - pose)
            if math.hypot(err[0], err[1]) <= 1e-3 and abs(math.remainder(err[2], 2 * math.pi)) <= math.radians(1):
                ok += 1
                break
        taps.append(n)
    return (f"the square positioned (beyond the thesis: 10 mm / 10 deg, any start orientation): {ok}/{runs} runs "
            f"reach 1 mm / 1 deg with the square's exact strikes, taps {taps} (staircase plans of the equivalent disk "
            f"over 5 directions x 4 faces, replanned after each tap; device limits not imposed)")


if __name__ == "__main__":
    from tapjax.experiments._common import cli

    cli(run, NAME)
