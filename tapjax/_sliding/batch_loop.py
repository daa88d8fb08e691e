r"""Batches of slides that keep every lane busy (layer 2).

Under ``jax.vmap`` an adaptive ``lax.while_loop`` runs until its *slowest* slide has
stopped: every lane pays for the longest slide of the batch (for random square slides
the longest takes about twice the mean number of steps).  :func:`slide_batch` instead
integrates ``lanes`` slides at a time in one loop whose every pass makes one step in
each lane; a lane whose slide has come to rest writes its result and takes the next
slide of the batch.  The batch then costs about ``N x mean steps / lanes`` passes.

Each slide takes exactly the steps it takes alone (the same :class:`~.integrator.
Stepper`, the same arithmetic), so the results agree with :func:`tapjax.slide` to
rounding, whatever the number of lanes or the order of the batch.  Forward values only:
for derivatives use :func:`tapjax.slide` (``jvp``/``jacfwd``/``grad``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .._core.lanes import refill_lanes
from .integrator import SlideOptions, Stepper, lane_problem, lane_result

__all__ = ["slide_lanes"]


def slide_lanes(body, surface, twists, thetas, opts: SlideOptions, lanes: int):
    """``(displacement (N, 3), duration (N,), status (N,), steps (N,))`` of ``N`` slides
    integrated ``lanes`` (static, ``1 <= lanes``) at a time with refilling (traceable)."""
    n = twists.shape[0]
    lanes = max(1, min(int(lanes), n))
    body = body.prepared()
    dtype = twists.dtype

    def lane(i):
        i = jnp.minimum(i, n - 1)
        valid, prob = lane_problem(body, surface, twists[i], thetas[i], opts)
        return valid, prob, Stepper(prob, opts)

    def init(i):
        return lane(i)[2].init()

    def advance(i, c):
        """One step where the lane's slide is running; then whether it has stopped."""
        _, _, st = lane(i)
        run = st.running(c)
        c = jax.tree_util.tree_map(lambda a, b: jnp.where(run, a, b), st.step(c), c)
        return c, ~st.running(c)

    def result(i, c):
        valid, prob, st = lane(i)
        return lane_result(valid, surface, prob, st.outcome(c))

    out0 = (jnp.full((n, 3), jnp.nan, dtype), jnp.full((n,), jnp.nan, dtype), jnp.zeros((n,), jnp.int32),
            jnp.zeros((n,), jnp.int32))
    return refill_lanes(n, lanes, init, advance, result, out0)
