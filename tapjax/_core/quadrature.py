"""Fixed quadrature rules (layer 0): Gauss-Legendre on [0, 1]."""

from __future__ import annotations

import numpy as np

__all__ = ["gauss_legendre_01"]


def gauss_legendre_01(n):
    """Gauss-Legendre nodes and weights on ``[0, 1]`` as numpy arrays (float64)."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w
