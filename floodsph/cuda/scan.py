"""Deterministic prefix sums of int64 device arrays (the slots of new particles, the cell-list sort).

Three launches, each with at most :data:`MAX_CHUNKS` threads: every thread sums one contiguous chunk
of at least :data:`MIN_CHUNK` items (:func:`chunk_sums`), one thread scans the chunk sums
(:func:`scan_chunk_sums`), and every thread rescans its chunk from its offset (:func:`chunk_scan`).
The order of the additions is fixed, so the result does not depend on the launch (integers: it is
exact anyway). Few threads keep the simulator fast; on a GPU the chunks are streamed sequentially by
each thread, which is enough for the particle counts here (one scan per step).
"""

from __future__ import annotations

from .runtime import THREADS, blocks, cuda_module

cuda = cuda_module()

#: most chunks (threads) of one scan: ``partial`` needs MAX_CHUNKS + 1 entries
MAX_CHUNKS = 4096
#: fewest items per chunk
MIN_CHUNK = 64


def chunking(m: int) -> tuple[int, int]:
    """(items per chunk, number of chunks) of a scan over ``m`` items (0 chunks for m = 0)."""
    m = int(m)
    if m <= 0:
        return MIN_CHUNK, 0
    chunk = max(MIN_CHUNK, (m + MAX_CHUNKS - 1) // MAX_CHUNKS)
    return chunk, (m + chunk - 1) // chunk


@cuda.jit
def chunk_sums(values, m, chunk, n_chunks, partial):
    """Kernel: partial[t] = Σ values[t·chunk : min((t + 1)·chunk, m)] for chunk t."""
    t = cuda.grid(1)
    if t < n_chunks:
        s = 0
        for i in range(t * chunk, min((t + 1) * chunk, m)):
            s += values[i]
        partial[t] = s


@cuda.jit
def scan_chunk_sums(partial, n_chunks):
    """Kernel, one thread: partial[:n_chunks] ← its exclusive prefix sums, partial[n_chunks] ← the total."""
    if cuda.grid(1) == 0:
        s = 0
        for t in range(n_chunks):
            v = partial[t]
            partial[t] = s
            s += v
        partial[n_chunks] = s


@cuda.jit
def chunk_scan(values, m, chunk, n_chunks, partial, inclusive):
    """Kernel: the prefix sums of chunk t in place, starting from its offset partial[t] (inclusive:
    values[i] ← Σ values[:i + 1]; exclusive: values[i] ← Σ values[:i])."""
    t = cuda.grid(1)
    if t < n_chunks:
        s = partial[t]
        for i in range(t * chunk, min((t + 1) * chunk, m)):
            v = values[i]
            if inclusive:
                s += v
                values[i] = s
            else:
                values[i] = s
                s += v


def _scan(values, m, partial, inclusive):
    """The three launches over values[:m] (inclusive or exclusive)."""
    m = int(m)
    chunk, n_chunks = chunking(m)
    if n_chunks == 0:
        return
    if partial.shape[0] < n_chunks + 1:
        raise ValueError(f"partial must hold at least {n_chunks + 1} entries, has {partial.shape[0]}")
    if values.shape[0] < m:
        raise ValueError(f"values has {values.shape[0]} entries, fewer than m = {m}")
    chunk_sums[blocks(n_chunks), THREADS](values, m, chunk, n_chunks, partial)
    scan_chunk_sums[1, 1](partial, n_chunks)
    chunk_scan[blocks(n_chunks), THREADS](values, m, chunk, n_chunks, partial, inclusive)


def inclusive_scan(values, m, partial) -> None:
    """values[i] ← values[0] + … + values[i] for i < m, in place (int64 device arrays; ``partial`` a work
    array of ≥ MAX_CHUNKS + 1 = 4097 entries; afterwards partial[chunking(m)[1]] holds the total). Any
    m ≥ 0 (m = 0: nothing)."""
    _scan(values, m, partial, True)


def exclusive_scan(values, m, partial) -> None:
    """values[i] ← values[0] + … + values[i − 1] for i < m (values[0] ← 0), in place; as
    :func:`inclusive_scan` (the total is left in partial[chunking(m)[1]])."""
    _scan(values, m, partial, False)


def ptx_signatures() -> dict:
    """{name: (kernel, argument types)} of the scan kernels (int64 values), for the PTX compile check."""
    from numba import boolean, int64

    i1 = int64[::1]
    return {"chunk_sums": (chunk_sums, (i1, int64, int64, int64, i1)),
            "scan_chunk_sums": (scan_chunk_sums, (i1, int64)),
            "chunk_scan": (chunk_scan, (i1, int64, int64, int64, i1, boolean))}
