"""qjax's version, a leaf: the package and the run directories read it here."""

__version__ = "0.3.0"
