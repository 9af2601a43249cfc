"""The core on the numpy and scipy QGIS runs with (Debian's: numpy 1.24, scipy 1.10).

This suite runs under Debian's python3, so the core's public-API fallbacks
(taken where scipy's private kernels are absent, as in scipy 1.10) run here.
Each case runs in a child process with a time limit: scipy 1.10's
strong-components pass never returned on a graph with repeated entries, and
a hang must fail the test, not the whole run.
"""

import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

JOIN = r"""
import numpy as np
from soid_geo.core import boundary

rng = np.random.default_rng(1)
a = rng.integers(0, 60, 300)
b = rng.integers(0, 60, 300)
a, b = np.concatenate([a, a, b]), np.concatenate([b, b, a])  # every pair repeated
got = boundary.join_labels(200, a, b)
parent = list(range(200))  # the reference: union-find, each component's smallest label
def find(i):
    while parent[i] != i:
        i = parent[i]
    return i
for x, y in zip(a.tolist(), b.tolist()):
    rx, ry = find(x), find(y)
    parent[max(rx, ry)] = min(rx, ry)
want = [find(i) for i in range(200)]
assert got.tolist() == want, (got.tolist(), want)
# the public fallback itself, repeated entries and the caller's arrays kept
ind = np.array([1, 1, 0, 0, 3], dtype=np.int32)
ptr = np.array([0, 2, 4, 4, 5, 5], dtype=np.int32)
before = ind.copy(), ptr.copy()
n, lab = boundary._symmetric_components(ind, ptr, 5, kernel=None)
assert n == 4 and lab[0] == lab[1] and len(set(lab.tolist())) == 4, (n, lab)
assert ind.tolist() == before[0].tolist() and ptr.tolist() == before[1].tolist()
print("kernel", boundary._SYMMETRIC_KERNEL is not None)
"""


def _strips(gap):
    """Code making ``xy``: two strips of 800 uniform points ``gap`` point spacings apart."""
    return f"""
import numpy as np
from soid_geo.core import Diagram
rng = np.random.default_rng(0)
s = np.sqrt(2 * 40 * 10 / 1600)
a = rng.uniform([0, 0], [40, 10], (800, 2))
b = rng.uniform([0, 10 + {gap} * s], [40, 20 + {gap} * s], (800, 2))
xy = np.concatenate([a, b])
"""


def _run(code):
    env = dict(os.environ, PYTHONPATH=REPO)
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=60)


def test_join_labels_with_repeated_pairs_returns_and_is_right():
    r = _run(JOIN)
    assert r.returncode == 0, r.stderr


def test_auto_with_a_bridge_search_returns_on_debian_scipy():
    # mu='auto' on two strips (the bridge search's levels join labels with repeats)
    code = _strips(4) + r"""
r = Diagram(xy).reconstruct("auto")
assert r.n_parts == 2, r.n_parts
"""
    r = _run(code)
    assert r.returncode == 0, r.stderr


def test_bridge_sides_near_the_merge_on_debian_scipy():
    # The bridge cut's side searches (a straight-line bound reached in rounds
    # of neighbours, cKDTree, two Dijkstras on the small graph) on scipy 1.10:
    # two strips 3 spacings apart are cut, and a search's region is the plain
    # Dijkstra's on the whole kept graph.
    code = _strips(3) + r"""
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from soid_geo.core import bridges
d = Diagram(xy)
mu = d.auto()[0]
cx = d._robust_view().cx
faces, n_cuts = bridges.bridge_faces(cx, mu)
assert n_cuts >= 1 and len(faces), n_cuts
keep = cx.face_mu <= mu
h = np.flatnonzero(np.repeat(keep, 3))  # the kept faces' edges, each once, both ways
t = cx.twin[h]
h = h[(t < 0) | (h < t) | ~np.append(keep, False)[t // 3]]
u, v = cx.he_org[h], cx.dst_of(h)
row, col = np.concatenate([u, v]), np.concatenate([v, u])
dxy = cx.xy[col] - cx.xy[row]
g = csr_matrix((np.hypot(dxy[:, 0], dxy[:, 1]), (row, col)), shape=(cx.n, cx.n))
vl = (np.arange(cx.n) % 3).astype(np.int32)
merge = np.arange(700, 760)
r = 2 * mu * np.asarray(cx.r, dtype=float)
dist = dijkstra(g, directed=True, indices=merge, min_only=True)
want = np.flatnonzero(dist <= 8.0 * np.median(r[merge]))  # connected: every vertex reached
sub = g[want][:, want]
d0 = dijkstra(sub, directed=True, indices=np.flatnonzero(vl[want] == 0), min_only=True)
d2 = dijkstra(sub, directed=True, indices=np.flatnonzero(vl[want] == 2), min_only=True)
for whole in (cx.n, 0):  # the whole kept graph (small layers) or each region's own
    bridges._WHOLE_GRAPH_POINTS = whole
    work = bridges._Scratch(cx, keep, bridges._edge_table(cx))
    got = bridges._near_merge(cx, keep, r, vl, (0, 2), merge, 8.0, work)
    side = work.owner[got]
    assert np.array_equal(got, want) and len(got) > 100, (len(got), len(want))
    assert (side[d0 < d2] == 0).all() and (side[d2 < d0] == 1).all()
    assert bridges.bridge_faces(cx, mu)[1] == n_cuts
"""
    r = _run(code)
    assert r.returncode == 0, r.stderr


def test_neighbour_query_threads_are_the_plain_query_on_debian_scipy():
    # mu='auto''s k-NN query in background threads (1 and 3 of them, blocks
    # taken with list.pop, a block held by a starved thread done again) on
    # Debian's numpy/scipy: the values of one plain query, and it returns.
    code = r"""
import os, time
import numpy as np
from scipy.spatial import cKDTree
from soid_geo.core.robust import NeighbourQuery
rng = np.random.default_rng(5)
xy = np.concatenate([rng.random((3000, 2)), np.mgrid[0:30, 0:30].reshape(2, -1).T / 30.0 + 2])
d, i = cKDTree(xy, balanced_tree=False, compact_nodes=False).query(xy, 13)
z = xy.view(np.complex128).ravel()
c = np.add.reduce(z[i[:, 1:]], axis=1) / 12 - z
nc = np.abs(c)
want = (nc / d[:, 12], np.where(nc > 0, -c / nc, 0), d[:, 5])
for threads in ("2", "4"):
    os.environ["SOID_GEO_THREADS"] = threads
    q = NeighbourQuery(xy, block=50)
    q.start()
    time.sleep(0.01)
    q.pause()
    q._todo and q._todo.pop()  # as if a starved thread held a block
    for got, w in zip(q.result(), want):
        assert np.array_equal(got, w), threads
"""
    r = _run(code)
    assert r.returncode == 0, r.stderr
