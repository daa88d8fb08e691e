r"""Summary-level fits of the friction parameters (layer 4): the coefficient of friction
``mu`` and the torque scale of a :class:`tapjax.Surface` from measured initial twists and
final displacements (thesis Sections 6.3 and 6.4).

The thesis scales the friction torque of its sliding model (factor 2.17 for the aluminium
square, 3.64 for the aluminium disk, after fitting ``mu = 0.17`` for the disk) by
minimising, over the runs, the sum of squares of run-averaged differences between measured
and calculated quantities:

* the **displacement metric** (Table 6.5 / 6.8): each measured initial twist is slid
  forward; the differences are those of the translation distance and of the rotation;
* the **velocity metric** (Table 6.6 / 6.9): each measured displacement is slid
  *inversely* (:func:`tapjax.solve_slide`) to the initial twist that produces it; the
  differences are those of the initial speed and of the initial spin.

:func:`fit_summary` implements both (and their single components, vector variants and
stacked combinations), for one or two of ``mu`` and ``torque_scale``.  Every objective
evaluation calls the library's jitted slide, inverse-solve and table programs with the
surface leaves as traced arguments (strongly typed), so a new parameter value never
recompiles, and one table per value serves the forward and the inverse slides of a disk.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .._core.status import RESULTS
from .._geometry.body import check_body
from .._sliding.inverse import solve_slide
from .._sliding.slide import check_surface, slide
from .._sliding.surface import Surface
from .._sliding.table import axisymmetric_table, check_tabulable

__all__ = ["SummaryFit", "fit_summary", "SUMMARY_METRICS", "SUMMARY_PARAMS"]

#: metric -> (which slide it needs, the residual components it contributes)
SUMMARY_METRICS = {
    "displacement": ("forward", ("translation", "rotation")),
    "translation": ("forward", ("translation",)),
    "rotation": ("forward", ("rotation",)),
    "displacement_vector": ("forward", ("dx", "dy", "rotation")),
    "velocity": ("inverse", ("speed", "spin")),
    "translational_velocity": ("inverse", ("speed",)),
    "rotational_velocity": ("inverse", ("spin",)),
    "velocity_vector": ("inverse", ("vx", "vy", "spin")),
}
#: the Surface fields that can be fitted, with their default search bounds
SUMMARY_PARAMS = {"mu": (0.01, 2.0), "torque_scale": (0.05, 20.0)}
FIT_METHODS = ("auto", "table", "direct")
_FD_STEP = 1e-4  # relative step of the central differences behind the standard errors


@dataclasses.dataclass(frozen=True, eq=False)
class SummaryFit:
    """Outcome of :func:`fit_summary` (host-side numpy values).

    values : ``{name: fitted value}`` for the fitted parameters.
    stderr : ``{name: standard error}`` from the Gauss-Newton curvature of the objective
        at the optimum, ``s^2 (J^T J)^{-1}`` with ``s^2 = cost / (m - p)`` (``m`` residual
        entries, ``p`` parameters): the scatter of the (run-averaged) residuals about the
        model, not measurement noise.  NaN when not meaningful (``m <= p``, a singular
        ``J``, or the optimum at a bound).
    cost : the objective at the optimum, ``sum(residuals ** 2)`` [m^2 or (m/s)^2].
    status : :data:`tapjax.RESULTS` code: ``converged``; ``max_steps`` (the optimiser's
        evaluation bound ran out); ``not_converged`` (the optimum lies at a bound of the
        search interval -- the data want a value outside it -- or the optimiser stopped
        without meeting its tolerance); ``nonfinite`` (non-finite objective at the
        optimum); or the first non-converged status of the trial slides / inverse solves
        at the optimum (``unreachable``, ``no_dissipation``, ...).
    metric : the metric (or tuple of metrics) fitted.
    residuals : ``(G, C)`` group means of measured - calculated per component at the
        optimum (rotation components times ``length``), groups in first-appearance order.
    components : names of the ``C`` residual columns (``translation``, ``rotation``,
        ``dx``, ``dy``, ``speed``, ``spin``, ``vx``, ``vy``).
    groups : the ``G`` group labels (the trial indices when no groups were given).
    trial_residuals : ``(N, C)`` per-trial measured - calculated at the optimum.
    trial_status : ``(N,)`` status of each trial's slide / solve at the optimum.
    surface : the :class:`tapjax.Surface` with the fitted values.
    length : the length [m] that turned rotations into metres.
    nfev : objective evaluations spent.
    message : what the optimiser reported, and why the status is what it is.
    """

    values: dict
    stderr: dict
    cost: float
    status: int
    metric: Any
    residuals: np.ndarray
    components: tuple
    groups: tuple
    trial_residuals: np.ndarray
    trial_status: np.ndarray
    surface: Surface
    length: float
    nfev: int
    message: str

    @property
    def converged(self) -> bool:
        """True only when the optimiser met its tolerance at an interior point and every
        trial's slide or solve converged there (``status == RESULTS.converged``)."""
        return self.status == RESULTS.converged

    def __repr__(self):
        vals = ", ".join(f"{k}={v:.6g} +- {self.stderr[k]:.2g}" for k, v in self.values.items())
        return (f"SummaryFit({vals}; metric={self.metric!r}, cost={self.cost:.4g}, "
                f"status={RESULTS.name(self.status)})")


# -------------------------------------------------------------------- the residuals


def _components(kind_comps, twists, targets, fwd_disp, inv_twist, length):
    """``(N, C)`` measured - calculated (numpy)."""
    norm = lambda a: np.hypot(a[:, 0], a[:, 1])  # noqa: E731
    cols = []
    for kind, comp in kind_comps:
        if kind == "forward":
            d = fwd_disp
            cols.append({"translation": lambda: norm(targets) - norm(d),
                         "rotation": lambda: length * (targets[:, 2] - d[:, 2]),
                         "dx": lambda: targets[:, 0] - d[:, 0],
                         "dy": lambda: targets[:, 1] - d[:, 1]}[comp]())
        else:
            w = inv_twist
            cols.append({"speed": lambda: norm(twists) - norm(w),
                         "spin": lambda: length * (twists[:, 2] - w[:, 2]),
                         "vx": lambda: twists[:, 0] - w[:, 0],
                         "vy": lambda: twists[:, 1] - w[:, 1]}[comp]())
    return np.stack(cols, axis=1)


def _slides(body, surface, twists, targets, theta0, kinds, use_table, solve_method, rtol, solve_tol, solve_max_iter):
    """The forward displacements and inverse twists (``None`` where not needed) and the
    ``(N,)`` status.  Only library functions that are already jitted with the surface
    leaves as traced arguments are called, so a new parameter value never recompiles
    (and programs compiled elsewhere for the same shapes are reused); with the table
    method one table per parameter value serves the forward and the inverse slides."""
    status = np.zeros(twists.shape[0], np.int32)
    fwd = inv = None
    table = axisymmetric_table(body, surface) if use_table else None
    if "forward" in kinds:
        if use_table:
            r = slide(body, surface, twists, theta0, table=table)
        else:
            r = slide(body, surface, twists, theta0, method="direct", rtol=rtol)
        fwd = np.asarray(r.displacement)
        status = np.where(status != RESULTS.converged, status, np.asarray(r.status))
    if "inverse" in kinds:
        if use_table:
            s = solve_slide(body, surface, targets, theta0, table=table, tol=solve_tol, max_iter=solve_max_iter)
        else:
            s = solve_slide(body, surface, targets, theta0, method=solve_method, tol=solve_tol,
                            max_iter=solve_max_iter, rtol=rtol)
        inv = np.asarray(s.twist0)
        status = np.where(status != RESULTS.converged, status, np.asarray(s.status))
    return fwd, inv, status


# ------------------------------------------------------------------------- validation


def _array(name, value, shape_doc):
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array {shape_doc}: {exc}") from None
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 1:
        raise ValueError(f"{name} must have shape {shape_doc}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name} must be finite (found NaN or inf at trial {bad[0]}, column {bad[1]})")
    return arr


def _check_params(params):
    if isinstance(params, str):
        params = (params,)
    params = tuple(params)
    if not params or len(params) > 2:
        raise ValueError(f"params must name 1 or 2 of {tuple(SUMMARY_PARAMS)}, got {params!r}")
    unknown = [p for p in params if p not in SUMMARY_PARAMS]
    if unknown:
        raise ValueError(f"params: unknown parameter(s) {unknown}; allowed: {tuple(SUMMARY_PARAMS)}")
    if len(set(params)) != len(params):
        raise ValueError(f"params names a parameter twice: {params!r}")
    return params


def _check_metric(metric):
    metrics = (metric,) if isinstance(metric, str) else tuple(metric)
    if not metrics:
        raise ValueError("metric must name at least one metric")
    unknown = [m for m in metrics if m not in SUMMARY_METRICS]
    if unknown:
        raise ValueError(f"metric: unknown metric(s) {unknown}; allowed: {tuple(SUMMARY_METRICS)}")
    if len(set(metrics)) != len(metrics):
        raise ValueError(f"metric names a metric twice: {metric!r}")
    kind_comps = tuple((SUMMARY_METRICS[m][0], c) for m in metrics for c in SUMMARY_METRICS[m][1])
    return metrics, kind_comps


def _check_bounds(bounds, params):
    if bounds is None:
        bounds = {}
    if isinstance(bounds, dict):
        unknown = [k for k in bounds if k not in params]
        if unknown:
            raise ValueError(f"bounds given for parameter(s) {unknown} that are not fitted (params={params!r})")
        pairs = [bounds.get(p, SUMMARY_PARAMS[p]) for p in params]
    else:
        pairs = list(bounds)
        if len(params) == 1 and len(pairs) == 2 and np.ndim(pairs[0]) == 0:
            pairs = [tuple(pairs)]
        if len(pairs) != len(params):
            raise ValueError(f"bounds must give one (low, high) pair per parameter {params!r}, got {bounds!r}")
    out = []
    for p, pair in zip(params, pairs):
        try:
            lo, hi = (float(v) for v in pair)
        except (TypeError, ValueError):
            raise ValueError(f"bounds for {p} must be a (low, high) pair of numbers, got {pair!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
            raise ValueError(f"bounds for {p} must be finite with 0 < low < high, got ({lo}, {hi})")
        out.append((lo, hi))
    return out


def _check_groups(groups, n):
    if groups is None:
        labels = tuple(range(n))
        index = np.arange(n)
    else:
        groups = list(groups) if not isinstance(groups, str) else None
        if groups is None or len(groups) != n:
            raise ValueError(f"groups must give one label per trial ({n}), got "
                             f"{'a string' if groups is None else len(groups)}")
        labels, index = [], np.empty(n, int)
        for i, g in enumerate(groups):
            try:
                if g not in labels:
                    labels.append(g)
            except TypeError:
                raise ValueError(f"groups: label of trial {i} is not comparable: {g!r}") from None
            index[i] = labels.index(g)
        labels = tuple(labels)
    mean = np.zeros((len(labels), n))
    mean[index, np.arange(n)] = 1.0
    mean /= mean.sum(axis=1, keepdims=True)
    return labels, mean


def _positive(name, value):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be finite and > 0, got {v}")
    return v


def _slack(lo, hi):
    """How close to an end of ``[lo, hi]`` a point counts as on it: 1e-6 of the
    interval plus 2e-7 relative (above bounded Brent's sqrt(eps) resolution)."""
    return 1e-6 * (hi - lo) + 2e-7 * max(abs(lo), abs(hi))


def _strong(tree):
    """Floating leaves as strongly typed arrays (a body made from Python floats and one
    made from arrays then share the compiled programs)."""
    def fix(x):
        a = jnp.asarray(x)
        return jnp.asarray(a, dtype=a.dtype) if jnp.issubdtype(a.dtype, jnp.floating) else x

    return jax.tree_util.tree_map(fix, tree)


def _methods(body, method):
    """``(use_table, solve_method)``."""
    if method not in FIT_METHODS:
        raise ValueError(f"method must be one of {FIT_METHODS}, got {method!r}")
    tabulable = True
    try:
        check_tabulable(body)
    except TypeError:
        tabulable = False
    if method == "table" and not tabulable:
        raise ValueError(f"method='table' needs a disk or annulus, got a {type(body).__name__}")
    return (method in ("auto", "table") and tabulable), "auto"


# ------------------------------------------------------------------------------ fit


def fit_summary(body, twists0, displacements, *, params=("torque_scale",), surface=None, metric="displacement",
                groups=None, theta0=0.0, bounds=None, length=None, method="auto", grid=9, xtol=1e-10,
                max_evals=200, rtol=1e-10, solve_tol=1e-9, solve_max_iter=40, throw=False) -> SummaryFit:
    r"""Fit ``mu`` and/or the torque scale of ``surface`` to measured slides.

    Each trial ``i`` is a measured initial twist ``twists0[i] = (vx, vy, omega)`` (world
    frame at the start pose: centre-of-mass velocity [m/s] and spin [rad/s]) and the
    measured final displacement ``displacements[i] = (dx, dy, dtheta)`` (world frame,
    relative to the start pose [m, m, rad]), starting from orientation ``theta0[i]``
    [rad] (it matters only for nonaxisymmetric bodies).  Signs must agree per trial (a
    positive spin makes a positive rotation); mirroring all of them gives the same fit.

    Metrics (``metric``; residual = measured - calculated; rotations are multiplied by
    ``length`` so that every component is in m or m/s):

    * ``"displacement"``: forward-slide every ``twists0[i]``; components: the
      translation distance ``|d_xy|`` and the rotation (the thesis's Table 6.5/6.8
      "translation difference" and "rotation difference");
      ``"translation"`` / ``"rotation"``: one of the two; ``"displacement_vector"``:
      ``(dx, dy, length dtheta)`` (needs measured displacement directions).
    * ``"velocity"``: inverse-slide every ``displacements[i]`` (:func:`tapjax.solve_slide`)
      to the initial twist producing it; components: the initial speed ``|v0|`` and the
      spin ``omega0`` (Table 6.6/6.9); ``"translational_velocity"`` /
      ``"rotational_velocity"``: one of the two (the thesis's disk fits of ``mu``, then
      of the torque scale); ``"velocity_vector"``: ``(vx, vy, length omega)``.
    * a tuple of metrics stacks their components (m and m/s are then added as numbers,
      i.e. with a time scale of 1 s -- the thesis's "mm and mm/s equivalent").

    Objective: with ``groups`` (one label per trial, e.g. the run letter) the residuals
    are **averaged over each group** and ``cost = sum over groups and components of the
    squared group means`` -- the thesis's "difference averaged over each run, squared and
    summed over the runs"; without ``groups`` every trial is its own group (plain least
    squares).  A group may be a single run-averaged pseudo-trial; ``mean f(x) != f(mean
    x)`` then makes the fit differ slightly from a per-trial one.

    Parameters
    ----------
    body : any tapjax body.
    twists0, displacements : ``(N, 3)`` arrays as above (finite).
    params : one or two of ``"mu"``, ``"torque_scale"`` (a name or a tuple).
    surface : the :class:`tapjax.Surface` supplying ``g`` and the parameters not fitted
        (required unless ``mu`` is fitted; then it defaults to ``Surface(mu=1.0)``).
    groups : optional run labels (length ``N``, hashable).
    theta0 : scalar or ``(N,)`` initial orientations [rad].
    bounds : search interval per parameter, ``{name: (low, high)}`` or a sequence of
        pairs in ``params`` order, ``0 < low < high``; defaults :data:`SUMMARY_PARAMS`.
    length : the length [m] turning rotations into metres (default: the body's radius of
        gyration).  ``0.18 / pi`` m (1 mm per degree) weighs millimetres and degrees
        equally, as the thesis's tables do.
    method : ``"auto"`` / ``"table"``: for disks and annuli one lookup table
        (:func:`tapjax.axisymmetric_table`, about 2e-8 relative) per parameter value
        serves every forward slide and inverse solve; ``"auto"`` integrates other bodies
        directly (``"table"`` refuses them).  ``"direct"``: always integrate (the cheaper
        choice for a handful of forward slides: no table build per evaluation).  Inverse
        solves of other bodies use ``solve_slide``'s ``"auto"`` method.
    grid : number of points of the coarse scan of the bounds that brackets the optimum
        (per parameter; geometric when ``high / low >= 10``), at least 3.
    xtol : relative tolerance on the parameters.
    max_evals : bound on the optimiser's objective evaluations (not counting the scan,
        nor, for two parameters, the finite-difference Jacobian's).
    rtol, solve_tol, solve_max_iter : settings of every slide and inverse solve.
    throw : raise ``RuntimeError`` (with the message) when the fit is not converged.

    Returns
    -------
    :class:`SummaryFit` (``values``, ``stderr``, ``cost``, ``status``, ``converged``,
    ``residuals``, ...).  One parameter: a coarse scan then bounded Brent
    (``scipy.optimize.minimize_scalar(method="bounded")``); two: a coarse grid then
    bounded trust-region least squares (``scipy.optimize.least_squares(method="trf")``,
    central-difference Jacobian).  Both search only inside ``bounds``: an optimum at a
    bound (within 1e-6 of the interval) is reported as ``not_converged`` with the bound
    value, never as a converged fit; the best point found is returned in every case.
    The scan makes the 1-D fit global at its resolution; the 2-D fit is local from the
    best grid point.

    Raises ``ValueError`` naming the argument for bad shapes, non-finite values, unknown
    parameters or metrics, bad bounds, groups or lengths; ``TypeError`` for a body or
    surface of the wrong type.  The compiled programs serve all evaluations and later
    calls with the same body type and number of trials.
    """
    from scipy import optimize

    check_body(body)
    params = _check_params(params)
    metrics, kind_comps = _check_metric(metric)
    if surface is None:
        if "mu" not in params:
            raise ValueError("surface is required when mu is not fitted (it supplies mu, g and the torque scale)")
        surface = Surface(mu=1.0)
    check_surface(surface)
    tw = _array("twists0", twists0, "(N, 3) = (vx, vy, omega)")
    disp = _array("displacements", displacements, "(N, 3) = (dx, dy, dtheta)")
    n = tw.shape[0]
    if disp.shape[0] != n:
        raise ValueError(f"displacements must have one row per twist ({n}), got {disp.shape[0]}")
    th = np.asarray(theta0, dtype=float)
    if th.shape not in ((), (n,)):
        raise ValueError(f"theta0 must be a scalar or of shape ({n},), got {th.shape}")
    if not np.all(np.isfinite(th)):
        raise ValueError("theta0 must be finite")
    th = np.broadcast_to(th, (n,))
    labels, mean = _check_groups(groups, n)
    box = _check_bounds(bounds, params)
    length = float(body.radius_of_gyration) if length is None else _positive("length", length)
    if int(grid) != grid or grid < 3:
        raise ValueError(f"grid must be an integer >= 3, got {grid!r}")
    if not (0 < float(xtol) < 1):
        raise ValueError(f"xtol must be in (0, 1), got {xtol!r}")
    if int(max_evals) != max_evals or max_evals < 1:
        raise ValueError(f"max_evals must be an integer >= 1, got {max_evals!r}")
    rtol, solve_tol = _positive("rtol", rtol), _positive("solve_tol", solve_tol)
    use_table, solve_method = _methods(body, method)
    body = _strong(body)
    comps = tuple(c for _, c in kind_comps)
    kinds = {k for k, _ in kind_comps}

    dt = jnp.result_type(float)
    tw_j, disp_j, th_j = jnp.asarray(tw, dt), jnp.asarray(disp, dt), jnp.asarray(th, dt)
    counter = [0]

    base = {name: float(getattr(surface, name)) for name in ("mu", "g", "torque_scale")}

    def surface_at(x):
        # every leaf a strongly typed float: one signature for every call (no recompiles)
        vals = dict(base, **{name: float(v) for name, v in zip(params, x)})
        return surface.replace(**{k: jnp.asarray(v, dt) for k, v in vals.items()})

    def evaluate(x):
        counter[0] += 1
        fwd, inv, st = _slides(body, surface_at(x), tw_j, disp_j, th_j, kinds, use_table, solve_method, rtol,
                               solve_tol, int(solve_max_iter))
        return _components(kind_comps, tw, disp, fwd, inv, length), st

    def group_vec(x):
        r, _ = evaluate(x)
        v = (mean @ r).ravel()
        return v if np.all(np.isfinite(v)) else np.full_like(v, np.inf)

    def cost_of(x):
        v = group_vec(x)
        return float(v @ v) if np.all(np.isfinite(v)) else math.inf

    def axis(lo, hi):
        return np.geomspace(lo, hi, grid) if hi / lo >= 10 else np.linspace(lo, hi, grid)

    message = ""
    opt_status = RESULTS.converged
    if len(params) == 1:
        (lo, hi), = box
        pts = axis(lo, hi)
        costs = np.array([cost_of([x]) for x in pts])
        if not np.any(np.isfinite(costs)):
            x_best = np.array([pts[0]])
            opt_status, message = RESULTS.nonfinite, "the objective is not finite anywhere on the scan"
        else:
            i = int(np.nanargmin(np.where(np.isfinite(costs), costs, np.nan)))
            a, b = pts[max(i - 1, 0)], pts[min(i + 1, grid - 1)]
            res = optimize.minimize_scalar(lambda x: cost_of([x]), bounds=(a, b), method="bounded",
                                           options=dict(xatol=float(xtol) * max(abs(a), abs(b)),
                                                        maxiter=int(max_evals)))
            cand = [(float(res.fun), float(res.x))] + [(float(c), float(x)) for c, x in zip(costs, pts)]
            x_best = np.array([min(cand)[1]])
            message = f"bounded Brent in [{a:.6g}, {b:.6g}] after a {grid}-point scan: {res.message}"
            if res.status == 1:
                opt_status = RESULTS.max_steps
            elif res.status == 2:
                opt_status = RESULTS.nonfinite
            elif not res.success:
                opt_status = RESULTS.not_converged
            else:  # stopped on an inner edge of its bracket: the scan missed the basin
                edges = [e for e, outer in ((a, lo), (b, hi)) if e != outer]
                if any(abs(x_best[0] - e) <= _slack(lo, hi) for e in edges):
                    opt_status = RESULTS.not_converged
                    message += "; the minimum lies on an edge of the bracket (objective not unimodal there)"
    else:
        axes = [axis(lo, hi) for lo, hi in box]
        mesh = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 2)
        costs = np.array([cost_of(x) for x in mesh])
        if not np.any(np.isfinite(costs)):
            x_best = mesh[0]
            opt_status, message = RESULTS.nonfinite, "the objective is not finite anywhere on the grid"
        else:
            x0 = mesh[int(np.nanargmin(np.where(np.isfinite(costs), costs, np.nan)))]
            lo_v, hi_v = np.array([b[0] for b in box]), np.array([b[1] for b in box])
            res = optimize.least_squares(group_vec, x0, bounds=(lo_v, hi_v), method="trf", jac="3-point",
                                         x_scale=np.maximum(np.abs(x0), 1e-3), xtol=float(xtol), ftol=float(xtol),
                                         gtol=float(xtol), max_nfev=int(max_evals))
            x_best = np.clip(res.x, lo_v, hi_v)
            message = f"trust-region least squares from the best of a {grid}x{grid} grid: {res.message}"
            if res.status == 0:
                opt_status = RESULTS.max_steps
            elif res.status < 0 or not np.all(np.isfinite(res.fun)):
                opt_status = RESULTS.not_converged
            for j in np.flatnonzero(res.active_mask):  # snap active bounds (reported below)
                x_best[j] = lo_v[j] if res.active_mask[j] < 0 else hi_v[j]
    # the optimum at a bound of the search box is not a converged fit
    at_bound = []
    for name, x, (lo, hi) in zip(params, x_best, box):
        slack = _slack(lo, hi)
        if x - lo <= slack or hi - x <= slack:
            at_bound.append(f"{name} = {x:.6g} at the {'lower' if x - lo <= slack else 'upper'} bound")
    if at_bound and opt_status == RESULTS.converged:
        opt_status = RESULTS.not_converged
    if at_bound:
        message += "; optimum at a bound of the search interval (" + ", ".join(at_bound) + ")"

    r_trial, st_trial = evaluate(x_best)
    r_group = mean @ r_trial
    cost = float(np.sum(r_group ** 2))
    status = opt_status
    if status == RESULTS.converged and np.any(st_trial != RESULTS.converged):
        status = int(st_trial[st_trial != RESULTS.converged][0])
        bad = int(np.sum(st_trial != RESULTS.converged))
        message += f"; {bad} of {n} trial slides/solves did not converge at the optimum ({RESULTS.name(status)})"
    if status == RESULTS.converged and not math.isfinite(cost):
        status = RESULTS.nonfinite
        message += "; non-finite objective at the optimum"

    # standard errors from the Gauss-Newton curvature (central differences)
    m, p = r_group.size, len(params)
    se = np.full(p, np.nan)
    if m > p and not at_bound and math.isfinite(cost):
        J = np.empty((m, p))
        for j in range(p):
            h = _FD_STEP * max(abs(x_best[j]), 1e-8)
            xp, xm = x_best.copy(), x_best.copy()
            xp[j] += h
            xm[j] -= h
            J[:, j] = ((mean @ evaluate(xp)[0]).ravel() - (mean @ evaluate(xm)[0]).ravel()) / (2 * h)
        JtJ = J.T @ J
        if np.all(np.isfinite(JtJ)) and np.linalg.cond(JtJ) < 1e14:
            se = np.sqrt(np.maximum(np.diag(np.linalg.inv(JtJ)) * cost / (m - p), 0.0))

    values = {name: float(x) for name, x in zip(params, x_best)}
    fit = SummaryFit(values=values, stderr={name: float(s) for name, s in zip(params, se)}, cost=cost,
                     status=int(status), metric=metric if isinstance(metric, str) else metrics, residuals=r_group,
                     components=comps, groups=labels, trial_residuals=r_trial, trial_status=st_trial,
                     surface=surface_at(x_best), length=length, nfev=counter[0], message=message.lstrip("; "))
    if throw and not fit.converged:
        raise RuntimeError(f"fit_summary did not converge ({RESULTS.name(fit.status)}: "
                           f"{RESULTS.message(fit.status)}): {fit.message}")
    return fit
