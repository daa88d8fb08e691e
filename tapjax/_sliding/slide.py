"""Slides to rest (layer 2): the public :func:`slide` and its result.

Two methods, chosen by the user and never by the batch size: ``"direct"`` integrates
every slide (:mod:`.integrator`), ``"table"`` looks disks and annuli up in their
one-variable table (:mod:`.table`), built per call or passed in by the user.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, PartitionSpec

from .._core.pytree import pytree_dataclass
from .._core.status import RESULTS, check_status, first_failure
from .._core.validation import as_float, check_finite, check_twist, concrete
from .._geometry.body import check_body
from .batch_loop import slide_lanes
from .derivatives import differentiable_slide
from .integrator import DEFAULT_MAX_STEPS, DEFAULT_RTOL, DEFAULT_S_MAX, SlideOptions
from .surface import Surface
from .table import AxisymmetricTable, axisymmetric_table, check_tabulable, table_slide

__all__ = ["SlideResult", "slide", "slide_batch", "SLIDE_METHODS", "check_surface"]

SLIDE_METHODS = ("direct", "table", "auto")


@pytree_dataclass
class SlideResult:
    """Outcome of :func:`slide`.

    displacement : ``(dx, dy, dtheta)`` world frame, relative to the start pose [m, m, rad].
    duration : time to come to rest [s].
    status : :data:`tapjax.RESULTS` code; ``converged`` is ``status == 0``.
    steps : number of accepted integration steps (0 for a table lookup).
    """

    displacement: jax.Array
    duration: jax.Array
    status: jax.Array
    steps: jax.Array

    @property
    def converged(self):
        """True when the slide came to rest within ``max_steps`` with positive
        dissipation throughout and finite values (``status == RESULTS.converged``)."""
        return self.status == RESULTS.converged


def check_surface(surface):
    if not isinstance(surface, Surface):
        raise TypeError(f"surface must be a tapjax.Surface, got {type(surface).__name__}")


def _same(a, b):
    """Whether two pytrees are concretely identical (``None`` if either is traced)."""
    la, lb = jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)
    if type(a) is not type(b) or len(la) != len(lb):
        return False
    for x, y in zip(la, lb):
        cx, cy = concrete(x), concrete(y)
        if cx is None or cy is None:
            return None
        if cx.shape != cy.shape or not np.array_equal(cx, cy):
            return False
    return True


def check_table(table, body, surface):
    """``ValueError`` when ``table`` was (concretely) built for another body or surface."""
    if not isinstance(table, AxisymmetricTable):
        raise TypeError(f"table must be a tapjax.AxisymmetricTable (tapjax.axisymmetric_table), got "
                        f"{type(table).__name__}")
    if _same(table.body, body) is False or _same(table.surface, surface) is False:
        raise ValueError("table was built for another body or surface: build it with "
                         "tapjax.axisymmetric_table(body, surface) for the ones you slide")


def slide(body, surface, twist0, theta0=0.0, *, method: str = "auto", table=None, rtol=DEFAULT_RTOL,
          max_steps=DEFAULT_MAX_STEPS, s_max=DEFAULT_S_MAX, duration_rtol=None, throw: bool = False) -> SlideResult:
    """Slide a body from ``twist0`` to rest.

    Parameters
    ----------
    body : any tapjax body.
    surface : :class:`Surface`.
    twist0 : ``(vx, vy, omega)`` initial **world-frame** velocity of the centre of mass
        [m/s] and spin [rad/s]; or a batch of shape ``(N, 3)``.
    theta0 : initial orientation [rad] (scalar, or ``(N,)`` for a batch).
    method : ``"direct"`` integrates every slide (about 1e-9 relative); ``"table"``
        (disks and annuli) builds the one-variable displacement table of the body on
        this surface (:func:`tapjax.axisymmetric_table`, milliseconds) and looks every
        twist up in it (about 2e-8 relative; see the table's docstring); ``"auto"``
        (default) is ``"table"`` when a ``table`` is passed and ``"direct"`` otherwise --
        never a choice by batch size.
    table : an :class:`AxisymmetricTable` to look the slides up in (implies the table
        method; built once by the user for many calls).  Derivatives with respect to the
        body and surface flow through the table's own leaves, so build it inside the
        function you differentiate (or use ``method="table"``).
    rtol, max_steps, s_max : integration settings (:class:`~tapjax._sliding.integrator.
        SlideOptions`; traced: new values do not recompile).  The table is built at its
        own tolerance.
    duration_rtol : tolerance of the duration's tail (direct integration; default
        ``None``: ``rtol``).  ``inf`` stops each slide once its displacement has settled
        -- about a quarter fewer steps when only the final pose is wanted; the duration
        is then good to about ``1e-5`` relative at ``rtol = 1e-8`` (module docstring of
        :mod:`tapjax._sliding.integrator`).
    throw : raise ``RuntimeError`` when a slide did not converge (under ``jit``/``vmap``
        the compiled computation fails with the message) instead of returning its status.

    Returns
    -------
    :class:`SlideResult`: ``displacement = (dx, dy, dtheta)`` (world frame, relative to
    the start pose), ``duration``, ``status`` (``converged``) and ``steps``.  A zero twist
    gives a zero displacement.  Not converged: ``max_steps`` ran out; ``no_dissipation``
    when ``mu = 0`` (nothing stops) or the model injects energy (possible only with
    ``torque_scale != 1`` on nonaxisymmetric bodies); ``invalid_input`` (NaN values) for
    traced non-finite twists, orientations or bodies, or an invalid traced surface.
    Concrete invalid input raises ``ValueError`` naming the parameter.

    Works under ``jit`` and ``vmap``; differentiable with ``jvp``/``jacfwd`` and with
    ``grad``/``jacrev`` (reverse mode is served by an explicit forward-mode Jacobian of
    the adaptive loop) with respect to the twist, the orientation, the surface leaves
    and the body's parameters, by either method.  A batch of N twists gives the same
    numbers as N single calls, for every N.

    Example
    -------
    >>> import tapjax
    >>> r = tapjax.slide(tapjax.disk(0.05, 0.1), tapjax.Surface(0.25), [1.0, 0.0, 0.0])
    >>> round(float(r.displacement[0]), 9), bool(r.converged)   # v0^2 / (2 mu g)
    (0.203873598, True)
    """
    check_body(body)
    check_surface(surface)
    if method not in SLIDE_METHODS:
        raise ValueError(f"method must be one of {SLIDE_METHODS}, got {method!r}")
    if table is not None:
        if method == "direct":
            raise ValueError("a table was passed with method='direct'; drop one of them")
        check_table(table, body, surface)
        method = "table"
    opts = SlideOptions(rtol, max_steps, s_max, duration_rtol)
    arr = as_float(twist0)
    if arr.ndim == 2:
        if arr.shape[-1] != 3:
            raise ValueError(f"twist0 must have shape (3,) or (N, 3) = (vx, vy, omega), got {arr.shape}")
        check_finite(("twist0",), (arr,))
        theta0 = jnp.asarray(theta0, arr.dtype)
        if theta0.shape not in ((), (arr.shape[0],)):
            raise ValueError(f"theta0 must be a scalar or of shape ({arr.shape[0]},), got {theta0.shape}")
        theta0 = jnp.broadcast_to(theta0, arr.shape[:1])
    else:
        arr = check_twist(arr, "twist0")
        theta0 = jnp.asarray(theta0, dtype=arr.dtype)
        if theta0.shape != ():
            raise ValueError(f"theta0 must be a scalar, got shape {theta0.shape}")
    check_finite(("theta0",), (theta0,))
    if method == "table":
        check_tabulable(body)
        res = _table_lookup(body, surface, arr, table)
    elif arr.ndim == 2:
        res = _direct_many(body, surface, arr, theta0, opts)
    else:
        res = _direct_one(body, surface, arr, theta0, opts)
    check_status(res.status, throw, "slide did not come to rest")
    return res


def _direct(body, surface, twist0, theta0, opts):
    d, t, status, n = differentiable_slide((body, surface, twist0, theta0, opts))
    return SlideResult(d, t, status, n)


_direct_one = jax.jit(_direct)


@jax.jit
def _direct_many(body, surface, twists, theta0, opts):
    return jax.vmap(_direct, in_axes=(None, None, 0, 0, None))(body, surface, twists, theta0, opts)


@jax.jit
def _table_lookup(body, surface, twists, table):
    if table is None:
        table = axisymmetric_table(body, surface)

    def one(tw):
        disp, dur = table_slide(table, tw)
        valid = jnp.all(jnp.isfinite(tw)) & surface.valid()
        finite = jnp.all(jnp.isfinite(disp)) & jnp.isfinite(dur)
        status = first_failure((~valid, RESULTS.invalid_input), (table.status != RESULTS.converged, table.status),
                               (~finite, RESULTS.nonfinite))
        disp = jnp.where(valid, disp, jnp.nan)
        return SlideResult(disp, jnp.where(valid, dur, jnp.nan), status, jnp.zeros((), jnp.int32))

    return jax.vmap(one)(twists) if twists.ndim == 2 else one(twists)


def slide_batch(body, surface, twists, theta0=0.0, *, lanes: int = 128, rtol=DEFAULT_RTOL,
                max_steps=DEFAULT_MAX_STEPS, s_max=DEFAULT_S_MAX, duration_rtol=None, devices=None,
                throw: bool = False) -> SlideResult:
    """Many slides to rest, fast: the forward-only batch of :func:`slide`.

    Parameters
    ----------
    body, surface : as for :func:`slide` (one body and surface for the whole batch).
    twists : ``(N, 3)`` initial **world-frame** twists ``(vx, vy, omega)`` [m/s, rad/s].
    theta0 : initial orientations [rad], scalar or ``(N,)``.
    lanes : slides integrated at once per device (static).  Each pass of the loop makes
        one step in every lane and a lane whose slide has stopped takes the next one, so
        the batch costs about the *mean* number of steps per slide, where ``jax.vmap``
        of :func:`slide` costs the *largest* (:mod:`tapjax._sliding.batch_loop`).
        Results do not depend on it (nor on the order of the batch).  The default 128
        was the fastest measured on this project's 2-core CPU (random heptagon slides at
        rtol 1e-8, one device: 128 lanes about 1.6x 1024 lanes; squares 1.7x, disks
        1.06x; 256 and 384 no faster than 128).
    rtol, max_steps, s_max, duration_rtol : as for :func:`slide` (traced: new values do
        not recompile).  ``duration_rtol=float("inf")`` is the fast final-pose mode.
    devices : devices to split the batch over (default: all local devices; start Python
        with ``JAX_NUM_CPU_DEVICES=<cores>`` to use every CPU core); one refilling loop
        per device on its share (``jax.shard_map``).
    throw : raise ``RuntimeError`` when a slide did not converge.

    Returns
    -------
    :class:`SlideResult` with leading dimension ``N``: the same numbers as
    ``slide(body, surface, twists, theta0)`` to rounding, statuses included (invalid
    traced inputs: ``invalid_input`` and NaN values; concrete non-finite twists raise
    ``ValueError`` naming the parameter).  Works under ``jit``; **values only** -- it is
    not differentiable (use :func:`slide` for ``jvp``/``jacfwd``/``grad``).
    """
    check_body(body)
    check_surface(surface)
    arr = as_float(twists)
    if arr.ndim != 2 or arr.shape[-1] != 3 or arr.shape[0] == 0:
        raise ValueError(f"twists must have shape (N, 3) with N >= 1 = (vx, vy, omega), got {arr.shape}")
    check_finite(("twists",), (arr,))
    theta0 = jnp.asarray(theta0, arr.dtype)
    if theta0.shape not in ((), (arr.shape[0],)):
        raise ValueError(f"theta0 must be a scalar or of shape ({arr.shape[0]},), got {theta0.shape}")
    check_finite(("theta0",), (theta0,))
    theta0 = jnp.broadcast_to(theta0, arr.shape[:1])
    if isinstance(lanes, bool) or not isinstance(lanes, (int, np.integer)) or lanes < 1:
        raise ValueError(f"lanes must be an integer >= 1, got {lanes!r}")
    opts = SlideOptions(rtol, max_steps, s_max, duration_rtol)
    devs = tuple(jax.local_devices() if devices is None else devices)
    n, nd = arr.shape[0], len(devs)
    if nd > 1:
        size = -(-n // nd) * nd
        pad = size - n
        tw = jnp.concatenate([arr, jnp.repeat(arr[-1:], pad, axis=0)])
        th = jnp.concatenate([theta0, jnp.repeat(theta0[-1:], pad, axis=0)])
        res = _sharded_lanes(devs, int(lanes))(body, surface, tw, th, opts)
        res = jax.tree_util.tree_map(lambda x: x[:n], res)
    else:
        res = _lanes_jit(body, surface, arr, theta0, opts, int(lanes))
    check_status(res.status, throw, "slide did not come to rest")
    return res


def _lanes(body, surface, twists, thetas, opts, lanes):
    return SlideResult(*slide_lanes(body, surface, twists, thetas, opts, lanes))


_lanes_jit = jax.jit(_lanes, static_argnums=(5,))


@functools.lru_cache(maxsize=16)
def _sharded_lanes(devices, lanes):
    mesh = Mesh(np.array(devices), ("batch",))
    rep, bat = PartitionSpec(), PartitionSpec("batch")

    def local(body, surface, twists, thetas, opts):
        return _lanes(body, surface, twists, thetas, opts, lanes)

    return jax.jit(jax.shard_map(local, mesh=mesh, in_specs=(rep, rep, bat, bat, rep), out_specs=bat,
                                 check_vma=False))
