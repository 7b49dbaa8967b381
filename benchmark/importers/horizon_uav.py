"""The Horizon-UAV layout (Indarto, github.com/NovelioPI/horizon-detection-for-uav, MIT) as a
sequence directory: real front-camera UAV frames with a hand-drawn sky mask and a horizon line.

The dataset's folder holds ``images/NAME.jpg``, ``label.csv`` and, optionally, the hand-drawn
masks ``masks/sky/NAME.png`` (white = sky) or ``masks/land/NAME.png`` (white = land); RGB or grey,
thresholded at half scale. ``label.csv`` has the header ``filename, slope, offset``: the horizon
``y = slope * x + offset * H`` in pixel indices (column ``x``, row ``y``, OpenCV's pixel centres;
the dataset fits it by least squares to the mask's boundary pixels), ``H`` the image height. An
optional ``has_horizon`` column (``true``/``false``, as other sets labelled in this layout write
it) marks frames without a horizon: they are imported without truth.

The masks become the sequence's ``masks/`` (255 sky, 0 ground), the truth where a scorer or the
appearance statistics read a mask; the line is the attitude truth. The set has no camera model and
no AHRS: each image size is one camera (``uav-WxH``) with square pixels, the principal point at the
centre and a nominal horizontal field of view (``--hfov-deg``), as for HLW; pixel-domain errors do
not depend on that choice, the angles do. Frames keep ``label.csv``'s order, one time step apart.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
from horizon_bench.benchmark.importers.common import (
    ImportInputError,
    SequenceWriter,
    frame_row,
    line_from_points,
    read_csv_table,
    sequence_meta,
)
from horizon_bench.benchmark.importers.frames import read_image_file
from horizon_bench.benchmark.importers.simulated_ahrs import SimulatedAhrs, clip_of_name, with_simulated_prior
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.camera import Camera

LABEL_COLUMNS = ("filename", "slope", "offset")
FLAGS = {"true": True, "1": True, "yes": True, "false": False, "0": False, "no": False}


def read_slope_labels(path: Path) -> pd.DataFrame:
    """``label.csv`` as columns filename, slope, offset (floats) and has_horizon (bool, True where
    the column is absent); one line naming the file, the row and the field for a bad value."""
    table = read_csv_table(path, "label file")
    table.columns = [str(c).strip().lower() for c in table.columns]
    missing = [c for c in LABEL_COLUMNS if c not in table.columns]
    if missing:
        raise ImportInputError(
            f"label file {path}: needs the columns {', '.join(LABEL_COLUMNS)} (has {', '.join(table.columns)})"
        )
    names = table["filename"].astype(str).str.strip()
    twice = names[names.duplicated()]
    if len(twice):
        raise ImportInputError(f"label file {path}: image {twice.iloc[0]!r} is labelled twice")
    flags = np.ones(len(table), bool)
    if "has_horizon" in table.columns:
        text = table["has_horizon"].astype(str).str.strip().str.lower()
        bad = ~text.isin(list(FLAGS))
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise ImportInputError(
                f"label file {path}: data row {k + 1} has has_horizon {table['has_horizon'].iloc[k]!r}; allowed:"
                " true or false"
            )
        flags = text.map(FLAGS).to_numpy(bool)
    out = pd.DataFrame({"filename": names, "has_horizon": flags})
    for col in ("slope", "offset"):
        values = pd.to_numeric(table[col], errors="coerce").to_numpy(float)
        bad = flags & ~np.isfinite(values)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise ImportInputError(
                f"label file {path}: data row {k + 1} ({names.iloc[k]}) has {col} {table[col].iloc[k]!r};"
                " a frame with a horizon needs a finite number"
            )
        out[col] = values
    if out.empty:
        raise ImportInputError(f"label file {path}: holds no labelled image")
    return out


def label_points(slope: float, offset: float, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """The label's line at the first and last pixel columns, OpenCV pixels (x right, y down)."""
    c = offset * height
    return np.array([0.0, c]), np.array([width - 1.0, slope * (width - 1.0) + c])


def _mask_source(root: Path) -> tuple[Path, bool] | None:
    """The mask folder and whether white in it is sky; None where the set has no masks."""
    for sub, white_is_sky in (("sky", True), ("land", False)):
        if (root / "masks" / sub).is_dir():
            return root / "masks" / sub, white_is_sky
    return None


def read_sky_mask(path: Path, white_is_sky: bool, size: tuple[int, int]) -> np.ndarray:
    """A hand-drawn mask as the project's sky mask (uint8, 255 sky, 0 ground) of ``size`` (w, h)."""
    raw = read_image_file(path)
    grey = raw if raw.ndim == 2 else raw[..., :3].max(axis=2)
    if (grey.shape[1], grey.shape[0]) != size:
        raise ImportInputError(
            f"{path}: the mask is {grey.shape[1]} x {grey.shape[0]} px, its image {size[0]} x {size[1]}"
        )
    white = grey >= (np.iinfo(grey.dtype).max + 1) // 2
    return np.where(white == white_is_sky, 255, 0).astype(np.uint8)


def import_horizon_uav(
    root: str | Path,
    out: str | Path,
    hfov_deg: float = 60.0,
    limit: int | None = None,
    simulated: SimulatedAhrs | None = None,
) -> Path:
    """Import the labelled images of a Horizon-UAV folder ``root`` (the first ``limit`` of
    ``label.csv``, or all), with ``simulated``'s prior drawn per clip (a file name without its
    trailing ``_N``); returns the sequence directory. Nothing is left at ``out`` on an error."""
    if not (math.isfinite(hfov_deg) and 0.0 < hfov_deg < 180.0):
        raise ImportInputError(f"--hfov-deg {hfov_deg:g}: must be a finite number between 0 and 180 (degrees)")
    r = Path(root)
    labels = read_slope_labels(r / "label.csv").iloc[:limit]
    masks = _mask_source(r)
    cals: dict[str, Calibration] = {}
    rows = []
    with SequenceWriter(out) as writer:
        for k, lab in enumerate(labels.itertuples(index=False)):
            path = r / "images" / lab.filename
            if not path.is_file():
                raise ImportInputError(f"{r / 'label.csv'}: labels {lab.filename!r}, which is not in {r / 'images'}")
            image = read_image_file(path)
            h, w = image.shape[:2]
            cam_name = f"uav-{w}x{h}"
            if cam_name not in cals:
                cals[cam_name] = Calibration(Camera.from_fov(w, h, hfov_deg), name=cam_name)
            cal = cals[cam_name]
            truth = None
            if lab.has_horizon:
                truth = line_from_points(cal, *label_points(lab.slope, lab.offset, w, h))
            row = frame_row(k, cam_name, float(k), "", cal, truth=truth)
            row["image"], row["image_sha256"] = writer.image(cam_name, k, image)
            row["mask_sha256"] = None
            if masks is not None:
                mask_path = masks[0] / f"{Path(lab.filename).stem}.png"
                if not mask_path.is_file():
                    raise ImportInputError(f"{masks[0]}: no mask {mask_path.name} for the image {lab.filename!r}")
                row["mask"], row["mask_sha256"] = writer.mask(cam_name, k, read_sky_mask(mask_path, masks[1], (w, h)))
            row["source_image"] = lab.filename
            rows.append(row)
        source = {
            "dataset": "Horizon-UAV layout",
            "root": str(r),
            "hfov_deg": hfov_deg,
            "masks": None if masks is None else str(masks[0]),
        }
        clips = [clip_of_name(Path(r["source_image"]).stem) for r in rows]
        frames, prior = with_simulated_prior(pd.DataFrame(rows), cals, simulated, clips)
        meta = sequence_meta("horizon-uav", cals, "dataset", source, len(rows), None, False, simulated_ahrs=prior)
        return writer.finish(frames, meta)
