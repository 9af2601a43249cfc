"""Run methods on ground-truth samples and summarise the scores."""

from __future__ import annotations

import multiprocessing as mp
import sys
import time
import traceback
import warnings

import numpy as np

from .methods import FIXED_MU, METHODS, PEERS, Method, label, warm_up
from .processes import PROCESSES, sample
from .regions import REGIONS, region
from .scores import as_areal, score

DEFAULT_SIZES = (1000, 4000, 16000)  # sizes users have; slow peers keep their caps
DEFAULT_SEEDS = (0, 1, 2)
DEFAULT_METHODS = ("soid_auto", "soid_fixed") + PEERS


class _Points(dict):
    """The samples of a run, kept in ``DataFrame.attrs``: compared by identity.

    pandas compares ``attrs`` with ``==`` when concatenating; arrays inside a
    plain dict would make that comparison ambiguous.
    """

    def __eq__(self, other):
        return self is other

    __hash__ = object.__hash__


def add_subset_arguments(ap):
    """``--sizes --seeds --regions --processes --jobs``: a subset of the runs (study scripts)."""
    ap.add_argument("--sizes", nargs="+", type=int, default=list(DEFAULT_SIZES))
    ap.add_argument("--seeds", nargs="+", type=int, default=list(DEFAULT_SEEDS))
    ap.add_argument("--regions", nargs="+", default=None)
    ap.add_argument("--processes", nargs="+", default=None)
    ap.add_argument("--jobs", type=int, default=1)


def _resolve(methods):
    """``{name: Method}`` from names, a dict of callables/Methods, or None."""
    if methods is None:
        methods = DEFAULT_METHODS
    if isinstance(methods, str):
        methods = [methods]
    out = {}
    items = methods.items() if isinstance(methods, dict) else [(m, None) for m in methods]
    for name, spec in items:
        if spec is None:
            if name not in METHODS:
                raise ValueError(f"unknown method {name!r}; choose from {', '.join(METHODS)} "
                                 "or pass {name: callable}")
            spec = METHODS[name]
        elif not isinstance(spec, Method):
            spec = Method(spec, name, kind="custom")
        out[name] = spec
    return out


def _timed(fn, xy):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        res = fn(xy)
        sec = time.perf_counter() - t0
    if isinstance(res, dict):  # a family
        return {k: (g, dict(info), s) for k, (g, info, s) in res.items()}
    if isinstance(res, tuple):
        geom, info = res
    else:
        geom, info = res, {}
    return {None: (geom, dict(info), sec)}


def _child(fn, xy, conn):
    try:
        res = _timed(fn, xy)
        msg = ("ok", {k: (None if g is None else g.wkb, info, s)
                      for k, (g, info, s) in res.items()})
    except BaseException as err:  # noqa: BLE001 - reported as the method's failure
        msg = ("error", f"{type(err).__name__}: {err}".splitlines()[0][:200])
    conn.send(msg)
    conn.close()


def _forked(fn, xy, timeout):
    """Run ``_timed(fn, xy)`` in a forked child; ``("timeout", None)`` past ``timeout``."""
    import shapely

    ctx = mp.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(fn, xy, send), daemon=True)
    proc.start()
    send.close()
    try:
        if not recv.poll(timeout):
            return "timeout", None
        kind, payload = recv.recv()
    except EOFError:
        return "error", f"worker died (exit code {proc.exitcode})"
    finally:
        if proc.is_alive():
            proc.kill()
        proc.join()
    if kind != "ok":
        return kind, payload
    return "ok", {k: (None if w is None else shapely.from_wkb(w), info, s)
                  for k, (w, info, s) in payload.items()}


def _call(spec, xy):
    if spec.timeout is not None:
        return _forked(spec.fn, xy, spec.timeout)
    try:
        return "ok", _timed(spec.fn, xy)
    except Exception as err:  # noqa: BLE001 - reported as the method's failure
        return "error", f"{type(err).__name__}: {err}".splitlines()[0][:200]


def run(methods=None, processes=None, sizes=DEFAULT_SIZES, seeds=DEFAULT_SEEDS, regions=None,
        *, keep_geometry=False, progress=True, jobs=1):
    """Run ``methods`` on every (region, process, size, seed) and score them.

    Parameters
    ----------
    methods : sequence of str, or dict, optional
        Names from :data:`benchmarks.quality.methods.METHODS` (default: soid
        auto, soid at the fixed mu, every peer), or ``{name: callable}`` where
        ``callable(xy)`` returns a geometry or ``(geometry, info_dict)``.
    processes, regions : sequence of str, optional
        Default: all (:data:`PROCESSES`, :data:`REGIONS`).
    sizes : sequence of int
        Points per sample (the outlier process adds 1 % on top; blue noise
        gives about this many).
    seeds : sequence of int
    keep_geometry : bool
        Keep each output geometry (column ``geometry``) and the points.
    progress : bool
        One line per sample on stderr.
    jobs : int
        Samples run in this many forked worker processes at once (each method's
        time is still its own call's wall time, on a busier machine).

    Returns
    -------
    pandas.DataFrame
        One row per run and method: ``region, process, n, seed, n_points,
        method, label, status`` (``ok``, ``error: ...``, ``timeout``,
        ``skipped``), ``seconds``, the scores of
        :func:`benchmarks.quality.scores.score` and method info (``mu``).

    Examples
    --------
    >>> from benchmarks.quality import run, summary
    >>> rows = run(["soid_auto", "convex_hull"], ["uniform"], sizes=[300], seeds=[0],
    ...            regions=["bench"], progress=False)
    >>> sorted(rows["method"].unique())
    ['convex_hull', 'soid_auto']
    """
    import pandas as pd

    global _SPECS
    _SPECS = _resolve(methods)
    processes = PROCESSES if processes is None else tuple(processes)
    regions = REGIONS if regions is None else tuple(regions)
    tasks = [(reg, proc, int(n), int(seed)) for reg in regions for proc in processes
             for n in sizes for seed in seeds]
    for reg in regions:
        region(reg)  # built (and downloaded) once, before any fork
    warm_up(_SPECS.values())
    results = [None] * len(tasks)

    def report(i, res, sec):
        results[i] = res
        if progress:
            reg, proc, n, seed = tasks[i]
            print(f"{reg:12s} {proc:10s} n={n:<6d} seed={seed} {len(res[1][0]):6d} points "
                  f"{sec:6.1f} s", file=sys.stderr, flush=True)

    if jobs <= 1:
        for i, task in enumerate(tasks):
            t0 = time.perf_counter()
            report(i, _one_sample(task, keep_geometry), time.perf_counter() - t0)
    else:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        # Workers are forked: they inherit _SPECS (lambdas included) and the warm-up.
        with ProcessPoolExecutor(jobs, mp_context=mp.get_context("fork")) as pool:
            futs = {pool.submit(_one_sample_wkb, t, keep_geometry): i
                    for i, t in enumerate(tasks)}
            for fut in as_completed(futs):
                rows, pts, sec = fut.result()
                report(futs[fut], (_from_wkb(rows), pts), sec)
    rows, points = [], _Points()
    for task, (r, pts) in zip(tasks, results):
        rows.extend(r)
        if keep_geometry:
            points[task] = pts
    df = pd.DataFrame(rows)
    df.attrs["points"] = points
    return df


_SPECS = {}


def _one_sample(task, keep_geometry):
    """Every method of ``_SPECS`` on one sample: ``(rows, (xy, outlier))``."""
    reg, proc, n, seed = task
    truth, crs = region(reg)
    xy, out = sample(proc, truth, n, seed, cache_key=reg)
    base = {"region": reg, "crs": crs, "process": proc, "n": n, "seed": seed,
            "n_points": len(xy)}
    rows = []
    for name, spec in _SPECS.items():
        names = spec.family or (name,)
        if (spec.max_n is not None and n > spec.max_n) or (
                spec.seeds is not None and seed not in spec.seeds):
            rows.extend({**base, "method": m, "label": label(m), "status": "skipped"}
                        for m in names)
            continue
        status, res = _call(spec, xy)
        if status != "ok":
            failed = score(None, truth, xy, out) if status != "timeout" else {}
            rows.extend({**base, "method": m, "label": label(m),
                         "status": "timeout" if status == "timeout" else f"error: {res}",
                         **failed} for m in names)
            continue
        for key, (geom, info, sec) in res.items():
            m = key or name
            g = as_areal(geom)
            info = {(k if k not in base and k not in ("method", "label", "status", "seconds")
                     else "info_" + k): v for k, v in info.items()}
            row = {**base, "method": m, "label": label(m), "status": "ok", "seconds": sec,
                   **score(g, truth, xy, out, cleaned=True), **info}
            if keep_geometry:
                row["geometry"] = g
            rows.append(row)
    return rows, (xy, out)


def _one_sample_wkb(task, keep_geometry):
    t0 = time.perf_counter()
    rows, pts = _one_sample(task, keep_geometry)
    for r in rows:
        if r.get("geometry") is not None:
            r["geometry"] = r["geometry"].wkb
    return rows, pts, time.perf_counter() - t0


def _from_wkb(rows):
    import shapely

    for r in rows:
        if isinstance(r.get("geometry"), bytes):
            r["geometry"] = shapely.from_wkb(r["geometry"])
    return rows


def _with_best_fixed(df):
    """Add rows ``soid_best_fixed``: per run, the fixed mu with the highest IoU (an oracle)."""
    import pandas as pd

    fixed = df[df["method"].str.startswith("soid_mu=") & (df["status"] == "ok")]
    if fixed.empty:
        return df
    keys = ["region", "process", "n", "seed"]
    best = fixed.loc[fixed.groupby(keys)["iou"].idxmax()].copy()
    best["method"] = "soid_best_fixed"
    best["label"] = "soid best fixed mu (oracle per run)"
    return pd.concat([df, best], ignore_index=True)


def _agg(g):
    ok = g[g["status"] == "ok"]
    scored = g[g["status"].str.startswith(("ok", "error"))]
    outl = scored[scored["n_outliers"] > 0] if "n_outliers" in scored else scored.iloc[:0]
    return {
        "runs": len(scored),
        "failed": int((g["status"] != "ok").sum() - (g["status"] == "skipped").sum()),
        "iou": float(scored["iou"].median()) if len(scored) else np.nan,
        "parts_right": float(scored["parts_right"].mean()) if len(scored) else np.nan,
        "holes_right": float(scored["holes_right"].mean()) if len(scored) else np.nan,
        "covered": float(scored["covered"].median()) if len(scored) else np.nan,
        "outliers_out": float((outl["outliers_out"] * outl["n_outliers"]).sum()
                              / outl["n_outliers"].sum()) if len(outl) else np.nan,
        "seconds": float(ok["seconds"].median()) if len(ok) else np.nan,
    }


def summary(df, by="process"):
    """Medians per method (and per ``by`` column, or over all runs with ``by=None``).

    ``iou`` and ``covered`` are medians over runs, ``parts_right`` and
    ``holes_right`` shares of runs, ``outliers_out`` the share of all outliers
    left out (over the runs that have outliers), ``seconds`` the median time.
    A run where a method raised scores IoU 0 (no region); time-outs and skipped
    sizes are left out of its figures and counted in ``failed`` / missing runs.
    """
    import pandas as pd

    df = _with_best_fixed(df)
    keys = ["method"] if by is None else [by, "method"]
    recs = []
    for k, g in df.groupby(keys, sort=False):
        k = k if isinstance(k, tuple) else (k,)
        recs.append({**dict(zip(keys, k)), "label": g["label"].iloc[0], **_agg(g)})
    return pd.DataFrame(recs)


def paired(df, method="soid_auto"):
    """Each other method's median IoU next to ``method``'s on the same runs."""
    import pandas as pd

    df = _with_best_fixed(df)
    keys = ["region", "process", "n", "seed"]
    ref = df[df["method"] == method].set_index(keys)["iou"]
    recs = []
    for m, g in df[df["method"] != method].groupby("method", sort=False):
        g = g[g["status"].str.startswith(("ok", "error"))].set_index(keys)
        common = g.index.intersection(ref.index)
        if len(common) == 0:
            continue
        a, b = ref.loc[common], g.loc[common, "iou"]
        recs.append({"method": m, "label": g["label"].iloc[0], "runs": len(common),
                     method: float(a.median()), "other": float(b.median()),
                     "wins": float((a >= b).mean())})
    return pd.DataFrame(recs)


def fixed_mu_names():
    """Names of the fixed-mu rows."""
    return [f"soid_mu={m:g}" for m in FIXED_MU]


def traceback_of(err):  # pragma: no cover - debugging aid
    return "".join(traceback.format_exception(err))
