"""Does each picture of a sequence show its horizon where its label puts it? (``horizon-bench check``)

First every image and mask is verified against the SHA-256 frames.parquet records; then the
picture columns (``render.visibility``) are read from frames.parquet, where rendering stores
them, or measured anew from the images (and stored) when asked or when the table lacks them.
Beside it, the pictures' appearance (``benchmark.appearance``: medians over the images that show a
horizon against real footage's range), which is reported, never failed on.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd
from horizon_bench.benchmark.appearance import sequence_appearance
from horizon_bench.core.progress import Progress
from horizon_bench.core.tables import VISIBILITY_COLUMNS, frames_path, write_frames
from horizon_bench.render import visibility
from horizon_bench.scenes.sequence import Sequence, open_sequence, read_sequence, verify_files
from horizon_bench.scenes.spec import SensorSpec


def remeasure(seq: Sequence, progress: Progress | None = None) -> pd.DataFrame:
    """The frames table with the visibility columns measured anew from every image on disk
    (rows with an image and a visible horizon; the others keep what they hold)."""
    frames = seq.frames.copy()
    for col in VISIBILITY_COLUMNS:
        if col not in frames:
            frames[col] = pd.Series(pd.NA, index=frames.index, dtype="boolean" if col == "horizon_seen" else "Float64")
    rows = frames[frames["image"].notna() & frames["visible"].astype(bool)]
    for done, (i, row) in enumerate(rows.iterrows(), start=1):
        for col, value in visibility.measure_frame(seq, row).to_row().items():
            frames.loc[i, col] = value
        if progress:
            progress("measure", done, len(rows))
    return frames


def check_sequence(
    root: str | Path, remeasure_images: bool = False, progress: Progress | None = None
) -> dict[str, Any]:
    """The check of the sequence at ``root``: ``images`` (how many rows have one), ``problems``
    (one line per image or mask that is missing or differs from its recorded SHA-256),
    ``imported``, ``render.visibility.summary`` (``failures``: clear-air frames that do not
    show their horizon within 1 px of the label) and ``appearance``
    (``benchmark.appearance.sequence_appearance``; None while a file is wrong).

    Nothing is measured while a file is wrong. Measuring (``remeasure_images``, or a table
    without the picture columns) rewrites frames.parquet, under the sequence's lock; a check
    that only reads the stored columns takes no lock."""
    s = read_sequence(root)  # the rows sequence.json promises, unique, with labels that are numbers
    frames = s.frames
    images = int(frames["image"].notna().sum())
    # Every picture is checked against its recorded checksum before anything is read from it:
    # a deleted, replaced or truncated file is a fault of its own, whatever its stored columns say.
    problems = verify_files(s, "image")[1] + verify_files(s, "mask")[1]
    # A table from before a picture column existed (or before the step was measured in linear light,
    # which came with coded_offset_px) is measured anew, and so is one of a camera with glare whose
    # render did not give the check the sun (horizon_glare left empty: no frame could be glare-hidden).
    stored = all(c in frames for c in VISIBILITY_COLUMNS) and not frames["horizon_contrast"].isna().all()
    stored = stored and not (_has_glare(s) and frames["horizon_glare"].isna().all())
    if not problems and images and (remeasure_images or not stored):
        with open_sequence(root, "check") as s:  # the table as it is once the lock is held
            frames = remeasure(s, progress)
            write_frames(frames_path(s.root), frames)
    looks = None if problems else sequence_appearance(s)
    return {
        "images": images, "problems": problems, "imported": "truth" in s.meta, **visibility.summary(s, frames),
        "appearance": looks,
    }  # fmt: skip


def _has_glare(seq: Sequence) -> bool:
    """Does the sequence's camera spread the sun's light (``SensorSpec`` bloom or glare above 0)?"""
    sensor = (seq.meta.get("spec") or {}).get("rig", {}).get("sensor")
    return isinstance(sensor, dict) and SensorSpec.model_validate(sensor).spreads_sun
