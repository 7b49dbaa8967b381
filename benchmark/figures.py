"""Figures shared by ``show`` and the leaderboard: a frame with its three horizons (the paper's
Figure 16) and error distributions per detector (its Figures 17-19)."""

from __future__ import annotations

import io
import json

import cv2
import horizon_bench.benchmark.plots  # noqa: F401  (Agg backend)
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.tables import detections_path, read_detections
from horizon_bench.detector.base import make_detector
from horizon_bench.detector.frames import detect_frames
from horizon_bench.detector.prior import ahrs_prior
from horizon_bench.detector.runner import read_image
from horizon_bench.scenes.attitude import Attitude, camera_down
from horizon_bench.scenes.horizon import true_horizon
from horizon_bench.scenes.horizon_curve import DistortedLine
from horizon_bench.scenes.lines import HorizonLine
from horizon_bench.scenes.sequence import Sequence

COLORS = {"truth": (255, 128, 0), "ahrs": (0, 0, 255), "detected": (255, 255, 0)}  # BGR: blue, red, cyan


def _draw(img: np.ndarray, pieces, color, thickness: int) -> None:
    for p in pieces:
        cv2.polylines(img, [np.round(p).astype(np.int32).reshape(-1, 1, 2)], False, color, thickness, cv2.LINE_AA)


def frame_figure(
    seq: Sequence, frame: int, camera: str, detector: str = "gradient-sampling"
) -> tuple[np.ndarray, bool]:
    """BGR image of a frame with the true (blue), AHRS (red) and detected (cyan) horizons, and
    whether there was a detection. The detection comes from SEQ/detections/DETECTOR.parquet when
    there, else it is computed now."""
    rows = seq.frames[(seq.frames.frame == frame) & (seq.frames.camera == camera)]
    if rows.empty:
        raise HorizonBenchError(f"{seq.root}: no frame {frame} for camera {camera}")
    row = rows.iloc[0]
    if pd.isna(row["image"]):
        raise HorizonBenchError(f"{seq.root}: frame {frame} has no image (labels-only sequence?)")
    cal = seq.calibration(camera)
    cam = cal.camera
    raw = read_image(seq, row["image"])
    scale = 255.0 / (65535.0 if raw.dtype == np.uint16 else 255.0)
    canvas = cv2.cvtColor(np.clip(raw * scale, 0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)
    thick = max(1, round(cam.width / 640))
    attitude = (row.yaw_deg, row.pitch_deg, row.roll_deg)
    if all(np.isfinite(attitude)):  # an imported frame without a hand label has no truth to draw
        g = camera_down(Attitude(*attitude), seq.true_mount(camera))
        dip = float(np.radians(row.get("dip_deg", 0.0) or 0.0))
        _draw(canvas, true_horizon(cam, g, dip).polyline_px, COLORS["truth"], thick)
    prior = ahrs_prior(cal, row.ahrs_yaw_deg, row.ahrs_pitch_deg, row.ahrs_roll_deg)
    if prior.valid:
        _draw(canvas, DistortedLine.from_line(cam, prior.line).polyline(), COLORS["ahrs"], thick)
    path = detections_path(seq.root, detector)
    if path.is_file():
        d = read_detections(path)
        d = d[(d.frame == frame) & (d.camera == camera)]
        if not (len(d) and d.iloc[0].valid):
            pieces = []
        elif "polyline_px" in d:
            pieces = [np.array(p) for p in json.loads(d.iloc[0].polyline_px)]
        else:  # a table from elsewhere, with the line only: draw its distorted image
            r = d.iloc[0]
            pieces = DistortedLine.from_line(cam, HorizonLine(float(r.nx), float(r.ny), float(r.d))).polyline()
    else:
        [(_, det)] = detect_frames(make_detector(detector), [row], lambda _: raw, {camera: cal})
        pieces = det.polyline_px if det.valid else []
    _draw(canvas, pieces, COLORS["detected"], max(1, thick - 1))
    return canvas, bool(pieces)


def png_bytes(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return buf.getvalue()


def error_distributions(scores: dict[str, pd.DataFrame], title: str) -> bytes:
    """Histograms of |roll|, |pitch| and mask errors per detector, means in the legend (PNG bytes)."""
    fig, ax = plt.subplots(1, 3, figsize=(14, 3.8), constrained_layout=True)
    panels = (("roll_err_deg", "roll error (deg)", 20.0), ("pitch_err_deg", "pitch error (deg)", 20.0),
              ("mask_error_pct", "mask error (% of pixels)", 30.0))  # fmt: skip
    for a, (col, label, top) in zip(ax, panels, strict=True):
        bins = np.linspace(0.0, top, 41)
        for name, s in scores.items():
            shown = s.visible & s.valid & (s.seen if "seen" in s else True)
            v = np.abs(s[shown][col].to_numpy(float))
            if v.size:
                a.hist(np.clip(v, 0, top), bins=bins, histtype="step", lw=1.4, label=f"{name}: {v.mean():.2f}")
        a.set(xlabel=label, ylabel="frames")
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=7, title="mean", title_fontsize=7)
        a.grid(alpha=0.3)
    fig.suptitle(title)
    return png_bytes(fig)
