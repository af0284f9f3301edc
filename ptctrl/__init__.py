"""ptctrl: symbolic acausal powertrain plants, linearization and MPC."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("ptctrl")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
