"""The installed horizon-bench's version, recorded with every sequence, detection table and score
so that a newer version recomputes what it would compute differently."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version


def project_version() -> str:
    """The installed distribution's version string ("unknown" when run from a checkout that is not installed)."""
    try:
        return version("horizon-bench")
    except PackageNotFoundError:
        return "unknown"
