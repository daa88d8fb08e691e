r"""Batches of 1-D tapping simulations that keep every lane busy (layer 4).

Under ``jax.vmap`` the event loop of :func:`~.one_d.simulate_tapping` runs until its
*slowest* simulation has finished: every lane pays for the longest one.  The number of
loop iterations per simulation is very uneven -- a few per impact for clean period-one
tapping, hundreds per impact where the gap grazes zero (near-tangential approaches,
chaotic motion) -- so a vmapped batch of random striker motions spends most of its time
on a few lanes.  :func:`simulate_tapping_batch` instead runs ``lanes`` simulations at a
time in one loop whose every pass makes one iteration in each lane; a lane whose
simulation has finished writes its result and takes the next simulation of the batch (:func:`tapjax._core.lanes.refill_lanes`, the loop that
:func:`tapjax.slide_batch` uses too).  The batch then costs about ``N x mean iterations / lanes`` passes instead of
``N x max iterations / lanes``.

Each simulation takes exactly the iterations it takes alone (the same loop body), so
the results are those of :func:`~.one_d.simulate_tapping` to the bit, whatever the
number of lanes or the order of the batch.  Forward values only (for derivatives use
:func:`~.one_d.simulate_tapping` under ``jvp``/``jacfwd``).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, PartitionSpec

from .._core.lanes import refill_lanes
from .._core.status import check_status
from .._core.validation import concrete
from .one_d import DEFAULT_TIME_TOL, StrikerMotion, TappingResult, _loop, _params, _result

__all__ = ["simulate_tapping_batch"]


def _check_batch(name, value, n, ok, allowed):
    """``value`` broadcast to ``(n,)`` floats; concrete entries violating ``ok`` raise
    ``ValueError`` naming the parameter and the first bad simulation."""
    arr = jnp.asarray(value, dtype=float) if not hasattr(value, "dtype") else jnp.asarray(value)
    if arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] != n):
        raise ValueError(f"{name} must be a scalar or of shape ({n},) (one per simulation), got {arr.shape}")
    arr = jnp.broadcast_to(arr, (n,))
    c = concrete(arr)
    if c is not None:
        c = np.asarray(c, dtype=float)
        bad = ~ok(c)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise ValueError(f"{name} must be {allowed}; simulation {i} has {c[i]}")
    return arr


def simulate_tapping_batch(strikers, mu, e, *, g=9.81, n_impacts: int = 100, gap0=0.0, velocity0=0.0,
                           t_max=jnp.inf, max_steps=None, stick_speed=None, time_tol=DEFAULT_TIME_TOL,
                           lanes: int = 64, devices=None, throw: bool = False) -> TappingResult:
    """``N`` 1-D tapping simulations (as :func:`tapjax.simulate_tapping`), ``lanes`` at a
    time with refilling (module docstring).

    Parameters
    ----------
    strikers : a :class:`StrikerMotion` whose fields have a leading batch axis of length
        ``N`` (build it with ``jax.vmap(tapjax.StrikerMotion)(A, omega, V, phase)``).
    mu, e, gap0, velocity0, t_max, stick_speed : scalars or ``(N,)`` arrays, one per
        simulation (meanings and defaults as for :func:`tapjax.simulate_tapping`).
    g, max_steps, time_tol : shared scalars.  ``n_impacts`` (static) sizes the records.
    lanes : simulations integrated side by side per device (static, ``>= 1``; capped at
        ``N``).  The results do not depend on it; the default 64 was the fastest of
        16-1024 on a 2-core CPU (a pass costs a fixed overhead plus the lanes' work, and
        wide carries fall out of cache).
    devices : the devices to split the batch over (default: all local devices; one
        refilling loop per device, ``jax.shard_map``; ``JAX_NUM_CPU_DEVICES=2`` gives a
        CPU two).  The results do not depend on it.
    throw : raise ``RuntimeError`` unless every simulation converged.

    Returns
    -------
    :class:`TappingResult` with a leading axis ``N`` on every field, equal to the
    per-simulation results of :func:`tapjax.simulate_tapping` (tested bit for bit).

    Failure: per simulation as :func:`tapjax.simulate_tapping` (``max_steps``,
    ``invalid_input`` with NaN values for traced bad input, ``nonfinite``); concrete bad
    input raises ``ValueError`` naming the parameter and the simulation.  Works under
    ``jit`` (new values do not recompile); forward values only.
    """
    if not isinstance(strikers, StrikerMotion):
        raise TypeError(f"strikers must be a StrikerMotion with batched fields, got {type(strikers).__name__}")
    amp = jnp.asarray(strikers.amplitude)
    if amp.ndim != 1 or amp.shape[0] < 1:
        raise ValueError("strikers must have fields of shape (N,), N >= 1 (jax.vmap(tapjax.StrikerMotion)(...)); "
                         f"got amplitude of shape {amp.shape}")
    n = amp.shape[0]
    if not isinstance(lanes, (int, np.integer)) or isinstance(lanes, bool) or lanes < 1:
        raise ValueError(f"lanes must be an integer >= 1, got {lanes!r}")
    if not isinstance(n_impacts, (int, np.integer)) or isinstance(n_impacts, bool) or n_impacts < 1:
        raise ValueError(f"n_impacts must be a positive int (it sets the record size; static), got {n_impacts!r}")
    finite = np.isfinite
    cols = dict(
        amplitude=_check_batch("strikers.amplitude", strikers.amplitude, n, lambda c: finite(c) & (c >= 0),
                               "finite and >= 0 m"),
        omega=_check_batch("strikers.omega", strikers.omega, n, lambda c: finite(c) & (c > 0), "finite and > 0 rad/s"),
        speed=_check_batch("strikers.speed", strikers.speed, n, finite, "finite"),
        phase=_check_batch("strikers.phase", strikers.phase, n, finite, "finite"),
        mu=_check_batch("mu", mu, n, lambda c: finite(c) & (c >= 0), "finite and >= 0"),
        e=_check_batch("e", e, n, lambda c: finite(c) & (c >= 0) & (c <= 1), "in [0, 1]"),
        gap0=_check_batch("gap0", gap0, n, lambda c: finite(c) & (c >= 0), "finite and >= 0 m"),
        velocity0=_check_batch("velocity0", velocity0, n, lambda c: finite(c) & (c >= 0),
                               "finite and >= 0 m/s (the object never moves backwards)"),
        t_max=_check_batch("t_max", t_max, n, lambda c: (c > 0) & ~np.isnan(c), "> 0 s (or inf)"),
    )
    if stick_speed is not None:
        cols["stick_speed"] = _check_batch("stick_speed", stick_speed, n, lambda c: finite(c) & (c >= 0),
                                           "finite and >= 0 m/s")
    if max_steps is None:  # (simulate_tapping's default)
        max_steps = 400 * int(n_impacts) + 1000
    max_steps, g, time_tol = jnp.asarray(max_steps), jnp.asarray(g, float), jnp.asarray(time_tol, float)
    devs = tuple(jax.local_devices() if devices is None else devices)
    nd = len(devs)
    if nd > 1:
        size = -(-n // nd) * nd
        cols = {k: jnp.concatenate([v, jnp.repeat(v[-1:], size - n)]) for k, v in cols.items()}
        out = _sharded(devs, int(n_impacts), min(int(lanes), size // nd))(cols, g, max_steps, time_tol)
        out = jax.tree_util.tree_map(lambda x: x[:n], out)
    else:
        out = _batch(cols, g, max_steps, time_tol, int(n_impacts), min(int(lanes), n))
    check_status(out.status, throw, "simulate_tapping_batch")
    return out


@functools.partial(jax.jit, static_argnums=(4, 5))
def _batch(cols, g, max_steps, time_tol, n_impacts, lanes):
    n = cols["amplitude"].shape[0]

    def lane(i):
        i = jnp.minimum(i, n - 1)
        col = {k: v[i] for k, v in cols.items()}
        striker = StrikerMotion(col["amplitude"], col["omega"], col["speed"], col["phase"])
        p, init = _params(striker, col["mu"], col["e"], g, col["t_max"], max_steps, col.get("stick_speed"), time_tol,
                          n_impacts, col["gap0"], col["velocity0"], False)
        return p, _loop(p, init, n_impacts, False)

    def init(i):
        """The lane's carry: its parameters (computed once, not on every pass) and loop
        state."""
        p, (c0, _, _) = lane(i)
        return p, c0

    def advance(i, pc):
        p, c = pc
        unused = dict(gap=p["A"], velocity=p["A"], position=p["A"])  # (only the loop's start needs it)
        _, cond, body = _loop(p, unused, n_impacts, False)
        run = cond(c)
        c = jax.tree_util.tree_map(lambda a, b: jnp.where(run, a, b), body(c), c)
        return (p, c), ~cond(c)

    def result(i, pc):
        return _result(pc[0], pc[1], n_impacts)

    shapes = jax.eval_shape(lambda i: result(i, init(i)), 0)

    def empty(s):
        fill = jnp.nan if jnp.issubdtype(s.dtype, jnp.floating) else 0
        return jnp.full((n,) + s.shape, fill, s.dtype)

    return refill_lanes(n, lanes, init, advance, result, jax.tree_util.tree_map(empty, shapes),
                        collect_at=max(1, lanes // 8))


@functools.lru_cache(maxsize=16)
def _sharded(devices, n_impacts, lanes):
    mesh = Mesh(np.array(devices), ("batch",))
    rep, bat = PartitionSpec(), PartitionSpec("batch")

    def local(cols, g, max_steps, time_tol):
        return _batch(cols, g, max_steps, time_tol, n_impacts, lanes)

    return jax.jit(jax.shard_map(local, mesh=mesh, in_specs=(bat, rep, rep, rep), out_specs=bat, check_vma=False))
