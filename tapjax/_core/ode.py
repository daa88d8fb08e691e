"""The Dormand-Prince 5(4) Runge-Kutta step (layer 0).

One step, with the seven stages evaluated in a ``lax.fori_loop`` so that the
right-hand side appears once in the compiled program (compile time grows with the
number of copies of the friction loads, not with the number of stages); used by the
slide integrator (which reuses the last stage as the next step's first: six
evaluations per step) and by the axisymmetric table's integration in the direction
angle.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["rk_step"]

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


def rk_step(f, x, y, h, first=None):
    """One Dormand-Prince 5(4) step of ``dy/dx = f(x, y)[0]`` from ``x`` to ``x + h``
    (``h`` may be negative).

    ``f(x, y)`` returns ``(dy/dx, aux)`` with ``aux`` a scalar of ``y``'s dtype.  Returns
    the fifth-order state, the embedded error estimate and the ``aux`` of every stage
    (shape (7,)); the last stage is evaluated at ``(x + h, y1)`` itself (the FSAL
    property), so it is the first stage of the next step.

    ``first = (k0, aux0)``: the first stage, already evaluated at ``(x, y)`` (the
    previous step's last stage, or the same point after a rejected step); only the six
    others are evaluated, and the stage derivatives ``(7,) + y.shape`` are returned as
    a fourth value.  A step with ``h = 0`` evaluates every stage at ``(x, y)`` whatever
    ``k0`` is: its last stage *is* ``f(x, y)`` (how a loop primes ``k0`` without a
    second copy of ``f`` in the program).
    """
    dtype = y.dtype
    a, c = jnp.asarray(_A, dtype), jnp.asarray(_C, dtype)
    ks = jnp.zeros((7,) + y.shape, dtype)
    auxs = jnp.zeros(7, dtype)
    lower = 0
    if first is not None:
        k0, aux0 = first
        ks, auxs = ks.at[0].set(k0), auxs.at[0].set(aux0)
        lower = 1

    def stage(j, carry):
        ks, auxs = carry
        kj, aj = f(x + c[j] * h, y + h * jnp.tensordot(a[j], ks, axes=1))
        return ks.at[j].set(kj), auxs.at[j].set(aj)

    ks, auxs = jax.lax.fori_loop(lower, 7, stage, (ks, auxs))
    y1 = y + h * jnp.tensordot(jnp.asarray(_B, dtype), ks, axes=1)
    err = h * jnp.tensordot(jnp.asarray(_B_ERR, dtype), ks, axes=1)
    if first is None:
        return y1, err, auxs
    return y1, err, auxs, ks
