"""Measured impacts: loading them and fitting the impact model (layer 5).

The reference dataset is the MIT MCube planar-impact dataset (Fazeli, Rodriguez et al.,
2017): an ellipse dropped on a fixed surface, with the contact Jacobian rows ``n``
(normal) and ``d`` (tangential), pre- and post-impact velocities and the impulse that
best explains each impact.  In Appendix A's contact frame (object minus a fixed
striker)::

    B1 = d M^-1 d^T,  B2 = n M^-1 n^T,  B3 = -d M^-1 n^T,  C0 = n.q0,  S0 = d.q0.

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
stand-in for the median, which is piecewise constant), all inside one ``jit``.
"""

from __future__ import annotations

import math
import os
from functools import partial
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ._impact import impact_impulse, tangential_restitution_impulse

__all__ = [
    "ImpactData",
    "ImpactFit",
    "load_impact_dataset",
    "impact_data_from_arrays",
    "fit_impact_model",
    "predict_impulses",
    "relative_impulse_error",
    "MIT_ELLIPSE",
    "PUBLISHED_MODELS",
    "VARIANTS",
    "RESTITUTION_MODELS",
]

#: The MIT dataset's object (its README): mass [kg], radius of gyration [m].
MIT_ELLIPSE = {"mass": 0.0364, "radius_of_gyration": 0.0192}
#: Column order of ``p_models.mat`` (pairs Pt, Pn).
PUBLISHED_MODELS = ("Drumwright-Shell", "AP Poisson", "AP Newton", "Mirtich", "Wang-Mason", "Whittaker")
VARIANTS = ("poisson", "newton", "tangential", "lcp")
RESTITUTION_MODELS = ("constant", "power")


class ImpactData(NamedTuple):
    """Measured impacts in Appendix A's contact frame (all arrays of length N).

    ``P_true`` (N, 2): measured ``(Pt, Pn)``; ``published``: name -> (N, 2) impulses of
    other models (may be empty); ``excluded``: indices of input impacts that were not
    approaching (``C0 >= 0``) and were left out (reported, never silently dropped).
    """

    B1: np.ndarray
    B2: np.ndarray
    B3: np.ndarray
    C0: np.ndarray
    S0: np.ndarray
    P_true: np.ndarray
    published: dict
    excluded: np.ndarray


def _check_2d(name, a, cols, n=None):
    a = np.asarray(a, dtype=float)
    if a.ndim != 2 or a.shape[1] != cols:
        raise ValueError(f"malformed impact log: {name} must have shape (N, {cols}), got {a.shape}")
    if n is not None and a.shape[0] != n:
        raise ValueError(f"malformed impact log: {name} has {a.shape[0]} rows, expected {n}")
    if not np.all(np.isfinite(a)):
        bad = int(np.sum(~np.all(np.isfinite(a), axis=1)))
        raise ValueError(f"malformed impact log: {name} has {bad} rows with NaN or inf")
    return a


def impact_data_from_arrays(n, d, qdot_pre, p_true, *, mass, radius_of_gyration=None, inertia=None,
                            published=None) -> ImpactData:
    """Build :class:`ImpactData` from contact Jacobian rows ``n``, ``d`` (N, 3), pre-impact
    generalised velocities ``qdot_pre`` (N, 3) = ``(vx, vy, omega)`` and measured impulses
    ``p_true`` (N, 2) = ``(Pt, Pn)``, for a body of ``mass`` and inertia (give
    ``inertia`` [kg m^2] or ``radius_of_gyration`` [m]) hitting a fixed surface."""
    n = _check_2d("n", n, 3)
    N = n.shape[0]
    d = _check_2d("d", d, 3, N)
    q = _check_2d("qdot_pre", qdot_pre, 3, N)
    p = _check_2d("p_true", p_true, 2, N)
    if not (mass > 0 and math.isfinite(mass)):
        raise ValueError(f"mass must be finite and > 0, got {mass}")
    if inertia is None:
        if radius_of_gyration is None:
            raise ValueError("give inertia or radius_of_gyration")
        if not radius_of_gyration > 0:
            raise ValueError(f"radius_of_gyration must be > 0, got {radius_of_gyration}")
        inertia = mass * radius_of_gyration**2
    if not inertia > 0:
        raise ValueError(f"inertia must be > 0, got {inertia}")
    minv = np.array([1.0 / mass, 1.0 / mass, 1.0 / inertia])
    B1 = np.einsum("ij,j,ij->i", d, minv, d)
    B2 = np.einsum("ij,j,ij->i", n, minv, n)
    B3 = -np.einsum("ij,j,ij->i", d, minv, n)
    C0 = np.sum(n * q, axis=1)
    S0 = np.sum(d * q, axis=1)
    keep = C0 < 0
    excluded = np.flatnonzero(~keep)
    pub = {}
    for name, arr in (published or {}).items():
        pub[name] = _check_2d(f"published[{name!r}]", arr, 2, N)[keep]
    return ImpactData(B1[keep], B2[keep], B3[keep], C0[keep], S0[keep], p[keep], pub, excluded)


def default_mit_path():
    """``$TAPJAX_MIT_IMPACT_DATA`` or ``../shared/data/mit-planar-impact`` near the checkout."""
    env = os.environ.get("TAPJAX_MIT_IMPACT_DATA")
    if env:
        return Path(env)
    here = Path(__file__).resolve().parent.parent
    for base in (here, Path.cwd()):
        cand = base.parent / "shared" / "data" / "mit-planar-impact"
        if cand.is_dir():
            return cand
    return here.parent / "shared" / "data" / "mit-planar-impact"


def load_impact_dataset(path=None, *, mass=MIT_ELLIPSE["mass"],
                        radius_of_gyration=MIT_ELLIPSE["radius_of_gyration"]) -> ImpactData:
    """Read impacts in the MIT planar-impact layout (read in place, never copied).

    ``path``: a folder with ``data_ellipse.mat`` (struct ``data`` with ``states_i``,
    ``n``, ``d``; ``states_f`` optional) and ``p_true_data.mat`` (``p_data`` (N, 2));
    ``p_models.mat`` (``p_models`` (N, 12), the six :data:`PUBLISHED_MODELS`) is optional.
    Or a ``.npz`` file with arrays ``n``, ``d``, ``qdot_pre`` and ``p_true``.
    Defaults: the MIT ellipse's mass and radius of gyration.  Needs ``scipy`` for the
    ``.mat`` files (``pip install tapjax[data]``).  Raises ``FileNotFoundError`` when
    the data is absent and ``ValueError`` for a malformed log.
    """
    path = Path(path) if path is not None else default_mit_path()
    if path.suffix == ".npz":
        if not path.is_file():
            raise FileNotFoundError(f"no impact log at {path}")
        z = np.load(path)
        missing = [k for k in ("n", "d", "qdot_pre", "p_true") if k not in z]
        if missing:
            raise ValueError(f"malformed impact log {path}: missing arrays {missing}")
        return impact_data_from_arrays(z["n"], z["d"], z["qdot_pre"], z["p_true"], mass=mass,
                                       radius_of_gyration=radius_of_gyration)
    data_file, p_file = path / "data_ellipse.mat", path / "p_true_data.mat"
    if not data_file.is_file() or not p_file.is_file():
        raise FileNotFoundError(f"impact dataset not found: expected {data_file} and {p_file}")
    try:
        from scipy.io import loadmat
    except ImportError as exc:  # pragma: no cover - scipy is in the data/test extras
        raise ImportError("reading .mat impact logs needs scipy: pip install 'tapjax[data]'") from exc
    raw = loadmat(data_file, squeeze_me=True, struct_as_record=False)
    if "data" not in raw:
        raise ValueError(f"malformed impact log {data_file}: no struct 'data'")
    data = raw["data"]
    for field in ("states_i", "n", "d"):
        if not hasattr(data, field):
            raise ValueError(f"malformed impact log {data_file}: struct 'data' lacks field {field!r}")
    states_i = _check_2d("data.states_i", data.states_i, 6)
    p_raw = loadmat(p_file, squeeze_me=True)
    if "p_data" not in p_raw:
        raise ValueError(f"malformed impact log {p_file}: no variable 'p_data'")
    published = {}
    models_file = path / "p_models.mat"
    if models_file.is_file():
        raw_models = loadmat(models_file, squeeze_me=True)
        if "p_models" not in raw_models:
            raise ValueError(f"malformed impact log {models_file}: no variable 'p_models'")
        pm = np.asarray(raw_models["p_models"], dtype=float)
        if pm.shape != (states_i.shape[0], 2 * len(PUBLISHED_MODELS)):
            raise ValueError(f"malformed {models_file}: p_models has shape {pm.shape}")
        published = {name: pm[:, 2 * i:2 * i + 2] for i, name in enumerate(PUBLISHED_MODELS)}
    return impact_data_from_arrays(data.n, data.d, states_i[:, 3:], p_raw["p_data"], mass=mass,
                                   radius_of_gyration=radius_of_gyration, published=published)


# ----------------------------------------------------------------------------- models


def _n_params(variant, restitution):
    return 2 + (restitution == "power") + (variant == "tangential")


def _unpack(theta, variant, restitution, C0, v_ref):
    """Unconstrained parameters -> (mu_r, e per impact, e_t)."""
    mu = jax.nn.softplus(theta[0])
    e0 = jax.nn.sigmoid(theta[1])
    i = 2
    if restitution == "power":
        e = e0 * (-C0 / v_ref) ** (-theta[i])
        i += 1
    else:
        e = e0 * jnp.ones_like(C0)
    e = jnp.clip(e, 0.0, 1.0)
    e_t = jnp.clip(theta[i], -1.0, 1.0) if variant == "tangential" else jnp.zeros(())
    return mu, e, e_t


def _impulses(theta, variant, restitution, B1, B2, B3, C0, S0, v_ref):
    mu, e, e_t = _unpack(theta, variant, restitution, C0, v_ref)
    if variant in ("poisson", "newton"):
        r = impact_impulse(B1, B2, B3, C0, S0, mu, e, law=variant)
    else:
        r = tangential_restitution_impulse(B1, B2, B3, C0, S0, mu, e, e_t)
    return jnp.stack([r.Px, r.Py], -1)


def relative_impulse_error(P, P_true):
    """``|P - P_true| / |P_true|`` per impact."""
    P, P_true = np.asarray(P), np.asarray(P_true)
    return np.linalg.norm(P - P_true, axis=-1) / np.linalg.norm(P_true, axis=-1)


class ImpactFit(NamedTuple):
    """A fitted impact model.  ``params``: ``mu_r``, ``e0`` (``e`` at ``v_ref``), ``k``
    (power-law exponent, 0 for constant ``e``), ``e_t`` (tangential restitution, only for
    ``variant="tangential"``), ``v_ref`` [m/s]; ``theta``: the unconstrained vector;
    ``train_median``: median relative impulse error on the fitted impacts; ``loss``:
    final surrogate loss; ``converged``: the surrogate's relative change over the last
    10% of the steps is below ``rtol``."""

    variant: str
    restitution: str
    params: dict
    theta: np.ndarray
    train_median: float
    loss: float
    converged: bool
    steps: int


def _check_variant(variant, restitution):
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")
    if restitution not in RESTITUTION_MODELS:
        raise ValueError(f"restitution must be one of {RESTITUTION_MODELS}, got {restitution!r}")


def fit_impact_model(data: ImpactData, variant="poisson", restitution="constant", *, indices=None,
                     steps=1500, learning_rate=0.01, rtol=1e-4, init=None) -> ImpactFit:
    """Fit ``mu_r``, ``e`` (and ``k``, ``e_t`` where the variant has them) to measured
    impacts ``data`` (or the subset ``indices``) by gradient descent (optax Adam) on
    ``mean(sqrt(err^2 + 0.01^2))`` of the relative impulse error.  One jit-compiled
    ``lax.scan`` over ``steps``; a second fit of the same size does not recompile.
    """
    _check_variant(variant, restitution)
    sel = np.arange(len(data.C0)) if indices is None else np.asarray(indices)
    if sel.size == 0:
        raise ValueError("indices selects no impacts")
    arrays = [jnp.asarray(a[sel]) for a in (data.B1, data.B2, data.B3, data.C0, data.S0)]
    P_true = jnp.asarray(data.P_true[sel])
    v_ref = float(np.median(-data.C0[sel]))
    k = _n_params(variant, restitution)
    theta0 = np.zeros(k)
    theta0[0] = math.log(math.expm1(0.15))  # mu_r = 0.15
    theta0[1] = 0.0  # e0 = 0.5
    if init is not None:
        theta0 = np.asarray(init, dtype=float)
    theta, losses = _fit_scan(jnp.asarray(theta0), *arrays, P_true, jnp.asarray(v_ref), variant, restitution,
                              int(steps), float(learning_rate))
    losses = np.asarray(losses)
    tail = max(1, steps // 10)
    rel_change = abs(losses[-1] - losses[-tail - 1]) / max(abs(losses[-1]), 1e-300) if steps > tail else np.inf
    P = _impulses(theta, variant, restitution, *arrays, v_ref)
    med = float(np.median(relative_impulse_error(P, P_true)))
    return ImpactFit(variant, restitution, _describe(theta, variant, restitution, v_ref), np.asarray(theta), med,
                     float(losses[-1]), bool(np.isfinite(losses[-1]) and rel_change < rtol), int(steps))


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


@partial(jax.jit, static_argnames=("variant", "restitution", "steps", "learning_rate"))
def _fit_scan(theta0, B1, B2, B3, C0, S0, P_true, v_ref, variant, restitution, steps, learning_rate):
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
    return np.asarray(_impulses(jnp.asarray(fit.theta), fit.variant, fit.restitution, *arrays, fit.params["v_ref"]))
