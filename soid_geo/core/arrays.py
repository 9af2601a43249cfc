"""Small array helpers shared by the core's whole-array passes."""

__all__ = ["abs_max"]


def abs_max(a):
    """Largest absolute value of ``a`` (0.0 if empty), without an ``abs`` copy.

    Two reductions instead of ``np.abs(a).max()``, which allocates an array
    as large as ``a`` (15x slower at 10M points).

    Examples
    --------
    >>> import numpy as np
    >>> abs_max(np.array([[1.0, -3.0], [2.0, 0.5]]))
    3.0
    """
    if a.size == 0:
        return 0.0
    return float(max(-a.min(), a.max()))
