"""Discovery of the experiments ``tapjax reproduce`` runs (layer 5).

The repository's ``experiments/`` folder is installed with the package as
``tapjax.experiments`` (``pyproject.toml`` maps it), so the command works from a regular
install as well as from a checkout.  Every module there that defines ``NAME`` and
``run(out_dir, quick)`` is an experiment; modules starting with ``_`` are helpers.
"""

from __future__ import annotations

import importlib
import pkgutil

__all__ = ["load_experiments"]


def load_experiments() -> dict:
    """``NAME -> module`` of every experiment, in module-name order."""
    import tapjax.experiments as pkg

    found = {}
    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda i: i.name):
        if info.name.startswith("_"):
            continue
        mod = importlib.import_module(f"{pkg.__name__}.{info.name}")
        if hasattr(mod, "NAME") and hasattr(mod, "run"):
            found[mod.NAME] = mod
    return found
