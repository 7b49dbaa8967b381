"""KITTI-horizon (Kluger, Ackermann, Yang, Rosenhahn, ICRA 2020) drives as sequence directories.

The dataset as its authors' ``process_kitti_horizon_raw.py`` writes it: one pickle per frame,
``ROOT/DATE/DRIVE/%06d.pkl``, a dict with ``image`` (3 x H x W, RGB, 0-255, the KITTI frame padded
to a fixed size and scaled), ``horizon_p1`` and ``horizon_p2`` (the horizon at the left and right
borders of that image, homogeneous pixels with the image's edges at 0 and W), ``K`` (the rectified
camera matrix of the unpadded, unscaled frame), ``padding`` (left, right, top, bottom, pixels before
scaling), ``G`` (gravity in the camera frame) and, in later versions, ``scale``. The camera of the
stored image is ``K`` shifted by the padding and scaled; KITTI's rectified images have no
distortion. The labels come from the OXTS unit's attitude, so no separate AHRS prior is imported.

Pickles can run code when loaded: they are read with an unpickler that admits numpy arrays and
matrices only.
"""

from __future__ import annotations

import math
import pickle
from pathlib import Path

import numpy as np
import pandas as pd
from horizon_bench.benchmark.importers.common import (
    ImportInputError,
    SequenceWriter,
    frame_row,
    line_from_points,
    numeric_array,
    sequence_meta,
)
from horizon_bench.benchmark.importers.simulated_ahrs import SimulatedAhrs, with_simulated_prior
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.camera import Camera

FRAME_RATE_HZ = 10.0  # KITTI raw
DEFAULT_SCALE = 0.5  # process_kitti_horizon_raw.py's default --image_scale
_ALLOWED = {
    ("numpy.core.multiarray", "_reconstruct"), ("numpy._core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"), ("numpy._core.multiarray", "scalar"),
    ("numpy", "ndarray"), ("numpy", "dtype"), ("numpy", "matrix"),
    ("numpy.matrixlib.defmatrix", "matrix"), ("numpy.core.numeric", "_frombuffer"),
    ("numpy._core.numeric", "_frombuffer"),
}  # fmt: skip


class _NumpyOnly(pickle.Unpickler):
    def find_class(self, module: str, name: str):
        if (module, name) in _ALLOWED:
            return super().find_class(module, name)
        raise pickle.UnpicklingError(f"refusing to load {module}.{name}")


def read_frame(path: Path) -> dict:
    """One frame's pickle, checked for the keys the importer needs."""
    try:
        with path.open("rb") as fh:
            data = _NumpyOnly(fh).load()
    except (pickle.UnpicklingError, EOFError, AttributeError, ValueError, TypeError) as exc:
        raise ImportInputError(f"{path}: not a KITTI-horizon frame pickle ({exc})") from None
    need = ("image", "horizon_p1", "horizon_p2", "K", "padding")
    if not isinstance(data, dict) or any(k not in data for k in need):
        raise ImportInputError(f"{path}: a KITTI-horizon frame needs the keys {', '.join(need)}")
    return data


def _camera(data: dict, scale: float, path: Path) -> Camera:
    k = numeric_array(data["K"], str(path), "K", (3, 3))
    w1, _, h1, _ = numeric_array(data["padding"], str(path), "padding", 4)
    img = numeric_array(data["image"], str(path), "image", (None, None, None))
    if img.shape[0] not in (1, 3):
        raise ImportInputError(f"{path}: image must be 3 x H x W (or 1 x H x W), got shape {img.shape}")
    h, w = img.shape[1:]
    p1 = numeric_array(data["horizon_p1"], str(path), "horizon_p1", 3)
    # The left border point sits at x = (0 + left padding) * scale: a check on the scale.
    if w1 > 0 and p1[2] != 0 and abs(p1[0] / p1[2] - w1 * scale) > 1e-3 * max(1.0, w1 * scale):
        raise ImportInputError(
            f"{path}: horizon_p1 lies at x = {p1[0] / p1[2]:g}, not at the scaled left padding {w1 * scale:g};"
            f" the scale {scale:g} is wrong: give --scale"
        )
    try:
        return Camera(w, h, k[0, 0] * scale, k[1, 1] * scale, (k[0, 2] + 0.5 + w1) * scale - 0.5,
                      (k[1, 2] + 0.5 + h1) * scale - 0.5)  # fmt: skip
    except HorizonBenchError as exc:
        raise ImportInputError(f"{path}: K, padding and scale give no valid camera ({exc})") from None


def _to_uint8_bgr(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image, float)
    img = np.transpose(img, (1, 2, 0))
    if img.shape[2] == 1:
        return np.clip(np.rint(img[..., 0]), 0, 255).astype(np.uint8)
    return np.clip(np.rint(img[..., ::-1]), 0, 255).astype(np.uint8)  # RGB to OpenCV's BGR


def import_kitti_horizon(
    root: str | Path,
    date: str,
    drive: str,
    out: str | Path,
    scale: float | None = None,
    simulated: SimulatedAhrs | None = None,
) -> Path:
    """Import one drive (``ROOT/DATE/DRIVE/*.pkl``), with ``simulated``'s prior drawn over the drive as
    one clip; returns the sequence directory."""
    folder = Path(root) / date / drive
    files = sorted(folder.glob("*.pkl"))
    if not files:
        raise ImportInputError(f"{folder}: holds no frame pickles (expected ROOT/DATE/DRIVE/000000.pkl ...)")
    by_frame: dict[int, Path] = {}
    for f in files:
        if not (f.stem.isascii() and f.stem.isdigit()):
            raise ImportInputError(f"{folder}: frame file {f.name} is not named by its frame number")
        k = int(f.stem)
        if k in by_frame:  # 0.pkl and 000000.pkl: two files of one frame
            raise ImportInputError(
                f"{folder}: {by_frame[k].name} and {f.name} are both frame {k}; keep one file per frame"
            )
        by_frame[k] = f
    rows = []
    cal = None
    with SequenceWriter(out) as writer:
        for f in files:
            k = int(f.stem)
            data = read_frame(f)
            given = data.get("scale", scale if scale is not None else DEFAULT_SCALE)
            s = float(numeric_array(given, str(f), "scale", ()))
            if not (math.isfinite(s) and s > 0):
                raise ImportInputError(f"{f}: scale {s!r} is not allowed: must be > 0")
            camera = _camera(data, s, f)
            if cal is None:
                cal = Calibration(camera, name="cam2")
            elif camera != cal.camera:
                raise ImportInputError(f"{f}: its camera (K, padding, scale, size) differs from the first frame's")
            pts = []
            for key in ("horizon_p1", "horizon_p2"):
                p = numeric_array(data[key], str(f), key, 3)
                if p[2] == 0:
                    raise ImportInputError(f"{f}: {key} is a point at infinity (its third coordinate is 0)")
                pts.append(np.array([p[0] / p[2] - 0.5, p[1] / p[2] - 0.5]))  # edges at 0 -> OpenCV pixels
            line = line_from_points(cal, *pts)
            if line is None:
                raise ImportInputError(f"{f}: horizon_p1 and horizon_p2 coincide")
            row = frame_row(k, "cam2", k / FRAME_RATE_HZ, "", cal, truth=line)
            row["image"], row["image_sha256"] = writer.image("cam2", k, _to_uint8_bgr(data["image"]))
            rows.append(row)
        source = {"dataset": "KITTI-horizon", "root": str(root), "date": date, "drive": drive}
        clips = [f"{date}/{drive}"] * len(rows)
        frames, prior = with_simulated_prior(pd.DataFrame(rows), {"cam2": cal}, simulated, clips)
        meta = sequence_meta("kitti-horizon", {"cam2": cal}, "dataset", source, len(rows), FRAME_RATE_HZ, False, prior)
        return writer.finish(frames, meta)
