"""Displacement targets of inverse slides (layer 2): their form and when one is met."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from .._core.safe_math import safe_norm
from .._core.validation import as_float, concrete

__all__ = ["check_target", "tolerance_met"]


def check_target(target, name="displacement"):
    """A float ``(3,)`` or ``(N, 3)`` target, finite when concrete."""
    target = as_float(target)
    if target.shape[-1:] != (3,) or target.ndim not in (1, 2):
        raise ValueError(f"{name} must have shape (3,) = (dx, dy, dtheta) or (N, 3); got {target.shape}")
    if concrete(target) is not None and not np.all(np.isfinite(concrete(target))):
        raise ValueError(f"{name} must be finite, got {np.asarray(target)}")
    return target


def tolerance_met(residual, target, tol):
    """Mixed absolute/relative acceptance: translation and rotation errors at most
    ``tol (1 + |target part|)`` (metres and radians)."""
    pos = safe_norm(residual[:2]) <= tol * (1.0 + safe_norm(target[:2]))
    rot = jnp.abs(residual[2]) <= tol * (1.0 + jnp.abs(target[2]))
    return pos & rot & jnp.all(jnp.isfinite(residual))
