"""One way to create a sequence directory, or to open the one that is there.

``create_or_open`` makes the labels, writes frames.parquet and sequence.json (with the renderer
and the render settings) where there is no sequence yet; where there is one, one rule decides:
the same resolved spec and the same render settings are the same sequence (resumed); another
spec is refused, and so are other render settings once an image exists (``restart`` clears the
directory and starts afresh). A sequence whose images are not started yet takes the new
renderer and settings. Every path that makes sequences (``generate``, suites, ``bench``) uses it.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.journal import replay
from horizon_bench.core.tables import frames_path, read_frames, write_frames
from horizon_bench.core.version import project_version
from horizon_bench.render.settings import RESTART_HINT, SETTINGS_KEY, check_resume
from horizon_bench.scenes.labels import make_labels, sequence_meta
from horizon_bench.scenes.sequence import (
    Sequence,
    clear_sequence,
    read_json_object,
    read_sequence,
    write_json,
)
from horizon_bench.scenes.spec import SequenceSpec

LABELS_ONLY = "labels-only"


def labels_only_info() -> dict[str, str]:
    return {"name": LABELS_ONLY, "version": project_version()}


def _read_meta(path: Path) -> dict:
    """sequence.json as a dict; a corrupt one is refused with the way out."""
    return read_json_object(path, "pass --restart to generate it afresh")


def _read_frames(out: Path):
    try:
        return read_frames(frames_path(out))
    except HorizonBenchError as exc:
        raise HorizonBenchError(f"{exc}; pass --restart to generate it afresh") from None


def create_or_open(
    out: str | Path,
    spec: SequenceSpec,
    renderer_info: dict[str, str] | None,
    settings: dict[str, Any] | None,
    restart: bool = False,
    progress: Callable[[int], None] | None = None,
    removed: Callable[[list[str]], None] | None = None,
    restart_hint: str = RESTART_HINT,
) -> tuple[Sequence, bool]:
    """The sequence at ``out`` for ``spec``, rendered with ``renderer_info`` and ``settings``
    (both None: labels only, no renderer); returns it and whether its labels were made now.

    The caller holds the sequence's lock. ``progress`` gets label rows as they are made;
    ``removed`` the names ``restart`` cleared; ``restart_hint`` ends the refusal of a resume with
    other settings (how this caller starts afresh).
    """
    out = Path(out)
    if restart:
        gone = clear_sequence(out)
        if gone and removed:
            removed(gone)
    meta_path = out / "sequence.json"
    if meta_path.is_file():
        meta = _read_meta(meta_path)
        if meta.get("spec") != spec.resolved() or not frames_path(out).is_file():
            raise HorizonBenchError(
                f"{out}: holds a different sequence; choose another --out, or pass --restart to replace it"
            )
        frames = _read_frames(out)
        if replay(out):  # an interrupted render's journal: its images count below
            frames = _read_frames(out)
        if settings is not None and check_resume(out, meta, frames, settings, restart_hint):
            meta["renderer"] = renderer_info
            meta[SETTINGS_KEY] = settings
            write_json(meta_path, meta)
        return read_sequence(out), False
    labels = make_labels(spec, progress=progress)
    write_frames(frames_path(out), labels.frames)
    meta = sequence_meta(labels, renderer_info if renderer_info is not None else labels_only_info())
    if settings is not None:
        meta[SETTINGS_KEY] = settings
    write_json(meta_path, meta)
    return read_sequence(out), True
