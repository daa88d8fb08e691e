r"""Trajectory-level fits of the friction parameters to logged tap trials (layer 4; thesis
Ch. 6, §6.3-6.4).

The model of a trial
--------------------
The object rests at ``pose0 = (x0, y0, theta0)`` (world frame) until the impact at an
unknown time ``t0`` that lies between samples; from then on it slides with the initial
world-frame twist ``twist0`` under the surface's Coulomb friction
(:func:`tapjax.slide_trajectory`'s motion, evaluated at the logged sample times
``t - t0``).  Two ways to get ``twist0``:

* ``mode="slide"`` -- ``twist0`` is a free per-trial unknown (3 numbers);
* ``mode="striker"`` -- the striker's tracked point moves at a constant world velocity
  ``v_s`` over a short window before the impact (``p_s(t) = p_c + v_s (t - t0)``), the
  sidecar's body-frame ``contact`` and ``normal`` locate the hit, and
  :func:`tapjax.strike` (the contact model's ``e``, ``mu_r``) gives ``twist0``; the
  striker's samples in that window are fitted too.

Per trial the unknowns are ``pose0, twist0, t0`` (slide mode, 7) or ``pose0, t0, v_s,
p_c`` (striker mode, 8); the shared ones are named by ``params`` (``mu``,
``torque_scale``, ``e``, ``mu_r``, ``rim_fraction`` -- the last the fraction of the
normal load on the rim of an axisymmetric body, :class:`tapjax.RadialSupport`, between a
uniform disk (0) and a thin ring (1)).

Residuals are *positions*, never differentiated velocities: the world positions of the
markers (marker-form logs), or ``(x, y, L theta)`` with ``L`` the body's radius of
gyration (pose form), against the logged ones at every sample; and the striker point in
striker mode.

The solver
----------
Levenberg-Marquardt on ``jacfwd`` Jacobians (the slides' adaptive integrations are
differentiated in forward mode, one tangent per unknown of a trial plus the shared
ones).  The normal equations have the arrow structure of a bundle adjustment -- each
trial's unknowns couple only to the shared parameters -- and are solved by the Schur
complement (cost linear in the number of trials).  A step is accepted when it lowers the
cost with every slide converged and the parameters valid; the fit *converges* when an
accepted step lowers the cost by less than ``ftol`` (relative) and changes no
parameter by more than ``xtol`` of its scale, when the scaled gradient is below
``gtol``, or -- statistically -- when a step changes ``chi^2 = RSS / sigma^2`` by less
than ``chi2_tol`` and every shared parameter by less than 1e-3 of its standard error (an
impact time whose optimum sits at a sample instant, where the cost has a kink, may then
still dither within its own error bar).  Otherwise the status says why (``max_steps``: iterations exhausted;
``not_converged``: no step lowers the cost; ``nonfinite``).

Error bars
----------
``sigma^2 = RSS / (n_residuals - n_unknowns)``, and the covariance of the shared
parameters is ``sigma^2 S^{-1}`` with ``S`` the Schur complement of ``J^T J`` (the
Gauss-Newton Hessian with the per-trial unknowns marginalised); the per-trial unknowns'
covariances follow from the same blocks.  ``fisher = S / sigma^2`` is the Fisher
information of the shared parameters; :meth:`SlideFit.identifiability` reports its rank,
condition (of the correlation form) and the weakest combination, and warns (e.g. pure
translations fix ``mu`` but not ``torque_scale``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
import warnings

import jax
import jax.numpy as jnp
import numpy as np

from .._core.safe_math import safe_norm
from .._core.status import RESULTS
from .._geometry.axisymmetric import RadialSupport
from .._geometry.body import check_body
from .._impact.contact_model import ContactModel
from .._impact.strike import strike
from .._sliding.integrator import SlideOptions
from .._sliding.surface import Surface
from .._sliding.trajectory import poses_at
from .fit_result import Identifiability, SlideFit
from .thesis_fit import thesis_fit
from .trials import TrialSet

__all__ = ["SlideFit", "Identifiability", "fit_slides", "compare_fits", "FIT_PARAMS", "FIT_METHODS"]

FIT_PARAMS = ("mu", "torque_scale", "e", "mu_r", "rim_fraction")
FIT_METHODS = ("trajectory", "thesis")
_STRIKER_PARAMS = ("e", "mu_r")
# valid ranges of the shared parameters (open/closed as the physics needs)
_RANGES = {"mu": (0.0, math.inf), "torque_scale": (0.0, math.inf), "e": (0.0, 1.0), "mu_r": (0.0, math.inf),
           "rim_fraction": (0.0, 1.0)}
_DEFAULT_START = {"mu": 0.3, "torque_scale": 1.0, "e": 0.5, "mu_r": 0.2, "rim_fraction": 0.2}
_LOCAL_NAMES = {"slide": ("x0", "y0", "theta0", "vx0", "vy0", "omega0", "t_impact"),
                "striker": ("x0", "y0", "theta0", "t_impact", "striker_vx", "striker_vy", "striker_x0",
                            "striker_y0")}


# ----------------------------------------------------------------------------- data

@dataclasses.dataclass(frozen=True)
class _Data:
    t: np.ndarray  # (N, K) sample times (padding repeats the last)
    obs: np.ndarray  # (N, K, C) observed coordinates [m]
    mask: np.ndarray  # (N, K) 1 for real samples
    s_obs: np.ndarray  # (N, K, 2) striker samples (zeros where unused)
    s_mask: np.ndarray  # (N, K) 1 for striker samples in the fitted window
    contact: np.ndarray  # (N, 2)
    normal: np.ndarray  # (N, 2)


def _coordinates(trial, markers, length):
    """The logged coordinates a trial is fitted to: marker positions or scaled poses."""
    if markers is not None and trial.markers is not None:
        return trial.markers.reshape(trial.num_samples, -1)
    p = trial.pose
    return np.stack([p[:, 0], p[:, 1], length * p[:, 2]], axis=-1)


def _predicted(pose, markers, length):
    """(K, C) predicted coordinates from (K, 3) world poses."""
    if markers is None:
        return jnp.stack([pose[:, 0], pose[:, 1], length * pose[:, 2]], axis=-1)
    c, s = jnp.cos(pose[:, 2])[:, None], jnp.sin(pose[:, 2])[:, None]
    mx, my = markers[None, :, 0], markers[None, :, 1]
    wx = pose[:, 0:1] + c * mx - s * my
    wy = pose[:, 1:2] + s * mx + c * my
    return jnp.stack([wx, wy], axis=-1).reshape(pose.shape[0], -1)


def _onset(trial, noise):
    """Index of the last rest sample before the motion starts (from positions)."""
    p = trial.pose
    ref = p[0]
    d = np.hypot(p[:, 0] - ref[0], p[:, 1] - ref[1])
    thr = max(6.0 * noise, 2e-4)
    moving = np.nonzero(d > thr)[0]
    if moving.size == 0:
        return None
    return max(int(moving[0]) - 1, 0)


_MAX_NODES = 1025  # the largest node buffer the fit grows to (a step needing more is rejected)
_CHUNK_STEP = 8  # trials per compiled evaluation: rounded up to a multiple of this (padding discarded)
_K_STEP = 64  # sample axis padded to a multiple of this


def _pad_chunk(data, c, _CHUNK):
    """The trials ``c`` of ``data``, padded to ``_CHUNK`` with copies of the last one."""
    n = c.stop - c.start

    def pad(x):
        x = x[c]
        return jnp.concatenate([x, jnp.repeat(x[-1:], _CHUNK - n, axis=0)]) if n < _CHUNK else x

    return jax.tree_util.tree_map(pad, data)


def _line_fit(t, x):
    A = np.stack([np.ones_like(t), t], axis=-1)
    coef, *_ = np.linalg.lstsq(A, x, rcond=None)
    return coef  # (2, ...) intercept, slope


# ----------------------------------------------------------------------------- model

def _make_model(params, mode, body, known, striker, law, opts, nodes, twists=False):
    """``model(p, q, t, contact, normal) -> (pose (K, 3), twist (K, 3), twist0, striker
    point (K, 2), status)``: one trial's world-frame motion at the times ``t``."""
    index = {k: i for i, k in enumerate(params)}

    def value(p, name):
        return p[index[name]] if name in index else known[name]

    def model(p, q, t, contact, normal):
        surface = Surface(value(p, "mu"), known["g"], value(p, "torque_scale"))
        b = body
        if "rim_fraction" in index:
            w = p[index["rim_fraction"]]
            b = RadialSupport(body.extent, body.mass, jnp.stack([1.0 - w, w]), body.inertia)
        pose0 = q[:3]
        if mode == "slide":
            twist0, t0 = q[3:6], q[6]
            status0 = jnp.asarray(RESULTS.converged)
            s_pt = jnp.zeros((t.shape[0], 2), q.dtype)
        else:
            t0, vs, pc = q[3], q[4:6], q[6:8]
            cm = ContactModel(value(p, "mu_r"), value(p, "e"), law)
            n_w = jnp.stack([jnp.cos(q[2]) * normal[0] - jnp.sin(q[2]) * normal[1],
                             jnp.sin(q[2]) * normal[0] + jnp.cos(q[2]) * normal[1]])
            speed = safe_norm(vs)
            incidence = jnp.arctan2(n_w[0] * vs[1] - n_w[1] * vs[0], jnp.dot(n_w, vs))
            hit = strike(b, striker, contact=contact, normal=normal, speed=speed, incidence=incidence,
                         contact_model=cm, pose=pose0)
            twist0, status0 = hit.twist, hit.status
            s_pt = pc[None, :] + vs[None, :] * (t - t0)[:, None]
        rel, tw, nd = poses_at(b, surface, twist0, pose0[2], t - t0, opts, nodes, reverse=False, twists=twists)
        pose = jnp.concatenate([pose0[None, :2] + rel[:, :2], rel[:, 2:]], axis=-1)
        status = jnp.where(status0 != RESULTS.converged, status0, nd.status)
        return pose, tw, twist0, s_pt, status

    return model


def _make_residual(params, mode, body, known, markers, length, striker, law, opts, nodes):
    """``residual(p, q, data_i) -> (r (R,), status, twist0)`` of one trial."""
    model = _make_model(params, mode, body, known, striker, law, opts, nodes)

    def residual(p, q, t, obs, mask, s_obs, s_mask, contact, normal):
        pose, _, twist0, s_pt, status = model(p, q, t, contact, normal)
        r = ((_predicted(pose, markers, length) - obs) * mask[:, None]).reshape(-1)
        if mode == "striker":
            r = jnp.concatenate([r, ((s_pt - s_obs) * s_mask[:, None]).reshape(-1)])
        return r, status, twist0

    return residual


@functools.lru_cache(maxsize=32)
def _compiled_model(key):
    """Jitted, trial-vmapped :func:`_make_model` (for predictions and plots)."""
    params, mode, law, nodes = key

    def run(p, q, t, contact, normal, body, known, striker, opts):
        model = _make_model(params, mode, body, known, striker, law, opts, nodes, twists=True)
        return jax.vmap(lambda qi, ti, ci, ni: model(p, qi, ti, ci, ni))(q, t, contact, normal)

    return jax.jit(run)


@functools.lru_cache(maxsize=32)
def _compiled(key):
    """One jitted ``evaluate(p, q, data, body, known, markers, striker, opts)`` per
    static configuration (reused across fits: new data or values do not recompile)."""
    params, mode, law, nodes, has_markers = key

    def evaluate(p, q, data, body, known, markers, length, striker, opts):
        res = _make_residual(params, mode, body, known, markers if has_markers else None, length, striker, law,
                             opts, nodes)

        def one(qi, *d):
            def f(p_, q_):
                r, st, tw = res(p_, q_, *d)
                return r, (r, st, tw)

            (ja, jb), (r, st, tw) = jax.jacfwd(f, argnums=(0, 1), has_aux=True)(p, qi)
            return r, st, tw, ja, jb

        return jax.vmap(one)(q, data.t, data.obs, data.mask, data.s_obs, data.s_mask, data.contact, data.normal)

    return jax.jit(evaluate)


jax.tree_util.register_dataclass(_Data, data_fields=["t", "obs", "mask", "s_obs", "s_mask", "contact", "normal"],
                                 meta_fields=[])


def _schur_solve(r, A, B, lam):
    """Damped Gauss-Newton step of the arrow-structured normal equations.

    r (N, R), A (N, R, P), B (N, R, Q); Marquardt damping ``lam * diag(J^T J)`` (the
    diagonal floored at 1e-12 of its largest entry, so a parameter the data do not see
    gets a zero step instead of a singular system).  Returns (dp (P,), dq (N, Q), the
    predicted decrease of the cost)."""
    U = np.einsum("nri,nrj->nij", B, B)
    W = np.einsum("nri,nrj->nij", B, A)
    V = np.einsum("nri,nrj->ij", A, A)
    gq = np.einsum("nri,nr->ni", B, r)
    gp = np.einsum("nri,nr->i", A, r)
    du = np.einsum("nii->ni", U)
    du = np.maximum(du, 1e-12 * np.max(du, axis=1, keepdims=True) + 1e-300)
    dv = np.diag(V)
    dv = np.maximum(dv, 1e-12 * (np.max(dv, initial=0.0)) + 1e-300)
    Ud = U + lam * du[:, :, None] * np.eye(U.shape[1])
    Vd = V + lam * np.diag(dv)
    Uinv = np.linalg.inv(Ud)
    UW = np.einsum("nij,njk->nik", Uinv, W)
    Ug = np.einsum("nij,nj->ni", Uinv, gq)
    S = Vd - np.einsum("nji,njk->ik", W, UW)
    rhs = gp - np.einsum("nji,nj->i", W, Ug)
    dp = -np.linalg.solve(S, rhs) if S.size else np.zeros(0)
    dq = -(Ug + np.einsum("nij,j->ni", UW, dp))
    # the decrease of the cost the linear model predicts for this step
    Jd = np.einsum("nri,i->nr", A, dp) + np.einsum("nri,ni->nr", B, dq)
    pred = -float(np.sum(Jd * r)) - 0.5 * float(np.sum(Jd * Jd))
    return dp, dq, pred


def _covariances(A, B, sigma2, p):
    """Marginal covariance of the shared parameters, per-trial local covariances and the
    Fisher information of the shared ones.

    The Schur complement ``S`` is inverted in the parameters' relative scale (``D S D``,
    ``D = diag(|p|)``); directions with an eigenvalue below ``1e-13`` of the largest are
    *not informed by the data*: the parameters they involve get infinite variance (a
    pseudo-inverse would report them as perfectly known)."""
    U = np.einsum("nri,nrj->nij", B, B)
    W = np.einsum("nri,nrj->nij", B, A)
    V = np.einsum("nri,nrj->ij", A, A)
    Uinv = np.linalg.pinv(U, hermitian=True)
    UW = np.einsum("nij,njk->nik", Uinv, W)
    S = V - np.einsum("nji,njk->ik", W, UW)
    S = 0.5 * (S + S.T)
    P = S.shape[0]
    Sinv = np.zeros((P, P))
    if P:
        d = np.where(np.abs(p) > 0, np.abs(p), 1.0)
        Ss = S * np.outer(d, d)
        ev, vec = np.linalg.eigh(Ss)
        top = max(float(ev.max()), 1e-300)
        ok = ev > 1e-13 * top
        Sinv_s = (vec[:, ok] / ev[ok]) @ vec[:, ok].T
        Sinv = Sinv_s * np.outer(d, d)
        null = np.any(np.abs(vec[:, ~ok]) > 1e-8, axis=1) if np.any(~ok) else np.zeros(P, bool)
        Sinv[null, :] = np.nan
        Sinv[:, null] = np.nan
        Sinv[null, null] = np.inf
    cov_p = sigma2 * Sinv
    Sz = np.where(np.isfinite(Sinv), Sinv, 0.0)
    cov_q = sigma2 * (Uinv + np.einsum("nij,jk,nlk->nil", UW, Sz, UW))
    fisher = S / sigma2 if sigma2 > 0 else S * np.inf
    return cov_p, cov_q, fisher


# ----------------------------------------------------------------------------- the fit

def _check_params(params, mode, body):
    if isinstance(params, str):
        params = (params,)
    params = tuple(params)
    for k in params:
        if k not in FIT_PARAMS:
            raise ValueError(f"params: unknown parameter {k!r}; allowed: {', '.join(FIT_PARAMS)}")
    if len(set(params)) != len(params):
        raise ValueError(f"params: each parameter once, got {params}")
    if mode == "slide" and any(k in _STRIKER_PARAMS for k in params):
        raise ValueError(f"params {params}: 'e' and 'mu_r' need the striker (mode='striker', striker tracks and "
                         "the sidecar's striker, contact and normal)")
    if "rim_fraction" in params and not body.is_axisymmetric:
        raise ValueError(f"params: 'rim_fraction' needs an axisymmetric body (disk, ring, annulus), got "
                         f"{type(body).__name__}")
    return params


def fit_slides(trials: TrialSet, params=("mu", "torque_scale"), *, body=None, mode=None, method="trajectory",
               initial=None, known=None, law="poisson", striker=None, noise=None, striker_window=0.03,
               rtol=1e-8, max_steps=128, max_iterations=60, ftol=1e-10, xtol=1e-7, gtol=1e-10, chi2_tol=0.1,
               chunk=None, progress=False, throw=False) -> SlideFit:
    """Fit the shared friction parameters ``params`` to logged trials (see the module
    docstring for the model, the solver and the error bars).

    Parameters
    ----------
    trials : a :class:`TrialSet` (:func:`tapjax.load_trials`, :func:`tapjax.simulate_trials`).
    params : names among :data:`FIT_PARAMS` (``"mu"``, ``"torque_scale"``, ``"e"``,
        ``"mu_r"``, ``"rim_fraction"``).
    body : the body (default: the log's).  ``mode``: ``"slide"`` (free initial twists)
        or ``"striker"`` (impact from the striker tracks); default ``"striker"`` when
        ``e`` or ``mu_r`` is fitted.  ``method``: ``"trajectory"`` (this fit) or
        ``"thesis"`` (the thesis's procedure, §6.1: μ from lines fitted to
        first-difference speed profiles of pure translations, initial velocities as
        their maxima, the torque scale by the displacement metric; a baseline).
    initial : ``{name: start value}`` of shared parameters (default: the thesis
        procedure's μ, torque scale 1, e 0.5, mu_r 0.2, rim fraction 0.2).
    known : ``{name: value}`` of parameters held fixed (``g``, and any of
        :data:`FIT_PARAMS` not fitted); default from the log's ``surface`` entry, then
        ``g = 9.81``, ``torque_scale = 1``, ``rim_fraction = 0``.
    law : the collision law of the striker's contact model; ``striker``: a
        :class:`tapjax.Striker` (default: the log's).
    noise : the position noise [m] used to detect the motion onset (default: estimated
        from the rest samples before it).  ``striker_window`` [s]: how long before the
        impact the striker is taken to move uniformly.
    rtol, max_steps : of the slides; ``max_steps`` sizes the buffer of integration
        nodes kept per slide (static); when a slide at the starting values needs more,
        the buffer doubles (and the evaluation recompiles) up to 1024 nodes; later, a
        step whose slides need more is rejected like one that raises the cost.
    max_iterations, ftol, xtol, gtol, chi2_tol : Levenberg-Marquardt stopping rules
        (see the module docstring).
    chunk : trials per compiled evaluation (static; the last chunk is padded with
        discarded copies); default: all trials in one chunk, their number rounded up to a
        multiple of 8 (wide batches run fastest; a refit of up to 8 trials, or of as many
        after rounding, reuses the compiled program -- the sample axis is padded to a
        multiple of 64 for the same reason).  Results do not depend on it.
    progress : a progress bar (``tqdm``) over the iterations.  ``throw``: raise when
        not converged.

    Returns
    -------
    :class:`SlideFit`.  Host-level (not under ``jit``); the compiled evaluation is cached
    per configuration (params, mode, law, buffer sizes), so refits with new data or
    starting values do not recompile.  A trial that cannot be used raises a
    ``ValueError`` naming it (no motion, too few samples, no striker track in striker
    mode); nothing is dropped silently.
    """
    t_start = time.perf_counter()
    if not isinstance(trials, TrialSet):
        raise TypeError(f"trials must be a tapjax TrialSet (tapjax.load_trials / simulate_trials), got "
                        f"{type(trials).__name__}")
    if len(trials) == 0:
        raise ValueError("trials: no usable trials" + (f" (rejected: {trials.rejected})" if trials.rejected else ""))
    body = trials.body if body is None else body
    if body is None:
        raise ValueError("body: the log has no body in its sidecar; pass body=")
    check_body(body)
    if method not in FIT_METHODS:
        raise ValueError(f"method must be one of {FIT_METHODS}, got {method!r}")
    if isinstance(params, str):
        params = (params,)
    if mode is None:
        mode = "striker" if any(k in _STRIKER_PARAMS for k in params) else "slide"
    if mode not in ("slide", "striker"):
        raise ValueError(f"mode must be 'slide' or 'striker', got {mode!r}")
    params = _check_params(params, mode, body)
    known = _known_values(trials, known, params)
    if method == "thesis":
        return thesis_fit(trials, params, body, known, mode, striker if striker is not None else trials.striker,
                          t_start)
    if mode == "striker":
        striker = trials.striker if striker is None else striker
        if striker is None:
            raise ValueError("striker: mode='striker' needs the striker (the sidecar's 'striker' entry or striker=)")
        for k in _STRIKER_PARAMS:
            if k not in params and k not in known:
                raise ValueError(f"known: mode='striker' needs {k}: fit it (params=(..., {k!r})) or hold it fixed "
                                 f"(known={{{k!r}: value}}; the thesis takes mu_r ~ 0.15-0.2, section 6.1.2)")
    markers = trials.marker_geometry
    use_markers = markers is not None and all(tr.markers is not None for tr in trials)
    length = float(body.radius_of_gyration)
    data, q0, p_start, noise = _prepare(trials, body, params, mode, initial, known, use_markers, length, noise,
                                        striker_window)
    law_key = law
    # the node buffer grows (doubling, recompiling) when a slide needs more steps
    buf = {"nodes": int(max_steps) + 1}

    def program():
        n = buf["nodes"]
        return _compiled((params, mode, law_key, n, use_markers)), SlideOptions(rtol, 4 * n, 18.0), n
    known_j = {k: jnp.asarray(v, jnp.result_type(float)) for k, v in known.items()}
    mk = jnp.asarray(markers if use_markers else np.zeros((1, 2)), jnp.result_type(float))
    st_j = striker if mode == "striker" else None
    data_j = jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.result_type(float)), data)

    N = len(trials)
    _CHUNK = -(-N // _CHUNK_STEP) * _CHUNK_STEP if chunk is None else int(chunk)
    chunks = [slice(i, min(i + _CHUNK, N)) for i in range(0, N, _CHUNK)]
    data_c = [_pad_chunk(data_j, c, _CHUNK) for c in chunks]

    def evaluate(p, q, grow=False):
        # fixed-size chunks of trials: one compiled program serves every number of trials
        while True:
            ev, opts, n = program()
            outs = []
            for c, d in zip(chunks, data_c):
                qc = np.concatenate([q[c], np.repeat(q[c.stop - 1:c.stop], _CHUNK - (c.stop - c.start), axis=0)])
                o = ev(jnp.asarray(p), jnp.asarray(qc), d, body, known_j, mk, length, st_j, opts)
                outs.append([np.asarray(x)[: c.stop - c.start] for x in o])
            out = tuple(np.concatenate(parts) for parts in zip(*outs))
            if grow and np.any(out[1] == RESULTS.max_steps) and n < _MAX_NODES:
                buf["nodes"] = 2 * n - 1
                continue
            return out

    def valid(p):
        return all(_RANGES[k][0] <= v <= _RANGES[k][1] and (k not in ("mu", "torque_scale") or v > 0)
                   for k, v in zip(params, p))

    p, q = np.asarray(p_start, float), np.asarray(q0, float)
    r, st, tw, A, B = evaluate(p, q, grow=True)
    if not np.all(np.isfinite(r)) or np.any(st != RESULTS.converged):
        bad = [trials.ids[i] for i in np.nonzero((st != RESULTS.converged) | ~np.all(np.isfinite(r), axis=1))[0]]
        names = sorted({RESULTS.name(int(c)) for c in st})
        raise ValueError(f"initial: the simulation fails at the starting values for trials {bad} "
                         f"(status {names}); pass initial= closer to the data")
    cost = 0.5 * float(np.sum(r * r))
    n_res = int(np.sum(data.mask)) * data.obs.shape[-1] + int(np.sum(data.s_mask)) * 2
    n_unk = len(params) + q.size
    p_scale = np.maximum(np.abs(p), 1e-3)
    q_scale = _local_scales(q, mode, length)
    lam, nu, status, message, it, small = 1e-3, 2.0, RESULTS.max_steps, "iteration limit reached", 0, 0
    bar = _progress(progress, max_iterations)
    for it in range(1, max_iterations + 1):
        gp = np.einsum("nri,nr->i", A, r)
        gq = np.einsum("nri,nr->ni", B, r)
        gscaled = max(np.max(np.abs(gp * p_scale), initial=0.0), np.max(np.abs(gq * q_scale), initial=0.0))
        if gscaled <= gtol * 2.0 * cost:
            status, message = RESULTS.converged, "gradient below gtol"
            break
        accepted = False
        sigma2_hat = 2.0 * cost / max(n_res - n_unk, 1)
        for attempt in range(30):
            dp, dq, pred = _schur_solve(r, A, B, lam)
            if attempt == 0:
                pred_first = pred
            p_new, q_new = p + dp, q + dq
            if valid(p_new):
                r_n, st_n, tw_n, A_n, B_n = evaluate(p_new, q_new)
                cost_n = 0.5 * float(np.sum(r_n * r_n))
                if np.isfinite(cost_n) and np.all(st_n == RESULTS.converged) and cost_n < cost:
                    accepted = True
                    break
            lam *= nu  # Nielsen's update: grow faster after each rejection
            nu *= 2.0
            if lam > 1e16:
                break
        if not accepted:
            if 2.0 * pred_first / sigma2_hat < chi2_tol:
                # at the optimum to the model's resolution: the remaining predicted decrease
                # is statistically nil (and below the integration's accuracy)
                status, message = RESULTS.converged, (f"at the optimum: the predicted chi^2 decrease "
                                                      f"({2.0 * pred_first / sigma2_hat:.2g}) is below chi2_tol")
            else:
                status, message = RESULTS.not_converged, ("no step lowers the cost (Levenberg-Marquardt damping "
                                                          "exhausted)")
            break
        step = max(np.max(np.abs(dp) / p_scale, initial=0.0), np.max(np.abs(dq) / q_scale, initial=0.0))
        decrease = (cost - cost_n) / max(cost, 1e-300)
        cost_prev = cost
        p, q, r, st, tw, A, B, cost = p_new, q_new, r_n, st_n, tw_n, A_n, B_n, cost_n
        rho = (cost_prev - cost) / max(pred, 1e-300)  # actual over predicted decrease
        lam = max(lam * max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3), 1e-12)
        nu = 2.0
        if bar is not None:
            bar.update(1)
            bar.set_postfix(cost=f"{cost:.4g}")
        if decrease <= ftol and step <= xtol or decrease <= ftol * 1e-3:
            status, message = RESULTS.converged, "relative cost decrease below ftol and step below xtol"
            break
        # statistically converged: the step changes chi^2 by less than chi2_tol and moves
        # every shared parameter by less than 1e-3 of its standard error (a per-trial
        # impact time may still dither at a sample instant, where the cost has a kink)
        sigma2_hat = 2.0 * cost / max(n_res - n_unk, 1)
        dchi2 = 2.0 * (cost_prev - cost) / sigma2_hat
        small = small + 1 if dchi2 < chi2_tol else 0
        if small:
            sd = np.sqrt(np.abs(np.diag(_covariances(A, B, sigma2_hat, p)[0])))
            if np.all(np.abs(dp) <= 1e-3 * sd):
                status, message = RESULTS.converged, (f"chi^2 changes by < {chi2_tol:g} and the shared parameters by "
                                                      "< 1e-3 standard errors per step")
                break
            if small >= 3:
                # three steps in a row that change chi^2 by less than chi2_tol: the data no
                # longer distinguish the values (a poorly determined parameter drifting along
                # a flat valley); its error bar says how little it is known
                status, message = RESULTS.converged, (f"chi^2 changed by < {chi2_tol:g} in three successive steps (a "
                                                      "parameter may be poorly determined: see identifiability())")
                break
    if bar is not None:
        bar.close()
    if not np.isfinite(cost):
        status, message = RESULTS.nonfinite, "non-finite cost"
    sigma2 = 2.0 * cost / max(n_res - n_unk, 1)
    cov_p, cov_q, fisher = _covariances(A, B, sigma2, p)
    if throw and status != RESULTS.converged:
        raise RuntimeError(f"fit_slides did not converge: {RESULTS.name(status)} ({message})")
    _, opts, nodes = program()
    run = _compiled_model((params, mode, law_key, nodes))
    p_fit, q_fit = jnp.asarray(p), jnp.asarray(q)

    def predict(times=None):
        """``{trial id: (times (K,), poses (K, 3), twists (K, 3))}`` of the fitted model,
        world frame, at ``times`` (one array for every trial, or ``{id: array}``; default
        the logged sample times)."""
        if times is None:
            tl = [tr.t for tr in trials]
        elif isinstance(times, dict):
            tl = [np.asarray(times[tid], float) for tid in trials.ids]
        else:
            tl = [np.asarray(times, float)] * len(trials)
        K = -(-max(x.shape[0] for x in tl) // _K_STEP) * _K_STEP
        tt = np.stack([np.concatenate([x, np.full(K - x.shape[0], x[-1])]) for x in tl])
        poses, twists = [], []
        for c in chunks:
            n = c.stop - c.start
            sel = np.r_[np.arange(c.start, c.stop), np.full(_CHUNK - n, c.stop - 1)]
            out = run(p_fit, q_fit[sel], jnp.asarray(tt[sel]), data_j.contact[sel], data_j.normal[sel], body, known_j,
                      st_j, opts)
            poses.append(np.asarray(out[0])[:n])
            twists.append(np.asarray(out[1])[:n])
        pose, twist = np.concatenate(poses), np.concatenate(twists)
        return {tid: (tl[i], pose[i, : tl[i].shape[0]], twist[i, : tl[i].shape[0]])
                for i, tid in enumerate(trials.ids)}

    fit = _result(trials, params, p, q, cov_p, cov_q, fisher, r, st, tw, data, sigma2, cost, status, message, it,
                  t_start, method, mode, known, length)
    return dataclasses.replace(fit, predict=predict, evaluate=evaluate)


def _progress(progress, total):
    if not progress:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover
        warnings.warn("progress=True needs tqdm (pip install tapjax[progress]); continuing without", stacklevel=3)
        return None
    return tqdm(total=total, desc="fit_slides", unit="it")


def _known_values(trials, known, params):
    out = {"g": 9.81, "torque_scale": 1.0, "rim_fraction": 0.0}
    for k, v in (trials.surface_spec or {}).items():
        if k in ("mu", "g", "torque_scale"):
            out[k] = float(v)
    spec = trials.striker_spec or {}
    for k in ("e", "mu_r"):
        if k in spec:
            out[k] = float(spec[k])
    for k, v in (known or {}).items():
        if k not in FIT_PARAMS + ("g",):
            raise ValueError(f"known: unknown parameter {k!r}; allowed: g, {', '.join(FIT_PARAMS)}")
        if not np.isfinite(v):
            raise ValueError(f"known: {k} must be finite, got {v}")
        out[k] = float(v)
    if not out["g"] > 0:
        raise ValueError(f"known: g must be > 0, got {out['g']}")
    for k in params:
        out.pop(k, None)
    return out


def _local_scales(q, mode, length):
    N = q.shape[0]
    if mode == "slide":
        s = [1e-3, 1e-3, 1e-3 / length, 1e-3, 1e-3, 1e-2, 1e-4]
    else:
        s = [1e-3, 1e-3, 1e-3 / length, 1e-4, 1e-3, 1e-3, 1e-3, 1e-3]
    return np.broadcast_to(np.asarray(s), (N, len(s))).copy()


def _prepare(trials, body, params, mode, initial, known, use_markers, length, noise, striker_window):
    from .thesis_procedure import thesis_estimates

    N = len(trials)
    K = -(-max(tr.num_samples for tr in trials) // _K_STEP) * _K_STEP  # padded: fewer recompilations
    if noise is None:
        noise = _estimate_noise(trials)
    est = thesis_estimates(trials, length=length)
    C = trials.marker_geometry.size if use_markers else 3
    t = np.zeros((N, K))
    obs = np.zeros((N, K, C))
    mask = np.zeros((N, K))
    s_obs = np.zeros((N, K, 2))
    s_mask = np.zeros((N, K))
    contact = np.zeros((N, 2))
    normal = np.tile([1.0, 0.0], (N, 1))
    Q = len(_LOCAL_NAMES[mode])
    q0 = np.zeros((N, Q))
    for i, tr in enumerate(trials):
        k = tr.num_samples
        t[i, :k], t[i, k:] = tr.t, tr.t[-1]
        c = _coordinates(tr, trials.marker_geometry if use_markers else None, length)
        obs[i, :k], obs[i, k:] = c, c[-1]
        mask[i, :k] = 1.0
        j = _onset(tr, noise)
        if j is None:
            raise ValueError(f"trial {tr.id!r}: no motion detected (displacement below {max(6 * noise, 2e-4):.2g} m)")
        if j < 1:
            raise ValueError(f"trial {tr.id!r}: moving from its first sample; the fit needs rest samples before the "
                             "impact")
        pose0 = tr.pose[: j + 1].mean(axis=0)
        t0, tw = _start_of_motion(tr, j, pose0)
        if not (np.isfinite(t0) and np.all(np.isfinite(tw))):  # fall back on the thesis's maxima
            t0, tw = float(est.t_impact[i]), np.asarray(est.twist0[i], float)
        q0[i, :3] = pose0
        if mode == "slide":
            if not np.all(np.isfinite(tw)):
                raise ValueError(f"trial {tr.id!r}: could not estimate the initial twist from the first samples")
            q0[i, 3:6], q0[i, 6] = tw, t0
        else:
            if tr.contact is None or tr.normal is None:
                raise ValueError(f"trial {tr.id!r}: mode='striker' needs its contact and normal in the sidecar's "
                                 "'trials' entry")
            contact[i], normal[i] = tr.contact, tr.normal
            if not tr.has_striker:
                raise ValueError(f"trial {tr.id!r}: mode='striker' needs the striker track (columns striker_x, "
                                 "striker_y)")
            sel = (np.isfinite(tr.striker[:, 0]) & (tr.t < t0 - 0.75 * (tr.t[1] - tr.t[0]))
                   & (tr.t >= t0 - striker_window))
            if np.sum(sel) < 3:
                raise ValueError(f"trial {tr.id!r}: fewer than 3 striker samples in the {striker_window} s before the "
                                 "impact (striker_window=)")
            s_mask[i, :k] = sel
            s_obs[i, :k] = np.where(sel[:, None], tr.striker, 0.0)
            b0, b1 = _line_fit(tr.t[sel] - t0, tr.striker[sel])
            q0[i, 3], q0[i, 4:6], q0[i, 6:8] = t0, b1, b0
    start = dict(_DEFAULT_START)
    if np.isfinite(est.mu):
        start["mu"] = float(est.mu)
    for k, v in (initial or {}).items():
        if k not in params:
            raise ValueError(f"initial: {k!r} is not among the fitted params {params}")
        lo, hi = _RANGES[k]
        if not (np.isfinite(v) and lo <= v <= hi):
            raise ValueError(f"initial: {k} must be in [{lo}, {hi}], got {v}")
        start[k] = float(v)
    p0 = np.array([start[k] for k in params], float)
    return _Data(t, obs, mask, s_obs, s_mask, contact, normal), q0, p0, noise


def _start_of_motion(trial, j, pose0, m=8):
    """Starting guesses of the impact time and the initial twist: quadratics fitted to
    the first ``m`` moving samples (after the last rest sample ``j``), extrapolated back
    to where the distance from the rest pose vanishes (between samples ``j - 1`` and
    ``j + 1``)."""
    k = np.arange(j + 1, min(j + 1 + m, trial.num_samples))
    if k.size < 4:
        return math.nan, np.full(3, np.nan)
    t_ref = trial.t[j + 1]
    tt = trial.t[k] - t_ref
    dp = trial.pose[k] - pose0
    u = dp[-1, :2] / max(np.hypot(*dp[-1, :2]), 1e-300)
    d = dp[:, :2] @ u
    cd = np.polyfit(tt, d, 2)
    roots = np.roots(cd)
    lo, hi = trial.t[max(j - 1, 0)] - t_ref, 0.0
    roots = [float(x.real) for x in roots if abs(x.imag) < 1e-12 and lo <= x.real <= hi]
    tau0 = max(roots) if roots else 0.5 * (trial.t[j] - t_ref)
    cx, cy, ct = (np.polyfit(tt, dp[:, c], 2) for c in range(3))
    tw = np.array([np.polyval(np.polyder(c), tau0) for c in (cx, cy, ct)])
    return float(t_ref + tau0), tw


def _estimate_noise(trials):
    """Robust position noise [m] from the first differences of the leading rest samples."""
    vals = []
    for tr in trials:
        p = tr.pose[: min(tr.num_samples, 12), :2]
        d = np.diff(p, axis=0).ravel()
        if d.size:
            vals.append(np.median(np.abs(d)) / 0.6745 / math.sqrt(2.0))
    return float(np.median(vals)) if vals else 1e-4


def _result(trials, params, p, q, cov_p, cov_q, fisher, r, st, tw, data, sigma2, cost, status, message, it,
            t_start, method, mode, known, length):
    values = {k: float(v) for k, v in zip(params, p)}
    sd_p = np.sqrt(np.maximum(np.diag(cov_p), 0.0)) if len(params) else np.zeros(0)
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov_p / np.outer(sd_p, sd_p)
    sd_q = np.sqrt(np.maximum(np.einsum("nii->ni", cov_q), 0.0))
    if mode == "slide":
        tw_sd, t0, t0_sd = sd_q[:, 3:6], q[:, 6], sd_q[:, 6]
    else:
        tw_sd, t0, t0_sd = np.full_like(tw, np.nan), q[:, 3], sd_q[:, 3]
    C = data.obs.shape[-1]
    rms = {}
    for i, tid in enumerate(trials.ids):
        m = data.mask[i]
        ri = r[i, : data.mask.shape[1] * C].reshape(-1, C)
        n = max(np.sum(m) * C, 1)
        rms[tid] = float(np.sqrt(np.sum(ri[m > 0] ** 2) / n))
    return SlideFit(params, values, {k: float(s) for k, s in zip(params, sd_p)}, corr, cov_p, fisher, np.asarray(tw),
                    tw_sd, np.asarray(t0), t0_sd, q[:, :3].copy(), rms,
                    {tid: int(s) for tid, s in zip(trials.ids, st)}, math.sqrt(sigma2), cost, int(status), message,
                    it, time.perf_counter() - t_start, trials.ids, method, mode, dict(known), q.copy(),
                    _LOCAL_NAMES[mode])


def compare_fits(*fits, labels=None):
    """Compare trajectory fits of the same trials with different parameter sets (e.g.
    ``("mu", "torque_scale")`` against ``("mu", "rim_fraction")``: which support model
    the data prefer).

    Returns a list of dicts (one per fit, best first) with ``label``, ``params``,
    ``sigma`` [m], ``aic`` (``n ln(RSS/n) + 2 k`` with Gaussian errors of unknown
    variance, ``k`` all unknowns), ``bic`` (``k ln n`` instead of ``2 k``), and
    ``delta_aic`` to the best.  ``ValueError`` unless the fits are trajectory fits of
    the same trials.
    """
    if not fits:
        raise ValueError("compare_fits needs at least one fit")
    labels = [", ".join(f.params) for f in fits] if labels is None else list(labels)
    if len(labels) != len(fits):
        raise ValueError(f"labels: one per fit ({len(fits)}), got {len(labels)}")
    ids = fits[0].ids
    rows = []
    for f, lab in zip(fits, labels):
        if not isinstance(f, SlideFit) or f.method != "trajectory":
            raise ValueError(f"fit {lab!r}: compare_fits needs trajectory fits (method='trajectory')")
        if f.ids != ids:
            raise ValueError(f"fit {lab!r} is of other trials than the first fit")
        k = len(f.params) + (f.local.size if f.local is not None else 0)
        # sigma^2 = RSS / (n - k)  =>  n from the stored values
        rss = 2.0 * f.cost
        n = int(round(rss / f.sigma**2)) + k if f.sigma > 0 else k + 1
        aic = n * math.log(rss / n) + 2 * k
        bic = n * math.log(rss / n) + k * math.log(n)
        rows.append({"label": lab, "params": f.params, "sigma": f.sigma, "aic": aic, "bic": bic,
                     "converged": f.converged})
    best = min(r["aic"] for r in rows)
    for r in rows:
        r["delta_aic"] = r["aic"] - best
    return sorted(rows, key=lambda r: r["aic"])
