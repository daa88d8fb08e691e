"""``sweep`` on a ``dask.distributed`` cluster (the ``dask`` extra; slow, run by .ci/run).

One ``LocalCluster(n_workers=2, threads_per_worker=1, processes=True)`` for the module:
two real worker processes (spawned by dask's nanny), so the tasks, the chunks and the
results cross process boundaries as they would on a remote cluster.  The results must
equal the in-process sweep (no executor) bit for bit -- the same compiled program on
the same padded chunks -- shards written by the workers must resume, and a failing
chunk must re-raise its worker's exception here.
"""

from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

import tapjax as tj
from reference import random_twists as _twists

distributed = pytest.importorskip("distributed")

pytestmark = pytest.mark.slow

DISK = tj.disk(0.05, 0.1)
SURF = tj.Surface(0.25)


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    c = distributed.Client(cluster)
    try:
        yield c
    finally:
        c.close()
        cluster.close()


def _assert_same(got, ref):
    assert got.keys() == ref.keys()
    for k in ref:
        assert got[k].dtype == ref[k].dtype, k
        np.testing.assert_array_equal(got[k], ref[k], err_msg=k)


def test_slide_sweep_on_dask_equals_in_process(client, tmp_path):
    tw = _twists(64)
    task = tj.SlideTask(DISK, SURF)
    local = tj.sweep(task, tw, chunk_size=16, progress=False).load()
    remote = tj.sweep(task, tw, chunk_size=16, executor=client, progress=False)
    assert remote.chunks == 4 and remote.n == 64
    _assert_same(remote.load(), local)
    assert local["displacement"].dtype == np.float64 and local["converged"].all()  # x64 on the workers

    # shards written by the workers; a deleted shard (an interrupted sweep) is recomputed
    # on the cluster and the others are skipped (pure=False: dask must not hand back the
    # result it still holds for the identical earlier task instead of writing the shard)
    r1 = tj.sweep(task, tw, chunk_size=16, out_dir=tmp_path, executor=client, progress=False)
    assert r1.skipped == 0 and all(Path(p).exists() for p in r1.paths)
    Path(r1.paths[2]).unlink()
    r2 = tj.sweep(task, tw, chunk_size=16, out_dir=tmp_path, executor=client, progress=False)
    assert r2.skipped == 3 and Path(r1.paths[2]).exists()
    _assert_same(r1.load(), local)
    _assert_same(r2.load(), local)


def test_solve_sweep_on_dask_equals_in_process(client):
    tw = _twists(24, seed=3)
    targets = np.asarray(tj.slide(DISK, SURF, jnp.asarray(tw), method="direct").displacement)
    task = tj.SolveTask(DISK, SURF)
    local = tj.sweep(task, targets, chunk_size=16, progress=False).load()
    # 24 = 16 + 8: the last chunk is padded on the worker exactly as in process
    remote = tj.sweep(task, targets, chunk_size=16, executor=client, progress=False).load()
    _assert_same(remote, local)
    assert remote["converged"].all()
    np.testing.assert_allclose(remote["twist0"], tw, rtol=1e-7)


def test_equal_chunks_are_separate_tasks(client, monkeypatch):
    """Two chunks with equal arguments are two dask tasks, and a rerun makes new ones:
    every chunk is submitted with ``pure=False`` and a key of its own (with dask's
    default ``pure=True`` equal arguments share a key, and a key the scheduler still
    holds is not run again: a resumed sweep would not rewrite a deleted shard)."""
    calls = []
    submit = client.submit

    def recording_submit(fn, *args, **kwargs):
        calls.append(kwargs)
        return submit(fn, *args, **kwargs)

    monkeypatch.setattr(client, "submit", recording_submit)
    tw = _twists(16, seed=5)
    task = tj.SlideTask(DISK, SURF)
    rep = np.concatenate([tw, tw])  # chunk_size 16 as above: no new compilation
    got = tj.sweep(task, rep, chunk_size=16, executor=client, progress=False).load()
    again = tj.sweep(task, rep, chunk_size=16, executor=client, progress=False).load()
    ref = tj.sweep(task, rep, chunk_size=16, progress=False).load()
    _assert_same(got, ref)
    _assert_same(again, ref)
    assert len(calls) == 4 and all(c.get("pure") is False for c in calls)
    keys = [c["key"] for c in calls]
    assert len(set(keys)) == 4 and all(k.startswith("tapjax-sweep-") for k in keys)


def test_a_failing_chunk_raises_with_its_worker_error(client):
    bad = np.zeros((5, 2))  # twists must have 3 components: the workers' trace fails
    with pytest.raises(ValueError, match="twist0 must have shape") as info:
        tj.sweep(tj.SlideTask(DISK, SURF), bad, chunk_size=4, executor=client, progress=False)
    assert any("tapjax.sweep: chunk 0 (elements 0:4) failed on the executor" in n
               for n in getattr(info.value, "__notes__", []))
    with pytest.raises(TypeError, match="picklable"):
        tj.sweep(lambda x: x, np.zeros((3, 3)), executor=client, progress=False)
