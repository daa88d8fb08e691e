"""Picklable per-element tasks for batches and sweeps (layer 5).

A task is a pytree (its bodies and surfaces are leaves), so a new body or surface
reuses the compiled program, and it pickles, so sweeps can send it to worker processes.
"""

from __future__ import annotations

from .._core.pytree import field_names, pytree_dataclass
from .._sliding.inverse import solve_slide
from .._sliding.slide import slide

__all__ = ["Task", "SlideTask", "SolveTask", "result_dict"]


class Task:
    """Base of the tasks (:func:`vmap_sharded` compiles tasks once per structure)."""


def result_dict(res):
    """``name -> array`` of a result's fields, plus ``converged``."""
    out = {name: getattr(res, name) for name in field_names(res)}
    if hasattr(res, "converged"):
        out["converged"] = res.converged
    return out


@pytree_dataclass(static=("per_element_theta",))
class SlideTask(Task):
    """Picklable per-element function for :func:`sweep`: ``twist (3,) -> dict`` of
    :func:`tapjax.slide`'s fields (``theta0`` fixed, or pass ``(twist, theta0)`` pairs
    with ``per_element_theta=True``).  ``rtol`` is traced (new values do not recompile)."""

    body: object
    surface: object
    theta0: float = 0.0
    rtol: float = 1e-10
    per_element_theta: bool = False

    def __call__(self, x):
        twist, theta0 = (x[0], x[1]) if self.per_element_theta else (x, self.theta0)
        return result_dict(slide(self.body, self.surface, twist, theta0, rtol=self.rtol))


@pytree_dataclass(static=("method",))
class SolveTask(Task):
    """Picklable per-element function for :func:`sweep`: ``target (3,) -> dict`` of
    :func:`tapjax.solve_slide`'s fields.  ``tol`` is traced."""

    body: object
    surface: object
    theta0: float = 0.0
    method: str = "auto"
    tol: float = 1e-9

    def __call__(self, target):
        return result_dict(solve_slide(self.body, self.surface, target, self.theta0, method=self.method,
                                       tol=self.tol))
