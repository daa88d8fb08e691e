r"""Double impacts of a free striker (layer 4; thesis section 5.2.1, Fig. 5.2).

A spring-loaded tapper's striker is free after the first impact ("the tapper tip should
be free to rebound", section 5.3), so when it keeps moving forward it can catch the
sliding object and hit it again -- the double impacts the thesis measured with its first
spring-loaded device (Fig. 5.2).  :func:`double_impact` simulates the first impact
(:func:`tapjax.collide` of the striker at ``speed`` / ``incidence`` with the object at
rest), then the striker and the object after it, and reports whether and when they
touch again; a second contact is resolved with :func:`tapjax.collide` as well.

Model (re-derived)
------------------
* The striker's tip is a ball of radius ``device.tip_radius`` (0: a point) whose
  centre starts at ``p - r n`` (``p`` the first contact, ``n`` the inward normal, world
  frame) and moves with the striker's post-impact velocity ``v_s'`` (from ``collide``),
  decelerating at the device's constant ``k`` (``device.deceleration``, the ``k`` of
  Eqs. 7.17-7.18 as :class:`Device` defines it: ``|v| = |v_s'| - k t`` until it stops,
  so it travels ``s(t) = |v_s'| t - k t^2 / 2``).  A rebounding striker (``v_s'``
  pointing away) moves away along its rebound direction in the same way.
* The object slides from rest pose ``pose`` with the first impact's twist
  (:func:`tapjax.slide` nodes, interpolated in time as :func:`tapjax.slide_trajectory`
  does).
* The gap is the distance from the tip's centre to the object's outline minus ``r``
  (a circle for disks, rings and annuli; the exact point-to-convex-polygon distance
  for polygons).  It is sampled on ``samples`` times over the slide and as many after
  the object has come to rest (until the striker has stopped, or has travelled far
  enough to have passed the object), and the first sign change is refined by bisection
  on the interpolated motion (60 halvings).  A contact shorter than the sample spacing
  (a near-tangent graze) can be missed.
* The second collision's contact is the point of the outline nearest the tip's
  centre and its normal the outline's (:meth:`contact_normal`; at a polygon vertex the
  lower-numbered edge's), the velocities those of the object's and striker's motions at
  that time.  The slide after the second impact is integrated to rest (``final_pose``);
  a third contact is not looked for.

1-D check (tests): a central tap of a disk by a rod of mass ``m``: the object leaves at
``v_o = (1 + e) m v / (m + M)``, the striker with ``v_s' = (m - e M) v / (m + M)`` (so
it follows the object iff ``m > e M``), the object decelerates at ``mu g`` and the
striker at ``k``; while both move the gap is ``(v_o - v_s') t - (mu g - k) t^2 / 2`` with
``v_o - v_s' = e v``, so the striker catches up at ``t* = 2 e v / (mu g - k)`` if that is
before the object stops (``v_o / (mu g)``); otherwise it reaches the resting object if
its travel ``v_s'^2 / (2 k)`` exceeds the object's ``v_o^2 / (2 mu g)``.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

from .._core.pytree import pytree_dataclass
from .._core.safe_math import rotate, safe_norm
from .._core.status import RESULTS, check_status, first_failure
from .._core.validation import check_pose, concrete, scalar, vector
from .._geometry.body import check_body
from .._impact.contact_model import ContactModel
from .._impact.strike import Collision, collide, unit_normal
from .._sliding.integrator import DEFAULT_RTOL, DEFAULT_S_MAX, SlideOptions
from .._sliding.slide import check_surface, slide
from .._sliding.trajectory import evaluate_nodes, slide_nodes
from .device import check_device

__all__ = ["DoubleImpact", "double_impact"]

_BISECTIONS = 60


@pytree_dataclass
class DoubleImpact:
    """Outcome of :func:`double_impact` (world frame unless the name says otherwise).

    first : the first impact's :class:`tapjax.Collision` (object at rest).
    caught : the striker touches the object again (a double impact).
    time : time of the second contact after the first [s] (NaN: none).
    pose_at_contact : the object's pose ``(x, y, theta)`` at the second contact [m, m, rad].
    striker_position : the tip's centre at the second contact [m].
    contact, normal : the second contact point and inward normal, body frame at
        ``pose_at_contact`` (NaN: none).
    second : the second impact's :class:`tapjax.Collision` (NaN fields when none).
    striker_velocity : the striker's velocity just after the first impact [m/s] (2,).
    min_gap : the smallest sampled gap after the first impact [m] (negative: caught).
    final_pose : where the object rests -- after the slide that follows the second impact
        when ``caught`` (a third contact is not looked for; NaN with ``resolve=False``),
        else after the first slide.
    single_pose : where the object would rest without the second impact.
    status : :data:`tapjax.RESULTS`: ``converged``; the first collision's or a slide's
        failure (``invalid_input``, ``max_steps``, ...); ``not_converged`` when the
        gap closed but the bodies were not approaching at the refined contact (a graze
        the sampling could not resolve).  ``caught`` is False unless ``converged``.
    """

    first: Collision
    caught: jax.Array
    time: jax.Array
    pose_at_contact: jax.Array
    striker_position: jax.Array
    contact: jax.Array
    normal: jax.Array
    second: Collision
    striker_velocity: jax.Array
    min_gap: jax.Array
    final_pose: jax.Array
    single_pose: jax.Array
    status: jax.Array

    @property
    def converged(self):
        return self.status == RESULTS.converged


def _outline(body):
    """``(gap_fn, closest_fn)`` of the body's outline in its body frame: the signed
    distance of a point to the outline (negative inside) and the nearest outline point."""
    if body.is_axisymmetric:
        R = body.boundary_radius

        def dist(q):
            return safe_norm(q) - R

        def closest(q):
            return R * q / safe_norm(q)

        return dist, closest
    verts = getattr(body, "vertices", None)
    if verts is None or not getattr(body, "has_boundary", False):
        raise ValueError("double_impact needs a circular outline (disk, ring, annulus) or a convex polygon, got "
                         f"{type(body).__name__}")

    def segments(q):
        v = body.vertices
        d = jnp.roll(v, -1, axis=0) - v
        t = jnp.clip(jnp.sum((q - v) * d, -1) / jnp.sum(d * d, -1), 0.0, 1.0)
        return v + t[:, None] * d, d, v

    def dist(q):
        near, d, v = segments(q)
        out_n = jnp.stack([d[:, 1], -d[:, 0]], -1) / safe_norm(d)[:, None]  # outward (vertices are CCW)
        offset = jnp.max(jnp.sum((q - v) * out_n, -1))
        outside = jnp.min(jnp.sqrt(jnp.sum((q - near) ** 2, -1)))
        return jnp.where(offset > 0, outside, offset)

    def closest(q):
        near, _, _ = segments(q)
        return near[jnp.argmin(jnp.sum((q - near) ** 2, -1))]

    return dist, closest


def _striker_travel(speed, k, t):
    """Distance [m] a striker leaving at ``speed`` and decelerating at ``k`` has travelled at ``t``."""
    stop = jnp.where(k > 0, speed / jnp.where(k > 0, k, 1.0), jnp.inf)
    tt = jnp.minimum(t, stop)
    return speed * tt - 0.5 * k * tt * tt


def _time_to_travel(speed, k, s):
    """The time the striker needs for the distance ``s`` (inf: it stops before)."""
    disc = speed * speed - 2.0 * k * s
    t_k = (speed - jnp.sqrt(jnp.maximum(disc, 0.0))) / jnp.where(k > 0, k, 1.0)
    t0 = s / jnp.where(speed > 0, speed, 1.0)
    t = jnp.where(k > 0, t_k, t0)
    return jnp.where((disc >= 0) & (speed > 0), t, jnp.inf)


@functools.partial(jax.jit, static_argnames=("samples", "nodes", "resolve"))
def _double(body, surface, striker, model, k, r_tip, pose, contact, normal, speed, incidence, opts, samples, nodes,
            resolve):
    dtype = pose.dtype
    theta = pose[2]
    n_world = rotate(normal, theta)
    vs = rotate(speed * rotate(normal, incidence), theta)
    zero = jnp.zeros((), dtype)
    first = collide(body, striker, contact=contact, normal=normal, twist=jnp.zeros(3, dtype),
                    striker_twist=jnp.stack([vs[0], vs[1], zero]), contact_model=model, pose=pose)
    ok_first = first.mode != -1
    tw0 = jnp.where(ok_first, first.twist, 0.0)
    nd = slide_nodes(body, surface, tw0, theta, opts, nodes, reverse=False)
    T = jnp.where(jnp.isfinite(nd.duration), nd.duration, 0.0)
    v_after = jnp.where(ok_first, first.striker_twist[:2], 0.0)
    s_speed = jnp.sqrt(jnp.sum(v_after**2))
    u_dir = v_after / jnp.where(s_speed > 0, s_speed, 1.0)
    c0 = pose[:2] + rotate(contact, theta) - r_tip * n_world
    dist, closest = _outline(body)

    def state(t):
        p, w = evaluate_nodes(nd, jnp.reshape(t, (1,)))
        obj = jnp.concatenate([pose[:2] + p[0, :2], p[0, 2:]])
        tip = c0 + u_dir * _striker_travel(s_speed, k, t)
        return obj, w[0], tip

    def gap(t):
        obj, _, tip = state(t)
        q = rotate(tip - obj[:2], -obj[2])
        return dist(q) - r_tip

    # after rest: the striker must pass the object within the distance from its position to the object plus its size
    _, _, tip_T = state(T)
    reach = jnp.sqrt(jnp.sum((tip_T - (pose[:2] + nd.rest_pose[:2])) ** 2)) + body.extent + r_tip
    t_pass = _time_to_travel(s_speed, k, _striker_travel(s_speed, k, T) + reach)
    t_stop = jnp.where(k > 0, s_speed / jnp.where(k > 0, k, 1.0), jnp.inf)
    t_end = jnp.maximum(T, jnp.minimum(jnp.minimum(t_pass, t_stop), T + 1e3 * (T + 1.0)))
    grid1 = jnp.linspace(0.0, 1.0, samples + 1, dtype=dtype)[1:]
    times = jnp.concatenate([T * grid1, T + (t_end - T) * grid1])
    gaps = jax.vmap(gap)(times)
    closed = gaps < 0
    any_closed = jnp.any(closed)
    i = jnp.argmax(closed)
    lo = jnp.where(i > 0, times[jnp.maximum(i - 1, 0)], 0.0)
    hi = times[i]

    def bisect(_, bracket):
        a, b = bracket
        m = 0.5 * (a + b)
        neg = gap(m) < 0
        return jnp.where(neg, a, m), jnp.where(neg, m, b)

    lo, hi = jax.lax.fori_loop(0, _BISECTIONS, bisect, (lo, hi))
    t_hit = hi
    obj, w_obj, tip = state(t_hit)
    q = rotate(tip - obj[:2], -obj[2])
    p_body = closest(q)
    n_body = body.contact_normal(p_body)
    v_tip = u_dir * jnp.maximum(s_speed - k * t_hit, 0.0)
    spin_s = jnp.where(ok_first, first.striker_twist[2], 0.0)
    safe = any_closed & ok_first
    second = collide(body, striker, contact=jnp.where(safe, p_body, contact),
                     normal=jnp.where(safe, n_body, normal),
                     twist=jnp.where(safe, w_obj, 0.0),
                     striker_twist=jnp.where(safe, jnp.stack([v_tip[0], v_tip[1], spin_s]), first.striker_twist),
                     contact_model=model, pose=jnp.where(safe, obj, pose))
    approaching = second.mode != -1
    caught = safe & approaching
    single = jnp.concatenate([pose[:2] + nd.rest_pose[:2], nd.rest_pose[2:]])
    if resolve:
        after = slide(body, surface, jnp.where(caught, second.twist, 0.0), jnp.where(caught, obj[2], theta),
                      rtol=opts.rtol, max_steps=opts.max_steps, s_max=opts.s_max)
        final, after_status = jnp.where(caught, obj + after.displacement, single), after.status
    else:
        final, after_status = jnp.where(caught, jnp.nan, single), jnp.asarray(RESULTS.converged, jnp.int32)
    status = first_failure((~ok_first, RESULTS.invalid_input),
                           (nd.status != RESULTS.converged, nd.status),
                           (safe & ~approaching, RESULTS.not_converged),
                           (caught & (after_status != RESULTS.converged), after_status))
    caught = caught & (status == RESULTS.converged)
    nan = jnp.nan
    nan_collision = jax.tree_util.tree_map(lambda a: jnp.where(caught, a, nan) if jnp.issubdtype(a.dtype, jnp.floating)
                                           else jnp.where(caught, a, -1), second)
    return DoubleImpact(first, caught, jnp.where(caught, t_hit, nan), jnp.where(caught, obj, nan),
                        jnp.where(caught, tip, nan), jnp.where(caught, p_body, nan), jnp.where(caught, n_body, nan),
                        nan_collision, jnp.where(ok_first, v_after, nan), jnp.min(gaps), final, single,
                        status.astype(jnp.int32))


def double_impact(body, surface, device, contact_model, *, contact, normal, speed, incidence, pose=None,
                  samples: int = 256, resolve: bool = True, rtol=DEFAULT_RTOL, max_steps: int = 1024,
                  s_max=DEFAULT_S_MAX, throw: bool = False) -> DoubleImpact:
    """Whether the striker of ``device`` hits ``body`` a second time after the tap
    ``(contact, normal, speed, incidence)`` of the body resting at ``pose`` (module
    docstring: the striker leaves the first impact freely and decelerates at
    ``device.deceleration``; its tip is a ball of ``device.tip_radius``).

    Parameters as for :func:`tapjax.tap`: ``contact`` and the inward ``normal`` in the
    body frame [m], ``speed`` [m/s] and ``incidence`` [rad, CCW from the inward normal],
    ``pose`` the world-frame ``(x, y, theta)`` (default: the identity).  ``samples``
    (static): gap samples over the slide and again after it; ``max_steps`` (static):
    the slide's step bound and node buffer; ``resolve`` (static): integrate the slide
    after a second impact (``final_pose``; False: ``final_pose`` is NaN when ``caught``,
    and one integrator less is compiled); ``rtol``, ``s_max``: as for
    :func:`tapjax.slide` (traced).

    Returns a :class:`DoubleImpact` (world frame; ``caught`` and the second
    :class:`tapjax.Collision`).  ``jit``/``vmap`` over the strike, the pose and every
    physical leaf; values only (the contact time is found by sampling and bisection: no
    derivatives are defined through the detection).  Concrete bad input raises
    ``ValueError`` naming the parameter; traced bad input gives a non-converged
    ``status``; ``throw=True`` raises when the status is not ``converged``.  Disks, rings,
    annuli and convex polygons (else ``ValueError``).
    """
    check_body(body)
    check_surface(surface)
    check_device(device)
    if not isinstance(contact_model, ContactModel):
        raise TypeError(f"contact_model must be a tapjax.ContactModel, got {type(contact_model).__name__}")
    body.require_boundary()
    _outline(body)
    if int(samples) < 2:
        raise ValueError(f"samples must be an integer >= 2, got {samples}")
    if int(max_steps) < 2:
        raise ValueError(f"max_steps must be an integer >= 2, got {max_steps}")
    contact = vector("contact", contact, 2)
    if contact.shape != (2,):
        raise ValueError(f"contact must have shape (2,), got {contact.shape} (use jax.vmap for batches)")
    normal = unit_normal(normal)
    speed = scalar("speed", speed, low=0.0, unit=" m/s")
    incidence = scalar("incidence", incidence, unit=" rad")
    ci = concrete(incidence)
    if ci is not None and abs(float(ci)) >= jnp.pi / 2:
        raise ValueError(f"incidence must be an angle in (-pi/2, pi/2) [rad] from the inward normal, got {float(ci)}")
    pose = check_pose(pose, "pose")
    opts = SlideOptions(rtol, max_steps, s_max)
    dtype = jnp.result_type(pose, contact, speed)
    out = _double(body, surface, device.striker, contact_model, device.deceleration, device.tip_radius,
                  pose.astype(dtype), contact.astype(dtype), normal.astype(dtype), speed.astype(dtype),
                  incidence.astype(dtype), opts, int(samples), int(max_steps) + 1, bool(resolve))
    check_status(out.status, throw, "double_impact: the first impact or a slide failed")
    return out
