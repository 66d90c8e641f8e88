"""The package's version (a module of its own, at the bottom of the layers, so that any
module may name it without importing the package's root, which imports the Python API)."""

__version__ = "0.1.0"
