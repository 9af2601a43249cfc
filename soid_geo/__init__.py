"""soid_geo: regions from point layers with the sphere-of-influence diagram.

>>> import numpy as np, soid_geo
>>> g = np.mgrid[0:5, 0:5].reshape(2, -1).T.astype(float)
>>> soid_geo.outline(g, mu=1).area
16.0
"""

from . import errors
from .core import Diagram, Reconstruction, conformal_proj_string, outline

__version__ = "0.1.0"
__all__ = [
    "Diagram",
    "Reconstruction",
    "outline",
    "conformal_proj_string",
    "errors",
    "__version__",
]

try:  # the .soid accessor, where geopandas is installed
    from . import accessor  # noqa: F401
except ImportError:  # pragma: no cover - core-only installs (e.g. inside QGIS)
    pass
