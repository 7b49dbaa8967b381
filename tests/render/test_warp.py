import numpy as np
import pytest
from horizon_bench.render.warp import overscan_for, warp, warp_maps
from horizon_bench.scenes.attitude import Attitude, Mount, camera_down
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import sky_mask

CAMS = [
    Camera.from_fov(160, 120, 60.0, -0.35, 0.12),
    Camera(200, 120, 110.0, 104.0, 90.0, 66.0, -0.2, 0.03),
    Camera.from_fov(160, 120, 60.0, 0.15, 0.02),
]


def _pinhole(over) -> Camera:
    return Camera(over.width, over.height, over.f, over.f, over.cx, over.cy)


@pytest.mark.parametrize("cam", CAMS, ids=["barrel", "asymmetric", "pincushion"])
def test_overscan_holds_every_ray_of_the_frame(cam):
    over = overscan_for(cam)
    map_u, map_v = warp_maps(over)
    assert map_u.min() >= 0.0 and map_u.max() <= over.width - 1
    assert map_v.min() >= 0.0 and map_v.max() <= over.height - 1


@pytest.mark.parametrize("cam", CAMS, ids=["barrel", "asymmetric", "pincushion"])
def test_warped_pinhole_render_is_the_distorted_image(cam):
    over = overscan_for(cam)
    pin = _pinhole(over)
    g = camera_down(Attitude(0, 4.0, 17.0), Mount())

    # Radiance: a smooth function of the ray direction, interpolated bilinearly.
    def radiance(c: Camera) -> np.ndarray:
        r = c.pixel_rays()
        return (1.0 + np.sin(3.0 * r[..., 0]) + r[..., 1] ** 2).astype(np.float32)

    warped = warp(radiance(pin), over)
    assert np.abs(warped - radiance(cam)).max() < 2e-3
    # Labels: nearest sampling, so only pixels at the boundary may differ, and no value is blended.
    mask = warp(sky_mask(pin, g), over, nearest=True)
    assert set(np.unique(mask)) <= {0, 255}
    truth = sky_mask(cam, g)
    assert (mask != truth).mean() < 0.02


def test_no_distortion_is_no_warp():
    cam = Camera.from_fov(160, 120, 60.0)
    over = overscan_for(cam)
    assert over.is_identity
    img = np.arange(160 * 120, dtype=np.float32).reshape(120, 160)
    assert warp(img, over) is img
