"""The Blender (bpy, Cycles) renderer. ``bpy`` is imported only where a frame is rendered."""

from __future__ import annotations

from horizon_bench.scenes.errors import HorizonBenchError

INSTALL_HINT = (
    "the Blender renderer needs the bpy module (Blender 5.0.1 as a Python module, Python 3.11 only):"
    " install it with  pip install 'horizon-bench[blender]'  (make test and make demo install it into .venv)"
)


def require_bpy():
    """The bpy module, or one clear error saying how to install it."""
    try:
        import bpy
    except ImportError:
        raise HorizonBenchError(INSTALL_HINT) from None
    return bpy


def blender_version() -> str:
    """Blender's version string, without rendering anything."""
    return require_bpy().app.version_string
