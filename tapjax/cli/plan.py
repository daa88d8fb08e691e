"""``tapjax plan``: the next tap from a pose to a goal (:func:`tapjax.planner`; thesis
section 7.2), printed as the wanted initial twist and the striker command (contact,
normal, incidence, speed), or with ``--json`` as one object.

The set-up is the thesis's aluminium disk, formica and rod tapper
(:func:`tapjax.thesis_setup`) unless flags replace parts of it.  ``--kind`` is passed
to :func:`tapjax.planner` as it is (any kind the library implements), ``--option
NAME=VALUE`` passes further planner options.  ``--simulate`` executes the planned tap
with :func:`tapjax.tap` and prints where the body comes to rest;
``--check-double-impact`` simulates the striker after the impact
(:func:`tapjax.double_impact`).

Exit status: 0 a tap was planned (or the pose is already within the tolerance: ``done``),
3 the planner found no tap (``unreachable`` -- the reason is printed, e.g. beyond two
maximal taps -- or a solve did not converge), 2 bad input (the message names it).
"""

from __future__ import annotations

import json
import math
import sys

from .fit_slides import _assignment, _num

__all__ = ["add_parser", "cmd_plan", "plan_to_json"]


def add_parser(sub):
    pp = sub.add_parser("plan", help="the next tap from a pose to a goal (thesis section 7.2)",
                        description="Plan the next tap that moves the body from --pose towards --goal (world frame "
                                    "x [m], y [m], theta [rad, or deg with --degrees]).  Default set-up: the thesis's "
                                    "aluminium disk (48 mm, 245.5 g) on formica (mu 0.17, torque scale 3.64) struck by "
                                    "the 113.8 g rod tapper (e 0.86), central taps of 1.7-35 mm.  Exit status: 0 "
                                    "planned or done, 3 no tap (unreachable / not converged; the reason is printed), 2 "
                                    "bad input.")
    pp.add_argument("--pose", type=float, nargs=3, metavar=("X", "Y", "THETA"), default=(0.0, 0.0, 0.0),
                    help="the body's pose now (default 0 0 0)")
    pp.add_argument("--goal", type=float, nargs=3, metavar=("X", "Y", "THETA"), required=True, help="the goal pose")
    pp.add_argument("--degrees", action="store_true", help="THETA of --pose and --goal in degrees")
    pp.add_argument("--kind", default="exact-two-tap", help="planner kind, passed to tapjax.planner "
                    "(default exact-two-tap; see tapjax.PLANNER_KINDS)")
    pp.add_argument("--tolerance", type=float, nargs=2, metavar=("POSITION_M", "ANGLE_DEG"), default=(1e-3, 1.0),
                    help="done within this distance [m] and rotation [deg] of the goal (default 0.001 1)")
    pp.add_argument("--option", type=_assignment, action="append", metavar="NAME=VALUE",
                    help="a further planner option (number), e.g. candidates=64; repeatable")
    pp.add_argument("--no-table", action="store_true", help="plan with direct integration (table=False)")
    g = pp.add_argument_group("set-up (defaults: the thesis's, section 7.1)")
    g.add_argument("--shape", choices=("disk", "ring"), default="disk")
    g.add_argument("--radius", type=float, help="body radius [m] (thesis 0.048)")
    g.add_argument("--mass", type=float, help="body mass [kg] (thesis 0.2455)")
    g.add_argument("--mu", type=float, help="support friction (thesis 0.17)")
    g.add_argument("--torque-scale", type=float, help="friction torque scale (thesis 3.64)")
    g.add_argument("--e", type=float, help="restitution (thesis 0.86)")
    g.add_argument("--mu-r", type=float, help="striker-body friction (default 0.5)")
    g.add_argument("--striker-mass", type=float, help="rod striker mass [kg] (thesis 0.1138)")
    g.add_argument("--translation-range", type=float, nargs=2, metavar=("MIN_M", "MAX_M"),
                   help="the device's speed range given as the central-tap translations of this body [m] "
                        "(default: the thesis device's speeds, 0.0017-0.035 m on the thesis disk)")
    g.add_argument("--max-incidence", type=float, help="largest usable angle of incidence [deg] (default 90)")
    g.add_argument("--deceleration", type=float, default=0.0, help="striker deceleration k [m/s^2] (default 0)")
    pp.add_argument("--simulate", action="store_true", help="execute the tap with tapjax.tap: the predicted rest pose")
    pp.add_argument("--check-double-impact", action="store_true",
                    help="simulate the free striker after the impact: does it hit the body again?")
    pp.add_argument("--json", action="store_true", help="print JSON")
    pp.set_defaults(func=cmd_plan)
    # poses are numbers that may be negative and in exponent form (-8.5e-19): argparse's
    # own pattern takes "-1e-3" for an option
    pp._negative_number_matcher = _NegativeNumber()
    return pp


class _NegativeNumber:
    """argparse's negative-number test (``match``), for any float literal."""

    @staticmethod
    def match(text):
        if not text.startswith("-"):
            return False
        try:
            float(text)
        except ValueError:
            return False
        return True


def _setup(args):
    import tapjax as tj

    s = tj.thesis_setup(0.5 if args.mu_r is None else args.mu_r)
    body = s.body
    if args.radius is not None or args.mass is not None or args.shape != "disk":
        radius = float(body.boundary_radius) if args.radius is None else args.radius
        mass = float(body.mass) if args.mass is None else args.mass
        body = tj.disk(radius, mass) if args.shape == "disk" else tj.ring(radius, mass)
    surface = s.surface
    if args.mu is not None or args.torque_scale is not None:
        surface = tj.Surface(float(surface.mu) if args.mu is None else args.mu,
                             torque_scale=float(surface.torque_scale) if args.torque_scale is None
                             else args.torque_scale)
    model = s.contact_model if args.e is None else tj.ContactModel(s.contact_model.mu_r, args.e)
    striker = s.device.striker if args.striker_mass is None else tj.Striker.rod(args.striker_mass)
    if args.translation_range is None:  # the thesis device's speeds (its 1.7-35 mm on the thesis disk)
        speeds = [float(s.device.speed_min), float(s.device.speed_max)]
    else:
        lo, hi = args.translation_range
        for name, v in (("translation-range MIN", lo), ("translation-range MAX", hi)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"--{name} must be a finite translation > 0 m, got {v}")
        if lo >= hi:
            raise ValueError(f"--translation-range: MIN must be below MAX, got {lo} >= {hi}")
        speeds = [float(tj.speed_for_translation(body, surface, striker, model, d)) for d in (lo, hi)]
    extra = {}
    if args.max_incidence is not None:
        extra["max_incidence"] = math.radians(args.max_incidence)
    device = tj.Device(striker, speeds[0], speeds[1], deceleration=args.deceleration,
                       tip_radius=float(s.device.tip_radius), **extra)
    return body, surface, model, device


def _options(args):
    opts = {}
    for name, value in args.option or ():
        if name in opts:
            raise ValueError(f"--option: {name} given twice")
        if name in ("tolerance", "table"):
            raise ValueError(f"--option: set {name} with its own flag")
        opts[name] = int(value) if float(value).is_integer() and name in ("candidates",) else value
    opts["tolerance"] = (args.tolerance[0], math.radians(args.tolerance[1]))
    if args.no_table:
        opts["table"] = False
    return opts


def _reason(body, surface, device, model, pose, goal, tap):
    """Why no tap: the one-tap reason (:func:`tapjax.one_tap_reachable`) and the planner's status."""
    import jax.numpy as jnp

    import tapjax as tj

    d = jnp.asarray(goal) - jnp.asarray(pose)
    d = d.at[2].set(jnp.mod(d[2] + jnp.pi, 2 * jnp.pi) - jnp.pi)
    one = tj.one_tap_reachable(body, surface, device, model, d, theta0=pose[2])
    status = tj.RESULTS.name(int(tap.status))
    more = ("no feasible subgoal within the device's range" if status == "unreachable"
            else f"the planner's solve failed ({status})")
    return f"one tap: {one.why()}; more taps: {more}"


def plan_to_json(tap, pose, goal, kind, tolerance) -> dict:
    """The ``--json`` document of a planned :class:`tapjax.Tap`."""
    import tapjax as tj

    tw = [float(x) for x in tap.twist0]
    return {
        "kind": kind,
        "pose": {"x_m": pose[0], "y_m": pose[1], "theta_rad": pose[2]},
        "goal": {"x_m": goal[0], "y_m": goal[1], "theta_rad": goal[2]},
        "tolerance": {"position_m": tolerance[0], "angle_rad": tolerance[1]},
        "tap": {
            "twist0": {"vx_m_s": _num(tw[0]), "vy_m_s": _num(tw[1]), "omega_rad_s": _num(tw[2])},
            "contact_m": [_num(x) for x in tap.contact],
            "normal": [_num(x) for x in tap.normal],
            "incidence_rad": _num(tap.incidence),
            "incidence_deg": _num(math.degrees(float(tap.incidence))),
            "speed_m_s": _num(tap.speed),
            "done": bool(tap.done),
            "status": tj.RESULTS.name(int(tap.status)),
        },
    }


def cmd_plan(args) -> int:
    import jax.numpy as jnp

    import tapjax as tj

    conv = math.radians if args.degrees else float
    pose = [float(args.pose[0]), float(args.pose[1]), conv(args.pose[2])]
    goal = [float(args.goal[0]), float(args.goal[1]), conv(args.goal[2])]
    for name, p in (("pose", pose), ("goal", goal)):
        if not all(math.isfinite(v) for v in p):
            raise ValueError(f"--{name} must be three finite numbers (x [m], y [m], theta), got {p}")
    tol = args.tolerance
    if not (math.isfinite(tol[0]) and tol[0] > 0 and math.isfinite(tol[1]) and tol[1] > 0):
        raise ValueError(f"--tolerance must be a position [m] and an angle [deg], both > 0, got {list(tol)}")
    if args.kind not in tj.PLANNER_KINDS:  # before any compilation (tapjax.planner says the same)
        planned = getattr(tj, "PLANNED_KINDS", ())
        extra = f" ({args.kind!r} is not implemented yet)" if args.kind in planned else ""
        raise ValueError(f"--kind must be one of {tuple(tj.PLANNER_KINDS)}, got {args.kind!r}{extra}")
    opts = _options(args)
    body, surface, model, device = _setup(args)
    plan = tj.planner(args.kind, body, surface, device, model, **opts)
    tap = plan(jnp.asarray(pose), jnp.asarray(goal))
    out = plan_to_json(tap, pose, goal, args.kind, opts["tolerance"])
    ok = int(tap.status) == tj.RESULTS.converged
    planned = ok and not bool(tap.done)
    out["reason"] = None if ok else _reason(body, surface, device, model, pose, goal, tap)
    if planned and args.simulate:
        t = tj.tap(body, surface, device.striker, model, pose=jnp.asarray(pose), contact=tap.contact,
                   normal=tap.normal, speed=tap.speed, incidence=tap.incidence)
        fp = [float(x) for x in t.final_pose]
        out["predicted_pose"] = {"x_m": fp[0], "y_m": fp[1], "theta_rad": fp[2], "status": tj.RESULTS.name(
            int(t.status))}
    if planned and args.check_double_impact:
        di = tj.double_impact(body, surface, device, model, pose=jnp.asarray(pose), contact=tap.contact,
                              normal=tap.normal, speed=tap.speed, incidence=tap.incidence)
        out["double_impact"] = {"caught": bool(di.caught), "time_s": _num(di.time),
                                "status": tj.RESULTS.name(int(di.status))}
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        t = out["tap"]
        if t["done"]:
            print(f"done: the pose is within {tol[0]:g} m and {tol[1]:g} deg of the goal (no tap)")
        elif ok:
            w = t["twist0"]
            print(f"next tap ({args.kind}): twist0 = ({w['vx_m_s']:.6g} m/s, {w['vy_m_s']:.6g} m/s, "
                  f"{w['omega_rad_s']:.6g} rad/s), world frame")
            print(f"strike at contact ({t['contact_m'][0]:.6g}, {t['contact_m'][1]:.6g}) m, inward normal "
                  f"({t['normal'][0]:.6g}, {t['normal'][1]:.6g}) (body frame), incidence {t['incidence_deg']:.4g} deg, "
                  f"speed {t['speed_m_s']:.6g} m/s")
        print(f"status = {t['status']}, done = {t['done']}")
        if out["reason"]:
            print(f"no tap: {out['reason']}")
        if "predicted_pose" in out:
            p = out["predicted_pose"]
            print(f"predicted rest pose: ({p['x_m']:.6g} m, {p['y_m']:.6g} m, {p['theta_rad']:.6g} rad), "
                  f"{p['status']}")
        if "double_impact" in out:
            d = out["double_impact"]
            print(f"double impact: {d['caught']}" + (f" at {d['time_s']:.4g} s" if d["caught"] else "")
                  + f" ({d['status']})")
    if not ok:
        print(f"tapjax plan: no tap ({out['tap']['status']}): {out['reason']}", file=sys.stderr)
        return 3
    return 0
