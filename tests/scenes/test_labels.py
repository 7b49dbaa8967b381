import hashlib
import math

import cv2
import numpy as np
import pandas as pd
import pytest
from horizon_bench.scenes import ahrs_model
from horizon_bench.scenes.attitude import Attitude, camera_down
from horizon_bench.scenes.horizon import flat_horizon_line
from horizon_bench.scenes.labels import make_labels
from horizon_bench.scenes.lines import wrap_deg
from horizon_bench.scenes.sequence import FRAME_COLUMNS
from horizon_bench.scenes.spec import load_spec, with_overrides
from scipy.spatial.transform import Rotation


def _small(name="paper-plains", **kw):
    return with_overrides(load_spec(name), frames=kw.pop("frames", 24), resolution=kw.pop("resolution", (80, 60)), **kw)


def _digest(frames: pd.DataFrame) -> str:
    return hashlib.sha256(pd.util.hash_pandas_object(frames, index=True).values.tobytes()).hexdigest()


def test_same_seed_same_table_other_seed_other_table():
    a = make_labels(_small()).frames
    b = make_labels(_small()).frames
    c = make_labels(_small(seed=7)).frames
    assert _digest(a) == _digest(b)
    assert _digest(a) != _digest(c)


def test_columns_and_paths():
    f = make_labels(_small()).frames
    assert set(FRAME_COLUMNS) <= set(f.columns)
    assert len(f) == 24 * 2 and list(f.camera.unique()) == ["cam0", "cam1"]
    assert f["image"].isna().all() and f["mask"].isna().all()
    np.testing.assert_allclose(f.t_s.unique(), np.arange(24) / 8.0)


# Camera x, y, z (OpenCV) in body axes (x forward, y right wing, z down), written out by hand.
BODY_FROM_CAMERA = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
# OpenCV never meets an eps of 1e-15 and runs every iteration; by 20 its points stop changing.
CONVERGED = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-15)


def _ypr(yaw_deg: float, pitch_deg: float, roll_deg: float) -> np.ndarray:
    return Rotation.from_euler("ZYX", [yaw_deg, pitch_deg, roll_deg], degrees=True).as_matrix()


def _undistorted(cam, u, v) -> np.ndarray:
    """Pixels to undistorted normalized coordinates with OpenCV (iterated to convergence)."""
    pts = np.stack(np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float)), -1).reshape(-1, 1, 2)
    dist = np.array([cam.k1, cam.k2, 0.0, 0.0])
    return cv2.undistortPointsIter(pts, cam.matrix, dist, None, None, CONVERGED).reshape(-1, 2)


def _hits_the_sphere(xy: np.ndarray, r_wc: np.ndarray, altitude: float, radius: float) -> np.ndarray:
    """Does the ray through undistorted normalized (x, y) meet a sphere of ``radius`` whose top
    lies ``altitude`` straight below the camera? Ray-sphere intersection, in the world frame."""
    rays = np.concatenate([xy, np.ones((len(xy), 1))], -1) @ r_wc.T
    dz = rays[:, 2] / np.linalg.norm(rays, axis=1)  # cosine to world down (NED: z down)
    centre = radius + altitude
    return (dz > 0) & (centre**2 * (1.0 - dz**2) <= radius**2)


def _tls(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Total-least-squares line of points evenly spaced along their length (numpy SVD)."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
    q = np.linspace(0.0, s[-1], 4000)
    even = np.stack([np.interp(q, s, points[:, 0]), np.interp(q, s, points[:, 1])], -1)
    c = even.mean(0)
    n = np.linalg.svd(even - c, full_matrices=False)[2][-1]
    return n, float(n @ c)


def test_truth_uses_the_true_mount_and_sky_fraction_the_true_mask():
    # The truth, derived here independently of scenes.horizon: the true mount is the calibrated
    # one turned by the tier's misalignment (scipy rotations); a pixel is ground when its ray
    # (undistorted by OpenCV) meets the spherical earth; the horizon curve is found column by
    # column by bisection between sky and ground, and its line is its TLS fit.
    spec = with_overrides(load_spec("hills"), frames=6, resolution=(64, 48))
    labels = make_labels(spec)
    mis = ahrs_model.TIERS[spec.ahrs.tier].misalignment
    radius = spec.world.radius_m
    assert spec.world.earth == "spherical" and spec.world.refraction == 0.0
    for row in labels.frames.itertuples():
        cal = labels.rig[row.camera]
        cam = cal.camera
        r_bc = (
            _ypr(mis.yaw_deg, mis.pitch_deg, mis.roll_deg)
            @ _ypr(cal.mount.yaw_deg, cal.mount.pitch_deg, cal.mount.roll_deg)
            @ BODY_FROM_CAMERA
        )
        r_wc = _ypr(row.yaw_deg, row.pitch_deg, row.roll_deg) @ r_bc

        def ground(u, v, r_wc=r_wc, cam=cam, row=row):
            return _hits_the_sphere(_undistorted(cam, u, v), r_wc, row.altitude_m, radius)

        vv, uu = np.mgrid[0 : cam.height, 0 : cam.width]
        sky = 1.0 - ground(uu.ravel(), vv.ravel()).mean()
        assert row.sky_fraction == pytest.approx(sky, abs=0.5 / (cam.width * cam.height))  # the same pixels
        u = np.linspace(-0.5, cam.width - 0.5, 801)
        top, bottom = ground(u, -0.5), ground(u, cam.height - 0.5)
        cross = top != bottom
        assert row.visible == bool(cross.any())
        u = u[cross]
        lo, hi = np.full(len(u), -0.5), np.full(len(u), cam.height - 0.5)
        lo_ground = top[cross]
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            same = ground(u, mid) == lo_ground
            lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
        curve = _undistorted(cam, u, 0.5 * (lo + hi))
        n, d = _tls(curve)
        probe = curve.mean(0) + 0.05 * n
        if not _hits_the_sphere(probe[None], r_wc, row.altitude_m, radius)[0]:
            n, d = -n, -d
        assert row.gt_roll_deg == pytest.approx(math.degrees(math.atan2(n[0], n[1])), abs=1e-6)
        assert row.gt_pitch_deg == pytest.approx(math.degrees(math.atan(d)), abs=1e-6)
        true_mount = labels.true_mounts[row.camera]
        np.testing.assert_allclose(
            _ypr(true_mount.yaw_deg, true_mount.pitch_deg, true_mount.roll_deg) @ BODY_FROM_CAMERA, r_bc, atol=1e-12
        )
        assert true_mount != cal.mount  # the tier's misalignment


@pytest.mark.slow
def test_paper_like_tier_reproduces_the_papers_ahrs_horizon_error():
    # The AHRS-only horizon of paper-plains errs by about 4.01 deg in roll and 6.75 deg in pitch,
    # as the paper measured on real flights (tiny images: line errors do not depend on pixels).
    spec = with_overrides(load_spec("paper-plains"), resolution=(32, 24))
    labels = make_labels(spec)
    f = labels.frames
    prior = [
        flat_horizon_line(
            camera_down(Attitude(r.ahrs_yaw_deg, r.ahrs_pitch_deg, r.ahrs_roll_deg), labels.rig[r.camera].mount)
        )
        for r in f.itertuples()
    ]
    roll_err = np.abs(wrap_deg(np.array([p.roll_deg for p in prior]) - f.gt_roll_deg))[f.visible]
    pitch_err = np.abs(wrap_deg(np.array([p.pitch_deg for p in prior]) - f.gt_pitch_deg))[f.visible]
    assert roll_err.mean() == pytest.approx(4.01, abs=0.3)
    assert pitch_err.mean() == pytest.approx(6.75, abs=0.3)
