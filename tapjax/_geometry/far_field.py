r"""Friction loads of a uniform region whose instantaneous centre is far away: the
expansion in the inverse distance of the ICR (layer 1).

With complex positions ``z`` (body frame, origin at the centroid) and the instantaneous
centre of rotation ``gamma = i v / omega`` (``v`` the complex centre-of-mass velocity),
the unit sliding direction is ``u_hat = sgn(omega) i E`` with

.. math::  E(z) = \frac{z - \gamma}{|z - \gamma|}
              = -\hat\gamma\,(1 - w)^{1/2} (1 - \bar w)^{-1/2}, \qquad w = z / \gamma .

Both binomial series converge for ``|w| < 1``, i.e. for every support point when
``|gamma|`` exceeds the region's extent ``R``, geometrically at the rate ``R/|gamma|``:

.. math::  E = -\hat\gamma \sum_{j,k \ge 0} a_j b_k\, \zeta^j \bar\zeta^k z^j \bar z^k,
   \qquad a_j = (-1)^j \binom{1/2}{j},\quad b_k = (-1)^k \binom{-1/2}{k} = \binom{2k}{k} 4^{-k},
   \qquad \zeta = 1/\gamma = -i\omega \bar v / |v|^2 .

So the loads need only the region's complex moments ``M_jk = int z^j conj(z)^k dA``
(body constants):

* ``int u_hat dA = (v/|v|) S_0``, ``S_0 = sum a_j b_k zeta^j conj(zeta)^k M_jk``;
* ``int (r x u_hat)_z dA = Im[(v/|v|) S_1]``, ``S_1`` the same sum over ``M_j,k+1``

(the factor ``sgn(omega)`` of ``u_hat`` cancels against the one in ``gamma_hat``).
Truncated at ``j + k <= K``, each sum is a polynomial of degree ``K`` in the two real
components ``(xi, eta)`` of ``zeta``; its coefficients are computed once per body
(:func:`far_field_coefficients`) and every evaluation is a real two-variable Horner
scheme -- about ``2 (K+1)(K+2)`` multiply-adds, no square roots, no branches.  ``zeta``
is finite and smooth through pure translation (``zeta = 0``: force ``A v_hat``, torque
zero), so one formula serves the whole far range.  The truncation error is about
``(R |zeta|)^(K+1)`` relative; tapjax's regions use it for ``|gamma| >= 8 R`` with
``K = 12`` (measured: 2e-15 relative at ``|gamma| = 8 R``, tests/test_friction.py).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np


__all__ = ["FAR_ORDER", "FAR_RATIO", "region_moments", "far_field_coefficients", "far_field_loads",
           "far_field_jacobian", "expansion_coefficients"]

FAR_ORDER = 12  # K
FAR_RATIO = 8.0  # the expansion serves ICR distances >= FAR_RATIO * extent


def expansion_coefficients(order=FAR_ORDER):
    """``(a, b)``: ``a_j = (-1)^j binom(1/2, j)``, ``b_k = binom(2k, k) / 4^k`` (numpy)."""
    a = np.empty(order + 1)
    b = np.empty(order + 1)
    a[0] = b[0] = 1.0
    for j in range(1, order + 1):
        a[j] = a[j - 1] * (j - 1.5) / j
        b[j] = b[j - 1] * (j - 0.5) / j
    return a, b


@functools.lru_cache(maxsize=4)
def _monomial_tensor(order):
    """``T[j, k, p, q]``: ``(xi + i eta)^j (xi - i eta)^k = sum T xi^p eta^q`` for
    ``j + k <= order`` (numpy complex)."""
    t = np.zeros((order + 1,) * 4, complex)
    for j in range(order + 1):
        for k in range(order + 1 - j):
            poly = np.zeros((order + 1, order + 1), complex)
            poly[0, 0] = 1.0
            for sign in [1j] * j + [-1j] * k:
                nxt = np.zeros_like(poly)
                nxt[1:, :] += poly[:-1, :]
                nxt[:, 1:] += sign * poly[:, :-1]
                poly = nxt
            t[j, k] = poly
    return t


def region_moments(points, weights, order=FAR_ORDER):
    """``M[j, k] = sum_p w_p z_p^j conj(z_p)^k`` for ``j <= order``, ``k <= order + 1``
    (complex), from body-frame ``points`` (P, 2) and area ``weights`` (P,); exact when the
    rule integrates polynomials of degree ``2 order + 1`` over the region."""
    z = points[:, 0] + 1j * points[:, 1]
    zp = [jnp.ones_like(z)]
    for _ in range(order + 1):
        zp.append(zp[-1] * z)
    zp = jnp.stack(zp)
    return jnp.einsum("p,jp,kp->jk", weights.astype(z.dtype), zp[: order + 1], jnp.conj(zp))


def far_field_coefficients(moments):
    """Real coefficient array ``(4, K+1, K+1)`` (``Re S_0, Im S_0, Re S_1, Im S_1`` as
    polynomials in ``(xi, eta)``, index ``[p, q]`` of ``xi^p eta^q``) from
    :func:`region_moments` of order ``K``."""
    order = moments.shape[0] - 1
    a, b = expansion_coefficients(order)
    ab = jnp.asarray(a[:, None] * b[None, :])
    t = jnp.asarray(_monomial_tensor(order))
    c0 = jnp.einsum("jk,jkpq->pq", ab * moments[:, : order + 1], t)
    c1 = jnp.einsum("jk,jkpq->pq", ab * moments[:, 1: order + 2], t)
    return jnp.stack([c0.real, c0.imag, c1.real, c1.imag])


def _horner2(c, xi, eta):
    """``sum_pq c[..., p, q] xi^p eta^q`` for every row of ``c`` at once (Horner in
    ``eta`` on the coefficient rows, then in ``xi``): about ``2K`` array operations, so
    the compiled program stays small under ``vmap`` and ``jacfwd``.  (Skipping the
    square array's exact zeros, ``p + q > K``, takes ``K^2/2`` smaller operations
    instead; measured slower inside the integrators' loops.)"""
    order = c.shape[-1] - 1
    acc = c[..., order]
    for q in range(order - 1, -1, -1):
        acc = acc * eta + c[..., q]
    out = acc[..., order]
    for p in range(order - 1, -1, -1):
        out = out * xi + acc[..., p]
    return out


def _direction(v, omega):
    """``(moving, h_x, h_y, spin = omega/|v|, 1/|v|)`` of a body-frame twist, ``h = v/|v|``
    (at rest: a harmless unit translation, so values and gradients stay finite).  Scaled
    by the larger component (a constant for differentiation): neither ``|v|^2`` nor the
    derivatives' ``|v|^2`` underflow for tiny velocities."""
    moving = jnp.any(v != 0)
    v = jnp.where(moving, v, jnp.array([1.0, 0.0], v.dtype))
    omega = jnp.where(moving, omega, 0.0)
    ms = jax.lax.stop_gradient(jnp.maximum(jnp.abs(v[0]), jnp.abs(v[1])))
    sx, sy = v[0] / ms, v[1] / ms
    norm = jnp.sqrt(sx * sx + sy * sy)
    return moving, sx / norm, sy / norm, (omega / ms) / norm, (1.0 / ms) / norm


def far_field_loads(coefficients, v, omega):
    """Per unit areal density: body-frame ``(int u_hat dA (2,), int (r x u_hat)_z dA)``
    for the centre-of-mass velocity ``v`` (body frame) and spin ``omega``, while
    the ICR is far (the caller keeps ``|omega| extent / |v| <= 1/FAR_RATIO``).
    ``coefficients`` from :func:`far_field_coefficients`.  Smooth in ``v`` and ``omega``,
    pure translation included; zero (with finite gradients) at ``v = 0``."""
    moving, hx, hy, spin, _ = _direction(v, omega)
    xi, eta = -spin * hy, -spin * hx
    s = _horner2(coefficients, xi, eta)  # (4,)
    force = jnp.stack([hx * s[0] - hy * s[1], hx * s[1] + hy * s[0]])
    torque = hx * s[3] + hy * s[2]
    return jnp.where(moving, force, 0.0), jnp.where(moving, torque, 0.0)


def _horner2_grad(c, xi, eta):
    """:func:`_horner2` and its two partial derivatives ``(s, ds/dxi, ds/deta)`` in one
    pass (the value path is the same arithmetic as :func:`_horner2`)."""
    order = c.shape[-1] - 1
    acc = c[..., order]
    dacc = jnp.zeros_like(acc)
    for q in range(order - 1, -1, -1):
        dacc = dacc * eta + acc
        acc = acc * eta + c[..., q]
    out, d_eta = acc[..., order], dacc[..., order]
    d_xi = jnp.zeros_like(out)
    for p in range(order - 1, -1, -1):
        d_xi = d_xi * xi + out
        out = out * xi + acc[..., p]
        d_eta = d_eta * xi + dacc[..., p]
    return out, d_xi, d_eta


def far_field_jacobian(coefficients, v, omega):
    """``d(force (2,), torque)/d(v_x, v_y, omega)`` (3 x 3) of :func:`far_field_loads`
    in closed form: the series and its two partial derivatives in ``(xi, eta)`` by one
    Horner pass, through ``h = v/|v|``, ``xi = -omega v_y/|v|^2``, ``eta = -omega
    v_x/|v|^2`` (every factor written with ``spin = omega/|v|`` and ``1/|v|``, so nothing
    overflows for a tiny velocity that the far field serves).  Zero at ``v = 0``."""
    moving, hx, hy, spin, inv_rho = _direction(v, omega)
    s, s_xi, s_eta = _horner2_grad(coefficients, -spin * hy, -spin * hx)  # (4,) each
    zero = jnp.zeros_like(hx)
    dhx = inv_rho * jnp.stack([hy * hy, -hx * hy, zero])
    dhy = inv_rho * jnp.stack([-hx * hy, hx * hx, zero])
    dxi = inv_rho * jnp.stack([2.0 * spin * hx * hy, spin * (2.0 * hy * hy - 1.0), -hy])
    deta = inv_rho * jnp.stack([spin * (2.0 * hx * hx - 1.0), 2.0 * spin * hx * hy, -hx])
    ds = s_xi[:, None] * dxi[None, :] + s_eta[:, None] * deta[None, :]  # (4, 3)
    jac = jnp.stack([dhx * s[0] + hx * ds[0] - dhy * s[1] - hy * ds[1],
                     dhx * s[1] + hx * ds[1] + dhy * s[0] + hy * ds[0],
                     dhx * s[3] + hx * ds[3] + dhy * s[2] + hy * ds[2]])
    return jnp.where(moving, jac, 0.0)
