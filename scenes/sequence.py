"""The sequence directory: the contract between renderers, detectors and the harness.

``SEQ/sequence.json`` holds the schema version, seed, resolved spec, renderer, cameras and world;
``SEQ/frames.parquet`` one row per frame and camera (read and written through ``core/tables.py``,
as are the detection and score tables). See docs/design.md, "The sequence directory", for the full
layout. Every write is atomic.
"""

from __future__ import annotations

import contextlib
import json
import shutil
from collections.abc import Iterator
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from horizon_bench.core.errors import SequenceError
from horizon_bench.core.files import atomic_write_text, sha256_file
from horizon_bench.core.journal import JOURNAL_NAME, replay
from horizon_bench.core.jsontext import json_text
from horizon_bench.core.locking import Wait, sequence_lock
from horizon_bench.core.tables import DETECTIONS, FRAMES, read_frames
from horizon_bench.scenes.attitude import Mount
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import Earth
from horizon_bench.scenes.rig import Rig

SCHEMA = 1
FRAME_COLUMNS = FRAMES.names
DETECTION_COLUMNS = DETECTIONS.names


def write_json(path: str | Path, data: dict[str, Any]) -> Path:
    """Pretty JSON (non-finite numbers as ``null``, ``core.jsontext``), written atomically."""
    return atomic_write_text(path, json_text(data, indent=2) + "\n")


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


# The truth of a labelled row (labels are exact: a NaN there is corruption, not a missing value);
# the line's columns only where the horizon is in the frame (docs/design.md: NaN when undefined).
TRUTH_ATTITUDE = ("yaw_deg", "pitch_deg", "roll_deg")
TRUTH_LINE = ("gt_nx", "gt_ny", "gt_d", "gt_roll_deg", "gt_pitch_deg")
REBUILD = "make the sequence again (generate --restart, or import it again)"


def _key(row: Any) -> str:
    return f"frame {int(row.frame)}, camera {row.camera}"


def check_frames(path: Path, meta: dict[str, Any], frames: pd.DataFrame, whole: bool = True) -> None:
    """Refuse, in one line, a frame table that does not hold the rows sequence.json promises
    (``whole``; otherwise only rows of listed cameras and frames) or whose labels are not numbers.

    A synthetic sequence has one row per frame ``0 .. frames - 1`` and camera; an imported one
    (``truth`` in sequence.json) at least one row per frame, each of a listed camera. A sequence's
    table is complete from the moment it is written (a render's results wait in the journal,
    which only fills in columns), so a difference is never a run in progress; only a render
    task's copy of its chunk holds fewer rows. Duplicated rows are refused by the reader itself
    (``tables.FRAMES``).
    """
    cams = list(meta["cameras"])
    stray = frames[~frames["camera"].astype(str).isin(cams)]
    if len(stray):
        raise SequenceError(
            f"{path}: row {_key(stray.iloc[0])} names a camera sequence.json does not list (has {', '.join(cams)});"
            f" {REBUILD}"
        )
    promised = meta.get("frames")
    # Every writer (render/create.py, the importers) writes a whole number: anything else is damage.
    if not (isinstance(promised, int) and not isinstance(promised, bool) and promised >= 1):
        raise SequenceError(
            f"{path.with_name('sequence.json')}: frames"
            f" {f'= {json.dumps(promised)} is not allowed' if 'frames' in meta else 'is missing'}:"
            f" must be a whole number >= 1 (the frames of each camera); {REBUILD}"
        )
    numbers = frames["frame"].astype(int)
    outside = frames[(numbers < 0) | (numbers >= promised)]
    if len(outside):
        raise SequenceError(
            f"{path}: row {_key(outside.iloc[0])} lies outside the {promised} frames (0 to {promised - 1})"
            f" sequence.json promises; {REBUILD}"
        )
    if whole:
        _check_count(path, meta, frames, promised)
    _check_inputs(path, meta, frames)
    labelled = frames["labelled"].astype(bool) if "labelled" in frames else pd.Series(True, index=frames.index)
    visible = labelled & frames["visible"].astype(bool)
    for cols, rows in ((TRUTH_ATTITUDE, labelled), (TRUTH_LINE, visible)):
        for col in cols:
            bad = rows.to_numpy() & ~np.isfinite(frames[col].to_numpy(float))
            if bad.any():
                raise _first_bad(
                    path, frames, col, bad, "labels are exact, so the table is corrupt", "label column",
                    ", not a finite number,",
                )  # fmt: skip


# The AHRS prior a detector gets: given on every row, or NaN on every row (a source without AHRS,
# such as the public datasets' importers write); all cameras of a sequence share one log.
AHRS_PRIOR = ("ahrs_yaw_deg", "ahrs_pitch_deg", "ahrs_roll_deg")


def _first_bad(
    path: Path, frames: pd.DataFrame, col: str, bad: np.ndarray, rule: str, what: str = "column", why: str = ""
) -> SequenceError:
    """The one-line refusal of the rows ``bad`` of column ``col``, naming the first of them."""
    row = frames[bad].iloc[0]
    more = f" and {int(bad.sum()) - 1} more row(s)" if bad.sum() > 1 else ""
    return SequenceError(f"{path}: {what} '{col}' is {float(row[col])!r}{why} at {_key(row)}{more}; {rule}: {REBUILD}")


def _check_inputs(path: Path, meta: dict[str, Any], frames: pd.DataFrame) -> None:
    """Refuse the non-label columns every writer fills: ``t_s`` finite on every row (seconds),
    ``altitude_m`` finite on every row of a synthetic sequence (an import may not know it), and
    the AHRS prior given on every row or on none."""
    finite = [("t_s", "the time must be a finite number on every row")]
    if "truth" not in meta:  # synthetic: scenes/labels.py writes the flown altitude on every row
        finite.append(("altitude_m", "a rendered sequence's altitude must be a finite number on every row"))
    for col, rule in finite:
        bad = ~np.isfinite(frames[col].to_numpy(float))
        if bad.any():
            raise _first_bad(path, frames, col, bad, rule)
    values = frames[list(AHRS_PRIOR)].to_numpy(float)
    given, absent = np.isfinite(values), np.isnan(values)
    if not (given.all() or absent.all()):
        j = int(np.flatnonzero(~given.all(axis=0))[0]) if given.any() else int(np.flatnonzero(~absent.all(axis=0))[0])
        bad = ~given[:, j] if given.any() else ~absent[:, j]
        raise _first_bad(
            path, frames, AHRS_PRIOR[j], bad,
            "the AHRS prior must be finite on every row, or NaN on every row (no AHRS), not a mix",
        )  # fmt: skip


def _check_count(path: Path, meta: dict[str, Any], frames: pd.DataFrame, promised: int) -> None:
    numbers = frames["frame"].astype(int)
    if "truth" in meta:  # imported: a camera may lack frames, but no frame lacks every camera
        absent = sorted(set(range(promised)) - set(numbers))
        expected = f"every frame 0 to {promised - 1}"
        first = f"no row of frame {absent[0]}" if absent else ""
    else:
        cams = list(meta["cameras"])
        have = set(zip(numbers, frames["camera"].astype(str), strict=True))
        absent = [(f, c) for f in range(promised) for c in cams if (f, c) not in have]
        expected = f"{promised * len(cams)} rows ({promised} frames x {len(cams)} cameras)"
        first = f"no row of frame {absent[0][0]}, camera {absent[0][1]}" if absent else ""
    if absent:
        raise SequenceError(
            f"{path}: {len(frames)} rows, sequence.json promises {expected}; {first} ({len(absent)} missing); {REBUILD}"
        )


def verify_files(seq: Sequence, column: str = "image") -> tuple[dict[tuple[int, str], str | None], list[str]]:
    """The SHA-256 of each row's file in ``column`` (``image`` or ``mask``; None where the row has
    none) and one line per problem: a file that is missing, or whose bytes differ from the
    checksum frames.parquet records in ``COLUMN_sha256``."""
    recorded = seq.frames[f"{column}_sha256"] if f"{column}_sha256" in seq.frames else None
    sums: dict[tuple[int, str], str | None] = {}
    problems: list[str] = []
    for i, row in enumerate(seq.frames.itertuples(index=False)):
        key = (int(row.frame), str(row.camera))
        rel = getattr(row, column)
        if pd.isna(rel):
            sums[key] = None
            continue
        path = seq.root / str(rel)
        if not path.is_file():
            sums[key] = None
            problems.append(f"{_key(row)}: {column} {rel} is missing")
            continue
        sums[key] = sha256_file(path)
        want = recorded.iloc[i] if recorded is not None else None
        if isinstance(want, str) and want != sums[key]:
            problems.append(
                f"{_key(row)}: {column} {rel} differs from the SHA-256 frames.parquet records"
                f" ({sums[key][:12]}..., recorded {want[:12]}...): replaced, truncated or corrupt"
            )
    return sums, problems


def read_sequence(root: str | Path, whole: bool = True) -> Sequence:
    """Read ``root/sequence.json`` and ``root/frames.parquet``, checking schema and columns, and
    (:func:`check_frames`) that the table holds the rows sequence.json promises, with labels that
    are numbers. ``whole=False`` skips the count alone: for a render task's private copy of its
    chunk, which holds only the chunk's rows (``render.remote``)."""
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
    frames = read_frames(frames_path)
    check_frames(frames_path, meta, frames, whole)
    return Sequence(r, meta, frames)


@contextlib.contextmanager
def open_sequence(root: str | Path, what: str, wait: Wait = False, whole: bool = True) -> Iterator[Sequence]:
    """Work on the sequence at ``root``: hold its lock, fold a killed render's journal into
    frames.parquet, then read it. The one way in for every function that writes into a sequence
    (``detector.runner.run_on_sequence``, ``benchmark.scoring.score_sequence``, the sweeps), so
    each is safe to call from Python on its own and inside another that already holds the lock.

    ``what`` names the work in the lock file (shown to whoever waits); ``wait`` as
    ``core.locking.sequence_lock`` takes it. A folder that is not a sequence is refused before
    any lock file is made in it."""
    if not (Path(root) / "sequence.json").is_file():
        raise SequenceError(f"{root}: not a sequence directory (no sequence.json)")
    with sequence_lock(root, wait, what):
        replay(root)  # the images a killed render finished count
        yield read_sequence(root, whole)


# What a sequence directory holds that a fresh start replaces (the lock file stays: it is held).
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
