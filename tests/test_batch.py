"""Sharded batches and chunked sweeps."""

import json
import multiprocessing
import os
import subprocess
import sys
import textwrap
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import tapjax as tj
from reference import random_twists as _twists

ROOT = Path(__file__).resolve().parents[1]
BODY = tj.rectangle(0.08, 0.05, 0.2)
SURF = tj.Surface(0.25)


@pytest.mark.slow  # default-run budget: a fresh 2-device process
def test_sharded_batches_equal_unsharded_ones():
    """Two CPU devices (a fresh process: the device count is fixed at start-up)."""
    script = textwrap.dedent(
        """
        import json, sys
        import jax, numpy as np
        jax.config.update("jax_enable_x64", True)
        import tapjax as tj
        body, surf = tj.rectangle(0.08, 0.05, 0.2), tj.Surface(0.25)
        rng = np.random.default_rng(0)
        v, a, w = rng.uniform(0.2, 2, 37), rng.uniform(-np.pi, np.pi, 37), rng.uniform(-30, 30, 37)
        tw = np.stack([v * np.cos(a), v * np.sin(a), w], 1)
        task = tj.SlideTask(body, surf)
        sharded = tj.vmap_sharded(task, tw)
        single = tj.vmap_sharded(task, tw, devices=jax.local_devices()[:1])
        print(json.dumps({"devices": jax.local_device_count(),
                          "placement": len(sharded["displacement"].sharding.device_set),
                          "diff": float(np.max(np.abs(np.asarray(sharded["displacement"])
                                                       - np.asarray(single["displacement"])))),
                          "scale": float(np.max(np.abs(np.asarray(single["displacement"])))),
                          "converged": bool(np.all(np.asarray(sharded["converged"]))),
                          "n": int(sharded["displacement"].shape[0])}))
        """
    )
    env = dict(os.environ, JAX_NUM_CPU_DEVICES="2", PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert r["devices"] == 2 and r["placement"] == 2 and r["n"] == 37 and r["converged"]
    # the same slides: agreement to the integration tolerance (lanes batched
    # differently may round differently and take other accepted steps)
    assert r["diff"] <= 1e-9 * r["scale"]


def test_vmap_sharded_one_device_is_vmap():
    tw = _twists(5)
    a = tj.vmap_sharded(tj.SlideTask(BODY, SURF), tw)
    b = tj.slide(BODY, SURF, jnp.asarray(tw), method="direct")
    np.testing.assert_allclose(np.asarray(a["displacement"]), np.asarray(b.displacement), rtol=1e-12, atol=1e-15)
    with pytest.raises(ValueError, match="leading"):
        tj.vmap_sharded(lambda x, y: x + y, np.zeros(3), np.zeros(4))


def test_sweep_in_memory_chunks_pad_and_match(tmp_path):
    tw = _twists(11)
    task = tj.SlideTask(BODY, SURF)
    r = tj.sweep(task, tw, chunk_size=4, progress=False)
    assert r.chunks == 3 and r.n == 11
    data = r.load()
    assert data["displacement"].shape == (11, 3) and data["converged"].all()
    ref = tj.slide(BODY, SURF, jnp.asarray(tw), method="direct")
    np.testing.assert_allclose(data["displacement"], np.asarray(ref.displacement), rtol=1e-12, atol=1e-15)


def test_sweep_writes_resumable_shards(tmp_path):
    tw = _twists(10)
    task = tj.SlideTask(BODY, SURF)
    r1 = tj.sweep(task, tw, chunk_size=4, out_dir=tmp_path, progress=False)
    assert len(r1.paths) == 3 and all(Path(p).exists() for p in r1.paths)
    # delete one shard (an interrupted sweep): only it is recomputed
    Path(r1.paths[1]).unlink()
    r2 = tj.sweep(task, tw, chunk_size=4, out_dir=tmp_path, progress=False)
    assert r2.skipped == 2
    np.testing.assert_array_equal(r1.load()["displacement"], r2.load()["displacement"])
    with pytest.raises(ValueError, match="format"):
        tj.sweep(task, tw, format="csv")
    with pytest.raises(ValueError, match="chunk_size"):
        tj.sweep(task, tw, chunk_size=0)


def test_sweep_parquet_shards(tmp_path):
    pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    tw = _twists(6)
    r = tj.sweep(tj.SlideTask(BODY, SURF), tw, chunk_size=4, out_dir=tmp_path, format="parquet", progress=False)
    ref = tj.sweep(tj.SlideTask(BODY, SURF), tw, chunk_size=4, progress=False).load()
    got = r.load()
    np.testing.assert_array_equal(got["displacement"], ref["displacement"])
    np.testing.assert_array_equal(got["converged"], ref["converged"])


@pytest.mark.slow  # default-run budget: spawns a process pool, ~25 s
def test_sweep_with_a_process_pool_matches_in_process(tmp_path):
    tw = _twists(12, seed=3)
    targets = np.asarray(tj.slide(tj.disk(0.05, 0.1), SURF, jnp.asarray(tw), method="direct").displacement)
    task = tj.SolveTask(tj.disk(0.05, 0.1), SURF)
    local = tj.sweep(task, targets, chunk_size=5, progress=False).load()
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=2, mp_context=ctx) as pool:
        remote = tj.sweep(task, targets, chunk_size=5, out_dir=tmp_path, executor=pool, progress=False).load()
    assert remote["twist0"].dtype == np.float64  # workers ran at the caller's precision
    assert remote["converged"].all()
    np.testing.assert_allclose(remote["twist0"], local["twist0"], rtol=1e-12)
    np.testing.assert_allclose(remote["twist0"], tw, rtol=1e-7)
