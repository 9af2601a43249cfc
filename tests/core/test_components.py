"""Component labelling of symmetric graphs: the fast kernel and the public fallback agree."""

import numpy as np
import pytest

from soid_geo.core import boundary


def _random_symmetric(seed, n=400, k=3):
    # k slots per node, like the face graph: a neighbour or a self-loop.
    rng = np.random.default_rng(seed)
    nb = np.where(rng.random((n, k)) < 0.3, rng.integers(0, n, (n, k)), np.arange(n)[:, None])
    # Symmetrise: every edge u-v listed at both ends (pad rows to equal length).
    u = np.repeat(np.arange(n), k)
    v = nb.ravel()
    edges = np.unique(np.sort(np.column_stack([u, v]), axis=1), axis=0)
    rows = [[] for _ in range(n)]
    for a, b in edges.tolist():
        rows[a].append(b)
        if a != b:
            rows[b].append(a)
    width = max(len(r) for r in rows) or 1
    slots = np.array([r + [i] * (width - len(r)) for i, r in enumerate(rows)], dtype=np.int32)
    return slots.ravel(), np.arange(0, width * n + 1, width, dtype=np.int32), n, edges


def _same_partition(a, b):
    pairs = np.unique(np.column_stack([a, b]), axis=0)
    return len(pairs) == len(np.unique(a)) == len(np.unique(b))


@pytest.mark.parametrize("seed", range(10))
def test_kernel_and_public_fallback_agree(seed):
    indices, indptr, n, edges = _random_symmetric(seed)
    n_pub, lab_pub = boundary._symmetric_components(indices, indptr, n, kernel=None)
    n_fast, lab_fast = boundary._symmetric_components(indices, indptr, n)
    assert n_pub == n_fast
    assert _same_partition(lab_pub, lab_fast)
    # And both are components: every edge inside one, counted by a union-find.
    assert (lab_fast[edges[:, 0]] == lab_fast[edges[:, 1]]).all()
    parent = list(range(n))

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a, b in edges.tolist():
        parent[find(a)] = find(b)
    assert n_fast == len({find(i) for i in range(n)})


def test_permutation_cycles_labels_and_ranks():
    succ = np.array([2, 0, 1, 4, 3, 5])  # cycles (0 2 1), (3 4), (5)
    n_cyc, label, rank = boundary.permutation_cycles(succ)
    assert n_cyc == 3
    assert label[0] == label[1] == label[2] != label[3] == label[4] != label[5]
    assert rank.tolist() == [0, 2, 1, 0, 1, 0]
