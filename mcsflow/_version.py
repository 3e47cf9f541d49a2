"""Package version (single source: pyproject.toml via installed metadata)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__: str = version("mcsflow")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0+unknown"
