"""EOO and AOO (#18) against a published tool's test values: ConR's ``dataset.ex``.

ConR (R, CRAN; Dauby et al. 2017) ships a data set of 321 occurrence records of
six plant taxa (``data/dataset.ex.RData``) and, in its own tests, the EOO
its ``EOO.computing`` gives for each (``tests/testthat/EOO.results.csv``,
ConR 1.2.3).  R is not needed: this script reads the ``.RData`` file (R's XDR
serialisation, a data frame of two double columns and a factor) itself,
outlines nothing, and prints, per taxon:

* ConR's published EOO, and ours (``soid_geo.range_measures``);
* the same convention as ConR computed here independently (a planar convex
  hull in lon/lat degrees, as ConR's ``chull``, measured on the WGS 84
  ellipsoid by pyproj's ``Geod``, as ConR's geosphere ``areaPolygon`` of the
  hull densified along great circles), to tell a convention difference from
  an error;
* our AOO (2 km cells, fixed grid and the minimum over 16 shifted grids)
  beside the convention of the R package red (``aoo``: records in the UTM
  zone of the westernmost record, ``floor(xy / 2000)``, distinct cells x 4).

The data are ConR's (GPL), so they are read from a copy of its public
repository, not kept in this one::

    git -C <ConR git dir> show 7614e8b:data/dataset.ex.RData > /tmp/dataset.ex.RData
    .venv/bin/python benchmarks/ranges_check.py /tmp/dataset.ex.RData
"""

import argparse
import gzip
import struct
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

#: ConR 1.2.3, tests/testthat/EOO.results.csv (km^2; NA: fewer than 3 records).
CONR_EOO = {"Berlinia bruneelii": 2635042, "Oncocalamus mannii": 657704,
            "Platycoryne guingangae": 3422563, "Psychotria minuta": 760348,
            "species_1": None, "species_2": 4604}


class _XDR:
    """The few R serialisation types a data frame uses (R Internals, 'Serialization Formats')."""

    def __init__(self, data):
        self.b, self.i, self.refs = data, 0, []

    def int(self):
        (v,) = struct.unpack(">i", self.b[self.i:self.i + 4])
        self.i += 4
        return v

    def item(self):
        flags = self.int()
        kind, has_attr, has_tag = flags & 0xFF, flags & (1 << 9), flags & (1 << 10)
        if kind == 254:  # NILVALUE
            return None
        if kind in (242, 251, 253):  # empty, base or global environment
            return ("env",)
        if kind == 255:  # reference to an earlier symbol
            return self.refs[(flags >> 8 or self.int()) - 1]
        if kind == 1:  # symbol
            sym = ("sym", self.item())
            self.refs.append(sym)
            return sym
        if kind == 9:  # CHARSXP
            n = self.int()
            if n == -1:
                return None
            s = self.b[self.i:self.i + n].decode("latin1")
            self.i += n
            return s
        if kind == 2:  # pairlist: attributes, tag, car, cdr
            if has_attr:
                self.item()
            tag = self.item() if has_tag else None
            car, cdr = self.item(), self.item()
            return [(tag, car)] + (cdr if isinstance(cdr, list) else [])
        if kind in (10, 13, 14, 16, 19):  # logical, integer, double, string, list
            n = self.int()
            if kind == 14:
                v = list(struct.unpack(f">{n}d", self.b[self.i:self.i + 8 * n]))
                self.i += 8 * n
            elif kind in (10, 13):
                v = list(struct.unpack(f">{n}i", self.b[self.i:self.i + 4 * n]))
                self.i += 4 * n
            else:
                v = [self.item() for _ in range(n)]
            attr = self.item() if has_attr else None
            return {"v": v, "attr": dict(attr or [])}
        raise ValueError(f"R type {kind} not handled")


def read_dataset_ex(path):
    """``(lon, lat, taxon)`` arrays of ConR's dataset.ex."""
    data = gzip.open(path).read()
    if data[:5] != b"RDX2\n":
        raise SystemExit(f"{path}: not an R XDR .RData file")
    r = _XDR(data)
    r.i = 7  # "RDX2\nX\n"
    for _ in range(3):  # format version, R version, minimal R version
        r.int()
    ((_, frame),) = r.item()
    names = frame["attr"][("sym", "names")]["v"]
    cols = {}
    for name, col in zip(names, frame["v"]):
        levels = col["attr"].get(("sym", "levels"))
        cols[name] = (np.array([levels["v"][k - 1] for k in col["v"]]) if levels
                      else np.asarray(col["v"], dtype=float))
    return cols["ddlon"], cols["ddlat"], cols["tax"]


def red_aoo(lon, lat):
    """The R package red's ``aoo`` convention on records: UTM of the westernmost, 2 km floor."""
    import pyproj

    zone = int(np.floor((lon.min() + 180) / 6) + 1)
    tr = pyproj.Transformer.from_crs("EPSG:4326", f"+proj=utm +zone={zone} +ellps=WGS84",
                                     always_xy=True)
    x, y = tr.transform(lon, lat)
    return 4.0 * len({(a, b) for a, b in zip(np.floor(np.asarray(x) / 2000),
                                             np.floor(np.asarray(y) / 2000))})


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rdata", help="ConR's data/dataset.ex.RData")
    args = ap.parse_args()
    import pyproj
    from scipy.spatial import ConvexHull, QhullError

    from soid_geo import range_measures

    geod = pyproj.Geod(ellps="WGS84")
    lon, lat, tax = read_dataset_ex(args.rdata)
    print(f"{len(lon)} records, {len(set(tax))} taxa\n")
    print("| taxon | records | EOO km², ConR | ours | ours / ConR | ConR's convention here "
          "| AOO km², ours fixed / min of 16 | red's convention |")
    print("|---|---|---|---|---|---|---|---|")
    for name in sorted(set(tax)):
        sel = tax == name
        ll = np.column_stack([lon[sel], lat[sel]])
        fixed = range_measures(ll, crs="EPSG:4326")
        shifted = range_measures(ll, crs="EPSG:4326", aoo_grid="min")
        uniq = np.unique(ll, axis=0)
        try:
            hull = ConvexHull(uniq).vertices
            conv = abs(geod.polygon_area_perimeter(uniq[hull, 0], uniq[hull, 1])[0]) / 1e6
            conv_s = f"{conv:,.0f}"
        except (QhullError, ValueError):
            conv_s = "collinear / < 3"
        want = CONR_EOO.get(name)
        ratio = f"{fixed['eoo_km2'] / want:.5f}" if want else "-"
        want_s = f"{want:,}" if want else "NA"
        print(f"| {name} | {sel.sum()} | {want_s} | {fixed['eoo_km2']:,.0f} | {ratio} "
              f"| {conv_s} | {fixed['aoo_km2']:g} / {shifted['aoo_km2']:g} "
              f"| {red_aoo(*ll.T):g} |")


if __name__ == "__main__":
    main()
