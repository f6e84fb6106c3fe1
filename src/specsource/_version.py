"""The package version (single source of truth, read by hatchling)."""

from __future__ import annotations

__version__ = "0.1.0"
