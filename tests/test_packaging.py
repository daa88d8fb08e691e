"""Packaging: pyproject lists every package of the tree, and ``tapjax reproduce`` works
from a regular (non-editable) install (a built wheel, imported from outside the
checkout; slow, run by .ci/run)."""

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_pyproject_lists_every_package():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(cfg["packages"])
    found = {".".join(p.relative_to(ROOT).parent.parts) for p in (ROOT / "tapjax").rglob("__init__.py")}
    found.add("tapjax.experiments")
    assert listed == found, f"missing {sorted(found - listed)}, stale {sorted(listed - found)}"
    assert cfg["package-dir"] == {"tapjax.experiments": "experiments"}
    assert (ROOT / "experiments" / "__init__.py").is_file()


@pytest.mark.slow
def test_reproduce_from_a_regular_install(tmp_path):
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(ROOT)],
                   check=True, capture_output=True, timeout=600)
    wheel = next(wheels.glob("tapjax-*.whl"))
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheel)],
                   check=True, capture_output=True, timeout=600)
    env = dict(os.environ, PYTHONPATH=str(site))
    run = dict(cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900)
    where = subprocess.run([sys.executable, "-c", "import tapjax, tapjax.experiments as e; "
                            "print(tapjax.__file__); print(e.__file__)"], **run)
    assert where.returncode == 0, where.stderr
    assert all(line.startswith(str(site)) for line in where.stdout.split()), where.stdout  # not the checkout
    out = subprocess.run([sys.executable, "-m", "tapjax.cli", "reproduce", "--list"], **run)
    assert out.returncode == 0 and "square-equivalent-disk" in out.stdout, out.stderr
    out = subprocess.run([sys.executable, "-m", "tapjax.cli", "reproduce", "square-equivalent-disk", "--quick",
                          "--out", str(tmp_path / "res")], **run)
    assert out.returncode == 0, out.stderr
    assert "R = 43.73 mm" in (tmp_path / "res" / "index.md").read_text()
