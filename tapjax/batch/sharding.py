"""Batches across devices (layer 5).

JAX sees one CPU device unless told otherwise.  Start Python with
``JAX_NUM_CPU_DEVICES=<cores>`` (or ``XLA_FLAGS=--xla_force_host_platform_device_count``)
and :func:`vmap_sharded` splits the leading batch axis over a 1-D ``("batch",)`` mesh of
the local devices with a ``NamedSharding`` inside ``jit``: XLA partitions the vmapped
computation, each device integrates its share, and the adaptive loops synchronise
only on their stopping test.  With one device it is ``jit(vmap(fn))``.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from .tasks import Task

__all__ = ["batch_sharding", "vmap_sharded", "leading_size", "pad_batch"]


def batch_sharding(devices=None) -> NamedSharding:
    """``NamedSharding`` over a 1-D ``("batch",)`` mesh of ``devices`` (default: all local
    devices), partitioning the leading axis."""
    devs = list(jax.local_devices() if devices is None else devices)
    return NamedSharding(Mesh(np.array(devs), ("batch",)), PartitionSpec("batch"))


@jax.jit
def _apply_task(task, *args):
    """Tasks are pytrees: new bodies or surfaces reuse the compiled program."""
    return jax.vmap(lambda *e: task(*e))(*args)


@functools.lru_cache(maxsize=64)
def _compiled(fn):
    return jax.jit(jax.vmap(fn))


def _call(fn, args):
    if isinstance(fn, Task):
        return _apply_task(fn, *args)
    return _compiled(fn)(*args)


def leading_size(tree):
    sizes = {int(np.shape(x)[0]) for x in jax.tree_util.tree_leaves(tree)}
    if len(sizes) != 1:
        raise ValueError(f"batched inputs must share their leading dimension, got sizes {sorted(sizes)}")
    return sizes.pop()


def pad_batch(tree, size):
    """Pad the leading axis to ``size`` by repeating the last element (valid inputs)."""

    def pad(x):
        x = jnp.asarray(x)
        extra = size - x.shape[0]
        if extra == 0:
            return x
        return jnp.concatenate([x, jnp.repeat(x[-1:], extra, axis=0)])

    return jax.tree_util.tree_map(pad, tree)


def vmap_sharded(fn, *args, devices=None):
    """``jax.vmap(fn)(*args)`` with the batch split over local devices.

    ``fn`` maps one element (the leading-axis slices of ``args``) to a pytree.  The batch
    is padded to a multiple of the device count (with copies of its last element) and
    the padding is removed from the results.  ``fn`` should be a stable object (a
    module-level function, a task such as :class:`SlideTask`) so that repeated calls
    reuse the compiled program.
    """
    n = leading_size(args)
    if n == 0:
        raise ValueError("vmap_sharded needs a non-empty batch")
    devs = list(jax.local_devices() if devices is None else devices)
    nd = len(devs)
    if nd == 1:
        return _call(fn, args)
    size = -(-n // nd) * nd
    padded = jax.device_put(pad_batch(args, size), batch_sharding(devs))  # jit follows the input sharding
    out = _call(fn, padded)
    return jax.tree_util.tree_map(lambda x: x[:n], out)
