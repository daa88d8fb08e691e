"""The ``tapjax`` command line (a user of the public API only).

``tapjax reproduce [NAME ...] [--quick] [--out DIR]`` runs the experiments (the
repository's ``experiments/`` folder, installed with the package as
``tapjax.experiments``) and writes their CSV/PNG files and an ``index.md``
summary; ``tapjax slide`` simulates one slide from flags, ``tapjax solve`` finds the
twist for a wanted displacement (exit status 3 when it did not converge), ``tapjax
strike`` resolves one strike, ``tapjax fit-impacts`` fits the impact model to logged
impacts and ``tapjax fit-slides LOG`` fits mu, the torque scale (and e, mu_r, the rim
fraction) to a logged set of tap trials, with ``--plot DIR`` for measured-vs-fitted
velocity profiles and residual figures (both: exit status 3 when the fit did not
converge, 2 for bad input); ``tapjax plan --goal X Y THETA`` gives the next tap of a
planner (exit status 3 when there is none, with the reason).  The CLI turns on float64.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from .fit_slides import add_parser as add_fit_slides_parser
from .plan import add_parser as add_plan_parser
from .reproduce import load_experiments

SHAPES = ("disk", "ring", "annulus", "ellipse", "rectangle", "square", "barbell")


def _progress(items, desc):
    try:
        from tqdm import tqdm

        return tqdm(items, desc=desc, unit="experiment")
    except ImportError:  # tqdm is an optional extra
        def gen():
            n = len(items)
            for i, it in enumerate(items):
                print(f"[{i + 1}/{n}] {desc}: {it}", file=sys.stderr, flush=True)
                yield it

        return gen()


def cmd_reproduce(args) -> int:
    exps = load_experiments()
    names = args.names or list(exps)
    unknown = [n for n in names if n not in exps]
    if unknown:
        print(f"tapjax reproduce: unknown experiment(s) {unknown}; choose from {sorted(exps)}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    sections = ["# tapjax reproduction of Huang (1997)", "",
                f"Mode: {'quick' if args.quick else 'full'}.  Each section: our numbers beside the thesis's.", ""]
    failed = 0
    for name in _progress(names, "reproduce"):
        mod = exps[name]
        t0 = time.perf_counter()
        try:
            summary = mod.run(out / name, args.quick)
        except Exception as exc:  # report and continue with the other experiments
            failed += 1
            sections += [f"## {name} ({getattr(mod, 'THESIS', '')})", "", f"FAILED: {exc!r}", ""]
            print(f"tapjax reproduce: {name} failed: {exc!r}", file=sys.stderr)
            continue
        dt = time.perf_counter() - t0
        sections += [f"## {name} -- thesis {summary.get('thesis', '')}", ""]
        sections += [f"- {line}" for line in summary["lines"]]
        sections += ["", "Files: " + ", ".join(f"[{f}]({name}/{f})" for f in summary.get("files", [])),
                     f"(ran in {dt:.1f} s)", ""]
        print(f"\n== {name} ==")
        for line in summary["lines"]:
            print("  " + line)
    (out / "index.md").write_text("\n".join(sections))
    print(f"\nwrote {out / 'index.md'}")
    return 1 if failed else 0


def _make_body(args):
    import tapjax as tj

    if args.shape == "disk":
        return tj.disk(args.radius, args.mass)
    if args.shape == "ring":
        return tj.ring(args.radius, args.mass)
    if args.shape == "annulus":
        return tj.annulus(args.inner_radius, args.radius, args.mass)
    if args.shape == "ellipse":
        return tj.ellipse(args.semi_axes[0], args.semi_axes[1], args.mass)
    if args.shape == "rectangle":
        return tj.rectangle(args.width, args.height, args.mass)
    if args.shape == "square":
        return tj.rectangle(args.width, args.width, args.mass)
    if args.shape == "barbell":
        return tj.barbell(args.length, args.mass / 2.0)
    raise ValueError(f"unknown shape {args.shape}")


def cmd_slide(args) -> int:
    import jax.numpy as jnp

    import tapjax as tj

    body = _make_body(args)
    surf = tj.Surface(args.mu, args.g, args.torque_scale)
    r = tj.slide(body, surf, jnp.asarray(args.twist, dtype=float), args.theta)
    d = [float(x) for x in r.displacement]
    out = {"shape": args.shape, "twist0": args.twist, "theta0": args.theta,
           "displacement": {"dx_m": d[0], "dy_m": d[1], "dtheta_rad": d[2]},
           "duration_s": float(r.duration), "converged": bool(r.converged), "steps": int(r.steps)}
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{args.shape}: dx = {d[0]:.9g} m, dy = {d[1]:.9g} m, dtheta = {d[2]:.9g} rad "
              f"({d[2] * 57.29577951308232:.6g} deg)")
        print(f"duration = {float(r.duration):.9g} s, converged = {bool(r.converged)}, steps = {int(r.steps)}")
    return 0 if bool(r.converged) else 3


def cmd_solve(args) -> int:
    import jax.numpy as jnp

    import tapjax as tj

    body = _make_body(args)
    surf = tj.Surface(args.mu, args.g, args.torque_scale)
    r = tj.solve_slide(body, surf, jnp.asarray(args.target, dtype=float), args.theta, method=args.method,
                       tol=args.tol)
    w = [float(x) for x in r.twist0]
    res = [float(x) for x in r.residual]
    out = {"shape": args.shape, "target": args.target, "theta0": args.theta, "method": args.method,
           "twist0": {"vx_m_s": w[0], "vy_m_s": w[1], "omega_rad_s": w[2]},
           "converged": bool(r.converged), "residual": {"dx_m": res[0], "dy_m": res[1], "dtheta_rad": res[2]},
           "iterations": int(r.iterations), "integrations": int(r.evaluations)}
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{args.shape}: vx = {w[0]:.9g} m/s, vy = {w[1]:.9g} m/s, omega = {w[2]:.9g} rad/s "
              f"({w[2] * 57.29577951308232:.6g} deg/s)")
        print(f"converged = {bool(r.converged)}, residual = ({res[0]:.2e} m, {res[1]:.2e} m, {res[2]:.2e} rad), "
              f"iterations = {int(r.iterations)}, integrations = {int(r.evaluations)}")
    return 0 if bool(r.converged) else 3


def cmd_strike(args) -> int:
    import math

    import tapjax as tj

    body = _make_body(args)
    if args.striker == "sphere":
        striker = tj.Striker.sphere(args.striker_mass, args.striker_radius)
    elif args.striker == "rod":
        striker = tj.Striker.rod(args.striker_mass)
    else:
        striker = tj.Striker.fixed()
    if args.contact is None:
        s = args.boundary if args.boundary is not None else (
            math.pi if args.shape in ("disk", "ring", "annulus", "ellipse") else 3.5)
        contact, normal = tj.boundary_contact(body, s)
    else:
        contact = args.contact
        normal = args.normal if args.normal is not None else tj.contact_normal(body, contact)
    r = tj.strike(body, striker, contact=contact, normal=normal, speed=args.speed,
                  incidence=math.radians(args.incidence), mu_r=args.mu_r, e=args.e, law=args.law)
    tw = [float(x) for x in r.twist]
    mode = tj.IMPACT_MODES[int(r.mode)]
    out = {"shape": args.shape, "contact_m": [float(x) for x in contact], "normal": [float(x) for x in normal],
           "twist0": {"vx_m_s": tw[0], "vy_m_s": tw[1], "omega_rad_s": tw[2]},
           "impulse_Ns": [float(x) for x in r.impulse], "mode": mode}
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{args.shape} struck at ({out['contact_m'][0]:.6g}, {out['contact_m'][1]:.6g}) m: "
              f"vx = {tw[0]:.9g} m/s, vy = {tw[1]:.9g} m/s, omega = {tw[2]:.9g} rad/s ({math.degrees(tw[2]):.6g} deg/s)")
        print(f"impulse = ({out['impulse_Ns'][0]:.6g}, {out['impulse_Ns'][1]:.6g}) N s, mode = {mode}")
    return 0


def cmd_fit_impacts(args) -> int:
    import numpy as np

    import tapjax as tj

    try:
        data = tj.load_impact_dataset(args.path, mass=args.mass, radius_of_gyration=args.radius_of_gyration)
    except FileNotFoundError as exc:
        print(f"tapjax fit-impacts: {exc}", file=sys.stderr)
        return 2
    N = len(data.C0)
    order = np.random.default_rng(args.seed).permutation(N)
    n_test = int(round(args.holdout * N))
    test, train = order[:n_test], order[n_test:]
    fit = tj.fit_impact_model(data, args.variant, args.restitution, indices=train, steps=args.steps)
    out = {"impacts": N, "excluded_not_approaching": data.excluded.tolist(), "variant": args.variant,
           "restitution": args.restitution, "params": fit.params, "converged": fit.converged,
           "train_median_rel_error": fit.train_median, "train_size": int(train.size), "heldout_size": int(test.size)}
    if test.size:
        err = tj.relative_impulse_error(tj.predict_impulses(fit, data, test), data.P_true[test])
        out["heldout_median_rel_error"] = float(np.median(err))
        out["published_heldout_median_rel_error"] = {
            k: float(np.median(tj.relative_impulse_error(v[test], data.P_true[test]))) for k, v in data.published.items()}
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{N} impacts ({len(data.excluded)} excluded as not approaching); fitted {args.variant}/"
              f"{args.restitution} on {train.size}: " + ", ".join(f"{k} = {v:.6g}" for k, v in fit.params.items()))
        print(f"converged = {fit.converged}; median relative impulse error: train {fit.train_median:.4f}"
              + (f", held-out ({test.size}) {out['heldout_median_rel_error']:.4f}" if test.size else ""))
        for k, v in sorted(out.get("published_heldout_median_rel_error", {}).items(), key=lambda t: t[1]):
            print(f"  published {k}: {v:.4f} on the same held-out impacts")
    return 0 if fit.converged else 3


def _add_body_flags(sp):
    sp.add_argument("--shape", choices=SHAPES, default="disk")
    sp.add_argument("--radius", type=float, default=0.05, help="disk/ring/annulus outer radius [m]")
    sp.add_argument("--inner-radius", type=float, default=0.02, help="annulus inner radius [m]")
    sp.add_argument("--semi-axes", type=float, nargs=2, default=(0.035, 0.025), metavar=("A", "B"),
                    help="ellipse semi-axes along body x and y [m] (default: the MIT impact ellipse)")
    sp.add_argument("--width", type=float, default=0.0762, help="rectangle width / square side [m]")
    sp.add_argument("--height", type=float, default=0.05, help="rectangle height [m]")
    sp.add_argument("--length", type=float, default=0.1, help="barbell length [m]")
    sp.add_argument("--mass", type=float, default=0.1, help="total mass [kg]")
    sp.add_argument("--mu", type=float, default=0.25, help="friction coefficient")
    sp.add_argument("--g", type=float, default=9.81, help="gravity [m/s^2]")
    sp.add_argument("--torque-scale", type=float, default=1.0, help="friction torque scaling factor")
    sp.add_argument("--theta", type=float, default=0.0, help="initial orientation [rad]")
    sp.add_argument("--json", action="store_true", help="print JSON")


def build_parser():
    p = argparse.ArgumentParser(prog="tapjax", description="Impulsive manipulation: exact Coulomb sliding in JAX.")
    sub = p.add_subparsers(dest="command", required=True)
    rp = sub.add_parser("reproduce", help="run the thesis experiments, write figures, CSV and index.md")
    rp.add_argument("names", nargs="*", help="experiments to run (default: all)")
    rp.add_argument("--quick", action="store_true", help="small grids (seconds instead of minutes)")
    rp.add_argument("--out", default="results", help="output directory (default: results)")
    rp.add_argument("--list", action="store_true", help="list the experiments and exit")
    rp.set_defaults(func=cmd_reproduce)
    sp = sub.add_parser("slide", help="simulate one slide to rest")
    _add_body_flags(sp)
    sp.add_argument("--twist", type=float, nargs=3, metavar=("VX", "VY", "OMEGA"), required=True,
                    help="initial velocity [m/s] and spin [rad/s]")
    sp.set_defaults(func=cmd_slide)
    vp = sub.add_parser("solve", help="the initial twist that slides a body to a wanted displacement")
    _add_body_flags(vp)
    vp.add_argument("--target", type=float, nargs=3, metavar=("DX", "DY", "DTHETA"), required=True,
                    help="wanted displacement [m, m, rad]")
    vp.add_argument("--method", default="auto",
                    choices=("auto", "ratio", "bisection", "newton", "practical", "practical-newton"),
                    help="solver (ratio/bisection: disks, rings, annuli; newton/practical: other shapes)")
    vp.add_argument("--tol", type=float, default=1e-9, help="acceptance tolerance [m, rad]")
    vp.set_defaults(func=cmd_solve)
    kp = sub.add_parser("strike", help="the initial twist a strike gives a body at rest (Appendix A)")
    _add_body_flags(kp)
    kp.add_argument("--striker", choices=("sphere", "rod", "fixed"), default="sphere")
    kp.add_argument("--striker-mass", type=float, default=0.0293, help="[kg] (wrecking ball 0.0293, rod 0.1138)")
    kp.add_argument("--striker-radius", type=float, default=0.0127, help="sphere radius [m]")
    kp.add_argument("--contact", type=float, nargs=2, metavar=("X", "Y"), help="contact point, body frame [m]")
    kp.add_argument("--normal", type=float, nargs=2, metavar=("NX", "NY"),
                    help="inward normal (default: the boundary's at the contact)")
    kp.add_argument("--boundary", type=float, help="boundary parameter instead of --contact (circle: angle [rad]; "
                    "ellipse: eccentric anomaly [rad]; polygon: edge index + fraction)")
    kp.add_argument("--speed", type=float, required=True, help="striker speed [m/s]")
    kp.add_argument("--incidence", type=float, default=0.0, help="angle of incidence [deg], CCW from the inward normal")
    kp.add_argument("--mu-r", type=float, default=0.2, help="striker-object friction")
    kp.add_argument("--e", type=float, default=0.5, help="coefficient of restitution")
    kp.add_argument("--law", choices=("poisson", "newton"), default="poisson")
    kp.set_defaults(func=cmd_strike)
    fp = sub.add_parser("fit-impacts", help="fit mu_r and e to measured impacts (MIT planar-impact layout or .npz)")
    fp.add_argument("path", nargs="?", default=None,
                    help="folder with data_ellipse.mat + p_true_data.mat (+ p_models.mat), or an .npz with n, d, "
                         "qdot_pre, p_true (default: ../shared/data/mit-planar-impact)")
    fp.add_argument("--variant", default="tangential", choices=("poisson", "newton", "lcp", "tangential"))
    fp.add_argument("--restitution", default="power", choices=("constant", "power"))
    fp.add_argument("--mass", type=float, default=0.0364, help="object mass [kg] (MIT ellipse 0.0364)")
    fp.add_argument("--radius-of-gyration", type=float, default=0.0192, help="[m] (MIT ellipse 0.0192)")
    fp.add_argument("--holdout", type=float, default=0.3, help="fraction held out for scoring (0: fit on all)")
    fp.add_argument("--seed", type=int, default=0)
    fp.add_argument("--steps", type=int, default=1500, help="optimiser steps")
    fp.add_argument("--json", action="store_true", help="print JSON")
    fp.set_defaults(func=cmd_fit_impacts)
    add_fit_slides_parser(sub)
    add_plan_parser(sub)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    import jax

    jax.config.update("jax_enable_x64", True)
    if getattr(args, "list", False):
        for name, mod in load_experiments().items():
            print(f"{name}: thesis {getattr(mod, 'THESIS', '')}")
        return 0
    try:
        return args.func(args)
    except ValueError as exc:  # invalid physical parameters: a message, not a traceback
        print(f"tapjax {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
