"""Small array helpers shared by the core's whole-array passes."""

import numpy as np

__all__ = ["abs_max", "column_bounds", "ring_successors", "thread_count"]


def abs_max(a):
    """Largest absolute value of ``a`` (0.0 if empty), without an ``abs`` copy.

    Two reductions instead of ``np.abs(a).max()``, which allocates an array
    as large as ``a`` (15x slower at 10M points).

    Examples
    --------
    >>> import numpy as np
    >>> abs_max(np.array([[1.0, -3.0], [2.0, 0.5]]))
    3.0
    """
    if a.size == 0:
        return 0.0
    return float(max(-a.min(), a.max()))


def column_bounds(a):
    """Per-column minimum and maximum of a 2-D array: ``(a.min(axis=0), a.max(axis=0))``.

    Column by column: numpy's ``min(axis=0)`` over a narrow C-ordered array
    walks it row by row, about 15x slower at a million rows.  Exact either way.

    Examples
    --------
    >>> import numpy as np
    >>> lo, hi = column_bounds(np.array([[1.0, -3.0], [2.0, 0.5]]))
    >>> lo.tolist(), hi.tolist()
    ([1.0, -3.0], [2.0, 0.5])
    """
    lo = np.array([a[:, j].min() for j in range(a.shape[1])], dtype=a.dtype)
    hi = np.array([a[:, j].max() for j in range(a.shape[1])], dtype=a.dtype)
    return lo, hi


def ring_successors(length):
    """Index of each vertex's successor on its own closed ring, for rings laid out flat.

    ``length``: vertices per ring, the rings' vertices one ring after another
    (open rings: the last vertex's successor is its ring's first).  All rings
    at once, as ``np.roll(ring, -1)`` of each would give.

    Examples
    --------
    >>> ring_successors(np.array([3, 2])).tolist()
    [1, 2, 0, 4, 3]
    """
    length = np.asarray(length, dtype=np.int64)
    start = np.repeat(np.cumsum(length) - length, length)
    nxt = np.arange(int(length.sum())) + 1
    last = nxt == start + np.repeat(length, length)
    nxt[last] = start[last]
    return nxt


#: Below this many faces a pass runs in the calling thread: thread start-up
#: would cost more than it saves.
PARALLEL_MIN_FACES = 1 << 19


def _workers():
    """Threads for a large pass.

    ``SOID_GEO_THREADS`` if set (1 turns threading off, e.g. on dask workers
    that already run one task per core), else the cores this process may
    use, at most 4 (the passes are memory-bound).
    """
    import os

    env = os.environ.get("SOID_GEO_THREADS", "").strip()
    if env.isdigit() and int(env) > 0:
        return int(env)
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return max(1, min(4, cores))


def thread_count():
    """Threads for a large pass, as the core's own passes use (``SOID_GEO_THREADS``, cores, 4).

    Examples
    --------
    >>> thread_count() >= 1
    True
    """
    return _workers()


def run_blocks(fn, m, block, *, local=None):
    """Call ``fn(faces, half_edges, acc)`` for every block of ``m`` faces, on all cores.

    numpy releases the GIL in its gathers and arithmetic, so blocks of a
    large pass run in a few threads.  Each block must write only its own
    slices of shared outputs; scatter reductions go to ``acc``, a per-thread
    accumulator made by ``local()`` (``None`` without it).  Returns the
    accumulators, to be combined by the caller (with an exact, order-free
    reduction such as ``np.minimum``, so the result does not depend on the
    threads).  Small passes run in the calling thread.

    Examples
    --------
    >>> import numpy as np
    >>> out = np.zeros(10)
    >>> def double(f, h, acc):
    ...     out[f] = 2 * np.arange(10)[f]
    >>> _ = run_blocks(double, 10, 4)
    >>> out.tolist()
    [0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0]
    """
    slices = [
        (slice(s, min(s + block, m)), slice(3 * s, 3 * min(s + block, m)))
        for s in range(0, m, block)
    ]
    workers = _workers() if m >= PARALLEL_MIN_FACES else 1
    if workers == 1:
        acc = local() if local else None
        for f, h in slices:
            fn(f, h, acc)
        return [acc] if local else []
    import threading
    from concurrent.futures import ThreadPoolExecutor

    mine = threading.local()
    accs = []
    lock = threading.Lock()

    def task(fh):
        acc = None
        if local:
            acc = getattr(mine, "acc", None)
            if acc is None:
                acc = mine.acc = local()
                with lock:
                    accs.append(acc)
        fn(fh[0], fh[1], acc)

    with ThreadPoolExecutor(workers) as pool:
        for _ in pool.map(task, slices):
            pass
    return accs
