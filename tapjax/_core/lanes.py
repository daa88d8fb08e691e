"""Lane refilling (layer 0): ``N`` independent iterative computations run ``lanes`` at a
time in one ``lax.while_loop``, a lane whose computation has finished taking the next.

Under ``jax.vmap`` a batch of adaptive loops runs until its slowest member has stopped,
so every lane pays for the longest computation.  Here every pass makes one iteration in
each lane; a lane that has finished writes its result into the output and is refilled
with the next computation of the batch, so the batch costs about ``N x mean
iterations / lanes`` passes.  Each computation makes exactly the iterations it makes
alone (the caller's ``advance`` is its loop body), so the results do not depend on the
number of lanes or the order of the batch.  Forward values only.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

__all__ = ["refill_lanes"]


def refill_lanes(n: int, lanes: int, init, advance, result, out0, collect_at: int = 1, attend=None):
    """Run computations ``0 .. n-1`` (``n``, ``lanes`` static; ``1 <= lanes <= n``).

    ``init(i)`` -> the loop carry of computation ``i`` (traced index, clamped to
    ``n - 1``: a spent lane recomputes the last one, whose result is dropped);
    ``advance(i, carry)`` -> ``(carry, done)``: one iteration where the computation is
    still running (the caller leaves a finished carry unchanged) and whether it has
    finished; ``result(i, carry)`` -> the result pytree of a finished carry; ``out0``:
    the output pytree, leading axis ``n``.  Returns the filled ``out0``.

    Finished lanes are collected and refilled together once ``collect_at`` lanes (or
    every running lane) have finished: an inner loop makes the passes, and the results,
    the scatter into the output and the new carries are paid once per collection (a
    cheap iteration -- the 1-D tapping loop -- gains from collecting several at once; a
    costly one -- a slide -- from refilling at once).  A finished lane waits unchanged
    until then, so results do not depend on when it is collected.

    ``attend(i, carry) -> (carry, finished)`` (optional) makes ``done`` a *pause*: at a
    collection every paused lane is attended once -- a costly step the computation needs
    only now and then, such as a Newton update after a slide -- and either goes on
    (``finished`` False: the new carry runs again) or is collected.  The costly step is
    then paid once per collection instead of in every pass.
    """
    batch = max(1, min(int(collect_at), lanes))

    def clamp(i):
        return jnp.minimum(i, n - 1)

    def step(s):
        idx, carry, _, _ = s
        carry, done = jax.vmap(advance)(clamp(idx), carry)
        return idx, carry, done, jnp.asarray(False)

    def stepping(s):  # (a do-while: at least one pass)
        idx, _, done, first = s
        active = idx < n
        n_fin = jnp.sum(active & done)
        return first | ((n_fin < batch) & (n_fin < jnp.sum(active)))

    def collect(state):
        """Iterate until enough lanes have finished, then write their results and
        refill them (the output is touched once per collection, not per pass)."""
        idx, carry, nxt, out = state
        _, carry, done, _ = jax.lax.while_loop(stepping, step, (idx, carry, jnp.zeros(idx.shape, bool),
                                                                 jnp.asarray(True)))
        if attend is not None:  # the paused lanes take their costly step
            attended, fin = jax.vmap(attend)(clamp(idx), carry)
            carry = jax.tree_util.tree_map(
                lambda a, c: jnp.where(done.reshape((-1,) + (1,) * (c.ndim - 1)), a, c), attended, carry)
            done = done & fin
        finished = (idx < n) & done
        res = jax.vmap(result)(clamp(idx), carry)
        where = jnp.where(finished, idx, n)  # out of range: dropped
        out = jax.tree_util.tree_map(lambda o, r: o.at[where].set(r.astype(o.dtype), mode="drop"), out, res)
        # refill the finished lanes with the next computations, in lane order
        rank = jnp.cumsum(finished) - 1
        new_idx = jnp.where(finished, jnp.minimum(nxt + rank, n), idx)
        fresh = jax.vmap(init)(clamp(new_idx))
        carry = jax.tree_util.tree_map(
            lambda f, c: jnp.where(finished.reshape((-1,) + (1,) * (c.ndim - 1)), f, c), fresh, carry)
        return new_idx, carry, nxt + jnp.sum(finished), out

    idx0 = jnp.arange(lanes)
    state = jax.lax.while_loop(lambda s: jnp.any(s[0] < n), collect,
                               (idx0, jax.vmap(init)(idx0), jnp.asarray(lanes), out0))
    return state[3]
