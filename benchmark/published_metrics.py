"""Scores computed the way the public horizon benchmarks publish them, beside the project's own.

- **HLW AUC, published procedure** (Workman, Zhai, Jacobs, *Horizon Lines in the Wild*, BMVC 2016;
  the same procedure is used by Kluger et al. for KITTI-horizon). Per image the horizon error is the
  larger vertical distance between the estimated and the true line at the left and right image
  borders, divided by the image height (``hlw_error`` of :mod:`benchmark.metrics`). The errors are
  sorted; the curve is the points ``(e_i, i / n)``; it is closed at the cut-off ``c = 0.25`` with the
  fraction ``(e_a f_a + e_b f_b) / (e_a + e_b)`` of the two errors ``e_a < c < e_b`` around it (1 when
  every error is below ``c``); the points with ``e <= c`` are integrated with trapezoids and the area
  is divided by ``c``. The curve does not start at ``(0, 0)``, and the trapezoids between the steps
  of the empirical CDF count half a step more than the CDF holds, so this number is higher than the
  exact area under the empirical CDF (``auc_hlw``, :func:`benchmark.metrics.auc_hlw`) by up to about
  ``1 / (2 n)``.
- **KITTI-horizon** (Kluger, Ackermann, Yang, Rosenhahn, *Temporally Consistent Horizon Lines*,
  ICRA 2020): the same horizon error and AUC (cut-off 0.25), its mean square (``MSE``), the average
  temporal variation of the signed error (``ATV``: the mean absolute frame-to-frame gradient,
  ``numpy.gradient``, of the signed error, the sign being that of the border with the larger gap)
  and the AUC of the angle between the true and estimated gravity directions, cut-off 5 deg.
- **SMD** (Prasad et al., Singapore Maritime Dataset; the horizon truth is a point of the horizon
  at the image's centre column and the line's normal): the position error, the vertical distance
  in pixels between the lines at the centre column ``u = (W - 1) / 2``, and the angle error, the
  difference of the lines' angles to the image rows in degrees, wrapped to (-90, 90] since a line
  has no direction. Reported as mean, standard deviation, median and 95th percentile of the
  absolute values.

- **Horizon benchmark (angle and Hesse distance)**: per frame, the angle between the estimated
  and the true line (``line_angle_error_deg``, in [0, 90] deg) and the difference of the two
  lines' distances from the top-left pixel in Hesse normal form (``hesse_distance_px``; that
  pixel's centre is the origin ``(0, 0)`` of the pixel convention), in pixels and as a share of
  the image height. A frame passes when the angle error is below ``PUBLIC_PASS_DEG`` and the
  Hesse error below ``PUBLIC_PASS_HEIGHT_SHARE`` of the height; the pass rate is taken over the
  frames whose horizon is visible and seen, a missing detection failing (``public_summary``).

Lines are compared in the ideal (undistorted) image, where they are straight; for the public
datasets, which have no distortion, that is the image itself. A missing detection counts as an
error beyond every cut-off (the published code has no notion of one; where it would be the upper
neighbour of the cut-off, the closing fraction is the one below, so a miss earns nothing).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.lines import ideal_row, wrap_deg

HLW_CUTOFF = 0.25
KITTI_ANGLE_CUTOFF_DEG = 5.0
# The horizon benchmark's pass: angle error and Hesse distance error both below these.
PUBLIC_PASS_DEG = 5.0
PUBLIC_PASS_HEIGHT_SHARE = 0.05


def auc_published(errors: np.ndarray, cutoff: float = HLW_CUTOFF) -> float:
    """AUC of the cumulative error curve by the published HLW procedure, in [0, 1].

    ``errors``: one non-negative error per image (HLW: fraction of the image height); NaN or inf
    marks a missed detection. NaN for an empty set.
    """
    e = np.asarray(errors, dtype=float).ravel()
    n = e.size
    if n == 0:
        return math.nan
    e = np.sort(np.where(np.isfinite(e), e, np.inf))
    frac = np.arange(1, n + 1) / n
    closing = 1.0
    # The pair straddling the cut-off strictly (at most one pair, the errors being sorted).
    below = e[:-1] < cutoff
    above = e[1:] > cutoff
    hits = np.flatnonzero(below & above)
    if hits.size:
        i = int(hits[0])
        lo, hi = e[i], e[i + 1]
        closing = frac[i] if not math.isfinite(hi) else (lo * frac[i] + hi * frac[i + 1]) / (lo + hi)
    keep = e <= cutoff
    x = np.append(e[keep], cutoff)
    y = np.append(frac[keep], closing if e[-1] >= cutoff else 1.0)
    if x.size < 2:
        return 0.0  # no error within the cut-off: the curve is empty
    return float(np.sum(np.diff(x) * (y[1:] + y[:-1])) / 2.0 / cutoff)


# -- lines in the ideal image -------------------------------------------------------------------


def row_at(camera: Camera, nx, ny, d, u) -> np.ndarray:
    """Row (ideal pixels) where the line ``n . (x, y) = d`` crosses column ``u``; NaN if it is vertical."""
    with np.errstate(divide="ignore", invalid="ignore"):
        v = ideal_row(camera, np.asarray(nx, float), np.asarray(ny, float), np.asarray(d, float), u)
    return np.where(np.isfinite(v), v, np.nan)


def angle_to_rows_deg(camera: Camera, nx, ny) -> np.ndarray:
    """Angle of the line to the image rows in the ideal image, degrees, counter-clockwise as seen on screen."""
    m = camera.normal_to_pixels(np.stack(np.broadcast_arrays(np.asarray(nx, float), np.asarray(ny, float)), -1))
    return np.degrees(np.arctan2(m[..., 0], m[..., 1]))


def smd_errors(camera: Camera, det: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """SMD position error (pixels, at the centre column) and angle error (deg, in (-90, 90]).

    ``det`` and ``truth``: (F, 3) arrays of nx, ny, d; NaN rows give NaN errors.
    """
    u = (camera.width - 1) / 2.0
    pos = row_at(camera, *det.T, u) - row_at(camera, *truth.T, u)
    return pos, line_angle_diff_deg(camera, det, truth)


def line_angle_diff_deg(camera: Camera, det: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Signed angle from the true to the detected line in the ideal image, degrees in (-90, 90]
    (lines have no direction: 180 deg apart is no difference). ``det``, ``truth``: (F, 3) nx, ny, d."""
    a = angle_to_rows_deg(camera, det[:, 0], det[:, 1]) - angle_to_rows_deg(camera, truth[:, 0], truth[:, 1])
    return np.asarray(wrap_deg(2.0 * a) / 2.0, float)


def line_angle_error_deg(camera: Camera, det: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """The angle between the detected and the true line in the ideal image, degrees in [0, 90]; NaN rows give NaN."""
    return np.abs(line_angle_diff_deg(camera, det, truth))


def hesse_distance_px(camera: Camera, lines: np.ndarray) -> np.ndarray:
    """Distance (ideal pixels, >= 0) of each line ``n . (x, y) = d`` ((F, 3) nx, ny, d) from the centre
    of the top-left pixel, the origin of the pixel convention: the ``rho`` of its Hesse normal form."""
    a = np.asarray(lines, float)
    with np.errstate(invalid="ignore", divide="ignore"):  # a detector's normal need not be a unit vector
        a = a / np.linalg.norm(a[:, :2], axis=1, keepdims=True)
    normal = camera.normal_to_pixels(a[:, :2])
    foot = camera.normalized_to_pixels(a[:, 2:3] * a[:, :2])  # d n lies on the line, n being a unit vector
    return np.abs(np.sum(normal * foot, axis=-1))


def hesse_error_px(camera: Camera, det: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """``|rho_det - rho_true|``, the difference of the lines' Hesse distances (:func:`hesse_distance_px`), pixels."""
    return np.abs(hesse_distance_px(camera, det) - hesse_distance_px(camera, truth))


def public_pass(angle_err_deg, hesse_err_share) -> np.ndarray:
    """Whether each frame passes the horizon benchmark: angle error (deg) below ``PUBLIC_PASS_DEG`` and Hesse
    error (share of the image height) below ``PUBLIC_PASS_HEIGHT_SHARE``; a NaN (no detection) fails."""
    a = np.asarray(angle_err_deg, float)
    h = np.asarray(hesse_err_share, float)
    with np.errstate(invalid="ignore"):
        return (a < PUBLIC_PASS_DEG) & (h < PUBLIC_PASS_HEIGHT_SHARE)


PUBLIC_COLUMNS = ("angle_err_deg", "hesse_err_px", "hesse_err_share")


def public_line_errors(seq, frames: pd.DataFrame) -> pd.DataFrame:
    """Per row of ``frames`` (frames.parquet merged with a detection table: ``camera``, ``valid``,
    ``nx``, ``ny``, ``d``, ``gt_nx``, ``gt_ny``, ``gt_d``), the horizon benchmark's errors
    (:data:`PUBLIC_COLUMNS`: angle deg, Hesse distance px and share of the image height), with the
    index of ``frames``; NaN where the detection is not valid."""
    out = pd.DataFrame(np.nan, index=frames.index, columns=list(PUBLIC_COLUMNS))
    valid = frames["valid"].fillna(False).astype(bool).to_numpy()
    for name in pd.unique(frames["camera"]):
        sel = (frames["camera"] == name).to_numpy() & valid
        if not sel.any():
            continue
        cam = seq.calibration(str(name)).camera
        det = frames.loc[sel, ["nx", "ny", "d"]].to_numpy(float)
        truth = frames.loc[sel, ["gt_nx", "gt_ny", "gt_d"]].to_numpy(float)
        hesse = hesse_error_px(cam, det, truth)
        out.loc[sel, "angle_err_deg"] = line_angle_error_deg(cam, det, truth)
        out.loc[sel, "hesse_err_px"] = hesse
        out.loc[sel, "hesse_err_share"] = hesse / cam.height
    return out


def public_summary(scores: pd.DataFrame) -> dict[str, float]:
    """The horizon benchmark's aggregates of a score table (columns :data:`PUBLIC_COLUMNS`, ``valid``):
    ``public_angle_mean_deg``, ``public_angle_median_deg``, ``public_hesse_mean_px``,
    ``public_hesse_mean_share`` over the valid rows, and ``public_pass_rate`` over all rows (a row
    not valid fails). The caller selects the rows (the visible and seen frames); a table scored
    before these columns existed gives NaN."""
    if not set(PUBLIC_COLUMNS) <= set(scores.columns):
        keys = ("angle_mean_deg", "angle_median_deg", "hesse_mean_px", "hesse_mean_share", "pass_rate")
        return {f"public_{k}": math.nan for k in keys}
    ok = scores[scores["valid"].astype(bool)]
    angle = ok["angle_err_deg"].to_numpy(float)
    hesse = ok["hesse_err_px"].to_numpy(float)
    share = ok["hesse_err_share"].to_numpy(float)
    passed = public_pass(scores["angle_err_deg"].to_numpy(float), scores["hesse_err_share"].to_numpy(float))
    passed &= scores["valid"].astype(bool).to_numpy()
    return {
        "public_angle_mean_deg": float(angle.mean()) if angle.size else math.nan,
        "public_angle_median_deg": float(np.median(angle)) if angle.size else math.nan,
        "public_hesse_mean_px": float(hesse.mean()) if hesse.size else math.nan,
        "public_hesse_mean_share": float(share.mean()) if share.size else math.nan,
        "public_pass_rate": float(passed.mean()) if len(scores) else math.nan,
    }


def signed_border_error(camera: Camera, det: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """The HLW/KITTI horizon error with a sign: the gap (detected minus true row) at the border
    where it is larger, over the image height. Its absolute value is ``hlw_error``."""
    gaps = [row_at(camera, *det.T, u) - row_at(camera, *truth.T, u) for u in camera.bounds[:2]]
    left, right = gaps
    return np.where(np.abs(left) >= np.abs(right), left, right) / camera.height


def gravity_angle_deg(det: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Angle between the gravity directions the two lines imply, degrees.

    The flat-earth horizon ``n . (x, y) = d`` is ``g_x x + g_y y + g_z = 0`` with ``g ~ (nx, ny, -d)``.
    """

    def unit(a: np.ndarray) -> np.ndarray:
        g = np.stack([a[:, 0], a[:, 1], -a[:, 2]], -1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return g / np.linalg.norm(g, axis=-1, keepdims=True)

    c = np.abs(np.sum(unit(det) * unit(truth), axis=-1))
    return np.degrees(np.arccos(np.clip(c, 0.0, 1.0)))


def _stats(prefix: str, values: np.ndarray) -> dict[str, float]:
    a = np.abs(values[np.isfinite(values)])
    if not a.size:
        return {f"{prefix}_{k}": math.nan for k in ("mean", "std", "median", "p95")}
    return {
        f"{prefix}_mean": float(a.mean()),
        f"{prefix}_std": float(a.std()),
        f"{prefix}_median": float(np.median(a)),
        f"{prefix}_p95": float(np.percentile(a, 95)),
    }


def published_scores(seq, detections: pd.DataFrame) -> dict:
    """The published scores of one detection table over the frames with a visible true horizon.

    Keys: ``auc_hlw_published`` (the HLW procedure), ``kitti_auc``, ``kitti_mse``, ``kitti_atv``,
    ``kitti_angle_auc``, and ``smd_position_px_*`` / ``smd_angle_deg_*`` (mean, std, median, p95).
    """
    f = seq.frames.merge(detections, on=["frame", "camera"], how="left", suffixes=("", "_det"))
    f = f[f.visible.astype(bool)].sort_values(["camera", "frame"], kind="stable")
    parts = {"signed": [], "angle": [], "pos": [], "smd_angle": [], "atv": []}
    for name, rows in f.groupby("camera", sort=True):
        cam = seq.calibration(str(name)).camera
        valid = rows.valid.fillna(False).astype(bool).to_numpy()
        det = np.where(valid[:, None], rows[["nx", "ny", "d"]].to_numpy(float), np.nan)
        truth = rows[["gt_nx", "gt_ny", "gt_d"]].to_numpy(float)
        signed = signed_border_error(cam, det, truth)
        parts["signed"].append(signed)
        parts["angle"].append(gravity_angle_deg(det, truth))
        pos, ang = smd_errors(cam, det, truth)
        parts["pos"].append(pos)
        parts["smd_angle"].append(ang)
        ok = signed[np.isfinite(signed)]
        if ok.size >= 2:
            parts["atv"].append(np.abs(np.gradient(ok)))
    cat = {k: np.concatenate(v) if v else np.empty(0) for k, v in parts.items()}
    err = np.abs(cat["signed"])
    finite = err[np.isfinite(err)]
    out = {
        "auc_hlw_published": auc_published(err),
        "kitti_auc": auc_published(err),
        "kitti_mse": float(np.mean(finite**2)) if finite.size else math.nan,
        "kitti_atv": float(cat["atv"].mean()) if cat["atv"].size else math.nan,
        "kitti_angle_auc": auc_published(cat["angle"], KITTI_ANGLE_CUTOFF_DEG),
    }
    out.update(_stats("smd_position_px", cat["pos"]))
    out.update(_stats("smd_angle_deg", cat["smd_angle"]))
    return out
