"""QGIS's own concave hull on a benchmark GeoPackage, headless.

Run with the Python QGIS uses (Debian's ``/usr/bin/python3``, no soid_geo
needed)::

    /usr/bin/python3 benchmarks/qgis_concavehull.py META.json

Prints one JSON line like ``cases.py``: the wall time of ``processing.run``
of ``qgis:concavehull`` (ALPHA 0.3, its default, HOLES true) on the UTM
GeoPackage, the peak memory of the process, and the parts, holes and area
of the result.
"""

import json
import os
import resource
import sys
import time

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
sys.path.append("/usr/share/qgis/python/plugins")


def _peak_mb():
    # High-water mark since exec (ru_maxrss would include the parent's peak).
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main(meta_path):
    with open(meta_path) as f:
        meta = json.load(f)
    out = {"case": "qgis_concavehull", "n": meta["n"]}
    try:
        from qgis.core import Qgis, QgsApplication, QgsVectorLayer
    except ImportError as err:
        out.update(status="skipped", note=f"QGIS not installed for {sys.executable}: {err}")
        print(json.dumps(out))
        return
    app = QgsApplication([], False)
    app.initQgis()
    from processing.core.Processing import Processing

    Processing.initialize()
    import processing

    layer = QgsVectorLayer(meta["gpkg"], "points", "ogr")
    base = _peak_mb()
    params = {"INPUT": layer, "ALPHA": 0.3, "HOLES": True, "NO_MULTIGEOMETRY": False,
              "OUTPUT": "TEMPORARY_OUTPUT"}
    t0 = time.perf_counter()
    res = processing.run("qgis:concavehull", params)
    dt = time.perf_counter() - t0
    parts = holes = 0
    area = 0.0
    for feat in res["OUTPUT"].getFeatures():
        geom = feat.geometry()
        area += geom.area()
        for poly in geom.asMultiPolygon() if geom.isMultipart() else [geom.asPolygon()]:
            parts += 1
            holes += len(poly) - 1
    region_area = meta.get("region_area_m2")
    out.update(
        status="ok",
        seconds=dt,
        info={
            "parts": parts,
            "holes": holes,
            "area_ratio": area / region_area if region_area else None,
            "params": "ALPHA=0.3 (default), HOLES=True",
            "qgis": Qgis.QGIS_VERSION,
        },
        peak_mb=_peak_mb(),
        base_mb=base,
    )
    print(json.dumps(out))
    app.exitQgis()


if __name__ == "__main__":
    main(sys.argv[1])
