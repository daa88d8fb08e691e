"""Fitting the contact model to measured impacts (layer 4).

Model variants fitted by :func:`fit_impact_model` (``variant``):

* ``"poisson"`` / ``"newton"``: Routh's impulse path (:func:`tapjax.impact_impulse`);
* ``"tangential"``: end-state Newton + tangential restitution capped by Coulomb friction
  (:func:`tapjax.tangential_restitution_impulse`), with ``e_t`` fitted too;
* ``"lcp"``: the same with ``e_t = 0`` (the velocity-level LCP model).

and a restitution law (``restitution``): ``"constant"`` or ``"power"``, ``e(v) = e0
(v / v_ref)^(-k)`` in the normal approach speed ``v = |C0|`` (``v_ref`` = the median of
the fitted impacts) -- the velocity dependence the thesis observes (Table 6.14;
elastic-plastic contact theory gives ``k = 1/4``).  Parameters are fitted by
``optax.adam`` on the mean of a smoothed absolute relative impulse error (a robust
stand-in for the median, which is piecewise constant), all inside one ``jit``.  The fit
returns a :class:`~tapjax.ContactModel` (``fit.model``) that strikes, collisions and taps
accept.
"""

from __future__ import annotations

import math
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from .._core.pytree import pytree_dataclass
from .._core.status import RESULTS, check_status
from .._impact.contact_model import ContactModel
from .impact_data import ImpactData

__all__ = ["ImpactFit", "fit_impact_model", "predict_impulses", "relative_impulse_error", "VARIANTS",
           "RESTITUTION_MODELS"]

VARIANTS = ("poisson", "newton", "tangential", "lcp")
RESTITUTION_MODELS = ("constant", "power")


def _n_params(variant, restitution):
    return 2 + (restitution == "power") + (variant == "tangential")


def _model(theta, variant, restitution, v_ref) -> ContactModel:
    """Unconstrained parameters -> the contact model."""
    mu = jax.nn.softplus(theta[0])
    e0 = jax.nn.sigmoid(theta[1])
    i = 2
    k = jnp.zeros((), theta.dtype)
    if restitution == "power":
        k = theta[i]
        i += 1
    e_t = jnp.clip(theta[i], -1.0, 1.0) if variant == "tangential" else jnp.zeros((), theta.dtype)
    law = variant if variant in ("poisson", "newton") else "tangential"
    return ContactModel(mu, e0, law, k, v_ref, e_t)


def _impulses(theta, variant, restitution, B1, B2, B3, C0, S0, v_ref):
    r = _model(theta, variant, restitution, v_ref).impulse(B1, B2, B3, C0, S0)
    return jnp.stack([r.Px, r.Py], -1)


def relative_impulse_error(P, P_true):
    """``|P - P_true| / |P_true|`` per impact."""
    P, P_true = np.asarray(P), np.asarray(P_true)
    return np.linalg.norm(P - P_true, axis=-1) / np.linalg.norm(P_true, axis=-1)


@pytree_dataclass(static=("variant", "restitution"))
class ImpactFit:
    """A fitted impact model.

    ``model``: the fitted :class:`ContactModel`; ``params``: ``mu_r``, ``e0`` (``e`` at
    ``v_ref``), ``k`` (power-law exponent, 0 for constant ``e``), ``e_t`` (tangential
    restitution, only for ``variant="tangential"``), ``v_ref`` [m/s]; ``theta``: the
    unconstrained vector; ``train_median``: median relative impulse error on the fitted
    impacts; ``loss``: final surrogate loss; ``status``: ``converged`` when the
    surrogate's relative change over the last 10% of the steps is below ``rtol``
    (``not_converged`` otherwise, ``nonfinite`` for a NaN loss); ``steps``: optimiser
    steps.
    """

    variant: str
    restitution: str
    params: dict
    theta: np.ndarray
    train_median: float
    loss: float
    status: int
    steps: int
    model: ContactModel

    @property
    def converged(self):
        return self.status == RESULTS.converged


def _check_variant(variant, restitution):
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")
    if restitution not in RESTITUTION_MODELS:
        raise ValueError(f"restitution must be one of {RESTITUTION_MODELS}, got {restitution!r}")


def fit_impact_model(data: ImpactData, variant="poisson", restitution="constant", *, indices=None,
                     steps=1500, learning_rate=0.01, rtol=1e-4, init=None, throw=False) -> ImpactFit:
    """Fit ``mu_r``, ``e`` (and ``k``, ``e_t`` where the variant has them) to measured
    impacts ``data`` (or the subset ``indices``) by gradient descent (optax Adam) on
    ``mean(sqrt(err^2 + 0.01^2))`` of the relative impulse error.  One jit-compiled
    ``lax.scan`` over ``steps`` (static: it sizes the loss history); a second fit of the
    same size does not recompile, whatever the data, ``learning_rate`` or ``init``.
    ``throw=True`` raises ``RuntimeError`` when the fit did not converge.
    """
    _check_variant(variant, restitution)
    sel = np.arange(len(data.C0)) if indices is None else np.asarray(indices)
    if sel.size == 0:
        raise ValueError("indices selects no impacts")
    if not (isinstance(steps, (int, np.integer)) and steps >= 1):
        raise ValueError(f"steps must be a positive integer, got {steps!r}")
    if not (learning_rate > 0 and math.isfinite(learning_rate)):
        raise ValueError(f"learning_rate must be finite and > 0, got {learning_rate!r}")
    arrays = [jnp.asarray(a[sel]) for a in (data.B1, data.B2, data.B3, data.C0, data.S0)]
    P_true = jnp.asarray(data.P_true[sel])
    v_ref = float(np.median(-data.C0[sel]))
    k = _n_params(variant, restitution)
    theta0 = np.zeros(k)
    theta0[0] = math.log(math.expm1(0.15))  # mu_r = 0.15
    theta0[1] = 0.0  # e0 = 0.5
    if init is not None:
        theta0 = np.asarray(init, dtype=float)
        if theta0.shape != (k,):
            raise ValueError(f"init must have shape ({k},) for variant={variant!r}, restitution={restitution!r}, "
                             f"got {theta0.shape}")
    theta, losses = _fit_scan(jnp.asarray(theta0), *arrays, P_true, jnp.asarray(v_ref), jnp.asarray(learning_rate),
                              variant, restitution, int(steps))
    losses = np.asarray(losses)
    tail = max(1, steps // 10)
    rel_change = abs(losses[-1] - losses[-tail - 1]) / max(abs(losses[-1]), 1e-300) if steps > tail else np.inf
    P = _impulses(theta, variant, restitution, *arrays, v_ref)
    med = float(np.median(relative_impulse_error(P, P_true)))
    if not np.isfinite(losses[-1]):
        status = RESULTS.nonfinite
    else:
        status = RESULTS.converged if rel_change < rtol else RESULTS.not_converged
    fit = ImpactFit(variant, restitution, _describe(theta, variant, restitution, v_ref), np.asarray(theta), med,
                    float(losses[-1]), int(status), int(steps), _model(jnp.asarray(theta), variant, restitution,
                                                                       jnp.asarray(v_ref)))
    check_status(np.asarray(fit.status), throw, f"fit_impact_model ({variant}/{restitution}) did not converge")
    return fit


def _describe(theta, variant, restitution, v_ref):
    theta = np.asarray(theta)
    out = {"mu_r": float(jax.nn.softplus(theta[0])), "e0": float(jax.nn.sigmoid(theta[1])), "k": 0.0,
           "v_ref": float(v_ref)}
    i = 2
    if restitution == "power":
        out["k"] = float(theta[i])
        i += 1
    if variant == "tangential":
        out["e_t"] = float(np.clip(theta[i], -1.0, 1.0))
    return out


@partial(jax.jit, static_argnames=("variant", "restitution", "steps"))
def _fit_scan(theta0, B1, B2, B3, C0, S0, P_true, v_ref, learning_rate, variant, restitution, steps):
    import optax

    opt = optax.adam(learning_rate)
    norm2 = jnp.sum(P_true * P_true, axis=-1)

    def loss(theta):
        P = _impulses(theta, variant, restitution, B1, B2, B3, C0, S0, v_ref)
        err2 = jnp.sum((P - P_true) ** 2, axis=-1) / norm2  # no norm: its gradient at 0 is NaN
        return jnp.mean(jnp.sqrt(err2 + 1e-4))

    vg = jax.value_and_grad(loss)

    def step(carry, _):
        theta, state = carry
        value, grad = vg(theta)
        updates, state = opt.update(grad, state)
        return (optax.apply_updates(theta, updates), state), value

    (theta, _), values = jax.lax.scan(step, (theta0, opt.init(theta0)), None, length=steps)
    return theta, values


def predict_impulses(fit: ImpactFit, data: ImpactData, indices=None):
    """``(N, 2)`` impulses ``(Pt, Pn)`` of a fitted model for ``data`` (or ``indices``)."""
    sel = np.arange(len(data.C0)) if indices is None else np.asarray(indices)
    arrays = [jnp.asarray(a[sel]) for a in (data.B1, data.B2, data.B3, data.C0, data.S0)]
    r = fit.model.impulse(*arrays)
    return np.asarray(jnp.stack([r.Px, r.Py], -1))
