r"""Exact event-driven 1-D vibratory tapping (thesis section 8.1; layer 4).

An object slides along a line with Coulomb friction (deceleration ``a = mu g`` while it
moves forward, static friction holds it when it is at rest) and a striker behind it
follows

.. math::  s(t) = V t + A \sin(\omega t + \phi_0)

(a sinusoid superimposed on a constant velocity, Eqs. 8.5-8.6).  The striker is
infinitely heavy; an impact (the gap ``x - s`` closing with the striker faster than the
object) sets the object's velocity to ``u+ = s' + e (s' - u-)`` (Newton's restitution
``e`` on the approach speed).  Between impacts the slide is closed form (a parabola
until the object stops, then rest); impacts are located exactly (below).

Modes
-----
* **free** -- the object slides (``u > 0``) or rests (``u = 0``) ahead of the striker
  (``gap >= 0``); it comes to rest *away from* the striker when its slide ends before the
  next impact (intermittent tapping, Fig. 8.5).
* **contact** -- the object rests *against* the striker and is pushed: it moves with the
  striker while the contact force ``m (s'' + a)`` is non-negative.  Contact is entered
  when the rebound speed ``e (s' - u-)`` of an impact is at most ``stick_speed`` while
  the striker presses (``s'' > -a``): the limit of the accumulating impact sequence
  (chatter; ``e = 0`` sticks at once).  It ends in closed form at the first phase where
  ``s'' = -a`` with ``s''`` falling (the object leaves with the striker's velocity) or
  where the striker stops (``s' = 0`` falling: the object rests, the striker recedes).

Locating an impact
------------------
The gap ``h(tau)`` after an event is known in closed form with its derivatives; the
search steps forward by steps that provably cannot pass a root:

* the first positive root of ``h + h' tau - (M/2) tau^2`` with ``M = a + A omega^2``
  (a bound on ``-h''``); near a root this is Newton's step from the safe side and
  converges quadratically;
* where ``h'' > 0``: the window ``c / (2 J)`` (``J = A omega^3`` bounds ``|h'''|``) over
  which ``h'' > c/2``, and where also ``h' >= 0`` and ``h''' > 0`` the window
  ``h''' / (2 A omega^4)`` -- these start a search from a grazing separation (the end
  of a contact, where ``h = h' = 0``).

The slide's stop only raises ``h''`` (by ``a``), so the bounds hold across it.  Once the
step is below ``time_tol / omega`` one Newton step ``-h/h'`` lands on the impact; it is
the step that carries the derivatives (the implicit function theorem), the search
itself is not differentiated.

The ``ball`` variant (:func:`simulate_bouncing`) is the bouncing ball on a vibrating
table (section 8.1.3): the "object" keeps decelerating through zero velocity (gravity
``a``), a resting ball moves with the table whatever its direction, and velocities may
be negative.  In the frame moving at ``V`` tapping *is* the bouncing ball as long as the
object never stops between impacts.

Everything is traced (``jit``/``vmap``; new parameter values do not recompile; the
number of recorded impacts is static); forward-mode derivatives (``jvp``/``jacfwd``)
through the ``lax.while_loop`` -- with respect to the striker motion, ``mu``, ``e`` and
the initial state -- are those of the exact event times; reverse mode is not supported.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from .._core.pytree import pytree_dataclass, set_fields
from .._core.status import RESULTS, check_status, first_failure
from .._core.validation import concrete, scalar

__all__ = ["StrikerMotion", "TappingResult", "simulate_tapping", "simulate_bouncing", "drift_velocity",
           "DEFAULT_TIME_TOL", "DEFAULT_STICK_SPEED"]

TWO_PI = 2.0 * math.pi
DEFAULT_TIME_TOL = 1e-9  # search steps below time_tol / omega end in the Newton landing
DEFAULT_STICK_SPEED = 1e-7  # relative to A omega + |V| + a / omega
FREE, CONTACT = 0, 1


@pytree_dataclass
class StrikerMotion:
    """The striker's motion ``s(t) = speed t + amplitude sin(omega t + phase)`` [m].

    amplitude : ``A`` [m] >= 0.   omega : angular frequency [rad/s] > 0 (``2 pi f``).
    speed : mean velocity ``V`` [m/s].   phase : ``phi_0`` [rad] at ``t = 0``.
    Scalars (batch with ``jax.vmap``); validated when concrete.
    """

    amplitude: jax.Array
    omega: jax.Array
    speed: jax.Array
    phase: jax.Array = 0.0

    def __post_init__(self):
        set_fields(self, amplitude=scalar("amplitude", self.amplitude, low=0.0, strict=False, unit=" m"),
                   omega=scalar("omega", self.omega, low=0.0, unit=" rad/s"),
                   speed=scalar("speed", self.speed, unit=" m/s"), phase=scalar("phase", self.phase))

    def position(self, t):
        """``s(t)`` [m]."""
        return self.speed * t + self.amplitude * jnp.sin(self.omega * t + self.phase)

    def velocity(self, t):
        """``s'(t)`` [m/s]."""
        return self.speed + self.amplitude * self.omega * jnp.cos(self.omega * t + self.phase)


@pytree_dataclass
class TappingResult:
    """Outcome of :func:`simulate_tapping` / :func:`simulate_bouncing`.

    Per impact (shape ``(n_impacts,)``, NaN after the last one that happened):
    impact_time [s]; impact_phase ``omega t + phi_0`` mod ``2 pi`` [rad];
    velocity_before, velocity_after : the object's [m/s]; striker_velocity [m/s];
    impact_position : the object's position [m] (ground frame; the striker's there).

    count : impacts that happened (``<= n_impacts``).  End state: time [s], position
    [m], velocity [m/s], gap ``x - s`` [m], in_contact (pushed at the end), phase [rad].
    contact_time : total time spent pushed [s].  steps : loop iterations.
    status : :data:`tapjax.RESULTS` -- ``converged`` when ``n_impacts`` impacts were
    simulated, ``t_max`` was reached, or the object can never be struck again;
    ``max_steps`` when the iteration bound ran out first (the records hold what was
    done); ``invalid_input`` (traced bad input, NaN values); ``nonfinite``.
    """

    impact_time: jax.Array
    impact_phase: jax.Array
    velocity_before: jax.Array
    velocity_after: jax.Array
    striker_velocity: jax.Array
    impact_position: jax.Array
    count: jax.Array
    time: jax.Array
    position: jax.Array
    velocity: jax.Array
    gap: jax.Array
    phase: jax.Array
    in_contact: jax.Array
    contact_time: jax.Array
    steps: jax.Array
    status: jax.Array

    @property
    def converged(self):
        return self.status == RESULTS.converged

    @property
    def approach_speed(self):
        """``s' - u-`` at each impact [m/s] (> 0)."""
        return self.striker_velocity - self.velocity_before


def drift_velocity(result, skip=0):
    """Average object velocity [m/s] from impact ``skip`` to the last recorded impact
    (``(x_last - x_skip) / (t_last - t_skip)``); NaN when fewer than ``skip + 2``
    impacts happened.  Differentiable (forward mode) through the simulation."""
    last = jnp.maximum(result.count - 1, 0)
    x1 = jnp.take(result.impact_position, last, axis=-1)
    t1 = jnp.take(result.impact_time, last, axis=-1)
    ok = result.count >= skip + 2
    dt = jnp.where(ok, t1 - result.impact_time[..., skip], 1.0)
    return jnp.where(ok, (x1 - result.impact_position[..., skip]) / dt, jnp.nan)


# ------------------------------------------------------------------ the closed-form gap


def _free(tau, ge, ue, phe, p, ball):
    """Gap ``h`` and its derivatives ``tau`` after a free event (gap ``ge``, object
    velocity ``ue``, striker phase ``phe``), and the object's displacement and velocity."""
    A, w, V, a = p["A"], p["omega"], p["V"], p["a"]
    if ball:
        tc = tau
        xdd = -a
    else:
        ts = jnp.where(a > 0, ue / jnp.where(a > 0, a, 1.0), jnp.inf)
        tc = jnp.minimum(tau, ts)
        xdd = jnp.where(tau < ts, -a, 0.0)
    xr = ue * tc - 0.5 * a * tc * tc
    xd = ue - a * tc
    ph = phe + w * tau
    sn, cs = jnp.sin(ph), jnp.cos(ph)
    sr = V * tau + 2.0 * A * jnp.cos(phe + 0.5 * w * tau) * jnp.sin(0.5 * w * tau)
    sd = V + A * w * cs
    sdd = -A * w * w * sn
    h = ge + xr - sr
    return dict(h=h, hd=xd - sd, hdd=xdd - sdd, hddd=A * w ** 3 * cs, xr=xr, xd=xd, xdd=xdd, sd=sd, sdd=sdd)


def _first_root(h, hd, half_k):
    """First positive root of ``h + hd t + half_k t^2`` (``h >= 0``), ``inf`` if there
    is none; cancellation-free."""
    disc = hd * hd - 4.0 * half_k * h
    sq = jnp.sqrt(jnp.maximum(disc, 0.0))
    falling = hd < 0
    r_fall = 2.0 * h / jnp.where(falling, sq - hd, 1.0)
    r_fall = jnp.where(disc >= 0, r_fall, jnp.inf)
    r_rise = jnp.where(half_k < 0, (hd + sq) / jnp.where(half_k < 0, -2.0 * half_k, 1.0), jnp.inf)
    return jnp.where(falling, r_fall, r_rise)


def _safe_step(v, p):
    """A step along which the gap provably stays positive (module docstring)."""
    A, w, a = p["A"], p["omega"], p["a"]
    h = jnp.maximum(v["h"], 0.0)
    hd, c, d = v["hd"], v["hdd"], v["hddd"]
    M = a + A * w * w
    step_a = _first_root(h, hd, -0.5 * M)
    J = A * w ** 3
    win_b = jnp.where(J > 0, c / jnp.where(J > 0, 2.0 * J, 1.0), jnp.inf)
    step_b = jnp.minimum(win_b, _first_root(h, hd, 0.25 * c))
    step_b = jnp.where(c > 0, step_b, 0.0)
    K = A * w ** 4
    step_c = jnp.where((c >= 0) & (hd >= 0) & (d > 0) & (K > 0), d / jnp.where(K > 0, 2.0 * K, 1.0), 0.0)
    return jnp.maximum(jnp.maximum(step_a, step_b), step_c)


def _contact_end(phe, p, ball):
    """Time [s] from phase ``phe`` to the end of a contact and whether the striker stops
    first (``inf`` when the contact never ends)."""
    A, w, V, a = p["A"], p["omega"], p["V"], p["a"]
    aw2 = A * w * w
    rho = jnp.where(aw2 > 0, a / jnp.where(aw2 > 0, aw2, 1.0), jnp.inf)
    sep = rho <= 1.0
    phi_sep = jnp.arcsin(jnp.clip(rho, -1.0, 1.0))
    d_sep = jnp.where(sep, jnp.mod(phi_sep - phe, TWO_PI), jnp.inf)
    aw = A * w
    ratio = jnp.where(aw > 0, -V / jnp.where(aw > 0, aw, 1.0), jnp.inf)
    stop = (jnp.abs(ratio) <= 1.0) & (not ball)
    phi_stop = jnp.arccos(jnp.clip(ratio, -1.0, 1.0))
    d_stop = jnp.where(stop, jnp.mod(phi_stop - phe, TWO_PI), jnp.inf)
    stops = d_stop < d_sep
    return jnp.minimum(d_sep, d_stop) / w, stops


# ------------------------------------------------------------------ the event loop


def _loop(p, init, n, ball):
    """The event loop's pieces ``(carry0, cond, body)`` for one simulation (used by
    :func:`_simulate`, one ``lax.while_loop``, and by the lane-refilling batch of
    :mod:`.tapping_batch`: the same iterations, so the same numbers)."""
    dtype = p["A"].dtype
    nan = jnp.full((n,), jnp.nan, dtype)
    tol_tau = p["time_tol"] / p["omega"]
    zero = jnp.zeros((), dtype)
    c0 = dict(mode=jnp.asarray(FREE), te=zero, phe=jnp.mod(p["phase"], TWO_PI), ge=init["gap"], ue=init["velocity"],
              xe=init["position"], tau=zero, k=jnp.asarray(0), steps=jnp.asarray(0), pushed=zero,
              done=jnp.asarray(False), rec=dict(t=nan, ph=nan, ub=nan, ua=nan, sd=nan, x=nan))

    def cond(c):
        return (~c["done"]) & (c["k"] < n) & (c["steps"] < p["max_steps"])

    def free_branch(c):
        tau = jax.lax.stop_gradient(c["tau"])
        v = _free(tau, c["ge"], c["ue"], c["phe"], p, ball)
        vs = jax.tree_util.tree_map(jax.lax.stop_gradient, v)
        step = _safe_step(vs, p)
        horizon = p["t_max"] - c["te"]
        hit = (step <= tol_tau) & (vs["hd"] < 0) & (tau - vs["h"] / jnp.minimum(vs["hd"], -1e-300) <= horizon)
        # Newton landing (carries the implicit-function derivatives)
        dt = -v["h"] / jnp.where(hit, v["hd"], -1.0)
        ti = tau + dt
        ph_i = c["phe"] + p["omega"] * ti
        sd = v["sd"] + v["sdd"] * dt
        ub = jnp.maximum(v["xd"] + v["xdd"] * dt, 0.0) if not ball else v["xd"] + v["xdd"] * dt
        xi = c["xe"] + v["xr"] + v["xd"] * dt
        w_app = sd - ub
        ua = sd + p["e"] * w_app
        alpha = -p["a"] - (-p["A"] * p["omega"] ** 2 * jnp.sin(ph_i))
        stick = (p["e"] * w_app <= p["stick_speed"]) & (alpha < 0)
        k = c["k"]
        rec = c["rec"]
        rec_hit = dict(t=rec["t"].at[k].set(c["te"] + ti), ph=rec["ph"].at[k].set(jnp.mod(ph_i, TWO_PI)),
                       ub=rec["ub"].at[k].set(ub), ua=rec["ua"].at[k].set(ua), sd=rec["sd"].at[k].set(sd),
                       x=rec["x"].at[k].set(xi))
        # never struck again: at rest, the striker's mean motion does not advance, out of reach
        resting = (vs["xd"] <= 0) & (not ball)
        lost = resting & (p["V"] <= 0) & (vs["h"] > 2.0 * p["A"])
        new_tau = tau + jnp.where(step <= tol_tau, tol_tau, step)
        ends = lost | (new_tau >= horizon) | ~jnp.isfinite(new_tau)
        # at the end: the state at the horizon (or where the search stands)
        t_end = jnp.where(jnp.isfinite(horizon) & (new_tau >= horizon), horizon, tau)
        ve = _free(jax.lax.stop_gradient(t_end), c["ge"], c["ue"], c["phe"], p, ball)
        out_hit = dict(c, mode=jnp.where(stick, CONTACT, FREE), te=c["te"] + ti, phe=jnp.mod(ph_i, TWO_PI),
                       ge=zero, ue=jnp.where(stick, sd, ua), xe=xi, tau=zero, k=k + 1, rec=rec_hit)
        out_end = dict(c, te=c["te"] + t_end, phe=jnp.mod(c["phe"] + p["omega"] * t_end, TWO_PI), ge=ve["h"],
                       ue=ve["xd"], xe=c["xe"] + ve["xr"], tau=zero, done=jnp.asarray(True))
        out_step = dict(c, tau=new_tau)
        pick = lambda x, y, z: jnp.where(hit, x, jnp.where(ends, y, z))  # noqa: E731
        return jax.tree_util.tree_map(pick, out_hit, out_end, out_step)

    def contact_branch(c):
        dur, stops = _contact_end(c["phe"], p, ball)
        horizon = p["t_max"] - c["te"]
        ends = dur >= horizon
        dur_eff = jnp.where(ends, horizon, dur)
        dur_eff = jnp.where(jnp.isfinite(dur_eff), dur_eff, 0.0)
        w, A, V = p["omega"], p["A"], p["V"]
        ph = c["phe"] + w * dur_eff
        sr = V * dur_eff + 2.0 * A * jnp.cos(c["phe"] + 0.5 * w * dur_eff) * jnp.sin(0.5 * w * dur_eff)
        sd = V + A * w * jnp.cos(ph)
        ue = jnp.where(stops & ~ends, 0.0, sd)
        if not ball:
            ue = jnp.maximum(ue, 0.0)
        never = ~jnp.isfinite(dur) & ~jnp.isfinite(horizon)
        return dict(c, mode=jnp.where(ends | never, CONTACT, FREE), te=c["te"] + dur_eff, phe=jnp.mod(ph, TWO_PI),
                    ge=zero, ue=ue, xe=c["xe"] + sr, tau=zero, pushed=c["pushed"] + dur_eff, done=ends | never)

    def body_fn(c):
        nxt = jax.lax.cond(c["mode"] == FREE, free_branch, contact_branch, c)
        return dict(nxt, steps=c["steps"] + 1)

    return c0, cond, body_fn


def _simulate(p, init, n, ball):
    c0, cond, body_fn = _loop(p, init, n, ball)
    return jax.lax.while_loop(cond, body_fn, c0)


def _run(p, init, n, ball):
    return _result(p, _simulate(p, init, n, ball), n)


def _result(p, c, n):
    """The :class:`TappingResult` of a finished (or stopped) loop carry ``c``."""
    rec = c["rec"]
    finished = (c["k"] >= n) | c["done"]
    vals = jnp.stack([c["te"], c["xe"], c["ue"]])
    status = first_failure((~p["valid"], RESULTS.invalid_input), (~jnp.all(jnp.isfinite(vals)), RESULTS.nonfinite),
                           (~finished, RESULTS.max_steps))
    bad = ~p["valid"]

    def clean(x):
        return jnp.where(bad, jnp.nan, x)

    return TappingResult(impact_time=clean(rec["t"]), impact_phase=clean(rec["ph"]), velocity_before=clean(rec["ub"]),
                         velocity_after=clean(rec["ua"]), striker_velocity=clean(rec["sd"]),
                         impact_position=clean(rec["x"]), count=c["k"], time=clean(c["te"]), position=clean(c["xe"]),
                         velocity=clean(c["ue"]), gap=clean(c["ge"]), phase=clean(c["phe"]),
                         in_contact=c["mode"] == CONTACT, contact_time=clean(c["pushed"]), steps=c["steps"],
                         status=status)


_run_jit = jax.jit(_run, static_argnums=(2, 3))


def _check_nonneg_concrete(name, x):
    cx = concrete(x)
    if cx is not None and (not np.all(np.isfinite(cx)) or np.any(cx < 0)):
        raise ValueError(f"{name} must be finite and >= 0, got {cx}")


def _params(striker, mu, e, g, t_max, max_steps, stick_speed, time_tol, n_impacts, gap0, velocity0, ball):
    if not isinstance(striker, StrikerMotion):
        raise TypeError(f"striker must be a StrikerMotion, got {type(striker).__name__}")
    if not isinstance(n_impacts, (int, np.integer)) or isinstance(n_impacts, bool) or n_impacts < 1:
        raise ValueError(f"n_impacts must be a positive int (it sets the record size; static), got {n_impacts!r}")
    mu = scalar("mu", mu, low=0.0, strict=False)
    e = scalar("e", e, low=0.0, strict=False)
    ce = concrete(e)
    if ce is not None and ce > 1:
        raise ValueError(f"e must be in [0, 1], got {float(ce)}")
    g = scalar("g", g, low=0.0, unit=" m/s^2")
    t_max = scalar("t_max", t_max, low=0.0, allow_inf=True, unit=" s")
    time_tol = scalar("time_tol", time_tol, low=0.0)
    gap0 = scalar("gap0", gap0, low=0.0, strict=False, unit=" m")
    velocity0 = scalar("velocity0", velocity0, unit=" m/s")
    if not ball:
        _check_nonneg_concrete("velocity0 (the object never moves backwards)", velocity0)
    dtype = jnp.result_type(striker.amplitude, striker.omega, striker.speed, mu, e, g, float)
    A, w, V = (jnp.asarray(x, dtype) for x in (striker.amplitude, striker.omega, striker.speed))
    a = mu.astype(dtype) * g.astype(dtype)
    if stick_speed is None:
        stick_speed = DEFAULT_STICK_SPEED * (A * w + jnp.abs(V) + a / w)
    stick_speed = scalar("stick_speed", stick_speed, low=0.0, strict=False, unit=" m/s")
    if max_steps is None:
        max_steps = 400 * n_impacts + 1000
    max_steps = jnp.asarray(max_steps)
    valid = (jnp.isfinite(A) & (A >= 0) & jnp.isfinite(w) & (w > 0) & jnp.isfinite(V) & (mu >= 0) & (e >= 0) & (e <= 1)
             & jnp.isfinite(a) & (g > 0) & (gap0 >= 0) & jnp.isfinite(gap0) & jnp.isfinite(velocity0)
             & jnp.isfinite(striker.phase) & (ball or (velocity0 >= 0)))
    safe = lambda x, ok_value: jnp.where(valid, x, ok_value)  # noqa: E731
    p = dict(A=safe(A, 0.0), omega=safe(w, 1.0), V=safe(V, 0.0), a=safe(a, 1.0), e=safe(e.astype(dtype), 0.0),
             phase=safe(jnp.asarray(striker.phase, dtype), 0.0), t_max=jnp.where(valid, t_max.astype(dtype), 0.0),
             max_steps=max_steps, stick_speed=stick_speed.astype(dtype), time_tol=time_tol.astype(dtype), valid=valid)
    s0 = p["A"] * jnp.sin(p["phase"])
    init = dict(gap=safe(gap0.astype(dtype), 0.0), velocity=safe(velocity0.astype(dtype), 0.0),
                position=s0 + safe(gap0.astype(dtype), 0.0))
    return p, init


def simulate_tapping(striker, mu, e, *, g=9.81, n_impacts: int = 100, gap0=0.0, velocity0=0.0, t_max=jnp.inf,
                     max_steps=None, stick_speed=None, time_tol=DEFAULT_TIME_TOL, throw: bool = False) -> TappingResult:
    """Simulate 1-D vibratory tapping exactly, event by event (module docstring).

    Parameters
    ----------
    striker : :class:`StrikerMotion` (``s(t) = V t + A sin(omega t + phi_0)`` [m]).
    mu : friction coefficient of the support (deceleration ``mu g`` while moving).
    e : coefficient of restitution in ``[0, 1]``.
    g : [m/s^2].
    n_impacts : impacts to simulate and record (static: the record size).
    gap0 : the object's initial lead over the striker ``x(0) - s(0)`` [m] >= 0.
    velocity0 : the object's initial velocity [m/s] >= 0.
    t_max : stop at this time [s] if ``n_impacts`` have not happened yet (default inf).
    max_steps : bound on the loop iterations (search steps + events; default
        ``400 n_impacts + 1000``; traced).
    stick_speed : rebound speed [m/s] at or below which a pressing contact sticks
        (default ``1e-7 (A omega + |V| + mu g / omega)``; traced).
    time_tol : the search ends in a Newton landing once its safe step is below
        ``time_tol / omega`` (traced; the landing's error is of the order of its square).
    throw : raise (or fail the compiled computation) unless converged.

    Returns
    -------
    :class:`TappingResult` (ground frame: positions from the striker's mean position at
    ``t = 0``; the object starts at ``s(0) + gap0``).

    Failure: ``status`` ``max_steps`` when the iteration bound ran out (the records hold
    the impacts found so far); traced invalid input gives ``invalid_input`` and NaN;
    concrete invalid input raises ``ValueError`` naming the parameter.  Works under
    ``jit``, ``vmap`` and forward-mode AD (``jvp``/``jacfwd``).
    """
    p, init = _params(striker, mu, e, g, t_max, max_steps, stick_speed, time_tol, n_impacts, gap0, velocity0, False)
    out = _run_jit(p, init, int(n_impacts), False)
    check_status(out.status, throw, "simulate_tapping")
    return out


def simulate_bouncing(table, g, e, *, n_impacts: int = 100, height0=0.0, velocity0=0.0, t_max=jnp.inf, max_steps=None,
                      stick_speed=None, time_tol=DEFAULT_TIME_TOL, throw: bool = False) -> TappingResult:
    """The bouncing ball on a vibrating table, exactly (Bapat et al.'s mechanics).

    ``table``: :class:`StrikerMotion` (its ``speed`` is normally 0); ``g`` the
    acceleration pulling the ball onto the table (for tapping: ``mu g``); ``e`` the
    restitution; ``height0`` the ball's initial height above the table [m] and
    ``velocity0`` its initial velocity [m/s] (any sign).  Positions are heights above
    the table's mean position; ``velocity_before/after`` are the ball's velocities.
    A ball resting on the table leaves it when the table's acceleration falls below
    ``-g``.  Otherwise as :func:`simulate_tapping` (which it equals in the frame moving
    at ``V`` for as long as the tapped object does not stop).
    """
    p, init = _params(table, 1.0, e, g, t_max, max_steps, stick_speed, time_tol, n_impacts, height0, velocity0, True)
    out = _run_jit(p, init, int(n_impacts), True)
    check_status(out.status, throw, "simulate_bouncing")
    return out
