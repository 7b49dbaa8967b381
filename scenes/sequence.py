"""The sequence directory: the contract between renderers, detectors and the harness.

``SEQ/sequence.json`` holds the schema version, seed, resolved spec, renderer, cameras and world;
``SEQ/frames.parquet`` one row per frame and camera (read and written through ``scenes/tables.py``,
as are the detection and score tables). See docs/design.md, "The sequence directory", for the full
layout. Every write is atomic.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import pandas as pd
from horizon_bench.scenes.attitude import Mount
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.errors import SequenceError
from horizon_bench.scenes.files import atomic_write_text
from horizon_bench.scenes.horizon import Earth
from horizon_bench.scenes.rig import Rig
from horizon_bench.scenes.tables import DETECTIONS, FRAMES, read_frames

SCHEMA = 1
FRAME_COLUMNS = FRAMES.names
DETECTION_COLUMNS = DETECTIONS.names


def write_json(path: str | Path, data: dict[str, Any]) -> Path:
    """Pretty JSON, written atomically."""
    return atomic_write_text(path, json.dumps(data, indent=2, sort_keys=False) + "\n")


def camera_entry(cal: Calibration, mount_true: Mount | None = None) -> dict[str, Any]:
    """The ``cameras`` entry of sequence.json for one camera."""
    entry = {**cal.camera.to_dict(), "mount": cal.mount.to_dict()}
    if mount_true is not None and mount_true != cal.mount:
        entry["mount_true"] = mount_true.to_dict()
    return entry


@dataclass
class Sequence:
    """A sequence directory read back: its metadata and frame table."""

    root: Path
    meta: dict[str, Any]
    frames: pd.DataFrame

    @property
    def camera_names(self) -> list[str]:
        return list(self.meta["cameras"])

    def calibration(self, name: str) -> Calibration:
        """The calibrated camera and mount a detector may use."""
        entry = self.meta["cameras"].get(name)
        if entry is None:
            raise SequenceError(f"{self.root}: no camera '{name}' (has {', '.join(self.camera_names)})")
        return Calibration(Camera.from_dict(entry), Mount(**entry.get("mount", {})), name)

    def true_mount(self, name: str) -> Mount:
        entry = self.meta["cameras"][name]
        return Mount(**entry.get("mount_true", entry.get("mount", {})))

    def rig(self) -> Rig:
        return Rig(tuple(self.calibration(n) for n in self.camera_names))

    def earth(self) -> Earth:
        w = self.meta.get("world", {})
        return Earth(w.get("earth", "flat"), w.get("radius_m", 6_371_000.0), w.get("refraction", 0.0))


def read_json_object(path: Path, remedy: str = "") -> dict[str, Any]:
    """A JSON file that must hold an object; anything else is one clear line (``remedy`` appended)."""
    tail = f"; {remedy}" if remedy else ""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SequenceError(f"{path}: unreadable ({exc}){tail}") from None
    if not isinstance(data, dict):
        raise SequenceError(f"{path}: must hold a JSON object, got a {type(data).__name__}{tail}")
    return data


# Fields of sequence.json that must be JSON objects (tables) where present.
TABLE_FIELDS = ("spec", "renderer", "world", "render_settings")
MOUNT_KEYS = tuple(f.name for f in fields(Mount))


def _kind(value: Any) -> str:
    return {list: "a list", str: "a string", bool: "a boolean", type(None): "null"}.get(
        type(value), f"a {type(value).__name__}"
    )


def _check_tables(path: Path, meta: dict[str, Any]) -> None:
    """Refuse, in one line naming the field, a sequence.json field that must be a table and is not."""
    for key in TABLE_FIELDS:
        if key in meta and not isinstance(meta[key], dict):
            raise SequenceError(f"{path}: '{key}' must be a table (JSON object), got {_kind(meta[key])}")
    for name, entry in meta["cameras"].items():
        for key in ("mount", "mount_true"):
            if key not in entry:
                continue
            m = entry[key]
            if not isinstance(m, dict):
                raise SequenceError(
                    f"{path}: cameras.{name}.{key} must be a table of {', '.join(MOUNT_KEYS)} (deg), got {_kind(m)}"
                )
            unknown = sorted(set(m) - set(MOUNT_KEYS))
            if unknown:
                raise SequenceError(
                    f"{path}: cameras.{name}.{key} has unknown key(s) {', '.join(unknown)};"
                    f" allowed: {', '.join(MOUNT_KEYS)}"
                )


def read_sequence(root: str | Path) -> Sequence:
    """Read ``root/sequence.json`` and ``root/frames.parquet``, checking schema and columns."""
    r = Path(root)
    meta_path, frames_path = r / "sequence.json", r / "frames.parquet"
    if not meta_path.is_file():
        raise SequenceError(f"{r}: not a sequence directory (no sequence.json)")
    meta = read_json_object(meta_path)
    if meta.get("schema") != SCHEMA:
        raise SequenceError(f"{meta_path}: schema {meta.get('schema')!r}, this version reads schema {SCHEMA}")
    cams = meta.get("cameras")
    if not isinstance(cams, dict) or not cams or not all(isinstance(c, dict) for c in cams.values()):
        raise SequenceError(f"{meta_path}: 'cameras' must be a non-empty object of camera entries, got {cams!r:.80}")
    _check_tables(meta_path, meta)
    if not frames_path.is_file():
        raise SequenceError(f"{r}: frames.parquet is missing")
    return Sequence(r, meta, read_frames(frames_path))


# What a sequence directory holds that a fresh start replaces (the lock file stays: it is held).
JOURNAL_NAME = "frames.journal.jsonl"  # a render's finished items, not yet in frames.parquet (render.journal)
SEQUENCE_CONTENT = (
    "sequence.json",
    "frames.parquet",
    JOURNAL_NAME,
    "images",
    "masks",
    "exr",
    "detections",
    "scores",
    ".work",
    "logs",
)


def clear_sequence(root: str | Path) -> list[str]:
    """Remove the sequence's own files and folders from ``root`` (nothing else there); returns what went."""
    import shutil

    r = Path(root)
    gone = []
    for name in SEQUENCE_CONTENT:
        p = r / name
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        elif p.exists() or p.is_symlink():
            p.unlink()
        else:
            continue
        gone.append(name)
    return gone
