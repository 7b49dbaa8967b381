"""The Blender (bpy, Cycles) renderer. ``bpy`` is imported only where a frame is rendered."""

from __future__ import annotations

import os
import sys

from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.render.protocol import process_temp_folder

BPY_TEMP_PREFIX = "horizon-bench-bpy"  # in the temporary folder: one folder per process using bpy

INSTALL_HINT = (
    "the Blender renderer needs the bpy module (Blender 5.0.1 as a Python module, Python 3.11 only):"
    " install it with  pip install 'horizon-bench[blender]'  (make test and make demo install it into .venv)"
)


def require_bpy():
    """The bpy module, or one clear error saying how to install it."""
    if "bpy" in sys.modules and sys.modules["bpy"] is not None:
        return sys.modules["bpy"]
    # bpy makes TMPDIR/blender_XXXXXX on import and removes it only in its own exit code, which a
    # process leaving by os._exit (the command line, benchmark.cli) or killed never runs: give it
    # a folder of this process's that is removed at exit, or by the next one if this is killed.
    saved = os.environ.get("TMPDIR")
    os.environ["TMPDIR"] = str(process_temp_folder(BPY_TEMP_PREFIX))
    try:
        import bpy
    except ImportError:
        raise HorizonBenchError(INSTALL_HINT) from None
    finally:
        if saved is None:
            os.environ.pop("TMPDIR", None)
        else:
            os.environ["TMPDIR"] = saved
    return bpy


def blender_version() -> str:
    """Blender's version string, without rendering anything."""
    return require_bpy().app.version_string
