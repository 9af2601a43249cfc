"""numpy + scipy core of soid_geo: no geopandas, no QGIS, no CLI in here."""

from .diagram import Diagram, Reconstruction, outline, validate_mu
from .projection import conformal_proj_string

__all__ = ["Diagram", "Reconstruction", "outline", "validate_mu", "conformal_proj_string"]
