"""Derivatives of a slide (layer 2): forward mode through the adaptive loop, reverse
mode through an explicit Jacobian, and the symmetry-reduced twist Jacobian of
axisymmetric bodies.

:func:`differentiable_slide` is :func:`~.integrator.slide_raw` wrapped by
:func:`tapjax._core.autodiff.explicit_jacobian`: ``jvp``/``jacfwd`` and ``grad``/
``jacrev`` work with respect to the twist, the orientation, the surface leaves and the
body's parameters.  Step sizes are not differentiated (derivatives are those of the
discretised slide, accurate to the integration tolerance).

For axisymmetric bodies the twist Jacobian uses the symmetries of the slide:
displacements scale as ``|twist|^2`` and durations as ``|twist|`` (trajectory scaling,
Euler: ``J w = (2 D, T)``), and slides rotate with the twist; only the remaining
direction is pushed through the integration (one tangent, not three).  Orientation-
dependent friction breaks scaling for other bodies (three tangents).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .._core.autodiff import explicit_jacobian
from .._core.safe_math import safe_norm
from .integrator import slide_raw

__all__ = ["differentiable_slide"]


def _twist_direction(w):
    """The twist direction orthogonal to ``w`` and to its rotation about z."""
    speed = safe_norm(w[:2])
    r = safe_norm(w)
    w_hat = jnp.where(r > 0, w / jnp.where(r > 0, r, 1.0), jnp.array([0.0, 0.0, 1.0], w.dtype))
    rot = jnp.stack([-w[1], w[0], jnp.zeros_like(w[0])]) / jnp.where(speed > 0, speed, 1.0)
    e = jnp.cross(w_hat, rot)
    return jnp.where(speed > 0, e, jnp.array([1.0, 0.0, 0.0], w.dtype))[None, :]


def _assemble(w, flat, cols, direction):
    """``d(disp, duration)/d twist`` (4 x 3) from the column along ``direction`` and the
    symmetry columns."""
    disp, duration = flat[:3], flat[3]
    r = safe_norm(w)
    moving = r > 0
    w_hat = jnp.where(moving, w / jnp.where(moving, r, 1.0), jnp.array([0.0, 0.0, 1.0], w.dtype))
    euler = jnp.concatenate([2.0 * disp, duration[None]]) / jnp.where(moving, r, 1.0)
    speed = safe_norm(w[:2])
    c_e = cols[:, 0]
    rot_dir = jnp.stack([-w[1], w[0], jnp.zeros_like(w[0])]) / jnp.where(speed > 0, speed, 1.0)
    c_rot = jnp.stack([-disp[1], disp[0], jnp.zeros_like(disp[0]), jnp.zeros_like(disp[0])]) / jnp.where(
        speed > 0, speed, 1.0)
    # at pure spin the slide is invariant under rotation: J e_y = R90 (J e_x)
    rot_dir = jnp.where(speed > 0, rot_dir, jnp.array([0.0, 1.0, 0.0], w.dtype))
    c_rot = jnp.where(speed > 0, c_rot, jnp.stack([-c_e[1], c_e[0], c_e[2], c_e[3]]))
    basis = jnp.stack([w_hat, rot_dir, direction[0]])
    columns = jnp.stack([euler, c_rot, c_e], axis=1)
    jac = columns @ basis  # basis rows are orthonormal
    return jnp.where(moving, jac, 0.0)


def _reduction(args, index):
    body, surface, twist0 = args[0], args[1], args[2]
    i_twist = len(jax.tree_util.tree_leaves(body)) + len(jax.tree_util.tree_leaves(surface))
    if index != i_twist or not body.is_axisymmetric:
        return None
    direction = _twist_direction(twist0)
    return direction, lambda args_, flat, cols: _assemble(twist0, flat, cols, direction)


differentiable_slide = explicit_jacobian(lambda args: slide_raw(*args), reduction=_reduction)
differentiable_slide.__doc__ = """``(displacement, duration, status, steps)`` of
``slide_raw(body, surface, twist0, theta0, opts)`` for ``args = (body, surface, twist0,
theta0, opts)``, differentiable in forward and reverse mode."""
