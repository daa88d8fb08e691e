"""Input conversion and checks shared by every layer (layer 0).

Concrete values (outside ``jit``) are checked here and a ``ValueError`` names the
parameter and what is allowed; traced values can only be checked for shape and dtype
here, so a traced value outside its allowed range is *poisoned* instead (replaced by
NaN, :func:`poison`): the solvers, which check that their inputs are finite, then flag it
with the ``invalid_input`` status and NaN results (:data:`tapjax.RESULTS`) -- never a
number computed from a negative mass or radius.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

__all__ = [
    "concrete",
    "as_float",
    "broadcast_float",
    "scalar",
    "per_point",
    "points_array",
    "vector",
    "check_twist",
    "check_pose",
    "check_finite",
    "poison",
    "finite_leaves",
]


def concrete(x):
    """A numpy copy of ``x`` if it is concrete, ``None`` if it is being traced."""
    if isinstance(x, jax.core.Tracer):
        return None
    try:
        return np.asarray(x, dtype=float)
    except (jax.errors.TracerArrayConversionError, jax.errors.ConcretizationTypeError, TypeError):
        return None


def as_float(x):
    """``x`` as a JAX array of a floating dtype (integers become the default float)."""
    x = jnp.asarray(x)
    if not jnp.issubdtype(x.dtype, jnp.floating):
        x = x.astype(jnp.result_type(float))
    return x


def broadcast_float(*args):
    """Float arrays broadcast against each other, all of one dtype."""
    args = jnp.broadcast_arrays(*[as_float(v) for v in args])
    dtype = jnp.result_type(*args)
    return [a.astype(dtype) for a in args]


def poison(value, ok):
    """``value`` where ``ok`` holds and NaN elsewhere, when ``value`` is traced (a concrete
    value is returned unchanged: concrete input is checked eagerly and raises).  How a
    traced out-of-range parameter reaches the solvers' finiteness checks."""
    if concrete(value) is not None:
        return value
    return jnp.where(ok, value, jnp.asarray(jnp.nan, value.dtype))


def finite_leaves(tree):
    """Traced: whether every array leaf of ``tree`` is finite (a 0-d bool)."""
    leaves = [jnp.all(jnp.isfinite(x)) for x in jax.tree_util.tree_leaves(tree)]
    return jnp.all(jnp.stack(leaves)) if leaves else jnp.asarray(True)


def check_finite(names, values):
    """``ValueError`` naming the first concrete value that holds NaN or inf."""
    for name, v in zip(names, values):
        c = concrete(v)
        if c is not None and not np.all(np.isfinite(c)):
            raise ValueError(f"{name} must be finite (found NaN or inf)")


def scalar(name, value, *, low=None, strict=True, allow_inf=False, unit=""):
    """A float scalar leaf; when concrete: finite (or ``+inf`` with ``allow_inf``) and
    ``> low`` (``>= low`` with ``strict=False``); when traced: NaN unless it is
    (:func:`poison`)."""
    arr = as_float(value)
    if arr.ndim != 0:
        raise ValueError(f"{name} must be a scalar, got an array of shape {arr.shape}")
    c = concrete(arr)
    if c is None:
        ok = jnp.isfinite(arr) | ((arr == jnp.inf) if allow_inf else False)
        if low is not None:
            ok = ok & ((arr > low) if strict else (arr >= low))
        return poison(arr, ok)
    c = float(c)
    if np.isnan(c) or (np.isinf(c) and not (allow_inf and c > 0)):
        allowed = "finite or +inf" if allow_inf else "finite"
        raise ValueError(f"{name} must be {allowed}, got {c}")
    if low is not None and (c <= low if strict else c < low):
        raise ValueError(f"{name} must be {'>' if strict else '>='} {low:g}{unit}, got {c}")
    return arr


def per_point(name, value, n, allow_zero):
    """A float (n,) array matching ``n`` points, checked finite and positive when concrete
    (traced: all NaN unless they are, :func:`poison`)."""
    arr = as_float(value)
    if arr.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},) to match points, got {arr.shape}")
    c = concrete(arr)
    if c is None:
        ok = jnp.all(jnp.isfinite(arr)) & jnp.all((arr >= 0) if allow_zero else (arr > 0)) & (jnp.sum(arr) > 0)
        return poison(arr, ok)
    if not np.all(np.isfinite(c)):
        raise ValueError(f"{name} must be finite")
    if np.any(c < 0) or (not allow_zero and np.any(c == 0)) or np.sum(c) <= 0:
        raise ValueError(f"{name} must all be {'>= 0 with a positive sum' if allow_zero else '> 0'}")
    return arr


def points_array(name, value):
    """A float (N, 2) array, finite when concrete."""
    arr = as_float(value)
    if arr.ndim != 2 or arr.shape[-1] != 2:
        raise ValueError(f"{name} must have shape (N, 2), got {arr.shape}")
    check_finite((name,), (arr,))
    return arr


def vector(name, value, size, what=""):
    """A float array whose last axis has ``size`` entries, finite when concrete."""
    arr = as_float(value)
    if arr.shape[-1:] != (size,):
        raise ValueError(f"{name} must have a last axis of size {size}{what}, got shape {arr.shape}")
    check_finite((name,), (arr,))
    return arr


def check_twist(twist, name="twist"):
    """A float ``(vx, vy, omega)`` array of shape (3,), finite when concrete."""
    twist = as_float(twist)
    if twist.shape != (3,):
        raise ValueError(f"{name} must have shape (3,) = (vx, vy, omega); got {twist.shape} "
                         "(use jax.vmap for batches)")
    check_finite((name,), (twist,))
    return twist


def check_pose(pose, name="pose"):
    """A world-frame pose ``(x, y, theta)`` [m, m, rad]; ``None`` is the identity.
    Finite when concrete; traced, all NaN if any entry is not finite (:func:`poison`: a
    routine that uses only ``theta`` still flags a NaN position)."""
    if pose is None:
        return jnp.zeros(3, jnp.result_type(float))
    pose = as_float(pose)
    if pose.shape != (3,):
        raise ValueError(f"{name} must have shape (3,) = (x, y, theta) in the world frame; got {pose.shape}")
    check_finite((name,), (pose,))
    return poison(pose, jnp.all(jnp.isfinite(pose)))
