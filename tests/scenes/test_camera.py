import math

import numpy as np
import pytest

from scenes.camera import Camera
from scenes.errors import InvalidParameterError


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
