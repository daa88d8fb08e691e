"""The thesis's own parameter-estimation procedure (Huang 1997, section 6.1), as a baseline
(layer 4, host-side numpy only).

What section 6.1 does with 500 Hz OptoTrak positions (0.1 mm accuracy):

* velocities by a *first-order difference* of the positions;
* "the initial velocities were taken as the maxima of the velocity profiles";
* "the slopes of lines fit to the translational velocity profiles [of the pure
  translational trials] were averaged in order to determine mu" -- for a pure
  translation under Coulomb friction the speed falls linearly, ``v(t) = v0 - mu g t``,
  so ``mu_i = -slope_i / g``.

:func:`thesis_estimates` reproduces exactly that (no smoothing beyond what the thesis
did), so that it can be compared with trajectory-level fitting.  Its biases are the point
of having it:

* **v0 from the maximum, noise-free: biased low.**  The first difference over an interval
  is the velocity at the interval's midpoint (exact for uniform deceleration), and the
  first full interval after the impact starts ``delta`` after it (``delta`` = the time
  from the impact to the next sample, in ``[0, dt)``), so its speed is ``v0 - mu g
  (delta + dt / 2)``.  The interval containing the impact moved only for ``delta`` and
  reads ``(v0 delta - mu g delta^2 / 2) / dt``.  The maximum is the larger of the two: low
  by at most ``mu g (delta + dt / 2)`` (up to ``1.5 mu g dt``, about 5.6 mm/s for
  ``mu = 0.19`` at 500 Hz).  The same holds for ``omega0`` with the angular deceleration.
* **v0 and omega0 from the maximum, noisy: biased high.**  The maximum of a noisy profile
  picks the largest positive noise excursion.  0.1 mm position noise gives a first-
  difference velocity noise of about ``sqrt(2) 0.1 mm / 2 ms = 0.07 m/s`` per component;
  angle noise from two markers 63-83 mm apart gives several rad/s on ``omega`` (the thesis
  quotes 140-180 deg/s), so ``omega0`` of a pure translation is far from zero.
* **mu from the speed-profile slope, noisy: biased low.**  The speed ``|v + noise|`` is
  biased upward where ``v`` is small (it is never negative), which flattens the line near
  rest; choosing the fit points by their (noisy) speed adds a selection bias.
* **Classification.**  A trial counts as a pure translation when ``|omega0| R_g / v0`` is
  below ``translation_ratio``; a real but small spin lowers a disk's translational
  deceleration (part of the friction goes into the torque: by 0.25 %, 1.0 % and 2.3 % at
  the ratios 0.1, 0.2 and 0.3, from the disk's load profile), biasing ``mu`` low, while
  noise in ``omega0`` can push a true translation over the threshold (see
  :func:`thesis_estimates`).

Frames and units: world frame, SI (m, rad, s); twists are ``(vx, vy, omega)`` [m/s, m/s,
rad/s] of the centre of mass.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .trials import Trial, TrialSet

__all__ = ["ThesisEstimate", "thesis_estimates", "velocity_profiles"]


def _checked(trial):
    """``(id, t (K,), pose (K, 3))`` as float arrays, or ValueError naming the trial."""
    tid = getattr(trial, "id", "?")
    t = np.asarray(trial.t, dtype=float)
    pose = np.asarray(trial.pose, dtype=float)
    if t.ndim != 1 or pose.shape != (t.shape[0], 3):
        raise ValueError(f"trial {tid!r}: t must be (K,) and pose (K, 3); got t {t.shape}, pose {pose.shape}")
    if t.shape[0] < 3:
        raise ValueError(f"trial {tid!r}: too few samples ({t.shape[0]}; at least 3 are needed)")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(pose))):
        raise ValueError(f"trial {tid!r}: t and pose must be finite (NaN or inf found)")
    if np.any(np.diff(t) <= 0):
        raise ValueError(f"trial {tid!r}: sample times must be strictly increasing")
    return tid, t, pose


def velocity_profiles(trial):
    """First-order-difference velocity profiles of a trial, as the thesis computed them.

    trial : a :class:`~tapjax.fitting.trials.Trial` (``t`` (K,) [s], ``pose`` (K, 3) world
        ``(x, y, theta)`` [m, m, rad], ``theta`` unwrapped).

    Returns ``(t_mid, speed, omega)``, each (K-1,): the interval midpoints ``(t[k] +
    t[k+1]) / 2`` [s], the translational speed ``|p[k+1] - p[k]| / (t[k+1] - t[k])`` [m/s]
    (the centre-of-mass path, world frame) and ``(theta[k+1] - theta[k]) / (t[k+1] -
    t[k])`` [rad/s].  No smoothing: the speed of a noisy resting object is the norm of the
    noise (never zero).  ValueError (naming the trial) for malformed arrays.
    """
    _, t, pose = _checked(trial)
    dt = np.diff(t)
    d = np.diff(pose, axis=0)
    return 0.5 * (t[:-1] + t[1:]), np.hypot(d[:, 0], d[:, 1]) / dt, d[:, 2] / dt


@dataclasses.dataclass(frozen=True, eq=False)
class ThesisEstimate:
    """What :func:`thesis_estimates` returns.  Per-trial arrays are (N,) (or (N, 3)) in the
    order of ``ids``.

    ids : tuple of the N trial ids.
    twist0 : (N, 3) world-frame initial twists ``(vx, vy, omega)`` [m/s, m/s, rad/s]: the
        thesis's maxima (see the module docstring for their biases).
    v0 : (N,) initial speeds ``|twist0[:, :2]|`` [m/s].
    t_impact : (N,) impact-time guesses [s]: the start of the interval in which motion is
        first detected (late by whole intervals when the first post-impact sample moved
        less than ``motion_tol``).
    spin_ratio : (N,) ``|omega0| length / v0`` (``inf`` where ``v0 = 0``).
    is_translation : (N,) bool, ``spin_ratio < translation_ratio``.
    translations : tuple of the ids of the pure translations.
    slopes : (N,) slopes [m/s^2] of the lines fitted to the speed profiles (NaN for
        trials that are not pure translations).
    mu_per_trial : (N,) ``-slope / g`` (NaN for trials that are not pure translations).
    fit_points : (N,) number of speed samples in each line fit (0 where none).
    mu : the mean of ``mu_per_trial`` over the pure translations; NaN when there are none.
    mu_std : the sample standard deviation of those (NaN for fewer than two).
    reason : why ``mu`` is NaN (``None`` when it is a number).
    length : the length ``R_g`` [m] used for the classification and motion detection.
    g : gravitational acceleration [m/s^2] used.
    """

    ids: tuple
    twist0: np.ndarray
    v0: np.ndarray
    t_impact: np.ndarray
    spin_ratio: np.ndarray
    is_translation: np.ndarray
    translations: tuple
    slopes: np.ndarray
    mu_per_trial: np.ndarray
    fit_points: np.ndarray
    mu: float
    mu_std: float
    reason: str | None
    length: float
    g: float


def _trial_list(trials):
    if isinstance(trials, Trial):
        return (trials,), None
    if isinstance(trials, TrialSet):
        return tuple(trials.trials), trials.body
    return tuple(trials), None


def _length(length, body):
    if length is None and body is not None:
        rg = getattr(body, "radius_of_gyration", None)
        if rg is not None:
            length = float(np.asarray(rg))
    if length is None:
        raise ValueError("length is needed (the radius of gyration R_g [m] that compares spin with "
                         "translation): pass length=, or a TrialSet whose body is known")
    length = float(length)
    if not (math.isfinite(length) and length > 0):
        raise ValueError(f"length must be a positive finite radius of gyration [m], got {length!r}")
    return length


def _one_trial(trial, length, motion_tol, band, peak_window=None):
    """``(twist0 (3,), t_impact, sliding-window (t_mid, speed))`` of one trial."""
    tid, t, pose = _checked(trial)
    t_mid, speed, omega = velocity_profiles(trial)
    d = np.diff(pose, axis=0)

    def dist(ref):  # rigid-body displacement of every sample from ``ref`` [m]
        dp = pose - ref
        return np.sqrt(dp[:, 0] ** 2 + dp[:, 1] ** 2 + (length * dp[:, 2]) ** 2)

    from_start, from_end = dist(pose[0]) > motion_tol, dist(pose[-1]) > motion_tol
    if not from_start.any():
        raise ValueError(f"trial {tid!r}: no motion detected (the pose never moves more than "
                         f"motion_tol = {motion_tol:g} m from its first sample, angle counted as "
                         f"length * theta)")
    k_on = int(np.argmax(from_start))  # first sample away from the start pose
    k_end = int(np.flatnonzero(from_end)[-1])  # last sample away from the final pose
    first, last = k_on - 1, k_end  # intervals [first, last] hold the motion
    if last - first + 1 < 2:
        raise ValueError(f"trial {tid!r}: too few moving samples (motion between the start and rest "
                         f"detected in {max(last - first + 1, 0)} interval(s), at least 2 are needed; the "
                         f"largest displacement from the start is {dist(pose[0]).max():.3g} m against "
                         f"motion_tol = {motion_tol:g} m)")
    window = np.arange(first, last + 1)
    if peak_window is not None:
        window = window[: max(int(peak_window), 1)]
    k_v = window[np.argmax(speed[window])]
    k_w = window[np.argmax(np.abs(omega[window]))]
    v0 = speed[k_v]
    u = d[k_v, :2] / np.hypot(*d[k_v, :2]) if v0 > 0 else np.zeros(2)
    twist0 = np.array([v0 * u[0], v0 * u[1], omega[k_w]])
    # the clearly sliding part: after the maximum (so never the impact interval), before
    # rest, speeds within ``band`` of the maximum
    after = np.arange(k_v + 1, last + 1)
    keep = after[(speed[after] >= band[0] * v0) & (speed[after] <= band[1] * v0)]
    return tid, twist0, float(t[first]), (t_mid[keep], speed[keep])


def thesis_estimates(trials, *, g=9.81, translation_ratio=0.3, length=None, band=(0.1, 0.9),
                     motion_tol=5e-4, min_fit_points=3, peak_window=5) -> ThesisEstimate:
    """The thesis's estimates (section 6.1): initial twists from the maxima of the first-
    difference velocity profiles, and ``mu`` from the slopes of lines fitted to the speed
    profiles of the pure translations, averaged.

    trials : a :class:`~tapjax.fitting.trials.TrialSet`, a single ``Trial`` or a sequence
        of them; each trial holds samples at rest before the impact and (usually) after
        the object stops.
    g : gravitational acceleration [m/s^2].
    translation_ratio : a trial is a pure translation when ``|omega0| length / v0`` is
        below this.  With noisy angles the ratio of a true translation is not small: its
        floor is about ``3 sqrt(2) sigma_theta length / (dt v0)`` (the maximum of
        ``|omega|`` noise over a slide), e.g. 0.25 for ``sigma_theta = 2 mrad``, ``length =
        35 mm``, ``v0 = 0.6 m/s`` at 500 Hz -- raise it for noisier or slower data.  The
        default 0.3 admits spins that lower a disk's deceleration by up to about 2 %.
    length : the radius of gyration ``R_g`` [m]; default ``trials.body.radius_of_gyration``
        (a ``TrialSet`` with a body), else ValueError.
    band : ``(lo, hi)``: the line is fitted to the speed samples after the maximum (so the
        interval containing the impact, which moved only part of the time, is never used)
        and before rest, whose speed lies within ``[lo, hi] * v0`` (drops the rounding into
        the maximum at ``hi`` and the stopping interval and noise-dominated tail at ``lo``).
    motion_tol : [m] a sample has moved when its rigid-body displacement ``sqrt(|dp|^2 +
        (length dtheta)^2)`` from the first sample exceeds this (motion start), and the
        object is sliding until its displacement from the last sample drops to this (rest).
        Default 0.5 mm, five times the OptoTrak's stated accuracy.
    min_fit_points : the least number of speed samples a line fit uses.
    peak_window : the maxima are taken over the first ``peak_window`` intervals of the
        motion (default 5, 10 ms at 500 Hz): after a single tap the speed and the spin
        only decrease, so the thesis's maxima lie there, and later noise (0.1 mm on
        markers 70 mm apart makes first-difference spins noisy by ~2 rad/s) cannot be
        taken for them.  ``None``: over the whole motion (the literal reading).

    Per trial: ``v0`` is the maximum of the speed profile over the motion (from the
    interval in which motion starts to the one in which the object comes to rest; the rest
    phases are excluded so their noise cannot be the maximum), its direction that of the
    first-difference displacement in the same interval, and ``omega0`` the first-difference
    ``omega`` of largest magnitude over the motion, with its sign.  ``t_impact`` is the
    start of the interval in which motion is first detected.

    Returns a :class:`ThesisEstimate`.  ``mu`` is NaN, with ``reason`` saying why, when no
    trial is a pure translation -- never a silent number.  ValueError naming the trial when
    a trial is malformed, shows no motion, has too few moving samples, or (a pure
    translation) has fewer than ``min_fit_points`` speed samples to fit.
    """
    items, body = _trial_list(trials)
    if not items:
        raise ValueError("no trials given")
    length = _length(length, body)
    g, ratio_max = float(g), float(translation_ratio)
    lo, hi = (float(b) for b in band)
    if not (g > 0 and ratio_max > 0 and 0 <= lo < hi <= 1 and motion_tol > 0 and min_fit_points >= 2):
        raise ValueError(f"need g > 0, translation_ratio > 0, 0 <= band[0] < band[1] <= 1, motion_tol > 0 and "
                         f"min_fit_points >= 2; got g={g}, translation_ratio={ratio_max}, band={band}, "
                         f"motion_tol={motion_tol}, min_fit_points={min_fit_points}")
    n = len(items)
    ids, twist0, t_imp = [], np.zeros((n, 3)), np.zeros(n)
    ratio, slopes, npts = np.zeros(n), np.full(n, np.nan), np.zeros(n, dtype=int)
    for i, trial in enumerate(items):
        tid, twist0[i], t_imp[i], (tf, sf) = _one_trial(trial, length, motion_tol, (lo, hi), peak_window)
        ids.append(tid)
        v0, w0 = math.hypot(twist0[i, 0], twist0[i, 1]), abs(twist0[i, 2])
        ratio[i] = w0 * length / v0 if v0 > 0 else (math.inf if w0 > 0 else 0.0)
        if ratio[i] < ratio_max:
            if tf.shape[0] < min_fit_points:
                raise ValueError(f"trial {tid!r}: too few moving samples to fit the speed line ({tf.shape[0]} "
                                 f"with speed in [{lo:g}, {hi:g}] * v0 after the maximum; min_fit_points = "
                                 f"{min_fit_points})")
            tc = tf - tf.mean()
            slopes[i] = float(np.dot(tc, sf - sf.mean()) / np.dot(tc, tc))
            npts[i] = tf.shape[0]
    is_tr = ratio < ratio_max
    mu_i = -slopes / g
    if is_tr.any():
        mu, reason = float(np.mean(mu_i[is_tr])), None
        mu_std = float(np.std(mu_i[is_tr], ddof=1)) if is_tr.sum() > 1 else math.nan
    else:
        j = int(np.argmin(ratio))
        mu, mu_std = math.nan, math.nan
        reason = (f"no pure translations: all {n} trials have |omega0| R_g / v0 >= translation_ratio = "
                  f"{ratio_max:g} (smallest {ratio[j]:.3g}, trial {ids[j]!r}; R_g = {length:g} m)")
    return ThesisEstimate(
        ids=tuple(ids), twist0=twist0, v0=np.hypot(twist0[:, 0], twist0[:, 1]), t_impact=t_imp,
        spin_ratio=ratio, is_translation=is_tr, translations=tuple(i for i, m in zip(ids, is_tr) if m),
        slopes=slopes, mu_per_trial=mu_i, fit_points=npts, mu=mu, mu_std=mu_std, reason=reason,
        length=length, g=g)
