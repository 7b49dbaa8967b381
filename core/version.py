"""The installed horizon-bench's version, recorded with every sequence, detection table and score
so that a newer version recomputes what it would compute differently, and a digest of the source
that a table depends on, for changes within one version."""

from __future__ import annotations

import functools
import hashlib
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path


def project_version() -> str:
    """The installed distribution's version string ("unknown" when run from a checkout that is not installed)."""
    try:
        return version("horizon-bench")
    except PackageNotFoundError:
        return "unknown"


@functools.lru_cache(maxsize=8)
def source_sha256(*directories: Path) -> str:
    """SHA-256 over the Python source under ``directories`` (each file's path relative to its
    directory, then its bytes, in sorted order): a table computed by that code is recomputed when
    the code changes within one version, as it is during development."""
    h = hashlib.sha256()
    for root in directories:
        for path in sorted(Path(root).rglob("*.py")):
            h.update(path.relative_to(root).as_posix().encode() + b"\0")
            h.update(path.read_bytes() + b"\0")
    return h.hexdigest()
