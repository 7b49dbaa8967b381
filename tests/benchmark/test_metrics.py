import math
import shutil

import numpy as np
import pandas as pd
import pytest
from horizon_bench.benchmark.metrics import auc_hlw, mask_grid, score_detections, summarize
from horizon_bench.scenes.attitude import Attitude, camera_down
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import sky_mask
from horizon_bench.scenes.sequence import read_sequence


def _detections_from(frames: pd.DataFrame, d_roll=0.0, d_pitch=0.0) -> pd.DataFrame:
    """Detections equal to the truth line turned by d_roll and shifted in pitch (degrees)."""
    roll = np.radians(frames.gt_roll_deg + d_roll)
    pitch = np.radians(frames.gt_pitch_deg + d_pitch)
    return pd.DataFrame({
        "frame": frames.frame, "camera": frames.camera, "valid": True,
        "nx": np.sin(roll), "ny": np.cos(roll), "d": np.tan(pitch),
        "roll_deg": np.degrees(roll), "pitch_deg": np.degrees(pitch), "score": 1.0, "runtime_s": 1e-4,
    })  # fmt: skip


def test_perfect_detections_score_zero(analytic_sequence):
    seq = read_sequence(analytic_sequence)
    s = score_detections(seq, _detections_from(seq.frames))
    assert np.abs(s.roll_err_deg).max() < 1e-9 and np.abs(s.pitch_err_deg).max() < 1e-9
    assert s.hlw_error.max() < 1e-9 and np.abs(s.center_err_px).max() < 1e-6
    summary = summarize(s)
    assert summary["auc_hlw"] == pytest.approx(1.0)
    assert summary["success_0.5deg"] == 1.0 and summary["no_detection_rate"] == 0.0
    # The analytic images' true mask is the spherical conic, the line its TLS fit: a sliver.
    assert summary["mask_error_pct"] < 0.5


def test_errors_are_what_was_put_in(analytic_sequence):
    seq = read_sequence(analytic_sequence)
    s = score_detections(seq, _detections_from(seq.frames, d_roll=2.0, d_pitch=-1.0))
    np.testing.assert_allclose(s.roll_err_deg, 2.0, atol=1e-9)
    np.testing.assert_allclose(s.pitch_err_deg, -1.0, atol=1e-9)
    summary = summarize(s)
    assert summary["roll_mae_deg"] == pytest.approx(2.0) and summary["success_1deg"] == 0.0
    assert summary["success_2deg"] == 1.0 and summary["roll_jitter_deg"] == pytest.approx(0.0, abs=1e-9)


def test_mask_error_matches_a_full_resolution_count(analytic_sequence):
    seq = read_sequence(analytic_sequence)
    frames = seq.frames[seq.frames.camera == "cam0"].reset_index(drop=True)
    det = _detections_from(frames, d_roll=3.0, d_pitch=1.5)
    s = score_detections(seq, det)
    cam = seq.calibration("cam0").camera
    for i, row in frames.iterrows():
        g = camera_down(Attitude(row.yaw_deg, row.pitch_deg, row.roll_deg), seq.true_mount("cam0"))
        truth = sky_mask(cam, g, math.radians(row.dip_deg)) == 0
        rays = cam.pixel_rays()
        line = det.iloc[i]
        ground = line.nx * rays[..., 0] + line.ny * rays[..., 1] > line.d * rays[..., 2]
        full = 100.0 * (ground != truth).mean()
        got = s[(s.frame == row.frame) & (s.camera == "cam0")].mask_error_pct.iloc[0]
        assert got == pytest.approx(full, abs=0.15)  # every 4th pixel against every pixel


def test_auc_hlw():
    assert auc_hlw(np.zeros(10)) == 1.0
    assert auc_hlw(np.full(10, 0.3)) == 0.0
    assert auc_hlw(np.array([0.0, np.nan])) == 0.5  # a missed detection counts as a failure
    assert auc_hlw(np.array([0.125])) == pytest.approx(0.5)


def test_invalid_detections_count_as_missing(analytic_sequence, tmp_path):
    seq = read_sequence(shutil.copytree(analytic_sequence, tmp_path / "s"))
    det = _detections_from(seq.frames)
    det.loc[det.index[:3], "valid"] = False
    summary = summarize(score_detections(seq, det))
    assert summary["valid_frames"] == len(det) - 3 and summary["no_detection_rate"] == pytest.approx(3 / len(det))
    assert summary["auc_hlw"] == pytest.approx(1 - 3 / len(det))


def test_mask_grid_samples_pixel_centres():
    cam = Camera.from_fov(64, 48, 60.0)
    rays, vv, uu = mask_grid(cam, 4)
    assert len(rays) == 16 * 12 and uu.min() == 2 and vv.max() == 46


def _rho_by_hand(cam, nx, ny, d):
    """Distance (pixels) of the pixel origin from the line, from two of its points and a cross product."""
    p = np.array([d * nx, d * ny])
    q = p + np.array([ny, -nx])  # a second point along the line
    p, q = (np.array([x * cam.fx + cam.cx, y * cam.fy + cam.cy]) for x, y in (p, q))
    a = q - p
    return abs(a[0] * p[1] - a[1] * p[0]) / np.linalg.norm(a)


def test_public_errors_per_frame_and_their_summary(analytic_sequence, tmp_path):
    seq = read_sequence(shutil.copytree(analytic_sequence, tmp_path / "s"))
    perfect = score_detections(seq, _detections_from(seq.frames))
    assert perfect.angle_err_deg.max() < 1e-9 and perfect.hesse_err_px.max() < 1e-6
    det = _detections_from(seq.frames, d_roll=2.0, d_pitch=-1.0)
    det.loc[det.index[:2], "valid"] = False
    s = score_detections(seq, det)
    assert s.angle_err_deg.iloc[:2].isna().all() and s.hesse_err_px.iloc[:2].isna().all()
    for i in range(2, len(s)):
        cam = seq.calibration(s.camera[i]).camera
        row, gt = det.iloc[i], seq.frames.iloc[i]
        # Square pixels: a turn of the normal by 2 deg is a turn of the line by 2 deg in the image.
        assert cam.fx == cam.fy and s.angle_err_deg[i] == pytest.approx(2.0, abs=1e-9)
        want = abs(_rho_by_hand(cam, row.nx, row.ny, row.d) - _rho_by_hand(cam, gt.gt_nx, gt.gt_ny, gt.gt_d))
        assert s.hesse_err_px[i] == pytest.approx(want, rel=1e-9)
        assert s.hesse_err_share[i] == pytest.approx(want / cam.height, rel=1e-9)
    summary = summarize(s)
    ok = s.iloc[2:]
    assert summary["public_angle_mean_deg"] == pytest.approx(2.0) and summary["public_angle_median_deg"] == 2.0
    assert summary["public_hesse_mean_px"] == pytest.approx(ok.hesse_err_px.mean())
    passes = (ok.hesse_err_share < 0.05).sum()  # every angle error (2 deg) is below 5 deg
    assert summary["public_pass_rate"] == pytest.approx(passes / len(s))
