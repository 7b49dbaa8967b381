"""Frame sources: a video (read with OpenCV) or a folder of images, and the frames' times."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
from horizon_bench.benchmark.importers.common import ImportInputError, read_csv_table
from horizon_bench.core.errors import InvalidParameterError

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".pgm", ".ppm")


def open_video(path: str | Path) -> tuple[cv2.VideoCapture, float]:
    """An opened video and its frame rate (Hz, from the container; NaN when it gives none)."""
    p = Path(path)
    if not p.is_file():
        raise ImportInputError(f"{p}: no such video file")
    cap = cv2.VideoCapture(str(p))
    if not cap.isOpened():
        raise ImportInputError(f"{p}: cannot be read as a video (OpenCV could not open it)")
    fps = float(cap.get(cv2.CAP_PROP_FPS) or math.nan)
    return cap, fps if fps > 0 else math.nan


def video_frames(path: str | Path) -> tuple[float, Iterator[tuple[int, np.ndarray]]]:
    """The video's frame rate and an iterator of (index, BGR image); an unreadable video raises
    before the first frame is yielded."""
    cap, fps = open_video(path)
    ok, first = cap.read()
    if not ok or first is None:
        cap.release()
        raise ImportInputError(f"{path}: cannot be read as a video (no frame could be decoded)")

    def frames() -> Iterator[tuple[int, np.ndarray]]:
        try:
            yield 0, first
            k = 1
            while True:
                ok, img = cap.read()
                if not ok or img is None:
                    return
                yield k, img
                k += 1
        finally:
            cap.release()

    return fps, frames()


def folder_images(folder: str | Path) -> list[Path]:
    """The image files of a folder, sorted by name."""
    d = Path(folder)
    if not d.is_dir():
        raise ImportInputError(f"--images {d}: no such folder")
    files = sorted(f for f in d.iterdir() if f.is_file() and f.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise ImportInputError(f"--images {d}: holds no images ({', '.join(IMAGE_SUFFIXES)})")
    return files


def read_image_file(path: Path) -> np.ndarray:
    """An image as stored (8- or 16-bit, monochrome or colour), or a clear error."""
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise ImportInputError(f"{path}: cannot be read as an image")
    return img


def times_from_csv(path: str | Path, names: list[str]) -> np.ndarray:
    """Frame times (seconds) from a CSV with columns ``image`` (file name) and ``t_s`` (or ``time``, ``t``).

    Each image is listed once, and the times increase strictly in the images' (name) order.
    """
    p = Path(path)
    if not p.is_file():
        raise ImportInputError(f"--times {p}: no such file")
    table = read_csv_table(p, "--times")
    cols = {str(c).strip().lower(): c for c in table.columns}
    name_col = next((cols[c] for c in ("image", "name", "file") if c in cols), None)
    time_col = next((cols[c] for c in ("t_s", "time_s", "time", "t") if c in cols), None)
    if name_col is None or time_col is None:
        raise ImportInputError(f"--times {p}: needs columns image and t_s (has {', '.join(map(str, table.columns))})")
    listed = table[name_col].astype(str).str.strip()
    repeated = listed.duplicated(keep=False)
    if repeated.any():
        rows = [int(i) + 1 for i in np.flatnonzero(repeated & (listed == listed[repeated].iloc[0]))]
        raise ImportInputError(
            f"--times {p}: image {listed[repeated].iloc[0]!r} is listed twice (data rows {rows[0]} and {rows[1]});"
            " each image must have one time"
        )
    row_of = {n: k for k, n in enumerate(listed)}
    missing = [n for n in names if n not in row_of]
    if missing:
        raise ImportInputError(f"--times {p}: no time for {len(missing)} image(s), e.g. {missing[0]!r}")
    values = pd.to_numeric(table[time_col], errors="coerce").to_numpy(float)
    t = np.array([values[row_of[n]] for n in names], float)
    if not np.all(np.isfinite(t)):
        bad = names[int(np.flatnonzero(~np.isfinite(t))[0])]
        raise ImportInputError(
            f"--times {p}: the time of {bad!r} (data row {row_of[bad] + 1}) is missing or not a number"
        )
    step = np.diff(t)
    if np.any(step <= 0):
        i = int(np.flatnonzero(step <= 0)[0])
        a, b = names[i], names[i + 1]
        raise ImportInputError(
            f"--times {p}: times must increase strictly in the images' name order; {b!r} (data row {row_of[b] + 1},"
            f" {t[i + 1]:g} s) does not follow {a!r} (data row {row_of[a] + 1}, {t[i]:g} s)"
        )
    return t


def check_frame_rate(field: str, frame_rate_hz: float) -> float:
    """``frame_rate_hz`` (frames per second) if it is a finite number > 0, else one line naming ``field``."""
    if not (isinstance(frame_rate_hz, int | float) and math.isfinite(frame_rate_hz) and frame_rate_hz > 0):
        raise InvalidParameterError(field, frame_rate_hz, "must be a finite number > 0 (frames per second)")
    return float(frame_rate_hz)


def regular_times(count: int, frame_rate_hz: float, where: str) -> np.ndarray:
    """``count`` times at ``frame_rate_hz`` from 0 s."""
    return np.arange(count) / check_frame_rate(f"{where}: frame rate", frame_rate_hz)
