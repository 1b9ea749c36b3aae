"""The installed package's version, importable by every layer (``netsim.__version__``)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("uav-netsim")
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"
