r"""Closed-loop positioning in a perturbed world (layer 4; thesis section 7.2: the
positioning experiments, simulated).

:func:`simulate_positioning` repeats: plan the next tap from the current pose
(``plan(pose, goal)``, e.g. ``tapjax.planner("exact-two-tap")``), execute it with
:func:`tapjax.tap` in a world whose parameters differ from the planner's, and replan
from where the body came to rest -- until the plan says ``done``, the planner fails,
or ``max_taps`` taps have been made.  Per tap the world draws (normal deviates ``z``):

* the surface's ``mu (1 + s_mu z)`` and ``torque_scale (1 + s_ts z)`` and the restitution
  ``e + s_e z`` (clipped to ``[0, 1]``; ``mu`` and the torque scale kept above 1 % of
  their nominal values) -- :class:`PositioningNoise`;
* the striker's placement ``(i, j)`` [m] (along the outward normal and across it) with
  the device's ``placement_sd``, its angle with ``angle_sd`` and its speed with the
  relative ``speed_sd``; with a device ``resolution`` ``(position, angle)`` the striker's
  requested position is rounded in the *world* frame (thesis section 7.3.1): a uniform
  error of half a step either way in world ``x`` and ``y``, turned into ``(i, j)`` by the
  strike's world normal, and half an angle step either way on the angle;
* the camera (``PositioningNoise.vision_position`` [m] per axis, ``vision_angle``
  [rad]): the planner sees the pose plus a normal error, drawn again before every plan.
  The striker is placed relative to the pose the camera saw, so the position error
  also displaces it relative to the body, and its body-frame contact is turned by the
  angle error.
  The displaced striker's first contact and arrival speed (its ``deceleration`` over
  the extra travel, its ``tip_radius``) are those of :func:`tapjax.offset_tap`.

Success is decided on the simulated final pose only: within ``tolerance`` of the goal
(``observed_done`` says whether the planner -- through the camera -- believed it was done).
A displaced striker that misses the body (``offset_tap``'s ``unreachable``: the thesis's
rounding to 15 mm can put the rod beside the disk) moves nothing; the tap counts and the
planner replans.
A *replan* is a tap after the first whose plan's ``taps_left`` is not one less than the
previous plan's (the previous plan did not bring the body where it expected).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

from .._core.pytree import pytree_dataclass, set_fields
from .._core.status import RESULTS
from .._core.safe_math import perp, rotate
from .._core.lanes import refill_lanes
from .._core.validation import check_finite, check_pose, poison, scalar
from .._geometry.body import check_body
from .._impact.contact_model import ContactModel
from .._sliding.slide import check_surface
from .reachability import wrap_angle
from .sensitivity import NominalTap, offset_tap

__all__ = ["PositioningNoise", "PositioningRun", "simulate_positioning", "simulate_positioning_batch"]


@pytree_dataclass
class PositioningNoise:
    """Per-tap perturbations of the world (standard deviations): ``mu`` and
    ``torque_scale`` relative, ``e`` absolute; the camera's ``vision_position`` [m, per
    axis] and ``vision_angle`` [rad].  The striker's errors are the device's
    (``placement_sd``, ``angle_sd``, ``speed_sd``, ``resolution``)."""

    mu: jax.Array = 0.0
    torque_scale: jax.Array = 0.0
    e: jax.Array = 0.0
    vision_position: jax.Array = 0.0
    vision_angle: jax.Array = 0.0

    def __post_init__(self):
        set_fields(self, mu=scalar("mu", self.mu, low=0.0, strict=False),
                   torque_scale=scalar("torque_scale", self.torque_scale, low=0.0, strict=False),
                   e=scalar("e", self.e, low=0.0, strict=False),
                   vision_position=scalar("vision_position", self.vision_position, low=0.0, strict=False, unit=" m"),
                   vision_angle=scalar("vision_angle", self.vision_angle, low=0.0, strict=False, unit=" rad"))


@pytree_dataclass
class PositioningRun:
    """Outcome of :func:`simulate_positioning`.

    poses : ``(max_taps + 1, 3)`` world poses ``(x, y, theta)`` [m, m, rad]: the start,
        then the rest pose after each tap (repeated once the run has stopped).
    speeds : ``(max_taps,)`` the commanded striker speeds [m/s] (NaN: no tap).
    taps : number of taps made; final_pose : the last pose; error : ``goal - final_pose``
        (rotation wrapped) [m, m, rad].
    success : the simulated final pose lies within the tolerance of the goal.
    status : :data:`tapjax.RESULTS`: ``converged`` (success), ``max_steps`` (``max_taps``
        ran out), the planner's failure (``unreachable``, ...) or the executed tap's.
    taps_left : ``(max_taps,)`` the plans' ``Tap.taps_left`` (-1: no tap).
    replans : number of replans (module docstring).
    observed_done : the planner declared the goal reached (from the camera's pose).
    planned : ``(max_taps, 3)`` the displacement each tap was planned to make (world,
        from the pose the camera saw; NaN: no tap) [m, m, rad].
    """

    poses: jax.Array
    speeds: jax.Array
    taps: jax.Array
    final_pose: jax.Array
    error: jax.Array
    success: jax.Array
    status: jax.Array
    taps_left: jax.Array = None
    replans: jax.Array = None
    observed_done: jax.Array = None
    planned: jax.Array = None


def _check_inputs(plan, body, surface, device, contact_model, max_taps, noise, tolerance):
    """The concrete checks both simulators make; returns ``(noise, n_taps, tol)``."""
    check_body(body)
    check_surface(surface)
    body.require_boundary()
    for name in ("striker", "placement_sd", "angle_sd", "speed_sd", "resolution", "deceleration", "tip_radius"):
        if not hasattr(device, name):
            raise TypeError(f"device must be a tapjax.Device (it has no {name!r}), got {type(device).__name__}")
    if not isinstance(contact_model, ContactModel):
        raise TypeError(f"contact_model must be a tapjax.ContactModel, got {type(contact_model).__name__}")
    if not callable(plan):
        raise TypeError("plan must be a planner: a callable plan(pose, goal) -> Tap (tapjax.planner)")
    noise = PositioningNoise() if noise is None else noise
    if not isinstance(noise, PositioningNoise):
        raise TypeError(f"noise must be a tapjax.PositioningNoise, got {type(noise).__name__}")
    n_taps = int(max_taps)
    if n_taps < 1:
        raise ValueError(f"max_taps must be an integer >= 1, got {max_taps}")
    tol = jnp.asarray(tolerance, dtype=jnp.result_type(float))
    if tol.shape != (2,):
        raise ValueError(f"tolerance must be (position [m], angle [rad]), got {tolerance!r}")
    return noise, n_taps, tol


def _tap_step(plan, body, surface, device, contact_model, noise, goal):
    """``step(carry, key) -> (carry, (pose, speed, taps_left, planned))``: one tap of the
    closed loop (module docstring); a stopped run's carry comes back unchanged."""
    res_pos, res_ang = device.resolution[0], device.resolution[1]

    def step(carry, key):
        pose, stopped, status, taps, prev_left, replans, seen_done = carry
        k_world, k_dev, k_res, k_cam = jax.random.split(key, 4)
        zc = jax.random.normal(k_cam, (3,), pose.dtype)
        cam = jnp.stack([noise.vision_position * zc[0], noise.vision_position * zc[1], noise.vision_angle * zc[2]])
        seen = pose + cam
        t = plan(seen, goal)
        z = jax.random.normal(k_world, (3,), pose.dtype)
        surf = surface.replace(mu=jnp.maximum(surface.mu * (1.0 + noise.mu * z[0]), 0.01 * surface.mu),
                               torque_scale=jnp.maximum(surface.torque_scale * (1.0 + noise.torque_scale * z[1]),
                                                        0.01 * surface.torque_scale))
        model = contact_model.replace(e=jnp.clip(contact_model.e + noise.e * z[2], 0.0, 1.0))
        zd = jax.random.normal(k_dev, (4,), pose.dtype)
        q = jax.random.uniform(k_res, (3,), pose.dtype, -0.5, 0.5)
        go = ~stopped & ~t.done & (t.status == RESULTS.converged)
        safe = lambda a, default: jnp.where(go, a, default)  # noqa: E731 (a harmless tap where none is made)
        R = body.extent
        # the commanded contact, body frame at the seen orientation -> the true body frame
        contact = rotate(safe(t.contact, jnp.stack([-R, jnp.zeros_like(R)])), cam[2])
        normal = rotate(safe(t.normal, jnp.array([1.0, 0.0], pose.dtype)), cam[2])
        # world offset of the striker from where it should be relative to the true body:
        # the camera's position error plus the world-frame rounding of its placement
        offset = cam[:2] + res_pos * q[:2]
        n_world = rotate(normal, pose[2])
        ij = jnp.stack([-jnp.sum(offset * n_world), jnp.sum(offset * perp(n_world))])
        deviation = jnp.stack([device.placement_sd * zd[0] + ij[0],
                               device.placement_sd * zd[1] + ij[1],
                               device.angle_sd * zd[2] + res_ang * q[2],
                               device.speed_sd * zd[3] * jnp.where(go, t.speed, 0.0)])
        nominal = NominalTap(safe(t.twist0, jnp.zeros(3, pose.dtype)),
                             body.contact_parameter(contact, normal), contact, normal,
                             safe(t.speed, 0.1), safe(t.incidence, 0.0), jnp.asarray(0, jnp.int32), pose,
                             jnp.zeros((), pose.dtype), jnp.zeros(3, pose.dtype), device.tip_radius,
                             device.deceleration, jnp.full(3, jnp.nan, pose.dtype),
                             jnp.asarray(RESULTS.converged, jnp.int32))
        moved = offset_tap(body, surf, device.striker, model, nominal, deviation)
        # a displaced striker that misses the body (``unreachable``) leaves it where it
        # was: the tap counts and the loop replans; any other failure stops the run
        broke = (moved.status != RESULTS.converged) & (moved.status != RESULTS.unreachable)
        new_pose = jnp.where(go & (moved.status == RESULTS.converged), moved.final_pose, pose)
        new_status = jnp.select([stopped, t.done, t.status != RESULTS.converged, broke],
                                [status, RESULTS.converged, t.status, moved.status], RESULTS.max_steps)
        new_stopped = stopped | ~go | broke
        left = jnp.where(go, -1 if t.taps_left is None else t.taps_left, -1).astype(jnp.int32)
        replan = go & (taps > 0) & ((prev_left < 1) | (left != prev_left - 1))
        target = jnp.full(3, jnp.nan, pose.dtype) if t.target is None else t.target
        planned = jnp.where(go, target, jnp.nan)
        out = (new_pose, jnp.where(go, t.speed, jnp.nan), left, planned)
        return (new_pose, new_stopped, new_status.astype(jnp.int32), taps + go.astype(jnp.int32),
                jnp.where(go, left, prev_left), replans + replan.astype(jnp.int32),
                seen_done | (~stopped & t.done)), out

    return step


def _init_carry(start):
    zero = jnp.asarray(0, jnp.int32)
    return (start, jnp.asarray(False), jnp.asarray(RESULTS.max_steps, jnp.int32), zero, jnp.asarray(-1, jnp.int32),
            zero, jnp.asarray(False))


def _run(start, goal, tol, carry, poses, speeds, lefts, planned):
    """The :class:`PositioningRun` of a finished loop."""
    pose, stopped, status, taps, _, replans, seen_done = carry
    err = goal - pose
    err = err.at[2].set(wrap_angle(err[2]))
    # the last tap's pose has not been judged by the planner yet: success is the pose's
    ok = (jnp.sqrt(jnp.sum(err[:2] ** 2)) <= tol[0]) & (jnp.abs(err[2]) <= tol[1])
    status = jnp.where(ok, RESULTS.converged, jnp.where(status == RESULTS.converged, RESULTS.not_converged,
                                                        status)).astype(jnp.int32)
    return PositioningRun(jnp.concatenate([start[None], poses]), speeds, taps, pose, err, ok, status, lefts, replans,
                          seen_done, planned)


def simulate_positioning(plan, body, surface, device, start, goal, key, *, contact_model, max_taps: int = 10,
                         noise=None, tolerance=(1e-3, math.radians(1.0))) -> PositioningRun:
    """Position ``body`` from the world pose ``start`` to ``goal`` (``(x, y, theta)`` [m,
    m, rad]) tap by tap with the planner ``plan`` (module docstring), in a world whose
    ``surface`` and ``contact_model`` are perturbed per tap by ``noise`` (a
    :class:`PositioningNoise`; default none) and whose striker errs as ``device`` says.
    ``key``: a ``jax.random`` key (the run is a pure function of it).

    ``max_taps`` (static) bounds the loop (a ``lax.scan``: the compiled cost is that of
    ``max_taps`` plans and taps, and under ``jax.vmap`` every run pays for all of them;
    :func:`simulate_positioning_batch` runs a Monte-Carlo batch with refilled lanes
    instead, to the same results).  ``jit``/``vmap`` over ``start``, ``goal`` and
    ``key``; no derivatives.  Returns a :class:`PositioningRun`; never raises on traced
    input.  Any convex body with a boundary: the disk planners' bodies (axisymmetric) and,
    with :func:`tapjax.staircase_planner`, a square or polygon (its world taps then run
    with the body's exact mechanics: direct integration, slower).
    """
    noise, n_taps, tol = _check_inputs(plan, body, surface, device, contact_model, max_taps, noise, tolerance)
    start, goal = check_pose(start, "start"), check_pose(goal, "goal")
    step = _tap_step(plan, body, surface, device, contact_model, noise, goal)
    carry, (poses, speeds, lefts, planned) = jax.lax.scan(step, _init_carry(start), jax.random.split(key, n_taps))
    return _run(start, goal, tol, carry, poses, speeds, lefts, planned)


def simulate_positioning_batch(plan, body, surface, device, starts, goals, keys, *, contact_model,
                               max_taps: int = 10, noise=None, tolerance=(1e-3, math.radians(1.0)),
                               lanes: int = 128) -> PositioningRun:
    """:func:`simulate_positioning` of ``N`` runs (``starts``, ``goals``: ``(N, 3)`` world
    poses, or one ``(3,)`` goal for all; ``keys``: ``N`` ``jax.random`` keys), ``lanes``
    (static) runs at a time with refilling (:func:`tapjax._core.lanes.refill_lanes`):
    every pass makes one tap in each lane, and a lane whose run has stopped writes its
    :class:`PositioningRun` and takes the next run.  A Monte-Carlo batch then costs
    about ``N x mean taps / lanes`` passes instead of ``N x max_taps`` lane-taps (most
    runs stop after two or three taps of the ten or twelve allowed).

    Each run makes exactly the taps it makes alone (the same step, the same keys), so
    the result equals ``jax.vmap`` of :func:`simulate_positioning` whatever ``lanes``
    and the order of the batch.  ``jit``-able (``plan`` a pytree argument or closed
    over); forward values only; never raises on traced input.  Returns a
    :class:`PositioningRun` whose fields have a leading axis ``N``.
    """
    noise, n_taps, tol = _check_inputs(plan, body, surface, device, contact_model, max_taps, noise, tolerance)
    starts = jnp.asarray(starts, jnp.result_type(float))
    if starts.ndim != 2 or starts.shape[1] != 3 or starts.shape[0] < 1:
        raise ValueError(f"starts must have shape (N, 3) = world poses (x, y, theta), N >= 1; got {starts.shape}")
    n = starts.shape[0]
    goals = jnp.asarray(goals, starts.dtype)
    if goals.shape == (3,):
        goals = jnp.broadcast_to(goals, (n, 3))
    if goals.shape != (n, 3):
        raise ValueError(f"goals must have shape (3,) or (N, 3) = ({n}, 3); got {goals.shape}")
    keys = jnp.asarray(keys)
    typed = jax.dtypes.issubdtype(keys.dtype, jax.dtypes.prng_key)
    if (keys.ndim != 1 if typed else keys.ndim != 2) or keys.shape[0] != n:
        raise ValueError(f"keys must hold one jax.random key per run ({n}): typed keys of shape ({n},) or raw keys of "
                         f"shape ({n}, k); got shape {keys.shape}")
    raw = jax.random.key_data(keys) if typed else keys
    if int(lanes) < 1:
        raise ValueError(f"lanes must be an integer >= 1, got {lanes}")
    lanes = min(int(lanes), n)
    if typed:
        impl = jax.random.key_impl(keys)
        wrap = lambda k: jax.random.wrap_key_data(k, impl=impl)  # noqa: E731
    else:
        wrap = lambda k: k  # noqa: E731
    for name, arr in (("starts", starts), ("goals", goals)):
        check_finite((name,), (arr,))
    # a traced row with a non-finite entry is all NaN, as check_pose makes it for one run
    starts = poison(starts, jnp.all(jnp.isfinite(starts), -1, keepdims=True))
    goals = poison(goals, jnp.all(jnp.isfinite(goals), -1, keepdims=True))
    dtype = starts.dtype

    def init(i):
        run_keys = jax.random.split(wrap(raw[i]), n_taps)
        keys_raw = jax.random.key_data(run_keys) if typed else run_keys
        return (jnp.asarray(0, jnp.int32), _init_carry(starts[i]), keys_raw, jnp.full((n_taps, 3), jnp.nan, dtype),
                jnp.full((n_taps,), jnp.nan, dtype), jnp.full((n_taps,), -1, jnp.int32),
                jnp.full((n_taps, 3), jnp.nan, dtype))

    def finished(c):
        return c[1][1] | (c[0] >= n_taps)

    def advance(i, c):
        k, carry, run_keys, poses, speeds, lefts, planned = c
        step = _tap_step(plan, body, surface, device, contact_model, noise, goals[i])
        carry, (pose, speed, left, plan_d) = step(carry, wrap(run_keys[jnp.minimum(k, n_taps - 1)]))
        new = (k + 1, carry, run_keys, poses.at[k].set(pose, mode="drop"), speeds.at[k].set(speed, mode="drop"),
               lefts.at[k].set(left, mode="drop"), planned.at[k].set(plan_d, mode="drop"))
        done = finished(c)
        c = jax.tree_util.tree_map(lambda a, b: jnp.where(done, b, a), new, c)
        return c, finished(c)

    def result(i, c):
        k, carry, _, poses, speeds, lefts, planned = c
        # the rows after the run stopped repeat its last pose (as the scan's do)
        poses = jnp.where((jnp.arange(n_taps) < k)[:, None], poses, carry[0])
        return _run(starts[i], goals[i], tol, carry, poses, speeds, lefts, planned)

    shapes = jax.eval_shape(lambda: result(0, init(0)))
    out0 = jax.tree_util.tree_map(lambda s: jnp.zeros((n,) + s.shape, s.dtype), shapes)
    return refill_lanes(n, lanes, init, advance, result, out0)
