import cv2
import numpy as np
import pytest
from horizon_bench.render.bayer import channel_map, mosaic
from horizon_bench.render.sensor import expose
from horizon_bench.scenes.camera import Camera

from tests.conftest import clean_sensor

H, W = 48, 64
CAM = Camera.from_fov(W, H, 60.0)
# OpenCV's names for the patterns (its docs: the second row's second and third pixels).
OPENCV = {"RGGB": "BG", "BGGR": "RG", "GRBG": "GB", "GBRG": "GR"}


def _scene():
    v, u = np.mgrid[0:H, 0:W] / 16.0
    return np.stack([0.5 + 0.4 * np.sin(u), 0.5 + 0.4 * np.cos(v), 0.5 + 0.4 * np.sin(u + v)], -1)


def _mosaic(rgb, pattern):
    out = np.empty(rgb.shape[:2])
    for (dy, dx), c in zip(((0, 0), (0, 1), (1, 0), (1, 1)), pattern, strict=True):
        out[dy::2, dx::2] = rgb[dy::2, dx::2, "RGB".index(c)]
    return out


@pytest.mark.parametrize("pattern", sorted(OPENCV))
def test_the_mosaic_keeps_each_photosites_colour(pattern):
    rgb = _scene()
    assert np.array_equal(mosaic(rgb, pattern), _mosaic(rgb, pattern))


@pytest.mark.parametrize(("pattern", "method", "suffix"), [("RGGB", "bilinear", ""), ("GBRG", "edge-aware", "_EA")])
def test_the_stored_colour_image_is_opencvs_demosaicing_of_the_mosaic(pattern, method, suffix):
    rgb = _scene()
    s = clean_sensor(colour="rgb", bayer=pattern, demosaic=method, bit_depth=16, exposure_ev=0.0, full_well_e=1e6,
                   read_noise_e=0.0, vignetting=0.0)  # fmt: skip
    got = expose(rgb, CAM, s, 0, 0, "c").astype(float)

    raw = np.rint(_mosaic(rgb, pattern) * 65535).astype(np.uint16)  # noise-free

    def demosaiced(p):
        return cv2.cvtColor(raw, getattr(cv2, f"COLOR_Bayer{OPENCV[p]}2RGB{suffix}")).astype(float)

    # Shot noise at 1e6 electrons is about 0.1 % of the signal; the wrong pattern's colours are off by far more.
    assert np.abs(got - demosaiced(pattern)).mean() < 0.002 * 65535
    assert np.abs(got - demosaiced("BGGR" if pattern != "BGGR" else "RGGB")).mean() > 0.05 * 65535


@pytest.mark.parametrize("pattern", sorted(OPENCV))
@pytest.mark.parametrize("shape", [(47, 63), (1, 1), (2, 5), (6, 1)])
def test_the_mosaic_of_any_size_is_each_photosites_pick_of_its_channel(pattern, shape):
    rgb = np.random.default_rng(7).uniform(0.0, 1.0, (*shape, 3)).astype(np.float32)
    pick = np.take_along_axis(rgb, channel_map(pattern, *shape)[..., None], axis=2)[..., 0]
    got = mosaic(rgb, pattern)
    assert got.dtype == np.float32 and np.array_equal(got, pick)
