"""Synthetic trial logs (layer 4): tap trials simulated with the library's own mechanics
and sampled like a motion-capture system, for tests, notebooks and benchmarks.

Each trial: the object rests at its pose for ``rest_before`` seconds, is struck at a
random instant between two samples (the impact phase is uniform in the sampling
interval), slides to rest, and is logged for ``rest_after`` seconds more.  Positions
(markers, or the pose) get independent Gaussian noise of standard deviation ``noise``;
with markers, the logged pose is what :func:`tapjax.load_trials` would compute from the
noisy markers (a least-squares rigid fit).  The true values are kept in
``TrialSet.metadata["truth"]`` (and written to the sidecar by ``save_trials``).
"""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np

from .._core.status import RESULTS
from .._geometry.body import check_body
from .._impact.contact_model import ContactModel
from .._impact.strike import strike
from .._sliding.integrator import SlideOptions
from .._sliding.slide import check_surface
from .._sliding.trajectory import poses_at
from .trial_log import body_spec, markers_from_pose, pose_from_markers, save_trials, striker_spec
from .trials import Trial, TrialSet

__all__ = ["simulate_trials"]


@jax.jit
def _strike_many(body, striker, model, contact, normal, speed, incidence, pose):
    def one(c, n, v, a, p):
        r = strike(body, striker, contact=c, normal=n, speed=v, incidence=a, contact_model=model, pose=p)
        return r.twist, r.status

    return jax.vmap(one)(contact, normal, speed, incidence, pose)


@functools.partial(jax.jit, static_argnums=(6,))
def _sample_jit(body, surface, twist0, theta0, times, opts, nodes):
    def one(tw, th, tt):
        rel, _, nd = poses_at(body, surface, tw, th, tt, opts, nodes, reverse=False, twists=False)
        return rel, nd.duration, nd.status

    return jax.vmap(one)(twist0, theta0, times)


def _sample_many(body, surface, twist0, theta0, times, rtol, nodes):
    """Slides sampled at ``times`` (N, K); N padded to a multiple of 8 and K to one of 64
    (so that simulating other trials reuses the compiled program)."""
    n, k = times.shape
    n_pad, k_pad = -(-n // 8) * 8, -(-k // 64) * 64
    idx = np.r_[np.arange(n), np.full(n_pad - n, n - 1)]
    tt = jnp.concatenate([times, jnp.repeat(times[:, -1:], k_pad - k, axis=1)], axis=1)[idx]
    rel, dur, st = _sample_jit(body, surface, twist0[idx], theta0[idx], tt, SlideOptions(rtol, 4 * nodes, 18.0), nodes)
    return rel[:n, :k], dur[:n], st[:n]


def simulate_trials(body, surface, twists0=None, *, poses0=None, striker=None, contact_model=None, contacts=None,
                    normals=None, speeds=None, incidences=None, rate=500.0, noise=1e-4, markers=None,
                    rest_before=0.04, rest_after=0.04, striker_window=0.04, seed=0, ids=None, path=None,
                    rtol=1e-11, max_steps=2048) -> TrialSet:
    """Simulate and sample tap trials.

    Two ways to start each slide:

    * ``twists0`` (N, 3): the initial world-frame twists [m/s, m/s, rad/s];
    * a striker: ``striker`` (:class:`tapjax.Striker`), ``contact_model``
      (:class:`tapjax.ContactModel`), and per trial ``contacts`` (N, 2) / ``normals``
      (N, 2) (body frame), ``speeds`` (N,) [m/s] and ``incidences`` (N,) [rad, CCW from
      the inward normal] -- the strike gives the twist, and the striker's point (the
      contact point at the impact) is logged over ``striker_window`` before the impact,
      moving uniformly (not tracked elsewhere).

    ``poses0`` (N, 3) world rest poses (default zeros); ``rate`` [Hz]; ``noise`` [m]
    (standard deviation per coordinate); ``markers`` (M, 2) body-frame marker positions
    [m] (marker-form log; default: pose form, where the angle gets noise ``noise / L``,
    ``L`` the body's radius of gyration); ``seed`` for the impact phases and the noise;
    ``ids`` (default ``"0", "1", ...``); ``path``: also write the log there
    (:func:`tapjax.save_trials`).  Slides are simulated at ``rtol`` (tight: these are
    the truth).  Returns a :class:`TrialSet`; ``metadata["truth"]`` holds the true
    twists, impact times, rest poses, surface and (striker mode) striker speeds.
    """
    check_body(body)
    check_surface(surface)
    dtype = jnp.result_type(float)
    if not (isinstance(rate, (int, float)) and rate > 0 and math.isfinite(rate)):
        raise ValueError(f"rate must be a positive number of samples per second, got {rate!r}")
    if not (isinstance(noise, (int, float)) and noise >= 0 and math.isfinite(noise)):
        raise ValueError(f"noise must be a standard deviation >= 0 [m], got {noise!r}")
    use_striker = twists0 is None
    if use_striker:
        if striker is None or contact_model is None or any(x is None for x in (contacts, normals, speeds, incidences)):
            raise ValueError("simulate_trials needs twists0, or striker, contact_model, contacts, normals, speeds "
                             "and incidences")
        contacts = np.asarray(contacts, float).reshape(-1, 2)
        N = contacts.shape[0]
        normals = np.broadcast_to(np.asarray(normals, float), (N, 2))
        speeds = np.broadcast_to(np.asarray(speeds, float), (N,))
        incidences = np.broadcast_to(np.asarray(incidences, float), (N,))
        if not isinstance(contact_model, ContactModel):
            raise TypeError(f"contact_model must be a tapjax.ContactModel, got {type(contact_model).__name__}")
    else:
        twists0 = np.asarray(twists0, float)
        if twists0.ndim != 2 or twists0.shape[1] != 3 or not np.all(np.isfinite(twists0)):
            raise ValueError(f"twists0 must be a finite (N, 3) array of world-frame twists, got shape {twists0.shape}")
        N = twists0.shape[0]
    poses0 = np.zeros((N, 3)) if poses0 is None else np.broadcast_to(np.asarray(poses0, float), (N, 3)).copy()
    if not np.all(np.isfinite(poses0)):
        raise ValueError("poses0 must be finite")
    ids = [str(i) for i in range(N)] if ids is None else [str(i) for i in ids]
    if len(ids) != N or len(set(ids)) != N:
        raise ValueError(f"ids must be {N} distinct ids, got {ids}")
    rng = np.random.default_rng(seed)
    if use_striker:
        tw, st = _strike_many(body, striker, contact_model, jnp.asarray(contacts, dtype), jnp.asarray(normals, dtype),
                              jnp.asarray(speeds, dtype), jnp.asarray(incidences, dtype), jnp.asarray(poses0, dtype))
        bad = np.nonzero(np.asarray(st) != RESULTS.converged)[0]
        if bad.size:
            raise ValueError(f"the strikes of trials {[ids[i] for i in bad]} failed (status "
                             f"{[RESULTS.name(int(np.asarray(st)[i])) for i in bad]})")
        twists0 = np.asarray(tw)
    dt = 1.0 / rate
    n_pre = max(int(round(rest_before * rate)), 2)
    phase = rng.uniform(0.0, 1.0, N)
    t_imp = (n_pre - 1 + phase) * dt
    # durations first (one short buffer), then every trial sampled on a common grid
    k_guess = np.full((N, 2), 0.0)
    _, dur, st = _sample_many(body, surface, jnp.asarray(twists0, dtype), jnp.asarray(poses0[:, 2], dtype),
                              jnp.asarray(k_guess, dtype), rtol, int(max_steps) + 1)
    dur, st = np.asarray(dur), np.asarray(st)
    bad = np.nonzero(st != RESULTS.converged)[0]
    if bad.size:
        raise ValueError(f"the slides of trials {[ids[i] for i in bad]} did not come to rest "
                         f"({[RESULTS.name(int(st[i])) for i in bad]}); check mu and the twists")
    lengths = np.ceil((t_imp + dur + rest_after) * rate).astype(int) + 1
    K = int(lengths.max())
    times = np.arange(K) * dt
    rel, _, _ = _sample_many(body, surface, jnp.asarray(twists0, dtype), jnp.asarray(poses0[:, 2], dtype),
                             jnp.asarray(times[None, :] - t_imp[:, None], dtype), rtol, int(max_steps) + 1)
    rel = np.asarray(rel)
    length = float(body.radius_of_gyration)
    geometry = None if markers is None else np.asarray(markers, float)
    trials = []
    for i in range(N):
        k = lengths[i]
        pose = rel[i, :k].copy()
        pose[:, :2] += poses0[i, :2]
        mk = None
        if geometry is not None:
            mk = markers_from_pose(geometry, pose) + rng.normal(0.0, noise, (k, geometry.shape[0], 2))
            logged, _ = pose_from_markers(geometry, mk)
        else:
            logged = pose + rng.normal(0.0, 1.0, (k, 3)) * np.array([noise, noise, noise / length])
        s_track, contact, normal = None, None, None
        if use_striker:
            contact, normal = contacts[i], normals[i] / np.linalg.norm(normals[i])
            c, s = math.cos(poses0[i, 2]), math.sin(poses0[i, 2])
            rot = np.array([[c, -s], [s, c]])
            n_w = rot @ normal
            a = incidences[i]
            d = np.array([math.cos(a) * n_w[0] - math.sin(a) * n_w[1], math.sin(a) * n_w[0] + math.cos(a) * n_w[1]])
            pc = poses0[i, :2] + rot @ contact
            s_track = np.full((k, 2), np.nan)
            sel = (times[:k] < t_imp[i]) & (times[:k] >= t_imp[i] - striker_window)
            s_track[sel] = (pc[None, :] + speeds[i] * d[None, :] * (times[:k][sel] - t_imp[i])[:, None]
                            + rng.normal(0.0, noise, (int(sel.sum()), 2)))
        trials.append(Trial(ids[i], times[:k].copy(), logged, mk, s_track, contact, normal))
    truth = {"twist0": twists0.tolist(), "t_impact": t_imp.tolist(), "pose0": poses0.tolist(),
             "surface": {"mu": float(surface.mu), "g": float(surface.g), "torque_scale": float(surface.torque_scale)},
             "noise": float(noise), "rate": float(rate)}
    if use_striker:
        truth.update(speeds=speeds.tolist(), incidences=incidences.tolist(), e=float(contact_model.e),
                     mu_r=float(contact_model.mu_r))
    try:
        spec = body_spec(body)
    except (TypeError, ValueError):
        spec = None
    s_spec = striker_spec(striker) if use_striker else None
    ts = TrialSet(tuple(trials), body=body, body_spec=spec, marker_geometry=geometry, striker_spec=s_spec,
                  striker=striker if use_striker else None, surface_spec={"g": float(surface.g)},
                  metadata={"truth": truth, "simulated": True})
    if path is not None:
        save_trials(ts, path)
    return ts
