"""The calibrated camera as a Mitsuba sensor (render/mitsuba/camera.py): its rays are the camera's
own, checked against OpenCV's undistortion, and it is what a distorted camera renders through."""

import cv2
import numpy as np
import pytest
from horizon_bench.scenes.camera import Camera

pytest.importorskip("mitsuba")


@pytest.fixture(scope="module")
def mi():
    from horizon_bench.render.mitsuba import choose_variant

    if not choose_variant(quiet=True).startswith("llvm"):
        pytest.skip("the calibrated sensor runs in the llvm variants; this machine has no LLVM 16+")
    import mitsuba

    return mitsuba


@pytest.mark.parametrize("size", [(64, 48), (1280, 960)])
def test_rays_are_opencvs_undistorted_pixels(mi, size):
    from horizon_bench.render.mitsuba.camera import calibrated_sensor

    w, h = size
    # About wide-fov's 122 deg lens, off-centre and with slightly unequal focal lengths.
    cam = Camera(w, h, 0.45 * w, 0.46 * w, 0.5 * w - 0.7, 0.5 * h + 1.3, k1=-0.22, k2=0.03)
    sensor = calibrated_sensor(cam, {"type": "independent", "sample_count": 1})
    sensor.set_to_world(np.eye(4))
    rng = np.random.default_rng(3)
    u, v = rng.uniform(-0.5, w - 0.5, 500), rng.uniform(-0.5, h - 0.5, 500)
    ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f((u + 0.5) / w, (v + 0.5) / h), mi.Point2f(0.5, 0.5))
    d = np.array(ray.d).T.astype(float) * [-1.0, -1.0, 1.0]  # Mitsuba's camera: x left, y up
    k = np.array([[cam.fx, 0.0, cam.cx], [0.0, cam.fy, cam.cy], [0.0, 0.0, 1.0]])
    dist = np.array([cam.k1, cam.k2, 0.0, 0.0])
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    pts = np.stack([u, v], -1)[:, None, :]
    ref = cv2.undistortPointsIter(pts, k, dist, None, None, criteria)[:, 0]
    got = d[:, :2] / d[:, 2:]
    # In pixels: the ray's error times the focal length.
    assert np.abs(got - ref).max() * cam.fx < (0.02 if w < 100 else 0.001)


def test_a_distorted_camera_renders_its_own_pixels(mi):
    from horizon_bench.render.mitsuba.camera import CalibratedCamera
    from horizon_bench.render.mitsuba.scene import MitsubaScene
    from horizon_bench.render.warp import overscan_for
    from horizon_bench.scenes.spec import load_spec, with_overrides

    spec = with_overrides(load_spec("sea"), frames=1, resolution=(32, 24))
    sky = {"radiance": np.full((8, 16, 3), 0.5, np.float32), "path_radiance": np.full((16, 3), 0.5, np.float32)}
    scene = MitsubaScene(spec, sky)
    distorted = Camera(32, 24, 20.0, 20.0, 15.5, 11.5, k1=-0.2, k2=0.02)
    pinhole = Camera(32, 24, 20.0, 20.0, 15.5, 11.5)
    assert scene.in_camera(overscan_for(distorted))
    assert isinstance(scene._sensor_pair(overscan_for(distorted))[0], CalibratedCamera)
    assert not scene.in_camera(overscan_for(pinhole))


def test_the_resample_blur_is_the_three_tap_kernel_of_the_warps_average_variance():
    from horizon_bench.render.mitsuba.scene import RESAMPLE_TAPS, resample_blur
    from scipy.ndimage import convolve1d

    # A bilinear tap pair (1 - t, t) at a uniform offset t has variance t (1 - t), 1/6 on average.
    taps = RESAMPLE_TAPS.astype(np.float64)
    assert taps.sum() == pytest.approx(1.0) and float(taps @ np.array([1.0, 0.0, 1.0])) == pytest.approx(1 / 6)
    img = np.random.default_rng(3).uniform(0, 1, (9, 13, 3)).astype(np.float32)
    ref = convolve1d(convolve1d(img.astype(np.float64), taps, axis=0, mode="nearest"), taps, axis=1, mode="nearest")
    np.testing.assert_allclose(resample_blur(img), ref, rtol=1e-5, atol=1e-6)
