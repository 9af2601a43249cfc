"""Degenerate-input check of every triangulation backend (part of ``make bench``).

Each case is triangulated by each installed backend, both directly (through
:func:`soid_geo.core.triangulation.triangulate`, on the raw coordinates) and
through :class:`soid_geo.Diagram` (which merges duplicates and centres first).
A triangulation passes when it is a valid Delaunay triangulation of the
distinct points: every point is a vertex, faces are counter-clockwise with
positive area, the adjacency agrees with the faces, the faces tile the convex
hull (Euler's count and the hull area) and every interior edge is locally
Delaunay up to rounding.  Run alone with::

    .venv/bin/python benchmarks/robustness.py [--markdown]
"""

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from scipy.spatial import ConvexHull  # noqa: E402

import soid_geo  # noqa: E402
from soid_geo.core.triangulation import (  # noqa: E402
    installed_backends,
    neighbours_from_triangles,
    triangulate,
)


def _grid(k, spacing=1.0, origin=(0.0, 0.0)):
    g = np.mgrid[0:k, 0:k].reshape(2, -1).T.astype(float) * spacing
    return g + np.asarray(origin)


def cases():
    """Named degenerate and awkward point sets."""
    rng = np.random.default_rng(7)
    line = np.column_stack([np.linspace(-1, 1, 100_000), np.zeros(100_000)])
    circle = np.linspace(0, 2 * np.pi, 1000, endpoint=False)
    clusters = np.concatenate([rng.random((5000, 2)) * 1e-3, rng.random((5000, 2)) * 1e-3 + 1e6])
    near = rng.random((20_000, 2))
    near = np.concatenate([near, near + 1e-9])
    dup = rng.random((20_000, 2))
    return {
        # shull 0.4 leaves (1, 0) out of every face (tests/core/test_backends.py).
        "nearly collinear hull (6 points)": np.array(
            [[7.0, 0], [5, 0], [12, 0], [1, 0], [0, 5.96046448e-08], [0, 0]]
        ),
        "grid 300x300": _grid(300),
        "grid 300x300, UTM-sized (1 m at 500 km, 6700 km)": _grid(300, 1.0, (500_000, 6_700_000)),
        "grid 300x300, lon/lat-sized (1e-5 deg at 24.9, 60.1)": _grid(300, 1e-5, (24.9, 60.1)),
        "100k collinear + 1 at height 0.5": np.vstack([line, [[0.0, 0.5]]]),
        "100k collinear + 1 at height 1e-6": np.vstack([line, [[0.0, 1e-6]]]),
        "1000 cocircular + centre": np.vstack(
            [np.column_stack([np.cos(circle), np.sin(circle)]), [[0.0, 0.0]]]
        ),
        "two tight clusters 1e6 apart": clusters,
        "near-duplicate pairs (1e-9)": near,
        "exact duplicates (each point twice)": np.concatenate([dup, dup]),
    }


def check_triangulation(xy, tri, nb):
    """List of problems with ``(tri, nb)`` as a Delaunay triangulation of distinct ``xy``."""
    problems = []
    n = len(xy)
    tri = np.asarray(tri, dtype=np.int64)
    nb = np.asarray(nb, dtype=np.int64)
    if len(np.unique(tri)) != n:
        problems.append(f"{n - len(np.unique(tri))} point(s) in no face")
    p0, p1, p2 = xy[tri[:, 0]], xy[tri[:, 1]], xy[tri[:, 2]]
    e1, e2 = p1 - p0, p2 - p0
    cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    if (cross <= 0).any():
        problems.append(f"{int((cross <= 0).sum())} face(s) not CCW with positive area")
    if not (neighbours_from_triangles(tri) == nb).all():
        problems.append("adjacency disagrees with faces")
    hull = ConvexHull(xy)
    n_bnd = int((nb < 0).sum())
    if len(tri) != 2 * n - n_bnd - 2:
        problems.append(f"Euler count: {len(tri)} faces, expected {2 * n - n_bnd - 2}")
    area = 0.5 * cross.sum()
    if not np.isclose(area, hull.volume, rtol=1e-6):  # both sums round
        problems.append(f"faces cover {area:.6g}, hull {hull.volume:.6g}")
    # Local Delaunay test across each interior edge, with a rounding allowance.
    f, k = np.nonzero(nb >= 0)
    g = nb[f, k]
    a, b, c = tri[f, k], tri[f, (k + 1) % 3], tri[f, (k + 2) % 3]
    tg = tri[g]
    opp = tg[~((tg == a[:, None]) | (tg == b[:, None]))]
    pa, pb, pc = (xy[i] - xy[opp] for i in (a, b, c))
    la = (pa**2).sum(1)
    lb = (pb**2).sum(1)
    lc = (pc**2).sum(1)
    det = (
        pa[:, 0] * (pb[:, 1] * lc - lb * pc[:, 1])
        - pa[:, 1] * (pb[:, 0] * lc - lb * pc[:, 0])
        + la * (pb[:, 0] * pc[:, 1] - pb[:, 1] * pc[:, 0])
    )
    scale = (
        np.abs(pa[:, 0] * pb[:, 1] * lc)
        + np.abs(pa[:, 1] * pb[:, 0] * lc)
        + np.abs(pa[:, 0] * lb * pc[:, 1])
        + np.abs(pa[:, 1] * lb * pc[:, 0])
        + np.abs(la * pb[:, 0] * pc[:, 1])
        + np.abs(la * pb[:, 1] * pc[:, 0])
    )
    bad = det > 1e-10 * scale
    if bad.any():
        problems.append(f"{int(bad.sum())} edge(s) not locally Delaunay")
    return problems


def check_one(name, be):
    """Check one case with one backend in this process; return a result dict."""
    pts = cases()[name]
    row = {"case": name, "backend": be}
    uniq = np.unique(pts, axis=0)
    t0 = time.perf_counter()
    try:
        tri, nb, _ = triangulate(uniq, be)
        probs = check_triangulation(uniq, tri, nb)
        row["raw"] = "ok" if not probs else "; ".join(probs)
    except Exception as err:  # report, do not stop
        row["raw"] = f"{type(err).__name__}: {str(err)[:60]}"
    row["raw_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    try:
        d = soid_geo.Diagram(pts, backend=be)
        r = d.reconstruct(1.0)
        cx = d._full.cx
        probs = check_triangulation(cx.xy, cx.tri, cx.nb)
        row["diagram"] = (
            f"ok, {r.n_parts} part(s), area {r.geometry.area:.6g}"
            if not probs
            else "; ".join(probs)
        )
    except Exception as err:
        row["diagram"] = f"{type(err).__name__}: {str(err)[:60]}"
    row["diagram_s"] = time.perf_counter() - t0
    return row


def run(markdown=False, timeout=60.0):
    """Check every case with every backend, each in a subprocess under ``timeout``."""
    rows = []
    for name in cases():
        for be in installed_backends():
            try:
                out = subprocess.run(
                    [sys.executable, __file__, "--one", name, be],
                    capture_output=True,
                    text=True,
                    timeout=timeout,
                    check=True,
                )
                row = json.loads(out.stdout.strip().splitlines()[-1])
            except subprocess.TimeoutExpired:
                row = {
                    "case": name,
                    "backend": be,
                    "raw": f"timed out after {timeout:.0f} s",
                    "raw_s": float("nan"),
                    "diagram": "not run",
                    "diagram_s": float("nan"),
                }
            rows.append(row)
            print(
                f"{name[:48]:48s} {be:10s} raw: {row['raw'][:50]:50s} "
                f"({row['raw_s']:.2f} s)  diagram: {row['diagram'][:60]} "
                f"({row['diagram_s']:.2f} s)",
                file=sys.stderr,
            )
    lines = ["| case | backend | triangulate (raw coordinates) | Diagram + reconstruct(1) |",
             "| --- | --- | --- | --- |"]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['backend']} | {r['raw']} ({r['raw_s']:.2f} s) "
            f"| {r['diagram']} ({r['diagram_s']:.2f} s) |"
        )
    if markdown:
        print("\n".join(lines))
    return rows, "\n".join(lines)


def write_docs(text):
    """Put the table between the robustness markers of docs/benchmarks.md."""
    doc = Path(__file__).resolve().parents[1] / "docs" / "benchmarks.md"
    start, end = "<!-- robustness:start -->", "<!-- robustness:end -->"
    body = doc.read_text()
    pre, rest = body.split(start, 1)
    doc.write_text(f"{pre}{start}\n{text}\n{end}{rest.split(end, 1)[1]}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markdown", action="store_true", help="print a markdown table on stdout")
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds per case and backend")
    ap.add_argument("--docs", action="store_true", help="write the table into docs/benchmarks.md")
    ap.add_argument("--one", nargs=2, metavar=("CASE", "BACKEND"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        print(json.dumps(check_one(*args.one)))
    else:
        _, table = run(args.markdown, args.timeout)
        if args.docs:
            write_docs(table)
