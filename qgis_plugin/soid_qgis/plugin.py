"""The plugin object: registers the ``soid`` Processing provider, nothing else."""

from qgis.core import QgsApplication

from .provider import SoidProvider


class SoidPlugin:
    """QGIS plugin that adds the ``soid`` provider to the Processing registry.

    Parameters
    ----------
    iface : qgis.gui.QgisInterface or None
        The QGIS interface; unused, so the plugin works headless too.

    Examples
    --------
    Keep a reference to the plugin, as QGIS does, or the provider goes away:

    >>> plugin = SoidPlugin(None)  # doctest: +SKIP
    >>> plugin.initProcessing()  # doctest: +SKIP
    >>> QgsApplication.processingRegistry().providerById("soid").name()  # doctest: +SKIP
    'soid'
    """

    def __init__(self, iface):
        self.iface = iface
        self.provider = None

    def initProcessing(self):
        """Register the provider (QGIS calls this headless as well as in the GUI)."""
        if self.provider is None:
            self.provider = SoidProvider()
            QgsApplication.processingRegistry().addProvider(self.provider)

    def initGui(self):
        """Register the provider: the algorithms live in the Processing toolbox only."""
        self.initProcessing()

    def unload(self):
        """Remove the provider (the registry deletes it)."""
        if self.provider is not None:
            QgsApplication.processingRegistry().removeProvider(self.provider)
            self.provider = None
