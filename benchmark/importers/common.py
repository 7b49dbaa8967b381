"""What every importer shares: the truth from two labelled image points, the frame rows, the
monochrome conversion and the atomic writing of a whole sequence directory.

A label is two points on the visible horizon in (distorted) image pixels. Two points carry no side,
and none of the formats read here says which side of its line is the ground: in all of them the
sky is above the horizon, so the ground is taken to lie below the line (towards larger image rows)
whichever point comes first; a label written right to left gives the same truth as one written left
to right. (A two-point label therefore cannot describe a view with the ground above the horizon.)
Both points are undistorted through the calibration, and the truth is the line through them in
undistorted normalized coordinates, exact for a straight (flat-earth) horizon. The "true attitude"
columns of a labelled frame hold the attitude whose flat-earth horizon is that line (yaw from the
AHRS, or 0), so the analytic mask and the attitude-domain errors of the scorer refer to the label.

The readers of the input files (:func:`read_text`, :func:`read_csv_table`, :func:`read_csv_rows`,
:func:`numeric_array`) are the one place where a file that is not text, not CSV or holds the wrong
kind of value becomes one line naming the file and the field, whatever the importer.
"""

from __future__ import annotations

import csv
import io
import math
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.files import current_umask, sha256_file
from horizon_bench.core.images import grey, write_png
from horizon_bench.core.tables import frames_path, write_frames
from horizon_bench.core.version import project_version
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.horizon import EARTH_RADIUS_M, attitude_from_line
from horizon_bench.scenes.lines import HorizonLine
from horizon_bench.scenes.sequence import FRAME_COLUMNS, SCHEMA, camera_entry, write_json

TRUTH_KINDS = ("hand-labelled", "dataset", "none")


class ImportInputError(HorizonBenchError):
    """Input to an importer that cannot be used: one line naming the file, the field and what is allowed."""


def read_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of the ``what`` file at ``path`` (a byte-order mark allowed), or one line saying
    that it is missing or not a text file."""
    p = Path(path)
    if not p.is_file():
        raise ImportInputError(f"{what} {p}: no such file")
    try:
        text = p.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ImportInputError(f"{what} {p}: not a UTF-8 text file (byte {exc.start} cannot be decoded)") from None
    except OSError as exc:
        raise ImportInputError(f"{what} {p}: cannot be read ({exc.strerror or exc})") from None
    if "\x00" in text:
        raise ImportInputError(f"{what} {p}: not a text file (it holds NUL bytes)")
    return text


def read_csv_table(path: str | Path, what: str, sep: str | None = ",") -> pd.DataFrame:
    """The ``what`` CSV at ``path`` with its header row (``sep=None``: the delimiter is guessed), or
    one line saying why it cannot be read; a file without a header is refused as empty."""
    p = Path(path)
    text = read_text(p, what)
    if not text.strip():
        raise ImportInputError(f"{what} {p}: the file is empty (it needs a header row and data rows)")
    try:
        return pd.read_csv(io.StringIO(text), sep=sep, engine="python" if sep is None else "c")
    except (pd.errors.ParserError, pd.errors.EmptyDataError, csv.Error, ValueError) as exc:
        raise ImportInputError(f"{what} {p}: not a readable CSV file ({str(exc).splitlines()[0]})") from None


def read_csv_rows(path: str | Path, what: str) -> list[list[str]]:
    """The non-empty rows of the ``what`` CSV at ``path``, each field stripped, or one line naming the file."""
    p = Path(path)
    try:
        rows = list(csv.reader(io.StringIO(read_text(p, what), newline="")))
    except csv.Error as exc:
        raise ImportInputError(f"{what} {p}: not a readable CSV file ({exc})") from None
    return [[c.strip() for c in r] for r in rows if r and any(c.strip() for c in r)]


def numeric_array(
    value: Any, where: str, field: str, shape: tuple[int | None, ...] | int | None = None, finite: bool = True
) -> np.ndarray:
    """``value`` as a float array, or one line naming ``where`` and ``field``.

    ``shape`` is the array's shape (``None`` on an axis: any length), or, as an int, the number of
    values, which are then returned flat; ``finite`` refuses NaN and infinities.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ImportInputError(f"{where}: {field} must hold numbers, got {type(value).__name__}") from None
    if isinstance(shape, int):
        if arr.size != shape:
            raise ImportInputError(f"{where}: {field} must hold {shape} numbers, got {arr.size}")
        arr = arr.ravel()
    elif shape is not None and (
        arr.ndim != len(shape) or any(n is not None and a != n for a, n in zip(arr.shape, shape, strict=True))
    ):
        want = " x ".join("N" if n is None else str(n) for n in shape) if shape else "a single number"
        raise ImportInputError(f"{where}: {field} must be {want}, got shape {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        raise ImportInputError(f"{where}: {field} must hold finite numbers, got NaN or infinity")
    return arr


def line_from_points(cal: Calibration, left_px, right_px) -> HorizonLine | None:
    """The horizon through two image points (pixels, distorted), in undistorted normalized
    coordinates, its normal pointing below the line (the ground side: positive y, whichever point
    comes first; for an exactly vertical line, to the right of the walk from ``left_px`` to
    ``right_px``); None if the points coincide or lie past the lens model's fold."""
    x, y = cal.camera.pixel_to_undistorted(
        np.array([left_px[0], right_px[0]], float), np.array([left_px[1], right_px[1]], float)
    )
    if not np.all(np.isfinite(x)) or not np.all(np.isfinite(y)):
        return None
    if x[1] < x[0]:  # a label written right to left: the sky is above the horizon in every format read
        x, y = x[::-1], y[::-1]
    dx, dy = float(x[1] - x[0]), float(y[1] - y[0])
    norm = math.hypot(dx, dy)
    if norm < 1e-12:
        return None
    nx, ny = -dy / norm, dx / norm  # the direction turned a quarter clockwise on screen (y down)
    return HorizonLine(nx, ny, nx * float(x[0]) + ny * float(y[0]))


def sky_fraction(cal: Calibration, line: HorizonLine) -> float:
    """Share of the image's pixels on the sky side of ``line``."""
    rays = cal.camera.pixel_rays()
    ground = line.nx * rays[..., 0] + line.ny * rays[..., 1] > line.d * rays[..., 2]
    return 1.0 - float(np.mean(ground))


def frame_row(
    frame: int,
    camera: str,
    t_s: float,
    image: str,
    cal: Calibration,
    ahrs_deg: tuple[float, float, float] = (math.nan, math.nan, math.nan),
    truth: HorizonLine | None = None,
    altitude_m: float = math.nan,
) -> dict[str, Any]:
    """One row of frames.parquet for an imported image (truth NaN and ``visible`` false without a label)."""
    yaw, pitch, roll = math.nan, math.nan, math.nan
    if truth is not None:
        p, r = attitude_from_line(truth.nx, truth.ny, truth.d, cal.mount.body_from_camera())
        yaw = ahrs_deg[0] if math.isfinite(ahrs_deg[0]) else 0.0
        pitch, roll = float(p), float(r)
    return {
        "frame": int(frame),
        "camera": camera,
        "t_s": float(t_s),
        "image": image,
        "mask": None,
        "yaw_deg": yaw,
        "pitch_deg": pitch,
        "roll_deg": roll,
        "ahrs_yaw_deg": float(ahrs_deg[0]),
        "ahrs_pitch_deg": float(ahrs_deg[1]),
        "ahrs_roll_deg": float(ahrs_deg[2]),
        "altitude_m": float(altitude_m),
        "visible": truth is not None,
        "gt_nx": truth.nx if truth else math.nan,
        "gt_ny": truth.ny if truth else math.nan,
        "gt_d": truth.d if truth else math.nan,
        "gt_roll_deg": truth.roll_deg if truth else math.nan,
        "gt_pitch_deg": truth.pitch_deg if truth else math.nan,
        "sky_fraction": sky_fraction(cal, truth) if truth else math.nan,
        "dip_deg": 0.0,
        "labelled": truth is not None,
    }


def to_mono(image: np.ndarray) -> np.ndarray:
    """A 2-D uint8 or uint16 image: colour (OpenCV's BGR order) becomes Rec. 709 luminance."""
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 4:
        img = img[..., :3]
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[..., 0]
    if img.ndim == 3:
        if img.dtype not in (np.uint8, np.uint16):
            raise ImportInputError(f"colour images must be 8- or 16-bit, got {img.dtype}")
        return grey(img[..., ::-1])
    if img.ndim != 2 or img.dtype not in (np.uint8, np.uint16):
        raise ImportInputError(f"images must be 8- or 16-bit, monochrome or colour; got {img.dtype} {img.shape}")
    return img


def sequence_meta(
    kind: str,
    cameras: dict[str, Calibration],
    truth: str,
    source: dict[str, Any],
    frames: int,
    frame_rate_hz: float | None,
    has_ahrs: bool,
    simulated_ahrs: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """sequence.json of an imported sequence: the keys of docs/design.md ("The sequence directory"),
    plus ``truth`` and ``source``; ``simulated_ahrs`` is the ``spec.ahrs`` entry of a prior drawn over
    the labels (:mod:`benchmark.importers.simulated_ahrs`)."""
    if truth not in TRUTH_KINDS:
        raise ValueError(f"truth must be one of {TRUTH_KINDS}")
    ours = project_version()
    return {
        "schema": SCHEMA,
        "seed": None,
        # No scene spec made these images; the spec says where they came from. "ahrs.tier" is read
        # by the leaderboard: "recorded" for a flight log, "none" where the source has no AHRS, a
        # named tier with "simulated": true for a prior drawn over the labels.
        "spec": {
            "imported": kind,
            "ahrs": simulated_ahrs or {"tier": "recorded" if has_ahrs else "none"},
            "source": source,
        },
        "renderer": {"name": f"import-{kind}", "version": ours},
        "cameras": {name: camera_entry(cal) for name, cal in cameras.items()},
        "world": {"earth": "flat", "radius_m": EARTH_RADIUS_M, "refraction": 0.0},
        "truth": truth,
        "frame_rate_hz": frame_rate_hz,
        "frames": frames,
    }


class SequenceWriter:
    """Writes a sequence directory into a hidden temporary folder beside ``out`` and renames it
    into place only when everything is written; any error removes the temporary folder, so no
    half-written sequence remains. ``out`` must not exist yet."""

    def __init__(self, out: str | Path) -> None:
        self.out = Path(out)
        if self.out.exists():
            raise ImportInputError(f"--out {self.out}: already exists; remove it or choose another directory")
        try:
            self.out.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:  # a plain file where a folder belongs, no permission
            raise ImportInputError(f"--out {self.out}: its folder cannot be made ({exc.strerror or exc})") from None
        self.tmp: Path | None = None

    def __enter__(self) -> SequenceWriter:
        try:
            tmp = Path(tempfile.mkdtemp(prefix=f".{self.out.name}.", suffix=".importing", dir=self.out.parent))
        except OSError as exc:
            raise ImportInputError(f"--out {self.out}: cannot be written ({exc.strerror or exc})") from None
        # mkdtemp makes it 0700; the sequence gets the mode of any made folder, as a generated one does.
        os.chmod(tmp, 0o777 & ~current_umask())
        self.tmp = tmp
        return self

    def image(self, camera: str, frame: int, image: np.ndarray) -> tuple[str, str]:
        """Write one frame as PNG (monochrome); returns its path relative to the sequence and SHA-256."""
        rel = f"images/{camera}/{frame:06d}.png"
        path = write_png(self.tmp / rel, to_mono(image))
        return rel, sha256_file(path)

    def mask(self, camera: str, frame: int, sky: np.ndarray) -> tuple[str, str]:
        """Write one frame's truth mask (uint8, 255 sky, 0 ground) as PNG; returns its path relative
        to the sequence and SHA-256, as the renderers record theirs."""
        if sky.dtype != np.uint8 or sky.ndim != 2:
            raise ValueError(f"a sky mask must be a 2-D uint8 array, got {sky.dtype} {sky.shape}")  # a bug
        rel = f"masks/{camera}/{frame:06d}.png"
        path = write_png(self.tmp / rel, sky)
        return rel, sha256_file(path)

    def finish(self, frames: pd.DataFrame, meta: dict[str, Any]) -> Path:
        """Write frames.parquet and sequence.json, then move the whole folder to ``out``."""
        missing = [c for c in FRAME_COLUMNS if c not in frames.columns]
        if missing:
            raise RuntimeError(f"frame table lacks {missing}")  # a bug, not bad input
        table = frames.sort_values(["frame", "camera"], kind="stable").reset_index(drop=True)
        for col in ("image", "mask", "image_sha256", "mask_sha256"):
            if col in table:
                table[col] = table[col].astype("string")
        write_frames(frames_path(self.tmp), table)
        write_json(self.tmp / "sequence.json", meta)
        if self.out.exists():
            raise ImportInputError(f"--out {self.out}: appeared while importing; nothing was written there")
        os.replace(self.tmp, self.out)
        self.tmp = None
        return self.out

    def __exit__(self, exc_type, exc, tb) -> None:
        if self.tmp is not None:
            shutil.rmtree(self.tmp, ignore_errors=True)


def stream_rows(
    writer: SequenceWriter,
    camera: str,
    items,
    row_for: Callable[[int, np.ndarray, str], dict[str, Any]],
) -> list[dict[str, Any]]:
    """Write each ``(frame, image)`` of ``items`` and collect ``row_for(frame, image, rel)`` with its checksum."""
    rows = []
    for frame, image in items:
        row = row_for(frame, image, "")
        rel, digest = writer.image(camera, frame, image)
        row["image"], row["image_sha256"] = rel, digest
        rows.append(row)
    return rows
