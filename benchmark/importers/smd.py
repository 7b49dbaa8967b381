"""Singapore Maritime Dataset (Prasad et al.) videos with their horizon truth as sequence directories.

Each video ``NAME.avi`` has ``NAME_HorizonGT.mat`` holding ``structXML``, one struct per frame with
``X`` and ``Y`` (a point of the horizon at the image's centre column, MATLAB pixels: the first pixel
is 1) and ``Nx``, ``Ny`` (the line's normal), i.e. ``Nx (u - X) + Ny (v - Y) = 0``. Frames whose
entry is missing or not finite are imported without truth, as are frames past the end of the truth;
a truth longer than the video is refused. SMD gives no camera model and no AHRS: the camera is a
pinhole with square pixels, centred, of a nominal field of view (``--hfov-deg``); the SMD errors
(position at the centre column, angle) do not depend on it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import scipy.io
from horizon_bench.benchmark.importers.common import (
    ImportInputError,
    SequenceWriter,
    frame_row,
    line_from_points,
    numeric_array,
    sequence_meta,
)
from horizon_bench.benchmark.importers.frames import video_frames
from horizon_bench.benchmark.importers.simulated_ahrs import SimulatedAhrs, with_simulated_prior
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.camera import Camera

FIELDS = ("X", "Y", "Nx", "Ny")


def read_horizon_gt(path: str | Path) -> np.ndarray:
    """(N, 4) array of X, Y, Nx, Ny per frame (NaN where an entry is empty)."""
    p = Path(path)
    if not p.is_file():
        raise ImportInputError(f"{p}: no such horizon truth file")
    try:
        mat = scipy.io.loadmat(str(p), squeeze_me=True, struct_as_record=False)
    except (ValueError, OSError, NotImplementedError) as exc:
        raise ImportInputError(f"{p}: not a readable MATLAB file ({exc})") from None
    if "structXML" not in mat:
        keys = ", ".join(k for k in mat if not k.startswith("__"))
        raise ImportInputError(f"{p}: has no variable 'structXML' (has {keys or 'none'}); is it an SMD HorizonGT file?")
    entries = np.atleast_1d(mat["structXML"])
    out = np.full((len(entries), 4), np.nan)
    for i, e in enumerate(entries):
        if not all(hasattr(e, f) for f in FIELDS):
            raise ImportInputError(f"{p}: structXML({i + 1}) lacks one of the fields {', '.join(FIELDS)}")
        for j, f in enumerate(FIELDS):
            v = numeric_array(getattr(e, f), str(p), f"structXML({i + 1}).{f}", finite=False).ravel()
            out[i, j] = v[0] if v.size else np.nan
    return out


def _points(x: float, y: float, nx: float, ny: float, width: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Two points of the line in OpenCV pixels, left one first (the sea lies below the horizon)."""
    if not all(math.isfinite(v) for v in (x, y, nx, ny)) or math.hypot(nx, ny) == 0.0:
        return None
    p = np.array([x - 1.0, y - 1.0])  # MATLAB's first pixel is 1
    direction = np.array([ny, -nx]) / math.hypot(nx, ny)
    a, b = p - 0.25 * width * direction, p + 0.25 * width * direction
    return (a, b) if a[0] <= b[0] else (b, a)


def import_smd(
    video: str | Path, gt: str | Path, out: str | Path, hfov_deg: float = 60.0, simulated: SimulatedAhrs | None = None
) -> Path:
    """Import one SMD video and its horizon truth, with ``simulated``'s prior drawn over the video as
    one clip; returns the sequence directory."""
    truth = read_horizon_gt(gt)
    fps, frames = video_frames(video)
    rate = fps if math.isfinite(fps) else 30.0  # SMD videos are 30 fps; some containers omit it
    rows = []
    cal = None
    with SequenceWriter(out) as writer:
        for k, image in frames:
            h, w = image.shape[:2]
            if cal is None:
                cal = Calibration(Camera.from_fov(w, h, hfov_deg), name="cam0")
            line = None
            if k < len(truth):
                pts = _points(*truth[k], w)
                line = line_from_points(cal, *pts) if pts else None
            row = frame_row(k, "cam0", k / rate, "", cal, truth=line)
            row["image"], row["image_sha256"] = writer.image("cam0", k, image)
            rows.append(row)
        if len(truth) > len(rows):
            raise ImportInputError(
                f"{gt}: holds the horizon of {len(truth)} frames, the video {video} has {len(rows)};"
                " are they the same recording?"
            )
        source = {"dataset": "SMD", "video": str(video), "horizon_gt": str(gt), "hfov_deg": hfov_deg}
        clips = [Path(video).stem] * len(rows)
        frames, prior = with_simulated_prior(pd.DataFrame(rows), {"cam0": cal}, simulated, clips)
        meta = sequence_meta("smd", {"cam0": cal}, "dataset", source, len(rows), rate, False, simulated_ahrs=prior)
        return writer.finish(frames, meta)
