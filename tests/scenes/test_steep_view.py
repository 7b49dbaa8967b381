"""The steep-view preset: frames with and without a horizon, from the labels alone (no render).

Whether the horizon is in view is computed here afresh: the image border's rays (undistorted by
OpenCV, rotated with scipy) against the horizon's dip below the horizontal. A horizon cone around
world down cannot close inside a 60 deg image, so it lies in the frame exactly when the border
holds both ground and sky rays.
"""

import math

import cv2
import numpy as np
import pytest
from horizon_bench.scenes.labels import make_labels
from horizon_bench.scenes.spec import load_spec
from scipy.spatial.transform import Rotation

# The designed band of frame-camera pairs without a horizon (issue #22: 30-60 %).
NO_HORIZON_BAND = (0.30, 0.60)
# The small render of the preset (`generate --frames 12`) must hold both kinds for each camera.
SMALL_FRAMES = 12
# Camera x, y, z (OpenCV) in body axes (x forward, y right wing, z down), written out by hand.
BODY_FROM_CAMERA = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
CONVERGED = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-15)
# Rows whose border comes within this many pixels' angle of the horizon are not judged: the labels
# find a piece of horizon inside the image by a scan in azimuth that resolves about 2 px.
TANGENT_PX = 3.0


@pytest.fixture(scope="module")
def labels():
    return make_labels(load_spec("steep-view"))


def _border_rays(width: int, height: int, hfov_deg: float, k1: float, k2: float) -> np.ndarray:
    """Unit camera-frame rays (N, 3) through the image's outer edge, every half pixel."""
    f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
    k = np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])
    us, vs = np.arange(-0.5, width, 0.5), np.arange(-0.5, height, 0.5)
    edge = [np.stack([us, np.full_like(us, v)], -1) for v in (-0.5, height - 0.5)]
    edge += [np.stack([np.full_like(vs, u), vs], -1) for u in (-0.5, width - 0.5)]
    pts = np.concatenate(edge).reshape(-1, 1, 2)
    xy = cv2.undistortPointsIter(pts, k, np.array([k1, k2, 0.0, 0.0]), None, None, CONVERGED).reshape(-1, 2)
    rays = np.concatenate([xy, np.ones((len(xy), 1))], 1)
    return rays / np.linalg.norm(rays, axis=1, keepdims=True)


def _independent(labels) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per row of the labels: (horizon in view, judged, all sky) by the border's rays."""
    spec = labels.spec
    frames = labels.frames
    r_eff = spec.world.radius_m / (1.0 - spec.world.refraction)
    in_view, judged, all_sky = (np.zeros(len(frames), bool) for _ in range(3))
    for cam_spec in spec.rig.cameras:
        rays = _border_rays(cam_spec.width, cam_spec.height, cam_spec.hfov_deg, cam_spec.k1, cam_spec.k2)
        tol = TANGENT_PX * math.radians(cam_spec.hfov_deg) / cam_spec.width
        m = labels.true_mounts[cam_spec.name]
        r_bc = Rotation.from_euler("ZYX", [m.yaw_deg, m.pitch_deg, m.roll_deg], degrees=True).as_matrix()
        rows = np.flatnonzero((frames["camera"] == cam_spec.name).to_numpy())
        f = frames.iloc[rows]
        r_wb = Rotation.from_euler("ZYX", f[["yaw_deg", "pitch_deg", "roll_deg"]].to_numpy(), degrees=True)
        # The down (NED z) component of each border ray in the world, per row.
        down = np.einsum("fj,nj->fn", r_wb.as_matrix()[:, 2, :] @ r_bc, rays @ BODY_FROM_CAMERA.T)
        dip = np.arccos(r_eff / (r_eff + f["altitude_m"].to_numpy()))
        # Angle of each ray below the horizon's cone: > 0 on the ground.
        below = np.arcsin(np.clip(down, -1.0, 1.0)) - dip[:, None]
        hi, lo = below.max(1), below.min(1)
        in_view[rows] = (hi > 0.0) & (lo < 0.0)
        judged[rows] = (np.abs(hi) > tol) & (np.abs(lo) > tol)
        all_sky[rows] = hi < 0.0
    return in_view, judged, all_sky


def test_the_labels_say_whether_the_horizon_is_in_view(labels):
    visible = labels.frames["visible"].to_numpy(bool)
    in_view, judged, _ = _independent(labels)
    assert judged.mean() > 0.95, f"{(~judged).sum()} rows with the horizon within {TANGENT_PX} px of the border"
    wrong = np.flatnonzero(judged & (visible != in_view))
    assert len(wrong) == 0, labels.frames.iloc[wrong][["frame", "camera", "visible"]]


def test_the_no_horizon_share_lies_in_the_band_with_both_kinds_per_camera(labels):
    f = labels.frames
    in_view, _, all_sky = _independent(labels)
    lo, hi = NO_HORIZON_BAND
    assert lo <= 1.0 - in_view.mean() <= hi, 1.0 - in_view.mean()
    assert lo <= 1.0 - f["visible"].mean() <= hi
    for name in ("down", "up"):
        cam = (f["camera"] == name).to_numpy()
        assert in_view[cam].any() and (~in_view[cam]).any(), name
        small = cam & (f["frame"] < SMALL_FRAMES).to_numpy()
        assert in_view[small].any() and (~in_view[small]).any(), f"{name}: first {SMALL_FRAMES} frames"
    # The down camera's empty frames are ground, the up camera's sky.
    down, up = (f["camera"] == "down").to_numpy(), (f["camera"] == "up").to_numpy()
    assert (~in_view & down).sum() > 0 and not (all_sky & down).any()
    assert (all_sky & up).sum() > 0 and (all_sky == (~in_view & up)).all()


def test_frames_without_a_horizon_carry_no_line_and_a_whole_sky_or_ground(labels):
    f = labels.frames
    _, judged, all_sky = _independent(labels)
    gone = ~f["visible"].to_numpy(bool)
    for col in ("gt_nx", "gt_ny", "gt_d", "gt_roll_deg", "gt_pitch_deg"):
        assert f.loc[gone, col].isna().all() and f.loc[~gone, col].notna().all(), col
    # Every pixel centre sky, or every one ground (the border's edge lies half a pixel outside them).
    sure = gone & judged
    np.testing.assert_array_equal(f.loc[sure, "sky_fraction"].to_numpy(), np.where(all_sky[sure], 1.0, 0.0))


def test_some_horizons_lie_near_an_image_border(labels):
    f = labels.frames
    shown = f[f["visible"]]
    for name, cam in shown.groupby("camera"):
        near = (cam["sky_fraction"] < 0.1) | (cam["sky_fraction"] > 0.9)
        assert near.sum() >= 5, (name, int(near.sum()))
