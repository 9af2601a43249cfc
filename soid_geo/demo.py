"""``make demo``: outline a shipped sample, write the layer and a figure.

Run as ``python -m soid_geo.demo --output demo_output``.
"""

import argparse
import sys
from pathlib import Path

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data" / "quartic.gpkg"


def main(argv=None):
    """Outline ``sample_data/quartic.gpkg`` at the automatic mu; write GPKG + PNG."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--input", default=str(SAMPLE), help="point layer to outline")
    parser.add_argument("--output", default="demo_output", help="folder for the results")
    args = parser.parse_args(argv)

    import geopandas as gpd

    import soid_geo
    from soid_geo.plot import plot_reconstruction

    src = Path(args.input)
    if not src.exists():
        print(f"soid demo: {src} not found (run sample_data/make_samples.py)", file=sys.stderr)
        return 1
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    points = gpd.read_file(src)
    layer = points.soid.outline(mu="auto")
    target = out / "outline.gpkg"
    layer.to_file(target, driver="GPKG")

    xy = points.get_coordinates().to_numpy()
    d = soid_geo.Diagram(xy)
    r = d.reconstruct("auto")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 5.5))
    plot_reconstruction(d, d.reconstruct(1.0), ax=axes[0])
    plot_reconstruction(d, r, ax=axes[1])
    fig.suptitle(f"{src.name}: {len(xy)} points, critical mu {d.critical_mu:.3f}")
    fig.tight_layout()
    figure = out / "reconstruction.png"
    fig.savefig(figure, dpi=110)
    row = layer.iloc[0]
    print(
        f"{src.name}: {len(xy)} points -> mu {row['mu']:.3f}, {row['n_parts']} part(s), "
        f"{row['n_holes']} hole(s); wrote {target} and {figure}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
