"""The installed distribution's version (package metadata), for report.json and provenance."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

__all__ = ["__version__"]

try:
    __version__ = version("impercept")
except PackageNotFoundError:  # run from a source tree that was never installed (pip install -e .)
    __version__ = "0+unknown"
