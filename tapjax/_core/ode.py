"""The Dormand-Prince 5(4) Runge-Kutta step (layer 0).

One step, with the seven stages evaluated in a ``lax.fori_loop`` so that the
right-hand side appears once in the compiled program (compile time grows with the
number of copies of the friction loads, not with the number of stages).
:func:`rk_step_fsal` serves the slide integrator (the last stage reused as the next
step's first: six evaluations per step, the stages accumulated), :func:`rk_step` the
axisymmetric table's integration in the direction angle.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["rk_step", "rk_step_fsal"]

# Dormand & Prince (1980) 5(4) tableau.
_A = np.zeros((7, 7))
_A[1, :1] = [1 / 5]
_A[2, :2] = [3 / 40, 9 / 40]
_A[3, :3] = [44 / 45, -56 / 15, 32 / 9]
_A[4, :4] = [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729]
_A[5, :5] = [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]
_A[6, :6] = [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0])
_B_ERR = _B - np.array([5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40])
# the stage inputs' weights by column (the stage they weigh): rows 0-6 the stages (row 6,
# the FSAL stage, is the fifth-order solution), row 7 the embedded error
_WEIGHTS = np.concatenate([_A, _B_ERR[None, :]])


def rk_step(f, x, y, h):
    """One Dormand-Prince 5(4) step of ``dy/dx = f(x, y)[0]`` from ``x`` to ``x + h``
    (``h`` may be negative; the axisymmetric table's integration).

    ``f(x, y)`` returns ``(dy/dx, aux)`` with ``aux`` a scalar of ``y``'s dtype.  Returns
    the fifth-order state, the embedded error estimate and the ``aux`` of every stage
    (shape (7,)); the last stage is evaluated at ``(x + h, y1)`` itself (the FSAL
    property).  Loops that reuse it as the next step's first use :func:`rk_step_fsal`.
    """
    dtype = y.dtype
    a, c = jnp.asarray(_A, dtype), jnp.asarray(_C, dtype)
    ks = jnp.zeros((7,) + y.shape, dtype)
    auxs = jnp.zeros(7, dtype)

    def stage(j, carry):
        ks, auxs = carry
        kj, aj = f(x + c[j] * h, y + h * jnp.tensordot(a[j], ks, axes=1))
        return ks.at[j].set(kj), auxs.at[j].set(aj)

    ks, auxs = jax.lax.fori_loop(0, 7, stage, (ks, auxs))
    y1 = y + h * jnp.tensordot(jnp.asarray(_B, dtype), ks, axes=1)
    err = h * jnp.tensordot(jnp.asarray(_B_ERR, dtype), ks, axes=1)
    return y1, err, auxs


def rk_step_fsal(f, x, y, h, k0, aux0, pre=None):
    """The Dormand-Prince 5(4) step of :func:`rk_step` with its first stage ``(k0,
    aux0)`` given (FSAL), in accumulated form: what a loop over steps needs, without
    the stage derivatives.

    Each stage adds its derivative, with its column of the tableau, to the inputs of
    every later stage and to the error (an ``(8,) + y.shape`` accumulator updated
    elementwise), so no stage array is written at a dynamic index: under ``vmap`` in a
    loop, the stage array's dynamic updates and copies cost about a quarter of a
    polygon slide's step.

    ``pre(x, y)`` (optional): a part of the right-hand side computed at the stage
    boundary -- at the end of the previous stage, carried into the next -- and passed
    as ``f(x, y, pre(x, y))``.  What it returns is computed once per stage: XLA's CPU
    fusion otherwise recomputes a shared elementwise value, transcendental or not, in
    each fused consumer (optimization barriers do not survive to fusion there).

    Returns ``(y1, err, aux_last, aux_min, k_last, k_absmax)``: the fifth-order state,
    the embedded error estimate, the ``aux`` of the last stage (at ``(x + h, y1)``) and
    the smallest over the seven stages, the last stage's derivative (the next step's
    first) and the elementwise largest ``|k|`` over the stages.  A step with ``h = 0``
    evaluates every stage at ``(x, y)`` whatever ``k0`` is: its last stage *is* ``f(x,
    y)`` (how a loop primes ``k0`` without a second copy of ``f`` in the program).
    """
    dtype = y.dtype
    wts, c = jnp.asarray(_WEIGHTS, dtype), jnp.asarray(_C, dtype)
    if pre is None:
        pre, f0 = (lambda xx, yy: ()), f
        f = lambda xx, yy, _: f0(xx, yy)  # noqa: E731
    acc = wts[:, 0, None] * k0[None, :]

    def boundary(j, acc):
        xj, yj = x + c[j] * h, y + h * acc[j]
        return xj, yj, pre(xj, yj)

    def stage(j, carry):
        acc, amin, kmax, _, _, (xj, yj, pj) = carry
        kj, aj = f(xj, yj, pj)
        acc = acc + wts[:, j, None] * kj[None, :]
        # the next stage's input (after the last stage: the last stage's again, unused)
        nxt = boundary(jnp.minimum(j + 1, 6), acc)
        return acc, jnp.minimum(amin, aj), jnp.maximum(kmax, jnp.abs(kj)), kj, aj, nxt

    carry = (acc, aux0, jnp.abs(k0), k0, aux0, boundary(1, acc))
    acc, amin, kmax, k_last, aux_last, _ = jax.lax.fori_loop(1, 7, stage, carry)
    return y + h * acc[6], h * acc[7], aux_last, amin, k_last, kmax
