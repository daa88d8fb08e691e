"""Shared helpers for the experiment scripts (file output and argument parsing only)."""

from __future__ import annotations

import argparse
import csv
from pathlib import Path


def write_csv(path: Path, header, rows):
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([f"{x:.12g}" if isinstance(x, float) else x for x in r])


def cli(run, name):
    p = argparse.ArgumentParser(description=f"tapjax experiment: {name}")
    p.add_argument("--quick", action="store_true", help="small grids (used by the tests)")
    p.add_argument("--out", default=f"results/{name}", help="output directory")
    a = p.parse_args()
    import jax

    jax.config.update("jax_enable_x64", True)
    summary = run(Path(a.out), a.quick)
    for line in summary["lines"]:
        print(line)
