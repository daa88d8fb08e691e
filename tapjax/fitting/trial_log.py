"""Trial logs on disk (layer 4): the ``tapjax-trials/1`` format, read and written.

A log is two files with one stem: a table (``run.csv`` or ``run.parquet``) with one row
per sample, and a JSON sidecar (``run.json``) describing the object, the striker and the
trials.  World frame and SI units throughout.

Table columns
-------------
``trial``
    the trial's id (text or integer; kept as a string, ``1`` and ``"1"`` are the same).
    Rows of one trial need not be contiguous; trials keep their order of first appearance.
``t`` [s]
    sample time, strictly increasing within a trial (any origin).
the object, in exactly one of two forms
    * pose form: ``x``, ``y`` [m] (the centre of mass) and ``theta`` [rad];
    * marker form: ``m1_x``, ``m1_y``, ``m2_x``, ``m2_y``, ... [m] -- two or more tracked
      markers, numbered from 1 without gaps.  The pose of each sample is the
      least-squares rigid fit (2-D Kabsch) of the sidecar's body-frame marker geometry
      to the logged positions.
    Every row needs a finite value in each of these columns.
``striker_x``, ``striker_y`` [m] (optional, both or neither)
    a tracked point of the striker; empty (or NaN) where it was not tracked.

No other column is allowed (a misspelt column would otherwise be ignored silently).
In both forms ``theta`` is unwrapped along each trial (``np.unwrap``), so a spin of
several turns is one continuous curve; in marker form the first sample's angle lies in
``(-pi, pi]``.  Samples before the impact (at rest) and after the object has stopped are
normal data.

Sidecar
-------
::

    {"format": "tapjax-trials/1",
     "body": {"shape": "disk", "radius": 0.05, "mass": 0.2},
     "markers": [[x1, y1], [x2, y2], ...],
     "striker": {"kind": "sphere", "mass": 0.0293, "radius": 0.01},
     "surface": {"mu": 0.3, "g": 9.81, "torque_scale": 1.0},
     "trials": {"<id>": {"contact": [x, y], "normal": [nx, ny]}},
     ...}

* ``format`` (required): :data:`~tapjax.fitting.trials.TRIAL_FORMAT`.
* ``body`` (optional): ``shape`` and the arguments of that body's constructor, by name
  (:data:`BODY_SHAPES`): ``disk(radius, mass)``, ``ring(radius, mass)``,
  ``annulus(inner_radius, outer_radius, mass)``, ``rectangle(width, height, mass)``,
  ``polygon(vertices, mass)``, ``points(points, masses)``, ``ellipse(a, b, mass[,
  panels])``, ``radial_support(radius, mass, weights[, inertia])`` (a disk whose normal
  load is spread over radial bins and its rim, :class:`tapjax.RadialSupport`).  Lengths
  in metres, masses in kilograms.
* ``markers``: body-frame marker positions [m] (required with marker columns, one per
  marker pair, in column order; allowed, and kept, with pose columns).
* ``striker`` (optional): ``kind`` ``"sphere"`` (``mass``, ``radius``), ``"rod"``
  (``mass``; a ``radius`` may be given and is informational only) or ``"fixed"``
  (nothing else) -- :meth:`tapjax.Striker.sphere` / ``.rod`` / ``.fixed``.
* ``surface`` (optional): known surface values, any subset of ``mu`` (>= 0), ``g``
  (> 0), ``torque_scale`` (> 0).
* ``trials`` (optional): per trial id of the log, ``contact`` (the struck point [m]) and
  ``normal`` (the inward normal there), each optional, body frame at the trial's initial
  pose.  A normal must be finite and non-zero and is normalised on reading.
* any other key is kept in :attr:`TrialSet.metadata` and written back by
  :func:`save_trials`.

Reading checks everything above and raises :class:`~tapjax.fitting.trials.TrialLogError`
naming the file, the trial and the column where they apply, and what is allowed.  A
trial with fewer than :data:`MIN_SAMPLES` samples cannot be fitted: it is reported in
:attr:`TrialSet.rejected` with the reason, and a warning names it.
"""

from __future__ import annotations

import csv
import json
import math
import warnings
from pathlib import Path

import numpy as np

from .._geometry.axisymmetric import Annulus, Disk, RadialSupport, Ring, annulus, disk, radial_support, ring
from .._geometry.ellipse import Ellipse, ellipse
from .._geometry.points import Points, points
from .._geometry.polygon import Polygon, polygon, rectangle
from .._impact.striker import Striker
from .trials import TRIAL_FORMAT, Trial, TrialLogError, TrialSet

__all__ = [
    "load_trials",
    "save_trials",
    "body_from_spec",
    "body_spec",
    "striker_from_spec",
    "striker_spec",
    "pose_from_markers",
    "markers_from_pose",
    "BODY_SHAPES",
    "STRIKER_KINDS",
    "MIN_SAMPLES",
    "DEFAULT_MARKER_TOLERANCE",
]

#: Fewest samples a usable trial has (fewer: reported in ``TrialSet.rejected``).
MIN_SAMPLES = 3
#: Default bound on the RMS residual of a sample's rigid marker fit [m].
DEFAULT_MARKER_TOLERANCE = 3e-3

_NUMBER = "a finite number"
_PAIRS = "a list of [x, y] pairs"
_NUMBERS = "a list of finite numbers"
_INTEGER = "an integer"

#: shape -> (constructor, required arguments {name: kind}, optional arguments {name: kind})
_SHAPE_TABLE = {
    "disk": (disk, {"radius": _NUMBER, "mass": _NUMBER}, {}),
    "ring": (ring, {"radius": _NUMBER, "mass": _NUMBER}, {}),
    "annulus": (annulus, {"inner_radius": _NUMBER, "outer_radius": _NUMBER, "mass": _NUMBER}, {}),
    "rectangle": (rectangle, {"width": _NUMBER, "height": _NUMBER, "mass": _NUMBER}, {}),
    "polygon": (polygon, {"vertices": _PAIRS, "mass": _NUMBER}, {}),
    "points": (points, {"points": _PAIRS, "masses": _NUMBERS}, {}),
    "ellipse": (ellipse, {"a": _NUMBER, "b": _NUMBER, "mass": _NUMBER}, {"panels": _INTEGER}),
    "radial_support": (radial_support, {"radius": _NUMBER, "mass": _NUMBER, "weights": _NUMBERS},
                       {"inertia": _NUMBER}),
}
#: The shapes a sidecar's ``body`` may name.
BODY_SHAPES = tuple(_SHAPE_TABLE)

# The serialisation layer's one mapping from body classes back to shapes.  The fields of
# these classes carry the names of their shape's constructor arguments (a rectangle is
# stored as a Polygon and is written as a polygon).
_SHAPE_OF_CLASS = {Disk: "disk", Ring: "ring", Annulus: "annulus", Polygon: "polygon", Points: "points",
                   Ellipse: "ellipse", RadialSupport: "radial_support"}

#: striker kind -> (required keys, optional informational keys)
_STRIKER_TABLE = {"sphere": (("mass", "radius"), ()), "rod": (("mass",), ("radius",)), "fixed": ((), ())}
#: The strikers a sidecar's ``striker`` may describe.
STRIKER_KINDS = tuple(_STRIKER_TABLE)

_SURFACE_KEYS = {"mu": (0.0, False), "g": (0.0, True), "torque_scale": (0.0, True)}  # name -> (low, strict)
_POSE = ("x", "y", "theta")
_STRIKER = ("striker_x", "striker_y")
_RESERVED = ("format", "body", "markers", "striker", "surface", "trials")
_TABLE_SUFFIXES = (".csv", ".parquet")
_INSTALL_HINT = "reading and writing .parquet trial logs needs pandas and pyarrow: pip install 'tapjax[shards]'"


# ---------------------------------------------------------------------------- helpers


def _is_number(v):
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def _plain(obj):
    """``obj`` with arrays, tuples and numpy scalars made JSON-serialisable."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, (str, bool, type(None))):
        return obj
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj)
    arr = np.asarray(obj)
    if arr.dtype.kind in "iu":
        return arr.tolist()
    return np.asarray(arr, dtype=float).tolist()


def _marker_columns(m):
    return [name for k in range(1, m + 1) for name in (f"m{k}_x", f"m{k}_y")]


def _parse_marker_name(name):
    """``(k, axis)`` for a column named ``m<k>_x`` / ``m<k>_y`` (k >= 1, no leading 0)."""
    if len(name) < 4 or name[0] != "m" or name[-2:] not in ("_x", "_y"):
        return None
    digits = name[1:-2]
    if not digits.isdigit() or digits.startswith("0"):
        return None
    return int(digits), name[-1]


def _fmt(v):
    """A float as the shortest text that reads back to the same float64 ('' for NaN)."""
    return "" if math.isnan(v) else repr(float(v))


# ------------------------------------------------------------------- body and striker


def _arg_value(shape, name, kind, value, path):
    where = f"body argument {name!r} of shape {shape!r}"
    if kind == _NUMBER:
        if hasattr(value, "__array__") and np.ndim(value) == 0 and np.asarray(value).dtype.kind in "iuf":
            value = float(np.asarray(value))  # a numpy or jax scalar
        if not _is_number(value) or not math.isfinite(float(value)):
            raise TrialLogError(f"{where} must be {kind}, got {value!r}", path=path)
        return float(value)
    if kind == _INTEGER:
        if not isinstance(value, (int, np.integer)) or isinstance(value, (bool, np.bool_)):
            raise TrialLogError(f"{where} must be {kind}, got {value!r}", path=path)
        return int(value)
    ndim = 2 if kind == _PAIRS else 1
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = None
    ok = arr is not None and arr.ndim == ndim and (ndim == 1 or arr.shape[1] == 2) and arr.size > 0
    if not ok or not np.all(np.isfinite(arr)) or not _all_numbers(value):
        raise TrialLogError(f"{where} must be {kind}, got {value!r}", path=path)
    return arr


def _all_numbers(value):
    if isinstance(value, (list, tuple)):
        return all(_all_numbers(v) for v in value)
    if isinstance(value, np.ndarray):
        return value.dtype.kind in "iuf"
    return _is_number(value) or hasattr(value, "__array__")


def _body_from_spec(spec, path=None):
    if not isinstance(spec, dict):
        raise TrialLogError(f"'body' must be an object {{\"shape\": ..., arguments}}, got {spec!r}", path=path)
    shape = spec.get("shape")
    if shape is None:
        raise TrialLogError(f"'body' needs a 'shape' (one of {', '.join(BODY_SHAPES)})", path=path)
    if shape not in _SHAPE_TABLE:
        raise TrialLogError(f"unknown body shape {shape!r}; allowed shapes: {', '.join(BODY_SHAPES)}", path=path)
    ctor, required, optional = _SHAPE_TABLE[shape]
    allowed = ", ".join(list(required) + [f"{k} (optional)" for k in optional])
    args = {k: v for k, v in spec.items() if k != "shape"}
    for name in required:
        if name not in args:
            raise TrialLogError(f"body shape {shape!r} is missing the argument {name!r} (arguments: {allowed})",
                                path=path)
    for name in args:
        if name not in required and name not in optional:
            raise TrialLogError(f"body shape {shape!r} takes no argument {name!r} (arguments: {allowed})",
                                path=path)
    kinds = {**required, **optional}
    values = {name: _arg_value(shape, name, kinds[name], v, path) for name, v in args.items()}
    try:
        return ctor(**values)
    except (TypeError, ValueError) as exc:
        raise TrialLogError(f"invalid body of shape {shape!r}: {exc}", path=path) from exc


def body_from_spec(spec):
    """The tapjax body a sidecar ``body`` entry describes.

    ``spec``: ``{"shape": name, <constructor arguments by name>}`` with ``name`` one of
    :data:`BODY_SHAPES` (SI units).  Raises :class:`TrialLogError` for a missing or
    unknown shape, a missing, unexpected or invalid argument (named), or values the
    constructor rejects (its message says what is allowed).
    """
    return _body_from_spec(spec)


def body_spec(body) -> dict:
    """The sidecar ``body`` entry of ``body`` (inverse of :func:`body_from_spec`).

    Values are plain Python numbers and lists at the body's precision; a polygon's and a
    point set's coordinates are the stored (centroid- / centre-of-mass-centred) ones, so
    ``body_from_spec(body_spec(b))`` reproduces ``b`` to float round-off.  A rectangle
    comes back as a polygon; an ellipse's ``panels`` is written only when it is not the
    default for its axes.  Raises ``TypeError`` for a body kind the format has no shape
    for (a pressure map, a user-defined class).
    """
    shape = _SHAPE_OF_CLASS.get(type(body))
    if shape is None:
        raise TypeError(f"a {type(body).__name__} body has no trial-log spec (the format knows the shapes "
                        f"{', '.join(BODY_SHAPES)}); give TrialSet.body_spec explicitly or use one of those bodies")
    ctor, required, optional = _SHAPE_TABLE[shape]

    def value(name, kind):
        v = getattr(body, name)
        if kind == _INTEGER:
            return int(v)
        if kind == _NUMBER:
            return float(np.asarray(v))
        return np.asarray(v, dtype=float).tolist()

    spec = {"shape": shape, **{name: value(name, kind) for name, kind in required.items()}}
    if optional:
        default = ctor(**{k: v for k, v in spec.items() if k != "shape"})
        for name, kind in optional.items():
            if np.any(np.asarray(getattr(body, name)) != np.asarray(getattr(default, name))):
                spec[name] = value(name, kind)
    return spec


def _striker_from_spec(spec, path=None):
    if not isinstance(spec, dict):
        raise TrialLogError(f"'striker' must be an object {{\"kind\": ..., ...}}, got {spec!r}", path=path)
    kind = spec.get("kind")
    if kind not in _STRIKER_TABLE:
        raise TrialLogError(f"unknown striker kind {kind!r}; allowed kinds: {', '.join(STRIKER_KINDS)} "
                            "(sphere: mass, radius; rod: mass; fixed: nothing)", path=path)
    required, informational = _STRIKER_TABLE[kind]
    allowed = ", ".join(("kind",) + required + informational) or "kind"
    for name in spec:
        if name != "kind" and name not in required and name not in informational:
            raise TrialLogError(f"a {kind!r} striker takes no key {name!r} (keys: {allowed})", path=path)
    values = {}
    for name in required + informational:
        if name not in spec:
            if name in required:
                raise TrialLogError(f"a {kind!r} striker needs {name!r} (keys: {allowed})", path=path)
            continue
        v = spec[name]
        if not _is_number(v) or not math.isfinite(float(v)) or float(v) <= 0:
            raise TrialLogError(f"striker {name!r} must be a finite number > 0, got {v!r}", path=path)
        values[name] = float(v)
    try:
        if kind == "sphere":
            return Striker.sphere(values["mass"], values["radius"])
        if kind == "rod":
            return Striker.rod(values["mass"])
        return Striker.fixed()
    except (TypeError, ValueError) as exc:
        raise TrialLogError(f"invalid {kind!r} striker: {exc}", path=path) from exc


def striker_from_spec(spec):
    """The :class:`tapjax.Striker` a sidecar ``striker`` entry describes.

    ``{"kind": "sphere", "mass": kg, "radius": m}`` -> ``Striker.sphere(mass, radius)``;
    ``{"kind": "rod", "mass": kg}`` -> ``Striker.rod(mass)`` (a ``radius`` key is allowed
    and ignored); ``{"kind": "fixed"}`` -> ``Striker.fixed()``.  Raises
    :class:`TrialLogError` for an unknown kind, a missing or unexpected key, or a value
    that is not a finite number > 0.
    """
    return _striker_from_spec(spec)


def striker_spec(striker) -> dict:
    """The sidecar ``striker`` entry of a striker made by ``Striker.sphere``, ``.rod`` or
    ``.fixed`` (recognised from its mass, inertia and offset); ``TypeError`` for any other
    (``Striker.general``) striker."""
    m = float(np.asarray(striker.mass))
    inertia = float(np.asarray(striker.inertia))
    off = np.asarray(striker.offset, dtype=float)
    if math.isinf(m) and math.isinf(inertia) and not np.any(off):
        return {"kind": "fixed"}
    if math.isfinite(m) and math.isinf(inertia) and not np.any(off):
        return {"kind": "rod", "mass": m}
    r = -float(off[1])
    if math.isfinite(m) and off[0] == 0 and r > 0 and math.isclose(inertia, 0.4 * m * r * r, rel_tol=1e-6):
        return {"kind": "sphere", "mass": m, "radius": r}
    raise TypeError("only strikers made by Striker.sphere, Striker.rod or Striker.fixed have a trial-log spec; "
                    "give TrialSet.striker_spec explicitly")


# ------------------------------------------------------------------ marker geometry


def markers_from_pose(geometry, pose):
    """World-frame marker positions (..., M, 2) [m] of body-frame markers ``geometry``
    (M, 2) [m] for world poses ``pose`` (..., 3) = ``(x, y, theta)`` [m, m, rad]."""
    g = np.asarray(geometry, dtype=float)
    pose = np.asarray(pose, dtype=float)
    c, s = np.cos(pose[..., 2])[..., None], np.sin(pose[..., 2])[..., None]
    x = pose[..., 0:1] + c * g[:, 0] - s * g[:, 1]
    y = pose[..., 1:2] + s * g[:, 0] + c * g[:, 1]
    return np.stack([x, y], axis=-1)


def pose_from_markers(geometry, markers):
    """Least-squares rigid fit (2-D Kabsch / Procrustes, no reflection) of body-frame
    markers ``geometry`` (M, 2) [m] to world positions ``markers`` (K, M, 2) [m].

    Returns ``(pose, residual)``: ``pose`` (K, 3) world ``(x, y, theta)`` of the body
    frame (the centre of mass), ``theta`` unwrapped along the samples (the first in
    ``(-pi, pi]``), and ``residual`` (K, M) the distance [m] of each logged marker from
    its fitted position.
    """
    g = np.asarray(geometry, dtype=float)
    w = np.asarray(markers, dtype=float)
    gc = g.mean(axis=0)
    wc = w.mean(axis=-2)
    b = g - gc
    d = w - wc[..., None, :]
    sin_sum = np.sum(b[:, 0] * d[..., 1] - b[:, 1] * d[..., 0], axis=-1)
    cos_sum = np.sum(b[:, 0] * d[..., 0] + b[:, 1] * d[..., 1], axis=-1)
    theta = np.unwrap(np.arctan2(sin_sum, cos_sum), axis=-1)
    c, s = np.cos(theta), np.sin(theta)
    pose = np.stack([wc[..., 0] - (c * gc[0] - s * gc[1]), wc[..., 1] - (s * gc[0] + c * gc[1]), theta], axis=-1)
    residual = np.hypot(*np.moveaxis(w - markers_from_pose(g, pose), -1, 0))
    return pose, residual


# ----------------------------------------------------------------------- the table


class _Table:
    """A log's table as columns of raw cells (text for csv, values for parquet)."""

    def __init__(self, path, names, cells, n, lines=None, missing=None, numeric=None):
        self.path, self.names, self.cells, self.n = path, names, cells, n
        self.lines = lines  # csv: the line of each data row
        self.missing = missing or {}  # parquet: column -> bool mask of null cells
        self.numeric = numeric or {}  # parquet: column -> float array (numeric dtypes)

    def where(self, i):
        return f"row {i + 1}" + (f" (line {self.lines[i]})" if self.lines is not None else "")


def _read_csv(path):
    with open(path, newline="", encoding="utf-8-sig") as f:
        reader = csv.reader(f)
        header, rows, lines = None, [], []
        for row in reader:
            if not row or all(not c.strip() for c in row):
                continue
            if header is None:
                header = [c.strip() for c in row]
                continue
            if len(row) != len(header):
                raise TrialLogError(f"line {reader.line_num} has {len(row)} fields but the header has "
                                    f"{len(header)} ({', '.join(header)})", path=path)
            rows.append(row)
            lines.append(reader.line_num)
    if header is None:
        raise TrialLogError("the table is empty (no header row)", path=path)
    cells = {name: [r[j] for r in rows] for j, name in enumerate(header)}
    return _Table(path, header, cells, len(rows), lines=lines)


def _import_pandas():
    try:
        import pandas
    except ImportError as exc:
        raise ImportError(_INSTALL_HINT) from exc
    return pandas


def _read_parquet(path):
    pd = _import_pandas()
    try:
        df = pd.read_parquet(path)
    except ImportError as exc:
        raise ImportError(_INSTALL_HINT) from exc
    except Exception as exc:  # a corrupt file: pyarrow's errors are not one type
        raise TrialLogError(f"cannot read the parquet table: {exc}", path=path) from exc
    names = [str(c) for c in df.columns]
    cells, missing, numeric = {}, {}, {}
    for name, col in zip(names, df.columns):
        series = df[col]
        missing[name] = np.asarray(series.isna().to_numpy(), dtype=bool)
        cells[name] = series.to_numpy(dtype=object)
        if series.dtype.kind in "iuf":
            numeric[name] = series.to_numpy(dtype=float, na_value=np.nan)
    return _Table(path, names, cells, len(df), missing=missing, numeric=numeric)


def _cell_float(v):
    """A cell as a float (NaN for empty); ``ValueError`` for anything non-numeric."""
    if v is None:
        return math.nan
    if isinstance(v, str):
        s = v.strip()
        return float(s) if s else math.nan
    if _is_number(v):
        return float(v)
    raise ValueError(v)


def _numbers(table, name, ids):
    """Column ``name`` as float64 (NaN where empty); ``TrialLogError`` for non-numbers."""
    if name in table.numeric:
        return table.numeric[name]
    cells = table.cells[name]
    if table.lines is not None:  # csv fast path: every cell a plain number
        try:
            return np.asarray(cells, dtype=float).reshape(table.n)
        except ValueError:
            pass
    missing = table.missing.get(name)
    out = np.empty(table.n)
    for i, v in enumerate(cells):
        if missing is not None and missing[i]:
            out[i] = math.nan
            continue
        try:
            out[i] = _cell_float(v)
        except (TypeError, ValueError):
            raise TrialLogError(f"non-numeric value {v!r} at {table.where(i)}; the column holds numbers "
                                "(SI units)", path=table.path, trial=ids[i], column=name) from None
    return out


def _trial_ids(table):
    cells, missing = table.cells["trial"], table.missing.get("trial")
    ids = []
    for i, v in enumerate(cells):
        if (missing is not None and missing[i]) or v is None:
            tid = ""
        elif isinstance(v, str):
            tid = v.strip()
        elif isinstance(v, (float, np.floating)) and float(v).is_integer():
            tid = str(int(v))
        else:
            tid = str(v)
        if not tid:
            raise TrialLogError(f"empty trial id at {table.where(i)}; every row names its trial", path=table.path,
                                column="trial")
        ids.append(tid)
    return ids


def _columns(table):
    """Check the header; returns the number of markers (0 for pose form) and whether
    there are striker columns."""
    path, names = table.path, table.names
    seen = set()
    for name in names:
        if name in seen:
            raise TrialLogError("the column appears twice", path=path, column=name)
        seen.add(name)
    for name in ("trial", "t"):
        if name not in seen:
            raise TrialLogError(f"missing column {name!r}; a log needs 'trial' and 't' columns", path=path,
                                column=name)
    marker_keys = {}
    for name in names:
        parsed = _parse_marker_name(name)
        if parsed is not None:
            marker_keys.setdefault(parsed[0], set()).add(parsed[1])
        elif name not in ("trial", "t") + _POSE + _STRIKER:
            raise TrialLogError("unknown column; allowed: trial, t, x, y, theta (pose form) or m1_x, m1_y, m2_x, "
                                "m2_y, ... (marker form), striker_x, striker_y", path=path, column=name)
    has_pose = any(c in seen for c in _POSE)
    if has_pose and marker_keys:
        raise TrialLogError("the table has both pose columns (x, y, theta) and marker columns (mK_x, mK_y); a log "
                            "holds one form", path=path, column=next(c for c in _POSE if c in seen))
    if not has_pose and not marker_keys:
        raise TrialLogError("no object columns: give pose columns x, y, theta or marker columns m1_x, m1_y, m2_x, "
                            "m2_y, ...", path=path, column="x")
    m = 0
    if has_pose:
        for c in _POSE:
            if c not in seen:
                raise TrialLogError("missing pose column; pose form needs x, y and theta", path=path, column=c)
    else:
        m = max(2, max(marker_keys))
        for k in range(1, m + 1):
            for axis in ("x", "y"):
                if axis not in marker_keys.get(k, ()):
                    raise TrialLogError(f"missing marker column; marker form needs the pairs m1_x, m1_y, ..., "
                                        f"m{m}_x, m{m}_y (at least two markers, numbered from 1)", path=path,
                                        column=f"m{k}_{axis}")
    striker = [c in seen for c in _STRIKER]
    if any(striker) and not all(striker):
        absent = _STRIKER[striker.index(False)]
        raise TrialLogError("missing striker column; striker_x and striker_y come together (or neither)",
                            path=path, column=absent)
    return m, all(striker)


def _required(table, name, ids):
    """A column that must hold a finite number in every row."""
    v = _numbers(table, name, ids)
    bad = np.flatnonzero(~np.isfinite(v))
    if bad.size:
        i = int(bad[0])
        what = "is empty or NaN" if np.isnan(v[i]) else f"is not finite ({float(v[i])!r})"
        raise TrialLogError(f"the value {what} at {table.where(i)}; every sample needs a finite value here (only "
                            "striker_x, striker_y may be empty)", path=table.path, trial=ids[i], column=name)
    return v


def _striker_columns(table, ids):
    xy = [_numbers(table, c, ids) for c in _STRIKER]
    for c, v in zip(_STRIKER, xy):
        bad = np.flatnonzero(np.isinf(v))
        if bad.size:
            i = int(bad[0])
            raise TrialLogError(f"the value {float(v[i])!r} at {table.where(i)} is not finite; a striker cell holds a "
                                "finite number or is empty (not tracked)", path=table.path, trial=ids[i], column=c)
    for j in (0, 1):
        bad = np.flatnonzero(np.isnan(xy[j]) & ~np.isnan(xy[1 - j]))
        if bad.size:
            i = int(bad[0])
            raise TrialLogError(f"empty at {table.where(i)} while {_STRIKER[1 - j]} is not; a striker sample is "
                                "both coordinates or neither", path=table.path, trial=ids[i], column=_STRIKER[j])
    return np.stack(xy, axis=-1)


# --------------------------------------------------------------------- the sidecar


def _resolve(path):
    """``(table path, sidecar path)`` of a log given by either file."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".json":
        sidecar = path
        found = [p for p in (path.with_suffix(s) for s in _TABLE_SUFFIXES) if p.exists()]
        if not found:
            raise TrialLogError(f"no table for this sidecar: expected {path.with_suffix('.csv').name} or "
                                f"{path.with_suffix('.parquet').name} beside it", path=path)
        if len(found) > 1:
            raise TrialLogError(f"ambiguous: both {found[0].name} and {found[1].name} exist beside this sidecar; "
                                "pass the table's path", path=path)
        table = found[0]
    elif suffix in _TABLE_SUFFIXES:
        table, sidecar = path, path.with_suffix(".json")
    else:
        raise TrialLogError("a trial log is a .csv or .parquet table (or its .json sidecar)", path=path)
    if not table.exists():
        raise TrialLogError("no such file", path=table)
    if not sidecar.exists():
        raise TrialLogError(f"missing the JSON sidecar {sidecar.name} (same stem as the table, with "
                            f"'format': {TRIAL_FORMAT!r} and the body)", path=sidecar)
    return table, sidecar


def _read_sidecar(path):
    try:
        with open(path, encoding="utf-8") as f:
            side = json.load(f)
    except json.JSONDecodeError as exc:
        raise TrialLogError(f"not valid JSON: {exc}", path=path) from exc
    if not isinstance(side, dict):
        raise TrialLogError("the sidecar must be a JSON object", path=path)
    fmt = side.get("format")
    if fmt != TRIAL_FORMAT:
        got = "no 'format' key" if "format" not in side else f"'format' {fmt!r}"
        raise TrialLogError(f"{got}; this reader knows the format {TRIAL_FORMAT!r}", path=path)
    return side


def _vector2(value, what, path, trial):
    ok = isinstance(value, (list, tuple)) and len(value) == 2 and all(_is_number(v) for v in value)
    arr = np.asarray(value, dtype=float) if ok else None
    if not ok or not np.all(np.isfinite(arr)):
        raise TrialLogError(f"sidecar 'trials' entry: {what!r} must be a 2-vector [x, y] of finite numbers, got "
                            f"{value!r}", path=path, trial=trial)
    return arr


def _trial_entries(entries, log_ids, path):
    """``{id: (contact, normal)}`` from the sidecar's ``trials``."""
    if entries is None:
        return {}
    if not isinstance(entries, dict):
        raise TrialLogError("sidecar 'trials' must be an object {\"<id>\": {\"contact\": [x, y], \"normal\": "
                            "[nx, ny]}}", path=path)
    out = {}
    for tid, entry in entries.items():
        if tid not in log_ids:
            raise TrialLogError(f"sidecar 'trials' names a trial that is not in the log (its trials: "
                                f"{', '.join(log_ids)})", path=path, trial=tid)
        if not isinstance(entry, dict):
            raise TrialLogError("sidecar 'trials' entry must be an object with 'contact' and/or 'normal'",
                                path=path, trial=tid)
        for key in entry:
            if key not in ("contact", "normal"):
                raise TrialLogError(f"sidecar 'trials' entry has unknown key {key!r} (allowed: contact, normal)",
                                    path=path, trial=tid)
        contact = _vector2(entry["contact"], "contact", path, tid) if "contact" in entry else None
        normal = None
        if "normal" in entry:
            normal = _vector2(entry["normal"], "normal", path, tid)
            length = float(np.hypot(*normal))
            if length == 0:
                raise TrialLogError("sidecar 'trials' entry: 'normal' must be non-zero (it is normalised)",
                                    path=path, trial=tid)
            normal = normal / length
        out[tid] = (contact, normal)
    return out


def _marker_geometry(value, path):
    try:
        g = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        g = None
    if g is None or g.ndim != 2 or g.shape[1] != 2 or g.shape[0] < 2 or not np.all(np.isfinite(g)) \
            or not _all_numbers(value):
        raise TrialLogError(f"sidecar 'markers' must list two or more body-frame marker positions [[x, y], ...] "
                            f"[m], got {value!r}", path=path)
    if not np.any(g != g[0]):
        raise TrialLogError("sidecar 'markers' all coincide; the markers must not all be at one point "
                            "(the orientation would be undefined)", path=path)
    return g


def _surface(value, path):
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise TrialLogError("sidecar 'surface' must be an object with any of mu, g, torque_scale", path=path)
    out = {}
    for key, v in value.items():
        if key not in _SURFACE_KEYS:
            raise TrialLogError(f"sidecar 'surface' has unknown key {key!r} (allowed: mu, g, torque_scale)",
                                path=path)
        low, strict = _SURFACE_KEYS[key]
        if not _is_number(v) or not math.isfinite(float(v)) or (float(v) <= low if strict else float(v) < low):
            raise TrialLogError(f"sidecar 'surface' value {key!r} must be a finite number "
                                f"{'>' if strict else '>='} {low:g}, got {v!r}", path=path)
        out[key] = float(v)
    return out


# ------------------------------------------------------------------------- loading


def load_trials(path, *, marker_tolerance=DEFAULT_MARKER_TOLERANCE) -> TrialSet:
    """Read a ``tapjax-trials/1`` log (format in the module docstring).

    path : the table (``.csv`` or ``.parquet``) or its ``.json`` sidecar (the table is
        then the file with the same stem; both tables present is ambiguous).
    marker_tolerance : [m] largest RMS residual allowed for one sample's rigid fit of
        the sidecar's marker geometry to the logged markers (marker form); a worse fit
        means the markers (their order, units or stated geometry) are wrong.

    Returns a :class:`TrialSet`: usable trials in order of first appearance, ids as
    strings, poses of the centre of mass with ``theta`` unwrapped, the body, striker,
    surface values and per-trial contacts from the sidecar.  Trials with fewer than
    :data:`MIN_SAMPLES` samples go to ``rejected`` (with a warning).  Raises
    :class:`TrialLogError` for a malformed log (naming file, trial and column), and
    ``ImportError`` for ``.parquet`` without pandas and pyarrow.
    """
    tol = float(marker_tolerance)
    if not math.isfinite(tol) or tol <= 0:
        raise ValueError(f"marker_tolerance must be a finite length > 0 [m], got {marker_tolerance!r}")
    table_path, side_path = _resolve(path)
    side = _read_sidecar(side_path)

    spec = side.get("body")
    body = _body_from_spec(spec, side_path) if spec is not None else None
    geometry = _marker_geometry(side["markers"], side_path) if side.get("markers") is not None else None
    sspec = side.get("striker")
    striker = _striker_from_spec(sspec, side_path) if sspec is not None else None
    surface = _surface(side.get("surface"), side_path)
    metadata = {k: v for k, v in side.items() if k not in _RESERVED}

    table = _read_csv(table_path) if table_path.suffix.lower() == ".csv" else _read_parquet(table_path)
    m, has_striker = _columns(table)
    if table.n == 0:
        raise TrialLogError("the table has no samples (only a header)", path=table_path)
    if m:
        if geometry is None:
            raise TrialLogError(f"marker columns need the markers' body-frame geometry: add 'markers': [[x, y], "
                                f"...] ({m} entries) to the sidecar {side_path.name}", path=table_path,
                                column="m1_x")
        if geometry.shape[0] != m:
            raise TrialLogError(f"the table has {m} markers (m1_x ... m{m}_y) but the sidecar {side_path.name} "
                                f"lists {geometry.shape[0]} in 'markers'; they must match one to one",
                                path=table_path, column=f"m{min(m, geometry.shape[0]) + 1}_x")

    ids = _trial_ids(table)
    t = _required(table, "t", ids)
    if m:
        cols = _marker_columns(m)
        values = np.stack([_required(table, c, ids) for c in cols], axis=-1).reshape(table.n, m, 2)
    else:
        values = np.stack([_required(table, c, ids) for c in _POSE], axis=-1)
    track = _striker_columns(table, ids) if has_striker else None

    groups = {}
    for i, tid in enumerate(ids):
        groups.setdefault(tid, []).append(i)
    entries = _trial_entries(side.get("trials"), list(groups), side_path)

    trials, rejected = [], {}
    for tid, rows in groups.items():
        rows = np.asarray(rows)
        tt = t[rows]
        back = np.flatnonzero(np.diff(tt) <= 0)
        if back.size:
            i, j = int(rows[back[0]]), int(rows[back[0] + 1])
            raise TrialLogError(f"time must be strictly increasing within a trial: t = {float(t[j])!r} at "
                                f"{table.where(j)} follows t = {float(t[i])!r} at {table.where(i)}", path=table_path,
                                trial=tid, column="t")
        if rows.size < MIN_SAMPLES:
            reason = f"{rows.size} sample{'s' if rows.size != 1 else ''}; a trial needs at least {MIN_SAMPLES}"
            rejected[tid] = reason
            warnings.warn(f"{table_path}: trial {tid!r} rejected ({reason})", stacklevel=2)
            continue
        markers = None
        if m:
            markers = values[rows]
            pose, residual = pose_from_markers(geometry, markers)
            rms = np.sqrt(np.mean(residual**2, axis=-1))
            k = int(np.argmax(rms))
            if rms[k] > tol:
                worst = int(np.argmax(residual[k]))
                raise TrialLogError(
                    f"the markers do not match the sidecar's marker geometry: at {table.where(int(rows[k]))} the "
                    f"rigid fit leaves an RMS residual of {rms[k] * 1e3:.3g} mm, above marker_tolerance = "
                    f"{tol * 1e3:.3g} mm (worst: marker m{worst + 1}, columns m{worst + 1}_x, m{worst + 1}_y, "
                    f"{residual[k, worst] * 1e3:.3g} mm off); check the marker order and the sidecar's 'markers' "
                    "(body frame, metres)", path=table_path, trial=tid, column=f"m{worst + 1}_x")
        else:
            pose = values[rows].copy()
            pose[:, 2] = np.unwrap(pose[:, 2])
        contact, normal = entries.get(tid, (None, None))
        trials.append(Trial(id=tid, t=tt, pose=pose, markers=markers,
                            striker=None if track is None else track[rows], contact=contact, normal=normal))

    return TrialSet(trials=tuple(trials), body=body, body_spec=spec, marker_geometry=geometry, striker_spec=sspec,
                    striker=striker, surface_spec=surface, rejected=rejected, path=table_path, metadata=metadata)


# ------------------------------------------------------------------------- saving


def _check_trial(tr, m):
    """Shapes and values of a trial about to be written (so the log reads back)."""
    where = f"trial {tr.id!r}"
    t = np.asarray(tr.t, dtype=float)
    k = t.shape[0] if t.ndim == 1 else -1
    pose = np.asarray(tr.pose, dtype=float)
    if t.ndim != 1 or pose.shape != (k, 3):
        raise ValueError(f"{where}: t must have shape (K,) and pose (K, 3), got {t.shape} and {pose.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)):
        raise ValueError(f"{where}: t must be finite and strictly increasing")
    if not np.all(np.isfinite(pose)):
        raise ValueError(f"{where}: pose must be finite")
    markers = None
    if tr.markers is not None and m:
        markers = np.asarray(tr.markers, dtype=float)
        if markers.shape != (k, m, 2) or not np.all(np.isfinite(markers)):
            raise ValueError(f"{where}: markers must be finite with shape ({k}, {m}, 2), got {markers.shape}")
    track = None
    if tr.striker is not None:
        track = np.asarray(tr.striker, dtype=float)
        if track.shape != (k, 2) or np.any(np.isinf(track)):
            raise ValueError(f"{where}: striker must have shape ({k}, 2) with finite values or NaN")
    return t, pose, markers, track


def save_trials(trials: TrialSet, path, *, form=None) -> Path:
    """Write ``trials`` as a ``tapjax-trials/1`` log: the table at ``path`` (``.csv`` or
    ``.parquet``, by suffix) and the sidecar beside it (same stem, ``.json``).

    form : ``"pose"`` (x, y, theta), ``"markers"`` (mK_x, mK_y from each trial's markers,
        or from its pose and ``trials.marker_geometry`` where it has none), or ``None``:
        markers when some trial carries marker data, else pose.
    Striker columns are written when some trial has a striker track (empty cells for
    NaN).  The body is ``trials.body_spec`` (written as given) or ``body_spec(trials.body)``;
    the striker likewise from ``striker_spec`` or ``striker``.  Floats are written at
    full precision, so :func:`load_trials` reads back the same numbers (poses of marker
    logs to float64 round-off of the fit).  Trials in ``rejected`` have no samples and
    are not written.  Returns the table's path.  Raises ``ValueError`` for an unknown
    suffix or form, malformed trials, or a marker form without marker geometry;
    ``TypeError`` for a body or striker the format cannot describe.
    """
    path = Path(path)
    if path.suffix.lower() not in _TABLE_SUFFIXES:
        raise ValueError(f"save_trials writes a .csv or .parquet table, got {path.name!r}")
    if form not in (None, "pose", "markers"):
        raise ValueError(f"form must be 'pose', 'markers' or None, got {form!r}")
    geometry = None
    if trials.marker_geometry is not None:
        geometry = _marker_geometry(_plain(trials.marker_geometry), None)
    if form is None:
        form = "markers" if any(tr.markers is not None for tr in trials) else "pose"
    if form == "markers" and geometry is None:
        raise ValueError("form='markers' needs trials.marker_geometry (the markers' body-frame positions)")
    m = geometry.shape[0] if form == "markers" else 0

    ids = [str(tr.id) for tr in trials]
    if not ids:
        raise ValueError("no trials to write (a log holds at least one sample)")
    if any(not i.strip() for i in ids) or len(set(ids)) != len(ids):
        raise ValueError(f"trial ids must be non-empty and unique, got {ids}")
    checked = [_check_trial(tr, m) for tr in trials]
    with_striker = any(tr.has_striker for tr in trials)

    names = ["t"] + (_marker_columns(m) if m else list(_POSE)) + (list(_STRIKER) if with_striker else [])
    blocks = []
    for t, pose, markers, track in checked:
        obj = (markers if markers is not None else markers_from_pose(geometry, pose)).reshape(-1, 2 * m) if m \
            else pose
        cols = [t[:, None], obj]
        if with_striker:
            cols.append(track if track is not None else np.full((t.shape[0], 2), np.nan))
        blocks.append(np.concatenate(cols, axis=1))
    data = np.concatenate(blocks, axis=0) if blocks else np.zeros((0, len(names)))
    row_ids = [tid for tid, (t, *_) in zip(ids, checked) for _ in range(t.shape[0])]

    side = {"format": TRIAL_FORMAT}
    spec = trials.body_spec if trials.body_spec is not None else (
        body_spec(trials.body) if trials.body is not None else None)
    if spec is not None:
        spec = _plain(spec)
        _body_from_spec(spec)
        side["body"] = spec
    if geometry is not None:
        side["markers"] = geometry.tolist()
    sspec = trials.striker_spec if trials.striker_spec is not None else (
        striker_spec(trials.striker) if trials.striker is not None else None)
    if sspec is not None:
        sspec = _plain(sspec)
        _striker_from_spec(sspec)
        side["striker"] = sspec
    if trials.surface_spec:
        side["surface"] = _surface(_plain(trials.surface_spec), None)
    entries = {}
    for tid, tr in zip(ids, trials):
        entry = {k: _plain(np.asarray(v, dtype=float)) for k, v in (("contact", tr.contact), ("normal", tr.normal))
                 if v is not None}
        if entry:
            entries[tid] = entry
    if entries:
        side["trials"] = entries
    for key, value in (trials.metadata or {}).items():
        if key in _RESERVED:
            raise ValueError(f"metadata key {key!r} is reserved by the format ({', '.join(_RESERVED)})")
        side[key] = _plain(value)

    if path.suffix.lower() == ".csv":
        with open(path, "w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow(["trial"] + names)
            for tid, row in zip(row_ids, data.tolist()):
                writer.writerow([tid] + [_fmt(v) for v in row])
    else:
        pd = _import_pandas()
        frame = pd.DataFrame({"trial": pd.Series(row_ids, dtype=object),
                              **{name: data[:, j] for j, name in enumerate(names)}})
        try:
            frame.to_parquet(path, index=False)
        except ImportError as exc:
            raise ImportError(_INSTALL_HINT) from exc
    with open(path.with_suffix(".json"), "w", encoding="utf-8") as f:
        f.write(_sidecar_text(side))
    return path


def _sidecar_text(side):
    """The sidecar as JSON, one top-level key (and one ``trials`` entry) per line."""
    def dumps(v):
        return json.dumps(v, separators=(", ", ": "))

    lines = []
    for key, value in side.items():
        if key == "trials":
            inner = ",\n".join(f"    {dumps(tid)}: {dumps(entry)}" for tid, entry in value.items())
            lines.append(f"  {dumps(key)}: {{\n{inner}\n  }}")
        else:
            lines.append(f"  {dumps(key)}: {dumps(value)}")
    return "{\n" + ",\n".join(lines) + "\n}\n"
