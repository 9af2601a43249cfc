"""soid: sphere-of-influence outlines of point layers in the QGIS Processing toolbox.

QGIS calls :func:`classFactory` with its interface, or with ``None`` when it
runs headless (``qgis_process``, scripts, tests): the plugin registers its
Processing provider either way and adds no other GUI.
"""


def classFactory(iface):
    """Return the plugin object QGIS loads (``iface`` may be None when headless).

    Examples
    --------
    >>> plugin = classFactory(None)  # doctest: +SKIP
    >>> plugin.initProcessing()  # doctest: +SKIP
    """
    from .plugin import SoidPlugin

    return SoidPlugin(iface)
