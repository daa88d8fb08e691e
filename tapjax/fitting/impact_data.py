"""Measured impacts: loading logs into the contact frame of Appendix A (layer 4).

The reference dataset is the MIT MCube planar-impact dataset (Fazeli, Rodriguez et al.,
2017): an ellipse dropped on a fixed surface, with the contact Jacobian rows ``n``
(normal) and ``d`` (tangential), pre- and post-impact velocities and the impulse that
best explains each impact.  In Appendix A's contact frame (object minus a fixed
striker)::

    B1 = d M^-1 d^T,  B2 = n M^-1 n^T,  B3 = -d M^-1 n^T,  C0 = n.q0,  S0 = d.q0.

The fits live in :mod:`.impact_fit`.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from .._core.pytree import pytree_dataclass

__all__ = ["ImpactData", "load_impact_dataset", "impact_data_from_arrays", "default_mit_path", "shared_data_path", "MIT_ELLIPSE",
           "PUBLISHED_MODELS"]

#: The MIT dataset's object (its README): mass [kg], radius of gyration [m].
MIT_ELLIPSE = {"mass": 0.0364, "radius_of_gyration": 0.0192}
#: Column order of ``p_models.mat`` (pairs Pt, Pn).
PUBLISHED_MODELS = ("Drumwright-Shell", "AP Poisson", "AP Newton", "Mirtich", "Wang-Mason", "Whittaker")


@pytree_dataclass
class ImpactData:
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


def shared_data_path(name: str, env: str) -> Path:
    """Where a dataset of the project's shared data lies (read in place, never copied):
    ``$env`` when set, else ``shared/data/<name>`` beside the checkout (or beside the
    working directory); the first candidate when none exists (callers skip cleanly)."""
    value = os.environ.get(env)
    if value:
        return Path(value)
    here = Path(__file__).resolve().parents[2]
    for base in (here, Path.cwd()):
        cand = base.parent / "shared" / "data" / name
        if cand.is_dir():
            return cand
    return here.parent / "shared" / "data" / name


def default_mit_path():
    """``$TAPJAX_MIT_IMPACT_DATA`` or ``../shared/data/mit-planar-impact`` near the checkout."""
    return shared_data_path("mit-planar-impact", "TAPJAX_MIT_IMPACT_DATA")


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
