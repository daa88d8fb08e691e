"""Reverse mode through adaptive loops (layer 0).

A ``lax.while_loop`` can be differentiated in forward mode (``jvp``, ``jacfwd``) but not
transposed, so ``grad`` through an adaptive integration fails.  :func:`explicit_jacobian`
wraps a function with a JVP rule that builds the Jacobian of its floating outputs with
``jacfwd`` -- only with respect to the input leaves whose tangents are not symbolically
zero -- and returns ``J @ t``.  That tangent is linear in ``t``, so JAX transposes it to
``J^T ct``: ``grad``, ``vjp`` and ``jacrev`` work, at the cost of one forward tangent per
active input.  Integer and boolean outputs (status codes, step counts) get no tangent.

A ``reduction`` hook lets a caller push fewer tangents for one input leaf when it knows
symmetries of the function (the twist of an axisymmetric slide: one tangent instead of
three, the other two columns from trajectory scaling and rotation).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jax.custom_derivatives import SymbolicZero

__all__ = ["explicit_jacobian"]


def _is_float(x):
    return jnp.issubdtype(jnp.result_type(x), jnp.inexact)


def explicit_jacobian(fn, reduction=None):
    """``fn(args)`` (one pytree argument, a pytree of arrays out) with a JVP rule that
    forms the Jacobian explicitly (see the module docstring).

    ``reduction(args, index)`` may return ``None`` or ``(directions, assemble)`` for the
    input leaf ``index``: ``directions`` (m, n) are the directions in that leaf's space
    (of size n) to differentiate along, and ``assemble(args, outputs, columns)`` turns
    the (n_out, m) derivative columns along them into the full (n_out, n) Jacobian
    (``outputs`` is the flat vector of floating outputs).
    """

    @jax.custom_jvp
    def wrapped(args):
        return fn(args)

    def rule(primals, tangents):
        (args,), (targs,) = primals, tangents
        leaves, treedef = jax.tree_util.tree_flatten(args)
        tleaves = jax.tree_util.tree_leaves(targs, is_leaf=lambda x: isinstance(x, SymbolicZero))
        active = [i for i, (x, t) in enumerate(zip(leaves, tleaves))
                  if not isinstance(t, SymbolicZero) and _is_float(x)]

        def flat_float(out):
            return jnp.concatenate([jnp.ravel(o) for o in jax.tree_util.tree_leaves(out) if _is_float(o)])

        special = {}
        if reduction is not None:
            for i in active:
                r = reduction(args, i)
                if r is not None:
                    special[i] = r
        plain = [i for i in active if i not in special]

        def of_active(xs, ss):
            full = list(leaves)
            for i, x in zip(plain, xs):
                full[i] = x
            for (i, (dirs, _)), s in zip(special.items(), ss):
                full[i] = leaves[i] + jnp.reshape(s @ dirs, jnp.shape(leaves[i]))
            out = fn(jax.tree_util.tree_unflatten(treedef, full))
            return flat_float(out), out

        if active:
            s0 = [jnp.zeros(d.shape[0], d.dtype) for d, _ in special.values()]
            (jac_x, jac_s), out = jax.jacfwd(of_active, argnums=(0, 1), has_aux=True)(
                [leaves[i] for i in plain], s0)
            flat = flat_float(out)
            dflat = jnp.zeros_like(flat)
            for jc, i in zip(jac_x, plain):
                dflat = dflat + jnp.tensordot(jc, tleaves[i], axes=jnp.ndim(tleaves[i]))
            for (i, (_, assemble)), cols in zip(special.items(), jac_s):
                jac = assemble(args, flat, cols)
                dflat = dflat + jac @ jnp.ravel(tleaves[i])
        else:
            out = fn(args)
            dflat = jnp.zeros_like(flat_float(out))
        # split the flat tangent back into the float outputs; others get float0 zeros
        tan, start = [], 0
        ol, out_def = jax.tree_util.tree_flatten(out)
        for o in ol:
            if _is_float(o):
                size = int(np.prod(np.shape(o)))
                tan.append(jnp.reshape(dflat[start:start + size], np.shape(o)))
                start += size
            else:
                tan.append(np.zeros(np.shape(o), jax.dtypes.float0))
        return out, jax.tree_util.tree_unflatten(out_def, tan)

    wrapped.defjvp(rule, symbolic_zeros=True)
    return wrapped
