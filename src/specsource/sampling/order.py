"""Pseudo-random file order: any prefix of a ray file is an unbiased subsample.

The rays of a job are written in a uniformly random permutation, with bounded
memory:

1. every ray carries a uniform key ``u ∈ [0, 1)`` drawn from its block's stream
   (so it does not depend on chunking);
2. the rays go to bucket ``⌊u·B⌋`` of ``B = ⌈n / BUCKET_RAYS⌉`` buckets, kept in
   generation order (in memory when ``B = 1``, else in temporary files);
3. each bucket in turn is permuted by its own stream
   (``SeedSequence(seed, spawn_key=(ORDER, frame, bucket))``) and emitted.

Buckets receive independent uniform subsets, and each is uniformly permuted,
so the whole order is a uniform random permutation: the first ``k`` rays of a
file are a uniformly random ``k``-subset.  ``B`` depends only on the ray count,
so the order is the same whatever the chunk size.
"""

from __future__ import annotations

import math
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from specsource.rays import RAY_DTYPE, RayBatch

__all__ = ["BUCKET_RAYS", "shuffled"]

#: Target rays per bucket (bounds the memory of the shuffle: ~40 bytes a ray).
BUCKET_RAYS = 1 << 20

_ORDER_STREAM = 0x4F52  # "OR": keeps permutation streams apart from block streams


def shuffled(
    batches: Iterable[tuple[RayBatch, np.ndarray]],
    n_rays: int,
    *,
    seed: int,
    frame: int = 0,
    chunk_rays: int = 1 << 18,
    temp_dir: str | Path | None = None,
) -> Iterator[RayBatch]:
    """Re-emit keyed batches in a uniformly random order, in chunks of at most ``chunk_rays``.

    Parameters
    ----------
    batches
        ``(batch, keys)`` pairs as the generators yield them; ``keys`` uniform in [0, 1).
    n_rays
        Total rays that ``batches`` will yield (known before any is drawn).
    seed, frame
        Key the per-bucket permutation streams.
    chunk_rays
        Most rays per emitted batch.
    temp_dir
        Where bucket files go when there is more than one bucket.
    """
    n_buckets = max(1, math.ceil(n_rays / BUCKET_RAYS))
    if n_buckets == 1:
        parts = [b.to_records() for b, _ in batches]
        rec = np.concatenate(parts) if parts else np.zeros(0, RAY_DTYPE)
        yield from _permuted_chunks(rec, seed, frame, 0, chunk_rays)
        return
    work = Path(tempfile.mkdtemp(prefix="specsource-order-", dir=temp_dir))
    try:
        paths = [work / f"bucket{i:05d}.bin" for i in range(n_buckets)]
        files = [p.open("wb") for p in paths]
        try:
            for batch, keys in batches:
                rec = batch.to_records()
                which = np.minimum((keys * n_buckets).astype(_bucket_dtype(n_buckets)), n_buckets - 1)
                order = np.argsort(which, kind="stable")  # a radix sort for 16-bit ids
                rec, which = _take_records(rec, order), which[order]
                bounds = np.searchsorted(which, np.arange(n_buckets + 1))
                for i in np.flatnonzero(np.diff(bounds)):
                    rec[bounds[i] : bounds[i + 1]].tofile(files[i])
        finally:
            for f in files:
                f.close()
        for bucket, p in enumerate(paths):
            rec = np.fromfile(p, dtype=RAY_DTYPE)
            p.unlink()
            yield from _permuted_chunks(rec, seed, frame, bucket, chunk_rays)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _permuted_chunks(
    rec: np.ndarray, seed: int, frame: int, bucket: int, chunk_rays: int
) -> Iterator[RayBatch]:
    ss = np.random.SeedSequence(seed, spawn_key=(_ORDER_STREAM, int(frame), int(bucket)))
    order = np.random.Generator(np.random.PCG64(ss)).permutation(len(rec))
    for start in range(0, len(order), chunk_rays):
        yield RayBatch.from_records(_take_records(rec, order[start : start + chunk_rays]))


def _bucket_dtype(n_buckets: int) -> type:
    return np.int16 if n_buckets < 2**15 else np.int64


def _take_records(rec: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``rec[index]`` for ray records, gathered as rows of 32-bit words (several times
    faster than NumPy's structured-dtype gather)."""
    words = rec.view(np.uint32).reshape(len(rec), RAY_DTYPE.itemsize // 4)
    return np.take(words, index, axis=0).view(RAY_DTYPE).reshape(-1)
