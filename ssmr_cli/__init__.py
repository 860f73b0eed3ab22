"""ssmr: trajectory-tracking experiments for skid-steering mobile robots (SMC and SMC-SS)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("ssmr")
except PackageNotFoundError:  # running from a source tree without an install
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
