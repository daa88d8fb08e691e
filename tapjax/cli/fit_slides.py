"""``tapjax fit-slides LOG``: fit the friction parameters to a logged set of tap trials
(:func:`tapjax.fit_slides` on :func:`tapjax.load_trials`; thesis Ch. 6), print the fit,
its identifiability and a per-trial table (or ``--json``), and with ``--plot DIR`` write
the figures of :mod:`tapjax.cli.figures`.

Exit status: 0 converged, 3 not converged (as ``fit-impacts``), 2 bad input (a malformed
log, an unknown parameter, ...: the message, naming the file / trial / column, on
stderr).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

__all__ = ["add_parser", "cmd_fit_slides", "exit_status", "fit_to_json"]

_DEFAULT_PARAMS = ("mu", "torque_scale")


def exit_status(fit) -> int:
    """The command's exit status for a fit: 0 when it converged, 3 when not."""
    return 0 if bool(fit.converged) else 3


def _assignment(text):
    """``NAME=VALUE`` -> ``(name, float)`` (argparse type)."""
    name, sep, value = text.partition("=")
    name = name.strip()
    try:
        v = float(value)
    except ValueError:
        v = None
    if not sep or not name or v is None:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE with a number, e.g. g=9.81; got {text!r}")
    return name, v


def _as_dict(pairs, flag):
    out = {}
    for k, v in pairs or ():
        if k in out:
            raise ValueError(f"{flag}: {k} given twice")
        out[k] = v
    return out


def _num(x):
    """A JSON-safe float (NaN and infinities -> null)."""
    x = float(x)
    return x if math.isfinite(x) else None


def fit_to_json(fit, trials, figures=None) -> dict:
    """The ``--json`` document of a fit (see ``tapjax fit-slides --help``)."""
    import tapjax as tj

    ident = fit.identifiability()
    corr = [[_num(c) for c in row] for row in fit.correlation]
    per_trial = []
    for i, tid in enumerate(fit.ids):
        tw = [float(x) for x in fit.twist0[i]]
        sd = [_num(x) for x in fit.twist0_stderr[i]]
        per_trial.append({
            "id": tid,
            "twist0": {"vx_m_s": _num(tw[0]), "vy_m_s": _num(tw[1]), "omega_rad_s": _num(tw[2])},
            "twist0_stderr": {"vx_m_s": sd[0], "vy_m_s": sd[1], "omega_rad_s": sd[2]},
            "speed0_m_s": _num(math.hypot(tw[0], tw[1])),
            "t_impact_s": _num(fit.t_impact[i]),
            "t_impact_stderr_s": _num(fit.t_impact_stderr[i]),
            "pose0": {"x_m": _num(fit.pose0[i, 0]), "y_m": _num(fit.pose0[i, 1]), "theta_rad": _num(fit.pose0[i, 2])},
            "rms_residual_m": _num(fit.residuals[tid]),
            "status": tj.RESULTS.name(fit.trial_status[tid]),
        })
    out = {
        "log": None if trials.path is None else str(trials.path),
        "method": fit.method,
        "mode": fit.mode,
        "params": list(fit.params),
        "values": {k: _num(v) for k, v in fit.values.items()},
        "stderr": {k: _num(v) for k, v in fit.stderr.items()},
        "correlation": corr,
        "known": {k: _num(v) for k, v in fit.known.items()},
        "sigma_m": _num(fit.sigma),
        "status": tj.RESULTS.name(fit.status),
        "converged": bool(fit.converged),
        "message": fit.message,
        "iterations": int(fit.iterations),
        "seconds": float(fit.seconds),
        "identifiability": {"rank": int(ident.rank), "condition": _num(ident.condition),
                            "determined": {k: bool(v) for k, v in ident.determined.items()},
                            "warnings": list(ident.warnings)},
        "trials": per_trial,
        "rejected": {str(k): str(v) for k, v in trials.rejected.items()},
    }
    if figures is not None:
        out["figures"] = [str(f) for f in figures]
    return out


def _report(fit, trials) -> str:
    import tapjax as tj

    lines = [fit.summary(), str(fit.identifiability()), ""]
    w = max([len("trial")] + [len(t) for t in fit.ids])
    lines.append(f"{'trial':>{w}}  {'|v0| [m/s]':>10}  {'omega0 [rad/s]':>14}  {'t_impact [s]':>12}  "
                 f"{'RMS [mm]':>9}  status")
    for i, tid in enumerate(fit.ids):
        v0 = math.hypot(float(fit.twist0[i, 0]), float(fit.twist0[i, 1]))
        rms = fit.residuals[tid]
        rms_s = f"{rms * 1e3:9.4f}" if math.isfinite(rms) else f"{'n/a':>9}"
        lines.append(f"{tid:>{w}}  {v0:10.5f}  {float(fit.twist0[i, 2]):14.5f}  {float(fit.t_impact[i]):12.6f}  "
                     f"{rms_s}  {tj.RESULTS.name(fit.trial_status[tid])}")
    for tid, why in trials.rejected.items():
        lines.append(f"rejected trial {tid}: {why}")
    return "\n".join(lines)


def cmd_fit_slides(args) -> int:
    import tapjax as tj

    params = tuple(args.params)
    unknown = [k for k in params if k not in tj.fitting.FIT_PARAMS]
    if unknown:
        raise ValueError(f"--params: unknown parameter(s) {', '.join(map(repr, unknown))}; choose from "
                         f"{', '.join(tj.fitting.FIT_PARAMS)}")
    known = _as_dict(args.known, "--known")
    initial = _as_dict(args.initial, "--initial")
    both = [k for k in known if k in params]
    if both:
        raise ValueError(f"--known {', '.join(both)}: also in --params (a parameter is either fitted or held fixed)")
    if args.max_iterations < 1:
        raise ValueError(f"--max-iterations must be >= 1, got {args.max_iterations}")
    try:
        trials = tj.load_trials(args.log)
    except ImportError as exc:  # .parquet without pandas / pyarrow
        print(f"tapjax fit-slides: error: {exc}", file=sys.stderr)
        return 2
    fit = tj.fit_slides(trials, params, mode=args.mode, method=args.method, known=known or None,
                        initial=initial or None, max_iterations=args.max_iterations,
                        progress=not (args.json or args.no_progress))
    figures = None
    if args.plot is not None:
        from .figures import fit_figures

        figures = fit_figures(fit, trials, args.plot)
    if args.json:
        print(json.dumps(fit_to_json(fit, trials, figures), indent=2))
    else:
        print(_report(fit, trials))
        for f in figures or ():
            print(f"wrote {f}")
    return exit_status(fit)


_EPILOG = """\
--json prints one object: log, method, mode, params, values {name: value}, stderr
{name: standard error}, correlation (P x P, order of params), known {name: value held
fixed}, sigma_m (residual standard deviation [m]), status (RESULTS name), converged,
message, iterations, seconds, identifiability {rank, condition, determined {name: bool},
warnings [...]}, trials [{id, twist0 {vx_m_s, vy_m_s, omega_rad_s}, twist0_stderr {...},
speed0_m_s, t_impact_s, t_impact_stderr_s, pose0 {x_m, y_m, theta_rad}, rms_residual_m,
status}], rejected {id: reason}, and with --plot figures [paths].  Numbers that are not
finite (e.g. the thesis method's error bars) are null.

--plot DIR writes velocity_profiles.png (measured first-difference speed and spin as dots,
the fitted model as lines; thesis Figs. 6.7-6.9, 6.13, 6.15), residuals.png (logged minus
fitted position per trial [mm]) and rms_residuals.png (per-trial RMS residual); more than
12 trials spread over velocity_profiles_1.png, _2.png, ... (residuals likewise).

Exit status: 0 converged, 3 not converged, 2 bad input."""


def add_parser(sub):
    """Register ``fit-slides`` on an argparse subparsers object."""
    p = sub.add_parser("fit-slides", help="fit mu, the torque scale (and e, mu_r, ...) to logged tap trials",
                       description="Fit the shared friction parameters to a tapjax-trials/1 log (thesis Ch. 6): "
                                   "tapjax.fit_slides on tapjax.load_trials.",
                       epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("log", help="the log: its .csv / .parquet table or its .json sidecar")
    p.add_argument("--params", nargs="+", default=list(_DEFAULT_PARAMS), metavar="NAME",
                   help="fitted parameters (tapjax.fitting.FIT_PARAMS: mu, torque_scale, e, mu_r, rim_fraction; "
                        "default: mu torque_scale)")
    p.add_argument("--method", choices=("trajectory", "thesis"), default="trajectory",
                   help="trajectory-level fit (default) or the thesis's procedure (section 6.1; a baseline)")
    p.add_argument("--mode", choices=("slide", "striker"), default=None,
                   help="free initial twists (slide) or twists from the striker tracks (striker); default: striker "
                        "when e or mu_r is fitted, else slide")
    p.add_argument("--known", nargs="+", type=_assignment, default=None, metavar="NAME=VALUE",
                   help="values held fixed, e.g. g=9.81 mu_r=0.2 (default: the log's surface entry, g = 9.81)")
    p.add_argument("--initial", nargs="+", type=_assignment, default=None, metavar="NAME=VALUE",
                   help="starting values of fitted parameters, e.g. mu=0.2 torque_scale=2")
    p.add_argument("--max-iterations", type=int, default=60, help="Levenberg-Marquardt iterations (default 60)")
    p.add_argument("--plot", metavar="DIR", default=None, help="write the figures (PNG) to DIR")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print JSON (no progress bar)")
    p.set_defaults(func=cmd_fit_slides)
    return p
