"""Logged tap trials in memory (layer 4): what :func:`tapjax.load_trials` returns and
:func:`tapjax.fit_slides` consumes.

Host-side data (numpy arrays, not pytrees): a log is read once, checked, and turned into
the fixed-shape arrays the jitted fits run on.  World frame and SI units throughout;
``pose`` is ``(x, y, theta)`` of the centre of mass [m, m, rad], ``theta`` unwrapped
(continuous across samples, so a spin of several turns is one smooth curve).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

__all__ = ["Trial", "TrialSet", "TrialLogError", "TRIAL_FORMAT"]

#: The format tag of the JSON sidecar (bumped when the layout changes incompatibly).
TRIAL_FORMAT = "tapjax-trials/1"


class TrialLogError(ValueError):
    """A malformed trial log.  The message names the file, and where it applies the trial
    and the column, and says what is allowed."""

    def __init__(self, message, *, path=None, trial=None, column=None):
        where = []
        if path is not None:
            where.append(f"file {str(path)!r}")
        if trial is not None:
            where.append(f"trial {trial!r}")
        if column is not None:
            where.append(f"column {column!r}")
        super().__init__((", ".join(where) + ": " if where else "") + message)
        self.path, self.trial, self.column = path, trial, column


@dataclasses.dataclass(frozen=True)
class Trial:
    """One logged trial.

    id : the trial's id (a string; integer ids of a log are kept as their string form).
    t : (K,) sample times [s], strictly increasing (any origin).
    pose : (K, 3) world-frame ``(x, y, theta)`` of the centre of mass [m, m, rad]
        (from the markers where the log has marker columns; ``theta`` unwrapped).
    markers : (K, M, 2) world-frame marker positions [m], or ``None`` (pose-form logs).
    striker : (K, 2) world-frame tracked striker point [m] (NaN where not tracked), or
        ``None`` when the log has no striker columns.
    contact, normal : (2,) body-frame contact point [m] and inward unit normal of the
        strike (from the sidecar's ``trials`` entry), or ``None``.
    """

    id: str
    t: np.ndarray
    pose: np.ndarray
    markers: np.ndarray | None = None
    striker: np.ndarray | None = None
    contact: np.ndarray | None = None
    normal: np.ndarray | None = None

    @property
    def num_samples(self) -> int:
        return int(self.t.shape[0])

    @property
    def has_striker(self) -> bool:
        """Whether the striker was tracked in at least one sample."""
        return self.striker is not None and bool(np.any(np.isfinite(self.striker[:, 0])))


@dataclasses.dataclass(frozen=True)
class TrialSet:
    """The trials of one log, with what its sidecar says about them.

    trials : tuple of :class:`Trial` (usable ones, in log order).
    body : the tapjax body built from the sidecar (``None`` if the sidecar has none).
    body_spec : the sidecar's ``body`` entry as read (``{"shape": ..., ...}``).
    marker_geometry : (M, 2) body-frame marker positions [m] (``None`` for pose form).
    striker_spec : the sidecar's ``striker`` entry (``{"kind": ..., "mass": ..., ...}``)
        or ``None``; ``striker``: the :class:`tapjax.Striker` it describes, or ``None``.
    surface_spec : known surface values from the sidecar (``{"mu": ..., "g": ...,
        "torque_scale": ...}``, any subset), ``{}`` when absent.
    rejected : ``{trial id: reason}`` for trials in the log that cannot be used (too few
        samples, ...): never dropped silently.
    path : the file read (``None`` for simulated sets).
    metadata : anything else the sidecar carried (kept, so save/load round-trips it).
    """

    trials: tuple
    body: Any = None
    body_spec: dict | None = None
    marker_geometry: np.ndarray | None = None
    striker_spec: dict | None = None
    striker: Any = None
    surface_spec: dict = dataclasses.field(default_factory=dict)
    rejected: dict = dataclasses.field(default_factory=dict)
    path: Any = None
    metadata: dict = dataclasses.field(default_factory=dict)

    def __len__(self):
        return len(self.trials)

    def __iter__(self):
        return iter(self.trials)

    def __getitem__(self, key):
        if isinstance(key, (int, np.integer)):
            return self.trials[key]
        for tr in self.trials:
            if tr.id == str(key):
                return tr
        raise KeyError(f"no trial {key!r} (trials: {', '.join(self.ids)})")

    @property
    def ids(self) -> tuple:
        return tuple(tr.id for tr in self.trials)

    def select(self, ids) -> "TrialSet":
        """The subset with the given ids (in that order)."""
        return dataclasses.replace(self, trials=tuple(self[i] for i in ids))
