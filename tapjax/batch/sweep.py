"""Sweeps larger than memory (layer 5).

:func:`sweep` runs a function over inputs too many for one call: fixed-size chunks
(the last padded, so every chunk is the same compiled call), a progress bar over
chunks, results written as resumable shards (``.npz``, or ``.parquet`` with pandas),
and an optional ``executor`` -- anything with ``submit(fn, *args) -> Future``: a
``concurrent.futures.ProcessPoolExecutor`` locally, a ``dask.distributed.Client``, or
a Ray adapter -- so the same sweep runs on an existing distributed engine.

Nothing here imports an engine.  A ``dask.distributed.Client`` is recognised by duck
typing (its class comes from the ``distributed`` package) only to submit with
``pure=False`` and a unique key per chunk: dask's default ``pure=True`` names a task by
a hash of its arguments and hands back a result it still holds for that name instead of
running the task again, so a shard deleted between two sweeps (a resumed sweep) would
not be rewritten.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import jax
import numpy as np

from .._core.pytree import pytree_dataclass
from .sharding import leading_size, pad_batch, vmap_sharded

__all__ = ["sweep", "SweepResult"]


def _flat(tree):
    """Name -> numpy array for every leaf of a pytree (names from the tree paths)."""
    def part(k):
        for attr in ("key", "name", "idx"):
            if hasattr(k, attr):
                return str(getattr(k, attr))
        return str(k)

    out = {}
    for path, leaf in jax.tree_util.tree_flatten_with_path(tree)[0]:
        out[".".join(part(k) for k in path) or "value"] = np.asarray(leaf)
    return out


def _run_chunk(fn, chunk, n_valid, path, fmt):
    """Evaluate one padded chunk and write its shard (runs in workers too)."""
    out = vmap_sharded(fn, chunk)
    data = {k: v[:n_valid] for k, v in _flat(out).items()}
    if path is not None:
        _write_shard(Path(path), data, fmt)
        return str(path)
    return data


def _run_chunk_remote(blob, x64):
    """Worker entry: set the caller's precision *before* unpickling the task and the
    chunk (arrays unpickled under float32 would be rounded)."""
    import pickle

    if jax.config.jax_enable_x64 != x64:
        jax.config.update("jax_enable_x64", x64)
    return _run_chunk(*pickle.loads(blob))


def _is_dask_client(executor) -> bool:
    """A ``dask.distributed.Client`` (or a subclass), recognised without importing dask."""
    return any((getattr(c, "__module__", "") or "").split(".")[0] == "distributed" for c in type(executor).__mro__)


def _submit_options(executor):
    """Per-chunk keyword arguments for ``executor.submit`` (none for plain executors)."""
    if not _is_dask_client(executor):
        return lambda i: {}
    token = os.urandom(6).hex()  # unique per sweep call: a rerun never reuses a held result
    return lambda i: {"pure": False, "key": f"tapjax-sweep-{token}-chunk_{i:05d}"}


def _note_failure(exc, i, lo, hi, where, out):
    """Say which chunk failed (the worker's exception keeps its type and traceback)."""
    kept = (f"; the shards already written in {out} are kept: rerun the same sweep to resume"
            if out is not None else "")
    exc.add_note(f"tapjax.sweep: chunk {i} (elements {lo}:{hi}) failed {where}{kept}")


def _write_shard(path, data, fmt):
    tmp = path.with_name(path.name + ".tmp")
    if fmt == "npz":
        with open(tmp, "wb") as fh:
            np.savez(fh, **data)
    else:
        import pandas as pd

        cols = {}
        for k, v in data.items():
            v2 = v.reshape(v.shape[0], -1)
            if v2.shape[1] == 1 and v.ndim == 1:
                cols[k] = v2[:, 0]
            else:
                for j in range(v2.shape[1]):
                    cols[f"{k}__{j}"] = v2[:, j]
        pd.DataFrame(cols).to_parquet(tmp)
    os.replace(tmp, path)  # a shard exists only once complete: resuming skips it safely


def _read_shard(path):
    if path.suffix == ".npz":
        with np.load(path) as z:
            return {k: z[k] for k in z.files}
    import pandas as pd

    df = pd.read_parquet(path)
    out, groups = {}, {}
    for c in df.columns:
        base, _, j = c.partition("__")
        groups.setdefault(base, []).append(c)
    for base, cs in groups.items():
        out[base] = df[cs[0]].to_numpy() if cs == [base] else np.stack([df[c].to_numpy() for c in cs], 1)
    return out


@pytree_dataclass(static=("paths", "n", "chunks", "skipped"))
class SweepResult:
    """Outcome of :func:`sweep`: the shard paths (when written), counts, and
    :meth:`load` to concatenate everything (``name -> array``)."""

    paths: tuple
    n: int
    chunks: int
    skipped: int  # chunks found complete on disk and not recomputed
    data: dict | None = None

    def load(self) -> dict:
        if self.data is not None:
            return self.data
        parts = [_read_shard(Path(p)) for p in self.paths]
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def _progress(total, enabled):
    if not enabled:
        return None
    try:
        from tqdm.auto import tqdm

        return tqdm(total=total, unit="chunk", desc="tapjax sweep")
    except ImportError:
        class _Bar:
            def __init__(self):
                self.done = 0

            def update(self, k=1):
                self.done += k
                print(f"\rtapjax sweep: {self.done}/{total} chunks", end="", file=sys.stderr, flush=True)

            def close(self):
                print(file=sys.stderr)

        return _Bar()


def sweep(fn, inputs, *, chunk_size: int = 4096, out_dir=None, executor=None, progress: bool = True,
          resume: bool = True, format: str = "npz") -> SweepResult:
    """Evaluate ``fn`` on every element of ``inputs`` in compiled chunks.

    Parameters
    ----------
    fn : per-element function returning a pytree of arrays (for example
        ``SlideTask(body, surface)``).  With an ``executor`` it must be picklable.
    inputs : an array or pytree of arrays sharing the leading dimension ``N``.
    chunk_size : elements per compiled call; the last chunk is padded (with copies of
        its last element) and the padding dropped, so there is one compilation.
    out_dir : directory for the shards ``chunk_00000.npz`` ...; ``None`` keeps the
        results in memory.  With ``resume=True`` complete shards already there are
        skipped (shards are written atomically, so an interrupted sweep resumes).
    executor : ``concurrent.futures``-style executor (``submit(f, *args)`` returning
        futures with ``result()``); chunks run there.  Worker processes use the caller's
        ``jax_enable_x64`` setting.  For a process pool use a ``spawn`` context
        (``ProcessPoolExecutor(mp_context=multiprocessing.get_context("spawn"))``):
        forking a process that has started JAX is unsafe.  A ``dask.distributed.Client``
        works as it is (``Client("tcp://scheduler:8786")`` or ``Client(LocalCluster())``;
        the workers need tapjax installed and, with ``out_dir``, a path they can all
        write).  A chunk that fails re-raises its worker's exception here, with a note
        naming the chunk; the chunks not yet run are cancelled.
    progress : progress bar over chunks (tqdm when installed).
    format : ``"npz"`` or ``"parquet"`` (needs pandas and pyarrow).

    Returns
    -------
    :class:`SweepResult`; ``.load()`` gives ``name -> array`` of length ``N``.
    """
    if format not in ("npz", "parquet"):
        raise ValueError(f"format must be 'npz' or 'parquet', got {format!r}")
    if format == "parquet":
        try:
            import pandas  # noqa: F401
        except ImportError as exc:
            raise ImportError("format='parquet' needs pandas (and pyarrow); use format='npz'") from exc
    if int(chunk_size) < 1:
        raise ValueError(f"chunk_size must be a positive integer, got {chunk_size}")
    chunk_size = int(chunk_size)
    inputs = jax.tree_util.tree_map(np.asarray, inputs)
    n = leading_size(inputs)
    n_chunks = -(-n // chunk_size)
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    x64 = bool(jax.config.jax_enable_x64)
    ext = ".npz" if format == "npz" else ".parquet"
    paths, jobs, skipped = [], [], 0
    for i in range(n_chunks):
        lo, hi = i * chunk_size, min(n, (i + 1) * chunk_size)
        path = out / f"chunk_{i:05d}{ext}" if out is not None else None
        paths.append(path)
        if path is not None and resume and path.exists():
            skipped += 1
            continue
        chunk = jax.tree_util.tree_map(lambda a: a[lo:hi], inputs)
        chunk = jax.tree_util.tree_map(np.asarray, pad_batch(chunk, chunk_size))
        jobs.append((i, chunk, hi - lo, path))
    bar = _progress(n_chunks, progress)
    if bar is not None and skipped:
        bar.update(skipped)
    results = {}
    try:
        if executor is None:
            for i, chunk, nv, path in jobs:
                try:
                    results[i] = _run_chunk(fn, chunk, nv, path, format)
                except Exception as exc:
                    _note_failure(exc, i, i * chunk_size, i * chunk_size + nv, "in process", out)
                    raise
                if bar is not None:
                    bar.update(1)
        else:
            import pickle

            try:
                pickle.dumps(fn)
            except Exception as exc:
                raise TypeError(f"sweep with an executor needs a picklable fn (a module-level function or a "
                                f"task such as SlideTask), got {fn!r}: {exc}") from exc
            options = _submit_options(executor)
            futures = []
            try:
                for i, chunk, nv, path in jobs:
                    blob = pickle.dumps((fn, chunk, nv, None if path is None else str(path), format))
                    futures.append((executor.submit(_run_chunk_remote, blob, x64, **options(i)), i, nv))
                for fut, i, nv in futures:
                    try:
                        results[i] = fut.result()
                    except Exception as exc:
                        _note_failure(exc, i, i * chunk_size, i * chunk_size + nv, f"on the executor {executor!r}",
                                      out)
                        raise
                    if bar is not None:
                        bar.update(1)
            except BaseException:
                for fut, _, _ in futures:  # do not leave the rest of a failed sweep running
                    fut.cancel()
                raise
    finally:
        if bar is not None:
            bar.close()
    if out is not None:
        return SweepResult(tuple(str(p) for p in paths), n, n_chunks, skipped)
    parts = [results[i] for i in range(n_chunks)]
    data = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    return SweepResult((), n, n_chunks, 0, data)
