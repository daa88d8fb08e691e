"""Status codes of every iterative or fallible routine, and the ``throw=`` switch (layer 0).

Each result that can fail carries an integer ``status`` (an array, so it batches under
``vmap``) with the meanings of :data:`RESULTS`; ``result.converged`` is
``status == RESULTS.converged``.  Routines take ``throw=False`` by default and return the
status; with ``throw=True`` a failure raises ``RuntimeError`` (concrete results) or makes
the compiled computation fail with the same message (under ``jit``/``vmap``), so a
non-converged answer is never taken for a converged one.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["RESULTS", "Results", "first_failure", "check_status"]


class Results:
    """The status codes (attributes) and their messages (:meth:`message`)."""

    _TABLE = (
        ("converged", "converged"),
        ("max_steps", "the step or iteration bound (max_steps / max_iter) ran out"),
        ("not_converged", "the solver stopped without meeting its tolerance (step size collapsed, "
                          "line search stalled or residual above tol)"),
        ("unreachable", "the target cannot be produced (outside the friction cone, not compressive, "
                        "or beyond what the body can reach)"),
        ("invalid_input", "invalid input (NaN or inf, negative friction, non-positive mass, g or "
                          "torque scale, separating bodies, ...)"),
        ("no_dissipation", "the motion does not come to rest (no friction, or the model injects energy)"),
        ("nonfinite", "a NaN or inf appeared during the computation"),
    )

    def __init__(self):
        for code, (name, _) in enumerate(self._TABLE):
            setattr(self, name, code)
        self.names = tuple(name for name, _ in self._TABLE)

    def message(self, code) -> str:
        """The message of one status code (an int or a 0-d array)."""
        code = int(code)
        if 0 <= code < len(self._TABLE):
            return self._TABLE[code][1]
        return f"unknown status {code}"

    def name(self, code) -> str:
        return self.names[int(code)]

    def __repr__(self):
        return "RESULTS(" + ", ".join(f"{n}={i}" for i, n in enumerate(self.names)) + ")"


RESULTS = Results()


def first_failure(*conditions):
    """The status of the first ``(failed, code)`` pair whose condition holds, else
    ``converged``.  Conditions broadcast (batched statuses)."""
    status = jnp.asarray(RESULTS.converged, jnp.int32)
    for failed, code in reversed(conditions):
        status = jnp.where(failed, jnp.asarray(code, jnp.int32), status)
    return status


def _summary(status, what):
    status = np.asarray(status)
    bad = status != RESULTS.converged
    codes, counts = np.unique(status[bad], return_counts=True)
    parts = [f"{n} x {RESULTS.name(c)} ({RESULTS.message(c)})" for c, n in zip(codes, counts)]
    return f"{what} failed for {int(bad.sum())} of {status.size}: " + "; ".join(parts)


def _raise_on_failure(status, what):
    if np.any(np.asarray(status) != RESULTS.converged):
        raise RuntimeError(_summary(status, what))


def check_status(status, throw: bool, what: str):
    """With ``throw``: raise ``RuntimeError`` saying what failed and why (concrete), or
    make the compiled computation fail with that message (traced).  Returns nothing."""
    if not throw:
        return
    if isinstance(status, jax.core.Tracer):
        jax.debug.callback(lambda s: _raise_on_failure(s, what), status)
    else:
        _raise_on_failure(status, what)
