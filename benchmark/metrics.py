"""Scores of detections against the truth of a sequence (docs/design.md "Ground truth" and "Metrics").

Per frame and camera: roll and pitch errors of the line (wrapped to (-180, 180]), the mask
error (share of pixels whose sky/ground class differs, in percent), the HLW-style edge error
(the larger vertical gap between the detected and true lines at the left and right image
borders, over the image height), the vertical error at the centre column in pixels, and the
attitude-domain errors (the detected horizon turned back into aircraft roll and pitch through
the calibrated mount, assuming a flat earth as a user would), and the public horizon
benchmark's angle and Hesse distance errors (``angle_err_deg``, ``hesse_err_px``,
``hesse_err_share``; ``benchmark.published_metrics``). Lines are compared in the ideal
(undistorted) image, where they are straight.

Beside the geometric truth, the visible skyline (the line fitted to the sky mask's skyline,
``scenes.skyline``, stored in frames.parquet by ``render.visibility``): ``skyline_roll_err_deg``
and ``skyline_pitch_err_deg`` against it, NaN where a sequence has none, and ``skyline_above``
where it stands above the geometric horizon (a distant ridge). A frame whose skyline dips below
the horizon (hidden) counts as not seen, scored apart as dense haze is.

The mask error is evaluated on every ``MASK_STEP``-th pixel in each direction (pixel centres),
against the renderer's mask when the sequence has one and the analytic truth otherwise.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd
from horizon_bench.benchmark.confusion import confusion
from horizon_bench.benchmark.kernels import mask_mismatch_truth
from horizon_bench.benchmark.published_metrics import (
    PUBLIC_COLUMNS,
    auc_published,
    public_line_errors,
    public_summary,
)
from horizon_bench.core.errors import SequenceError
from horizon_bench.core.files import sha256_bytes
from horizon_bench.core.images import decode_mask
from horizon_bench.render.visibility import shown, skyline_flags
from horizon_bench.scenes.attitude import world_down_in_camera, world_from_body
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import attitude_from_line, ground_masks_of_rays
from horizon_bench.scenes.lines import HorizonLine, ideal_row, wrap_deg
from horizon_bench.scenes.sequence import Sequence

MASK_STEP = 4
TRUTH_CHUNK = 64  # frames whose analytic truth is held at once (64 x 77k rays at 1280x960: 5 MB)
SUCCESS_DEG = (0.5, 1.0, 2.0)
HLW_MAX = 0.25


@functools.lru_cache(maxsize=16)
def mask_grid(camera: Camera, step: int = MASK_STEP) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit rays (N, 3) at every ``step``-th pixel centre, and their pixel rows and columns."""
    v = np.arange(step // 2, camera.height, step)
    u = np.arange(step // 2, camera.width, step)
    uu, vv = np.meshgrid(u, v)
    rays = camera.unproject(uu.ravel().astype(float), vv.ravel().astype(float))
    return np.ascontiguousarray(rays), vv.ravel(), uu.ravel()


def _truth_ground_from_masks(
    seq: Sequence, rows: pd.DataFrame, camera: Camera, masks: Mapping[str, bytes] | None
) -> np.ndarray:
    """Per row, the true class (ground) at the mask grid, from the renderer's masks, each checked
    against the SHA-256 frames.parquet records (``mask_sha256``) before it is used."""
    _, vv, uu = mask_grid(camera)
    size = (camera.width, camera.height)
    out = np.zeros((len(rows), len(vv)), dtype=np.bool_)
    recorded = rows["mask_sha256"] if "mask_sha256" in rows else [None] * len(rows)
    for i, (row, want) in enumerate(zip(rows.itertuples(index=False), recorded, strict=True)):
        sent = None if masks is None else masks.get(row.mask)
        data = checked_mask(seq.root, row.mask, want, f"frame {row.frame}, camera {row.camera}", sent)
        out[i] = ~decode_mask(data, str(seq.root / row.mask), size)[vv, uu]
    return out


def checked_mask(root: Path, rel: str, want: str | None, which: str, data: bytes | None = None) -> bytes:
    """The bytes of the mask ``root/rel`` (read here, or ``data`` as sent to a worker) after checking
    them against ``want``, the SHA-256 frames.parquet records for it (None: nothing recorded);
    a missing or different mask is one :class:`SequenceError` line naming ``which`` row."""
    path = Path(root) / rel
    if data is None:
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise SequenceError(f"{path}: the mask of {which} cannot be read ({exc.strerror or exc})") from None
    if isinstance(want, str) and sha256_bytes(data) != want:
        raise SequenceError(
            f"{path}: the mask of {which} differs from the SHA-256 frames.parquet records (replaced, truncated or"
            " corrupt); rerun  horizon-bench generate  on the sequence to render it again"
        )
    return data


def score_detections(seq: Sequence, detections: pd.DataFrame, masks: Mapping[str, bytes] | None = None) -> pd.DataFrame:
    """One row of errors per frame and camera (NaN where the detection is invalid). The sky masks
    are read from the sequence directory, or from ``masks`` (path in the sequence -> the file's
    bytes) on a machine without it."""
    f = seq.frames.merge(detections, on=["frame", "camera"], how="left", suffixes=("", "_det"))
    f["valid"] = f["valid"].fillna(False).astype(bool)
    out = pd.DataFrame({"frame": f.frame, "camera": f.camera, "visible": f.visible.astype(bool), "valid": f.valid})
    # Whether the picture shows the horizon (render.visibility): at the label, or at the skyline of
    # a ridge above it (then scored against both truths, apart); sequences without the check
    # (labels only, imported footage) count every visible horizon as seen.
    out["seen"] = shown(f)
    if "labelled" in f:  # imported footage: a frame without a label has no truth either way
        out["labelled"] = f["labelled"].fillna(True).astype(bool).to_numpy()
    out["skyline_above"] = skyline_flags(f)[0]
    out["roll_err_deg"] = np.where(f.valid, wrap_deg(f.roll_deg_det - f.gt_roll_deg), np.nan)
    out["pitch_err_deg"] = np.where(f.valid, f.pitch_deg_det - f.gt_pitch_deg, np.nan)
    sky_roll, sky_pitch = skyline_angles_deg(f)
    with np.errstate(invalid="ignore"):  # NaN where a frame has no skyline
        out["skyline_roll_err_deg"] = np.where(f.valid, wrap_deg(f.roll_deg_det.to_numpy(float) - sky_roll), np.nan)
        out["skyline_pitch_err_deg"] = np.where(f.valid, f.pitch_deg_det.to_numpy(float) - sky_pitch, np.nan)
    for col in ("hlw_error", "center_err_px", "mask_error_pct", "att_roll_err_deg", "att_pitch_err_deg"):
        out[col] = np.nan
    # The horizon benchmark's angle and Hesse distance errors (benchmark.published_metrics).
    public = public_line_errors(seq, f)
    for col in PUBLIC_COLUMNS:
        out[col] = public[col].to_numpy(float)
    for name in seq.camera_names:
        sel = (f.camera == name).to_numpy()
        if not sel.any():
            continue
        rows = f[sel]
        cal = seq.calibration(name)
        cam = cal.camera
        det = rows[["nx", "ny", "d"]].to_numpy(float)
        gt = rows[["gt_nx", "gt_ny", "gt_d"]].to_numpy(float)
        valid = rows.valid.to_numpy() & np.all(np.isfinite(det), axis=1)
        gaps = []
        for u in cam.bounds[:2]:
            gaps.append(np.abs(ideal_row(cam, *det.T, u) - ideal_row(cam, *gt.T, u)))
        hlw = np.maximum(*gaps) / cam.height
        centre = ideal_row(cam, *det.T, cam.cx) - ideal_row(cam, *gt.T, cam.cx)
        out.loc[sel, "hlw_error"] = np.where(valid, hlw, np.nan)
        out.loc[sel, "center_err_px"] = np.where(valid, centre, np.nan)
        rays, _, _ = mask_grid(cam)
        safe_det = np.where(np.isfinite(det), det, 0.0)
        if "mask" in rows and rows["mask"].notna().all():
            truth = _truth_ground_from_masks(seq, rows, cam, masks)
            share = mask_mismatch_truth(rays, safe_det, valid, truth)
        else:
            r_wb = world_from_body(*(np.radians(rows[c].to_numpy(float)) for c in ("yaw_deg", "pitch_deg", "roll_deg")))
            g = world_down_in_camera(r_wb, seq.true_mount(name).body_from_camera())
            dip = np.radians(rows.get("dip_deg", pd.Series(0.0, index=rows.index)).to_numpy(float))
            share = np.empty(len(rows))
            for s in range(0, len(rows), TRUTH_CHUNK):  # frames x rays of truth, a chunk at a time
                part = slice(s, s + TRUTH_CHUNK)
                truth = ground_masks_of_rays(rays, g[part], dip[part])
                share[part] = mask_mismatch_truth(rays, safe_det[part], valid[part], truth)
        out.loc[sel, "mask_error_pct"] = 100.0 * share
        pitch, roll = attitude_from_line(*safe_det.T, cal.mount.body_from_camera())
        out.loc[sel, "att_pitch_err_deg"] = np.where(valid, pitch - rows.pitch_deg.to_numpy(float), np.nan)
        out.loc[sel, "att_roll_err_deg"] = np.where(valid, wrap_deg(roll - rows.roll_deg.to_numpy(float)), np.nan)
    return out


def skyline_angles_deg(frames: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """Per row, roll and pitch (degrees, ``scenes.lines``) of the skyline's line ``skyline_nx``,
    ``skyline_ny``, ``skyline_d``; NaN where the row (or the table) has none."""
    cols = ("skyline_nx", "skyline_ny", "skyline_d")
    if not all(c in frames for c in cols):
        return np.full(len(frames), np.nan), np.full(len(frames), np.nan)
    lines = frames[list(cols)].to_numpy(float, na_value=np.nan)
    roll, pitch = np.full(len(frames), np.nan), np.full(len(frames), np.nan)
    for i, (nx, ny, d) in enumerate(lines):
        if np.isfinite([nx, ny, d]).all():
            line = HorizonLine(nx, ny, d)
            roll[i], pitch[i] = line.roll_deg, line.pitch_deg
    return roll, pitch


def auc_hlw(errors: np.ndarray, max_error: float = HLW_MAX) -> float:
    """Area under the cumulative HLW-error curve up to ``max_error``, normalized to [0, 1];
    frames without a detection count as errors beyond the range."""
    e = np.asarray(errors, float)
    if e.size == 0:
        return math.nan
    e = np.where(np.isfinite(e), e, np.inf)
    return float(np.mean(np.clip(1.0 - e / max_error, 0.0, 1.0)))


def _jitter(scores: pd.DataFrame, col: str) -> float:
    parts = []
    for _, g in scores.sort_values("frame").groupby("camera"):
        d = np.abs(np.diff(g[col].to_numpy(float)))
        parts.append(d[np.isfinite(d)])
    d = np.concatenate(parts) if parts else np.empty(0)
    return float(d.mean()) if d.size else math.nan


def summarize(scores: pd.DataFrame, seen: bool = True) -> dict:
    """Aggregates over the frames whose true horizon is inside the frame and, with ``seen``, shown
    by the picture (``seen=False``: those whose picture does not show it, such as dense haze;
    an annotator could not have labelled them either, so they are reported apart). The horizon
    benchmark's ``public_*`` keys (``published_metrics.public_summary``) cover the same frames;
    with ``seen``, the horizon / no horizon counts and rates (``benchmark.confusion``) cover all."""
    shown = scores["seen"].astype(bool) if "seen" in scores else pd.Series(True, index=scores.index)
    s = scores[scores.visible & (shown if seen else ~shown)]
    ok = s[s.valid]
    out: dict = {"frames": len(s), "valid_frames": len(ok)}
    if seen:
        out["unseen_frames"] = int((scores.visible & ~shown).sum())
    out["no_detection_rate"] = float(1.0 - len(ok) / len(s)) if len(s) else math.nan
    for col, key in (("roll_err_deg", "roll"), ("pitch_err_deg", "pitch"), ("att_roll_err_deg", "att_roll"),
                     ("att_pitch_err_deg", "att_pitch")):  # fmt: skip
        a = np.abs(ok[col].to_numpy(float))
        out[f"{key}_mae_deg"] = float(a.mean()) if a.size else math.nan
        if key in ("roll", "pitch"):
            out[f"{key}_median_deg"] = float(np.median(a)) if a.size else math.nan
            out[f"{key}_p95_deg"] = float(np.percentile(a, 95)) if a.size else math.nan
            out[f"{key}_max_deg"] = float(a.max()) if a.size else math.nan
            out[f"{key}_jitter_deg"] = _jitter(s, col)
    # Against the visible skyline, apart (frames whose sequence records one).
    out["skyline_above_frames"] = int(s["skyline_above"].astype(bool).sum()) if "skyline_above" in s else 0
    for col, key in (("skyline_roll_err_deg", "skyline_roll"), ("skyline_pitch_err_deg", "skyline_pitch")):
        a = np.abs(ok[col].to_numpy(float)) if col in ok else np.empty(0)
        a = a[np.isfinite(a)]
        out[f"{key}_mae_deg"] = float(a.mean()) if a.size else math.nan
    m = ok.mask_error_pct.to_numpy(float)
    out["mask_error_pct"] = float(m.mean()) if m.size else math.nan
    out["mask_error_median_pct"] = float(np.median(m)) if m.size else math.nan
    out["center_mae_px"] = float(np.abs(ok.center_err_px).mean()) if len(ok) else math.nan
    out["auc_hlw"] = auc_hlw(s.hlw_error.to_numpy(float))
    # The same errors by the published HLW evaluation procedure (see benchmark/published_metrics.py).
    out["auc_hlw_published"] = auc_published(s.hlw_error.to_numpy(float))
    worst = np.maximum(np.abs(s.roll_err_deg.to_numpy(float)), np.abs(s.pitch_err_deg.to_numpy(float)))
    worst = np.where(np.isfinite(worst), worst, np.inf)
    for t in SUCCESS_DEG:
        out[f"success_{t:g}deg"] = float(np.mean(worst <= t)) if len(s) else math.nan
    # The horizon benchmark's angle / Hesse errors and pass rate (a miss fails), over the same frames.
    out.update(public_summary(s))
    if seen:  # horizon / no horizon over every frame: the frames without a visible horizon are its negatives
        out.update(confusion(scores))
    return out
