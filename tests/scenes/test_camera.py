import math

import numpy as np
import pytest
from horizon_bench.core.errors import InvalidParameterError
from horizon_bench.scenes.camera import Camera


def test_from_fov_gives_the_field_of_view():
    cam = Camera.from_fov(1280, 960, 60.0)
    assert cam.fov_deg()[0] == pytest.approx(60.0, abs=1e-9)
    assert cam.fx == pytest.approx(640 / math.tan(math.radians(30)))
    assert (cam.cx, cam.cy) == (639.5, 479.5)


def test_pixel_centre_convention():
    cam = Camera(4, 2, 1.0, 1.0, 1.5, 0.5)
    # The image spans [-0.5, 3.5] x [-0.5, 1.5]; its centre is the principal point.
    assert cam.bounds == (-0.5, 3.5, -0.5, 1.5)
    rays = cam.pixel_rays()
    assert rays.shape == (2, 4, 3)
    np.testing.assert_allclose(rays[0, 0], np.array([-1.5, -0.5, 1.0]) / np.linalg.norm([-1.5, -0.5, 1.0]))


def test_scaled_keeps_the_field_of_view():
    cam = Camera.from_fov(1280, 960, 60.0, -0.1, 0.02)
    small = cam.scaled(160, 120)
    np.testing.assert_allclose(small.fov_deg(), cam.fov_deg(), rtol=1e-9)
    assert (small.cx, small.cy) == (79.5, 59.5)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"fx": 0.0}, "camera.fx"),
        ({"fx": -5.0}, "camera.fx"),
        ({"fy": math.nan}, "camera.fy"),
        ({"cx": 2000.0}, "camera.cx"),
        ({"cy": -3.0}, "camera.cy"),
        ({"width": 0}, "camera.width"),
        ({"height": -1}, "camera.height"),
        ({"width": 12.5}, "camera.width"),
        ({"k1": math.inf}, "camera.k1"),
    ],
)
def test_bad_intrinsics_name_the_field(kwargs, field):
    args = {"width": 1280, "height": 960, "fx": 1000.0, "fy": 1000.0, "cx": 640.0, "cy": 480.0, **kwargs}
    with pytest.raises(InvalidParameterError) as err:
        Camera(**args)
    assert err.value.field == field
    assert field in str(err.value) and "allowed" in str(err.value)


# Off-centre principal point and fx != fy, so a swapped axis or a sign slip shows.
ODD = Camera(400, 300, 310.0, 290.0, 211.25, 140.5, k1=-0.1, k2=0.01)


def _opencv_projection(cam: Camera, xy: np.ndarray) -> np.ndarray:
    """OpenCV's pinhole projection (no distortion) of the points (x, y, 1): ideal pixels."""
    import cv2

    pts = np.column_stack([xy, np.ones(len(xy))])
    uv, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), cam.matrix, None)
    return uv.reshape(-1, 2)


def test_pixels_to_normalized_is_opencvs_undistort_points_without_distortion():
    import cv2

    rng = np.random.default_rng(5)
    uv = rng.uniform([-0.5, -0.5], [399.5, 299.5], size=(200, 2))
    ref = cv2.undistortPoints(uv.reshape(-1, 1, 2), ODD.matrix, None).reshape(-1, 2)
    np.testing.assert_allclose(ODD.pixels_to_normalized(uv), ref, rtol=0, atol=1e-12)
    # The shape is kept: one point, or a grid of points.
    assert ODD.pixels_to_normalized(uv[0]).shape == (2,)
    assert ODD.pixels_to_normalized(uv.reshape(10, 20, 2)).shape == (10, 20, 2)


def test_normalized_to_pixels_is_opencvs_pinhole_projection():
    rng = np.random.default_rng(6)
    xy = rng.uniform(-0.8, 0.8, size=(200, 2))
    np.testing.assert_allclose(ODD.normalized_to_pixels(xy), _opencv_projection(ODD, xy), rtol=0, atol=1e-9)
    np.testing.assert_allclose(ODD.pixels_to_normalized(ODD.normalized_to_pixels(xy)), xy, rtol=0, atol=1e-14)


def test_the_image_edges_are_half_a_pixel_beyond_the_outer_pixel_centres():
    # A 60 deg pinhole camera: its left and right image edges (u = -0.5 and W - 0.5) are the rays
    # at -30 and +30 deg, and the image's middle (W - 1) / 2 is the optical axis.
    cam = Camera.from_fov(640, 480, 60.0)
    xy = cam.pixels_to_normalized([[-0.5, 239.5], [639.5, 239.5], [319.5, 239.5]])
    np.testing.assert_allclose(xy[:, 0], [-math.tan(math.radians(30)), math.tan(math.radians(30)), 0.0], atol=1e-15)
    np.testing.assert_allclose(xy[:, 1], 0.0, atol=1e-15)


def test_a_line_normal_in_pixels_is_perpendicular_to_the_projected_line_and_points_to_the_ground():
    rng = np.random.default_rng(7)
    for _ in range(20):
        angle = rng.uniform(-np.pi, np.pi)
        n, d = np.array([math.sin(angle), math.cos(angle)]), rng.uniform(-0.3, 0.3)
        along = np.array([n[1], -n[0]])
        on_line = n * d + np.outer(rng.uniform(-0.5, 0.5, 2), along)
        ground = n * (d + 0.05)  # off the line on the side n points to
        p = _opencv_projection(ODD, np.vstack([on_line, ground]))
        m = ODD.normal_to_pixels(n)
        assert np.linalg.norm(m) == pytest.approx(1.0, abs=1e-15)
        assert abs(m @ (p[1] - p[0])) < 1e-9 * np.linalg.norm(p[1] - p[0])
        assert m @ (p[2] - p[0]) > 0.0
        np.testing.assert_allclose(ODD.normal_to_normalized(m), n, atol=1e-15)
    assert np.isnan(ODD.normal_to_pixels([0.0, 0.0])).all()  # no line, no normal
