"""The render settings a sequence is made with, recorded in sequence.json, so a resumed render
never mixes images made with other settings (4-spp frames beside 1-spp frames)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.render.chunk import STAGED_DIR

if TYPE_CHECKING:
    import pandas as pd

SETTINGS_KEY = "render_settings"
MAX_SAMPLES = 4096  # samples per pixel that generate, a suite entry and bench quality accept


def render_settings(renderer: dict[str, str], samples: int, denoise: bool, exr: bool) -> dict[str, Any]:
    """What decides the pixels: the renderer (name and version), samples per pixel, denoising, EXR output."""
    return {"renderer": dict(renderer), "samples": int(samples), "denoise": bool(denoise), "exr": bool(exr)}


RESTART_HINT = "pass --restart to render it afresh"


def check_resume(root, meta: dict[str, Any], frames: pd.DataFrame, settings: dict[str, Any],
                 hint: str = RESTART_HINT) -> bool:  # fmt: skip
    """Whether ``meta`` must be updated to ``settings``; raise when rendered images were made otherwise.

    A sequence with no image yet (labels only, or a render killed before its first image) takes the
    new settings; one with images, or with items staged for a lagged exposure (rendered, not yet
    exposed: ``render.exposure_lag``), must be resumed with the settings it was started with (the
    error ends with ``hint``, how to start afresh).
    """
    old = meta.get(SETTINGS_KEY)
    if old == settings:
        return False
    if not frames["image"].notna().any() and not any((Path(root) / STAGED_DIR).glob("*/*.npz")):
        return True
    if old is None:
        old = {"renderer": meta.get("renderer"), "samples": "unrecorded"}
    diff = [f"{k} {old.get(k)!r} (now {v!r})" for k, v in settings.items() if old.get(k) != v]
    raise HorizonBenchError(
        f"{root}: its images were rendered with {', '.join(diff)}; resume with the same settings, or {hint}"
    )
