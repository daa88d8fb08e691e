"""Compile times: the first call of each main routine in a fresh process (no persistent
compilation cache), beside the same call once compiled and a call with new tolerances,
bounds and physical values (which must not recompile).

    python benchmarks/bench_compile.py [--only NAME,...]

Prints, per routine: first call [s] (trace + compile + run), warm call [s], the call with
new options [s] and whether the jitted entry point compiled again.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

CASES = {
    "square-newton-solve": ("rectangle(0.0762, 0.0762, 0.2051)", "solve", "newton"),
    "square-auto-solve": ("rectangle(0.0762, 0.0762, 0.2051)", "solve", "auto"),
    "disk-ratio-solve": ("disk(0.05, 0.1)", "solve", "auto"),
    "square-slide": ("rectangle(0.0762, 0.0762, 0.2051)", "slide", None),
    "disk-slide": ("disk(0.05, 0.1)", "slide", None),
    "ellipse-slide": ("ellipse(0.035, 0.025, 0.0364)", "slide", None),
    "square-tap": ("rectangle(0.0762, 0.0762, 0.2051)", "tap", None),
    "disk-table": ("disk(0.05, 0.1)", "table", None),
}

CHILD = r"""
import json, sys, time
import jax
jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp
import tapjax as tj
body = tj.{body}
kind, method = {kind!r}, {method!r}
s = tj.Surface(0.25)
def call(mu, tol, rtol, target):
    if kind == "solve":
        return tj.solve_slide(body, tj.Surface(mu), target, 0.3, method=method, tol=tol, rtol=rtol).twist0
    if kind == "slide":
        return tj.slide(body, tj.Surface(mu), jnp.array([1.0, 0.2, 15.0]) * target[0] / 0.1, 0.3, rtol=rtol).displacement
    if kind == "table":
        return tj.slide(body, tj.Surface(mu), jnp.tile(jnp.array([[1.0, 0.2, 15.0]]), (64, 1)), method="table").displacement
    c, n = tj.boundary_contact(body, 3.5)
    return tj.tap(body, tj.Surface(mu), tj.Striker.sphere(0.0293, 0.0127), tj.ContactModel(0.2, 0.7), contact=c,
                  normal=n, speed=target[0] * 8, incidence=0.1, rtol=rtol).final_pose
def timed(*a):
    t0 = time.perf_counter(); jax.block_until_ready(call(*a)); return time.perf_counter() - t0
first = timed(0.25, 1e-9, 1e-10, jnp.array([0.1, 0.02, 1.5]))
warm = timed(0.25, 1e-9, 1e-10, jnp.array([0.11, 0.02, 1.5]))
from tapjax._sliding import inverse, slide as sl
from tapjax._tap import tap as tp
fns = [inverse._solve_one_jit, sl._direct_one, sl._table_lookup]
sizes = [f._cache_size() for f in fns]
new = timed(0.3, 1e-8, 1e-9, jnp.array([0.12, 0.03, 1.4]))
again = [f._cache_size() for f in fns] != sizes
print(json.dumps(dict(first=first, warm=warm, new=new, recompiled=again)))
"""


def measure(name):
    body, kind, method = CASES[name]
    env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_COMPILATION_CACHE")}
    env["JAX_ENABLE_COMPILATION_CACHE"] = "false"
    out = subprocess.run([sys.executable, "-c", CHILD.format(body=body, kind=kind, method=method)],
                         capture_output=True, text=True, env=env, timeout=900)
    if out.returncode:
        raise RuntimeError(out.stderr)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--only", default=",".join(CASES))
    args = p.parse_args()
    print(f"{'routine':24s} {'first call [s]':>15s} {'warm [s]':>10s} {'new options [s]':>16s}  recompiled")
    for name in args.only.split(","):
        r = measure(name)
        print(f"{name:24s} {r['first']:15.2f} {r['warm']:10.4f} {r['new']:16.4f}  {r['recompiled']}")


if __name__ == "__main__":
    main()
