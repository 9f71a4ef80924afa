"""The softgrasp version (a bottom-layer module, so that any layer may record it)."""

__version__ = "0.1.0"
