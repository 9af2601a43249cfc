"""Out of core: partition states spilled to a directory the workers share.

What a whole-layer run keeps in the cluster grows with the layer: the spatial
partitions (24 to 40 bytes a point) and the proved patches (about 190 bytes a
point: thresholds per half-edge, coordinates and radii per vertex), kept
until the last mu.  With a :class:`Store` the workers write them to files
and read them back in the task that needs them, so what stays in the
workers' memory is a path per partition; the shuffle goes through files as
well (each input chunk sorted along the curve once, each partition reading
its slice of every chunk through a memory map).

The directory must be one that every worker and the client see at the same
path: any local directory on one machine (a ``LocalCluster``), a shared file
system on a cluster.
"""

import os
import pickle
import shutil
import tempfile
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

__all__ = ["Store", "Stored", "load", "stored"]


@dataclass(frozen=True)
class Stored:
    """A value written to a file by a worker: its path, size and a few small attributes."""

    path: str
    nbytes: int
    meta: dict = field(default_factory=dict, hash=False, compare=False)


class Store:
    """A run's own directory (made under ``root``, removed by :meth:`close`).

    Examples
    --------
    >>> import tempfile
    >>> s = Store(tempfile.gettempdir())
    >>> ref = stored(s.path("x"), lambda: {"a": 1})
    >>> load(ref)
    {'a': 1}
    >>> s.close()
    >>> os.path.exists(s.root)
    False
    """

    def __init__(self, root):
        os.makedirs(root, exist_ok=True)
        self.root = tempfile.mkdtemp(prefix="soid-dask-", dir=root)
        self._n = 0

    def path(self, name):
        """A fresh file name in the run's directory (unique per call)."""
        self._n += 1
        return os.path.join(self.root, f"{name}-{self._n}")

    def close(self):
        """Remove the run's directory and everything in it."""
        shutil.rmtree(self.root, ignore_errors=True)


def _write(path, write):
    # written whole then renamed: a task run twice (a lost worker) or a reader
    # never sees half a file
    tmp = f"{path}.{os.getpid()}.tmp"
    with open(tmp, "wb") as f:
        write(f)
    os.replace(tmp, path)
    return os.path.getsize(path)


def stored(path, fn, *args, meta=None):
    """``fn(*args)`` written to ``path`` (pickle 5); a :class:`Stored` for it.

    ``meta``: names of attributes of the value kept on the reference too (read
    by the client without loading the file).
    """
    value = fn(*args)
    size = _write(path, lambda f: pickle.dump(value, f, protocol=5))
    return Stored(path, size, {m: getattr(value, m) for m in (meta or ())})


def load(obj):
    """The value behind a :class:`Stored` (anything else is returned as it is)."""
    if not isinstance(obj, Stored):
        return obj
    with open(obj.path, "rb") as f:
        return pickle.load(f)  # noqa: S301 - the run's own files


def on(fn, obj, *args):
    """``fn(load(obj), *args)``: a task on a stored partition or patch."""
    return fn(load(obj), *args)


def put_chunk(path, sorted_frame, cuts):
    """A chunk sorted along the curve, as a record array (read back in slices)."""
    rec = sorted_frame.to_records(index=False)
    _write(path, lambda f: np.save(f, rec, allow_pickle=False))
    return path, np.asarray(cuts, dtype=np.int64)


def chunk_slice(piece, k):
    """Rows of spatial partition ``k`` in a chunk written by :func:`put_chunk`."""
    path, cuts = piece
    rec = np.load(path, mmap_mode="r", allow_pickle=False)
    return pd.DataFrame(np.array(rec[cuts[k]:cuts[k + 1]]))
