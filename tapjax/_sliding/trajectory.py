"""Slide trajectories sampled at a fixed rate (layer 2): the velocity profiles of Ch. 6,
and what a motion-capture log of a slide is compared with."""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np

from .._core.autodiff import explicit_jacobian
from .._core.interpolation import cubic_hermite
from .._core.pytree import pytree_dataclass
from .._core.safe_math import safe_norm
from .._core.status import RESULTS, check_status
from .._core.validation import check_finite, check_twist
from .._geometry.body import check_body
from .friction import friction_wrench
from .integrator import DEFAULT_RTOL, DEFAULT_S_MAX, Problem, SlideOptions, integrate, inputs_valid, rest, status_of
from .slide import check_surface, slide

__all__ = ["Trajectory", "slide_trajectory", "SlideNodes", "slide_nodes", "evaluate_nodes", "poses_at"]


@pytree_dataclass
class Trajectory:
    """Samples of a slide at a fixed rate (see :func:`slide_trajectory`).

    times (K,) [s]; poses (K, 3) ``(x, y, theta)`` world frame, relative to the start
    position (theta absolute); twists (K, 3) ``(vx, vy, omega)`` world frame; samples
    after rest repeat the rest pose with zero twist.  ``duration`` and ``status`` as in
    :class:`SlideResult` (``converged`` is ``status == 0``); ``complete`` is False when
    ``num_samples`` ended before rest.
    """

    times: jax.Array
    poses: jax.Array
    twists: jax.Array
    duration: jax.Array
    status: jax.Array
    complete: jax.Array

    @property
    def converged(self):
        return self.status == RESULTS.converged


@pytree_dataclass
class SlideNodes:
    """The accepted integration nodes of one slide, from which :func:`poses_at` evaluates
    the motion at any time (what a trajectory fit differentiates).

    times (B,) [s] since the tap; poses (B, 3) world frame ``(x, y, theta)`` relative to
    the start position (theta absolute); twists (B, 3) and accelerations (B, 3) world
    frame; unused buffer rows repeat the last accepted node (index ``last``).
    (NaN when not computed, ``accelerations=False``: then :func:`evaluate_nodes` gives
    positions only).  ``rest_pose`` (3,) and ``duration`` [s]: where and when the slide ends; ``status``
    as for :class:`SlideResult`; ``valid``: the inputs were valid (else NaN values).
    """

    times: jax.Array
    poses: jax.Array
    twists: jax.Array
    accelerations: jax.Array
    last: jax.Array
    rest_pose: jax.Array
    duration: jax.Array
    status: jax.Array
    valid: jax.Array


def _nodes_raw(body, surface, twist0, theta0, opts, nodes, accelerations=True):
    valid = inputs_valid(body, surface, twist0, theta0)
    twist0 = jnp.where(valid, twist0, 0.0)
    theta0 = jnp.where(valid, theta0, 0.0)
    prob = Problem(body, surface, twist0, theta0, opts)
    res, (bu, by) = integrate(prob, opts, record=nodes)
    n_acc = jnp.minimum(res["n_acc"], nodes - 1)
    disp, duration, p_end = rest(prob, res["u"], res["y"], res["piv"], res["jpiv"], res["p_end"])
    res["moving"] = prob.moving
    status = status_of(valid, surface, res, disp, duration, p_end)
    # a buffer too short for the accepted steps: the samples would be wrong
    status = jnp.where((status == RESULTS.converged) & (res["n_acc"] >= nodes - 1), RESULTS.max_steps, status)
    k, r0 = prob.k, prob.r0
    # node times, poses and twists; unused buffer rows repeat the last accepted node
    idx = jnp.arange(bu.shape[0])
    used = idx <= n_acc
    bu = jnp.where(used, bu, bu[n_acc])
    by = jnp.where(used[:, None], by, by[n_acc])
    t_n = by[:, 6]
    nn = by[:, :3] / safe_norm(by[:, :3])[:, None]
    r = r0 * bu
    tw = jnp.stack([r * nn[:, 0], r * nn[:, 1], r * nn[:, 2] / k], axis=-1)
    pose = by[:, 3:6].at[:, 2].add(theta0)  # (the integrator carries theta - theta0)
    if accelerations:
        loads = body.prepared()
        acc = jax.vmap(lambda tw_, th: friction_wrench(loads, surface, tw_, th))(tw, pose[:, 2])
        acc = acc / jnp.stack([body.mass, body.mass, body.inertia])
    else:  # positions only (a trajectory fit): the loads at the nodes cost ~40 % of a slide
        acc = jnp.full_like(tw, jnp.nan)
    rest_pose = jnp.concatenate([disp[:2], (disp[2] + theta0)[None]])
    nan = lambda x: jnp.where(valid, x, jnp.nan)
    return SlideNodes(t_n, nan(pose), nan(tw), nan(acc), n_acc, nan(rest_pose), nan(duration), status, valid)


def evaluate_nodes(nd: SlideNodes, times):
    """Poses and twists (world frame, positions relative to the start) of a slide at
    ``times`` (K,) [s] since the tap: cubic Hermite between nodes, the exact
    constant-deceleration tail beyond the last node, the rest pose after ``duration``;
    times before the tap (``t < 0``) give the start pose with zero twist.  Smooth in the
    times (what makes an unknown impact time fittable)."""
    t_n, pose, tw, acc, n_acc = nd.times, nd.poses, nd.twists, nd.accelerations, nd.last
    duration, rest_pose = nd.duration, nd.rest_pose
    times = jnp.asarray(times, dtype=t_n.dtype)
    last_t = t_n[n_acc]
    j = jnp.clip(jnp.searchsorted(t_n, times, side="right") - 1, 0, t_n.shape[0] - 2)
    j = jnp.minimum(j, jnp.maximum(n_acc - 1, 0))
    ta, tb = t_n[j][:, None], t_n[j + 1][:, None]
    tt = jnp.maximum(times, 0.0)[:, None]
    p_int = cubic_hermite(ta, tb, pose[j], pose[j + 1], tw[j], tw[j + 1], tt)
    v_int = cubic_hermite(ta, tb, tw[j], tw[j + 1], acc[j], acc[j + 1], tt)
    # beyond the last node: constant deceleration to rest (tail or pivot)
    last_pose, last_tw = pose[n_acc], tw[n_acc]
    tail_T = jnp.maximum(duration - last_t, 0.0)
    frac = jnp.clip((times - last_t) / jnp.where(tail_T > 0, tail_T, 1.0), 0.0, 1.0)[:, None]
    p_tail = last_pose + (rest_pose - last_pose) * (1.0 - (1.0 - frac) ** 2)
    v_tail = last_tw * (1.0 - frac)
    after = (times > last_t)[:, None]
    poses = jnp.where(after, p_tail, p_int)
    twists = jnp.where(after, v_tail, v_int)
    at_rest = (times >= duration)[:, None]
    poses = jnp.where(at_rest, rest_pose, poses)
    twists = jnp.where(at_rest, 0.0, twists)
    before = (times < 0)[:, None]
    poses = jnp.where(before, pose[0], poses)
    twists = jnp.where(before, 0.0, twists)
    return poses, twists


@functools.lru_cache(maxsize=None)
def _differentiable_nodes(nodes, accelerations):
    return explicit_jacobian(lambda args: _nodes_raw(*args, nodes, accelerations))


def slide_nodes(body, surface, twist0, theta0, opts: SlideOptions, nodes: int, *, reverse: bool = True,
                accelerations: bool = True) -> SlideNodes:
    """The integration nodes of one slide (traceable; ``nodes`` static: the buffer
    length, at least the accepted steps + 1, else ``status`` is ``max_steps``).

    ``reverse=True``: forward and reverse mode (explicit Jacobian) in every float input;
    ``False``: forward mode only (``jacfwd`` through the loop: compiles faster and runs
    ~15 % faster -- what a Gauss-Newton fit needs).  ``accelerations=False`` skips the
    loads at the nodes (positions only)."""
    if reverse:
        return _differentiable_nodes(int(nodes), bool(accelerations))((body, surface, twist0, theta0, opts))
    return _nodes_raw(body, surface, twist0, theta0, opts, int(nodes), bool(accelerations))


def poses_at(body, surface, twist0, theta0, times, opts: SlideOptions, nodes: int, *, reverse: bool = True,
             twists: bool = True):
    """``(poses (K, 3), twists (K, 3) or None, nodes)`` of a slide at ``times`` [s] since
    the tap (traceable; see :func:`slide_nodes` and :func:`evaluate_nodes`;
    ``twists=False``: positions only, cheaper)."""
    nd = slide_nodes(body, surface, twist0, theta0, opts, nodes, reverse=reverse, accelerations=twists)
    poses, tw = evaluate_nodes(nd, times)
    return poses, (tw if twists else None), nd


@functools.partial(jax.jit, static_argnums=(6,))
def _trajectory_jit(body, surface, twist0, theta0, times, opts, nodes):
    poses, twists, nd = poses_at(body, surface, twist0, theta0, times, opts, nodes)
    poses = jnp.where(nd.valid, poses, jnp.nan)
    twists = jnp.where(nd.valid, twists, jnp.nan)
    complete = times[-1] >= nd.duration
    return Trajectory(times, poses, twists, nd.duration, nd.status, complete)


def slide_trajectory(body, surface, twist0, theta0=0.0, *, rate=500.0, num_samples: int | None = None,
                     times=None, rtol=DEFAULT_RTOL, max_steps: int = 1024, s_max=DEFAULT_S_MAX,
                     throw: bool = False) -> Trajectory:
    """Sample a slide at ``rate`` [Hz] from the tap until rest (then padded with rest),
    or at given ``times``.

    ``twist0`` is the initial world-frame twist, ``theta0`` the initial orientation.
    ``num_samples`` (static: it sets the output length) fixes the number of samples;
    ``None`` runs :func:`slide` first and uses ``ceil(duration * rate) + 2`` samples (not
    usable under ``jit``; pass a number there).  ``times`` (K,) [s since the tap,
    increasing; traced] replaces the fixed-rate grid (``rate`` and ``num_samples`` are
    then ignored); times before the tap give the start pose.  ``max_steps`` (static) sizes the buffer
    of integration nodes and bounds the steps; ``rate``, ``rtol`` and ``s_max`` are
    traced.  Between integration nodes the pose and twist are cubic Hermite
    interpolants (using twist and friction acceleration as derivatives); the last
    ``exp(-2 s_max)`` of the energy, and a pivot about a support point, follow the exact
    constant-deceleration motion in time.  These are the velocity profiles of Ch. 6.
    Differentiable in forward and reverse mode (explicit Jacobian) with respect to the
    twist, orientation, surface and body; ``status``/``throw`` as for :func:`slide`.

    Example
    -------
    >>> import tapjax
    >>> tr = tapjax.slide_trajectory(tapjax.disk(0.05, 0.1), tapjax.Surface(0.25), [1.0, 0.0, 5.0])
    >>> tr.poses.shape[1], bool(tr.complete)
    (3, True)
    """
    check_body(body)
    check_surface(surface)
    twist0 = check_twist(twist0, "twist0")
    theta0 = jnp.asarray(theta0, dtype=twist0.dtype)
    check_finite(("theta0",), (theta0,))
    if not (isinstance(rate, (int, float, np.floating)) and rate > 0 and math.isfinite(rate)) and not isinstance(
            rate, jax.core.Tracer):
        raise ValueError(f"rate must be a positive number of samples per second, got {rate!r}")
    if int(max_steps) < 2:
        raise ValueError(f"max_steps must be an integer >= 2, got {max_steps}")
    opts = SlideOptions(rtol, max_steps, s_max)
    if times is not None:
        times = jnp.asarray(times, dtype=twist0.dtype)
        if times.ndim != 1 or times.shape[0] < 1:
            raise ValueError(f"times must be a 1-D array of sample times [s], got shape {times.shape}")
        check_finite(("times",), (times,))
    else:
        if num_samples is None:
            res = slide(body, surface, twist0, theta0, rtol=rtol, s_max=s_max)
            dur = float(res.duration)
            if not np.isfinite(dur) or not bool(res.converged):
                raise ValueError("the slide did not come to rest (mu = 0?); pass num_samples explicitly")
            num_samples = int(math.ceil(dur * rate)) + 2
        if int(num_samples) < 2:
            raise ValueError(f"num_samples must be >= 2, got {num_samples}")
        times = jnp.arange(int(num_samples), dtype=twist0.dtype) / jnp.asarray(rate, twist0.dtype)
    tr = _trajectory_jit(body, surface, twist0, theta0, times, opts, int(max_steps) + 1)
    check_status(tr.status, throw, "slide_trajectory did not come to rest")
    return tr
