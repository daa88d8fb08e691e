"""The architecture, checked: every module lives in a package of a known layer, imports
only from lower layers (or its own package), takes no private name from another package,
the import graph has no cycle, bodies are never dispatched on by type outside the
geometry package, and heavy or file-format dependencies stay where they belong."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "tapjax"

# layer of each subpackage (tapjax.experiments is the repository's experiments/ folder)
LAYERS = {
    "_core": 0,
    "_geometry": 1,
    "_sliding": 2,
    "_impact": 2,
    "_tap": 3,
    "fitting": 4,
    "planning": 4,
    "vibratory": 4,
    "devices": 4,
    "batch": 5,
    "cli": 5,
    "experiments": 6,
    "": 7,  # tapjax/__init__.py: the flat public API
}
# uses inside one layer: a planner plans for a device (the cycle check keeps it one-way)
SAME_LAYER_USES = {"planning": {"devices"}}
# packages whose modules use the public API only (``import tapjax``), never a subpackage
PUBLIC_USERS = {"cli", "experiments"}
BODY_CLASSES = {"Disk", "Ring", "Annulus", "Polygon", "Points", "PressureMap", "Ellipse", "AXISYMMETRIC"}
ALLOWED_THIRD_PARTY = {
    # package -> extra third-party modules it may import (jax and numpy are allowed everywhere)
    "fitting": {"optax", "scipy", "pandas", "tqdm"},
    "batch": {"pandas", "tqdm"},
    "cli": {"tqdm", "matplotlib"},
    "experiments": {"matplotlib", "scipy", "optax"},
}
STDLIB_OK = {"__future__", "dataclasses", "functools", "math", "typing", "os", "sys", "pathlib", "argparse", "json",
             "time", "csv", "pickle", "importlib", "pkgutil", "itertools", "warnings"}


def _modules():
    mods = {}
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG).with_suffix("")
        mods[("tapjax",) + rel.parts] = path
    for path in sorted((ROOT / "experiments").glob("*.py")):
        mods[("tapjax", "experiments", path.stem)] = path
    return mods


MODULES = _modules()


def _package_of(parts):
    """The layer key of a module (``parts`` without a trailing ``__init__``)."""
    if len(parts) == 1 or (len(parts) == 2 and parts[1] == "__init__"):
        return ""
    return parts[1]


def _resolve(parts, node):
    """Absolute module path (tuple) of an ``ImportFrom`` in the module ``parts``."""
    if node.level == 0:
        return tuple(node.module.split(".")) if node.module else ()
    is_pkg = parts[-1] == "__init__"
    base = list(parts[:-1]) if not is_pkg else list(parts[:-1])
    up = node.level - 1
    base = base[: len(base) - up] if up else base
    return tuple(base) + (tuple(node.module.split(".")) if node.module else ())


def _imports(parts, path):
    """``(target module parts, imported names, lineno)`` of every tapjax import, and the
    set of third-party top-level modules imported (function-level imports included)."""
    tree = ast.parse(path.read_text())
    found, third = [], set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                top = a.name.split(".")[0]
                if top == "tapjax":
                    found.append((tuple(a.name.split(".")), [], node.lineno))
                else:
                    third.add(top)
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(parts, node)
            if target and target[0] == "tapjax":
                names = [a.name for a in node.names]
                # "from . import x" / "from .pkg import module": names may be modules
                found.append((target, names, node.lineno))
            elif target:
                third.add(target[0])
    return found, third


def _module_key(target):
    """The module a target refers to (the deepest existing module path)."""
    for cut in range(len(target), 0, -1):
        t = target[:cut]
        if t in MODULES or t + ("__init__",) in MODULES:
            return t if t in MODULES else t + ("__init__",)
    return None


def test_every_module_is_in_a_layered_package():
    stray = [".".join(p) for p in MODULES if _package_of(p) not in LAYERS]
    assert not stray, f"modules outside the layered packages: {stray}"
    # one concept per module: no implementation module directly in tapjax/
    loose = [".".join(p) for p in MODULES if len(p) == 2 and p[1] != "__init__"]
    assert not loose, f"modules directly in tapjax/ (put them in a subpackage): {loose}"


def test_imports_respect_the_layers_and_privacy():
    problems = []
    for parts, path in MODULES.items():
        pkg = _package_of(parts)
        layer = LAYERS[pkg]
        for target, names, line in _imports(parts, path)[0]:
            tkey = _module_key(target)
            assert tkey is not None, f"{path}:{line} imports unknown module {'.'.join(target)}"
            tpkg = _package_of(tkey)
            where = f"{path.relative_to(ROOT)}:{line}"
            # the public API users import ``tapjax`` itself; ``tapjax reproduce`` discovers
            # the experiments (the one sanctioned upward import)
            sanctioned = pkg in PUBLIC_USERS and (tpkg == "" or (pkg == "cli" and tpkg == "experiments"))
            if pkg in PUBLIC_USERS and tpkg != pkg and not sanctioned:
                problems.append(f"{where}: {pkg} uses the public API only, imports {'.'.join(target)}")
            same_layer_ok = tpkg in SAME_LAYER_USES.get(pkg, ())
            if tpkg != pkg and LAYERS[tpkg] >= layer and pkg != "" and not sanctioned and not same_layer_ok:
                problems.append(f"{where}: layer {layer} ({pkg}) imports layer {LAYERS[tpkg]} ({tpkg})")
            if tpkg != pkg:
                private = [n for n in names if n.startswith("_") and n != "__version__"]
                if private:
                    problems.append(f"{where}: takes private names {private} from {'.'.join(target)}")
    assert not problems, "\n".join(problems)


def test_import_graph_has_no_cycle():
    graph = {p: set() for p in MODULES}
    for parts, path in MODULES.items():
        for target, names, _ in _imports(parts, path)[0]:
            key = _module_key(target)
            graph[parts].add(key)
            for n in names:  # "from .pkg import module"
                sub = _module_key(key[:-1] + (n,) if key[-1] == "__init__" else key + (n,))
                if sub is not None and sub != key and sub[-2:] != key[-2:]:
                    graph[parts].add(sub)
    state = {}

    def visit(node, stack):
        state[node] = 1
        for nxt in graph.get(node, ()):
            if nxt == node:
                continue
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt):] + [nxt] if nxt in stack else [node, nxt]
                pytest.fail("import cycle: " + " -> ".join(".".join(c) for c in cycle))
            if state.get(nxt) is None:
                visit(nxt, stack + [nxt])
        state[node] = 2

    for node in graph:
        if state.get(node) is None:
            visit(node, [node])


def test_no_dispatch_on_body_types_outside_geometry():
    offenders = []
    for parts, path in MODULES.items():
        if _package_of(parts) == "_geometry":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "isinstance" and len(node.args) == 2:
                names = {n.id for n in ast.walk(node.args[1]) if isinstance(n, ast.Name)}
                names |= {n.attr for n in ast.walk(node.args[1]) if isinstance(n, ast.Attribute)}
                if names & BODY_CLASSES:
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not offenders, f"isinstance dispatch on body classes outside _geometry: {offenders}"


def test_third_party_dependencies_stay_where_they_belong():
    problems = []
    for parts, path in MODULES.items():
        pkg = _package_of(parts)
        allowed = {"jax", "numpy"} | STDLIB_OK | ALLOWED_THIRD_PARTY.get(pkg, set())
        extra = _imports(parts, path)[1] - allowed
        if extra:
            problems.append(f"{path.relative_to(ROOT)} imports {sorted(extra)}")
    assert not problems, "\n".join(problems)


def test_the_checker_catches_violations(tmp_path):
    """The rules above can fail: a fake upward import and a private name are flagged."""
    parts = ("tapjax", "_geometry", "fake")
    src = tmp_path / "fake.py"
    src.write_text("from .._sliding.slide import slide\nfrom .._core.roots import _private\n")
    found = _imports(parts, src)[0]
    layers = [LAYERS[_package_of(_module_key(t))] for t, _, _ in found]
    assert layers == [2, 0] and LAYERS["_geometry"] == 1  # 2 >= 1: an upward import
    assert any(n.startswith("_") for _, names, _ in found for n in names)
