import io

import av
import numpy as np
import pytest
from horizon_bench.render.compression import encode
from horizon_bench.render.sensor import expose
from horizon_bench.scenes.camera import Camera
from PIL import Image

from tests.conftest import clean_sensor

CAM = Camera.from_fov(63, 47, 60.0)  # odd sizes: H.264's 4:2:0 pads and crops
BASE = {"exposure_ev": 0.0, "vignetting": 0.0, "response": "srgb"}


def _scene(colour):
    v, u = np.mgrid[0:47, 0:63]
    grey = 0.3 + 0.25 * np.sin(u / 6.0) * np.cos(v / 5.0)
    return np.stack([grey, grey**1.2, 0.6 - 0.5 * grey], -1) if colour else grey


def _psnr(a, b):
    return 10 * np.log10(255.0**2 / np.mean((a.astype(float) - b.astype(float)) ** 2))


def _pyav_decode(data, colour):
    with av.open(io.BytesIO(data), format="h264") as container:
        frames = list(container.decode(video=0))
    assert len(frames) == 1 and frames[0].key_frame  # one intra-coded image
    f = frames[0]
    if colour:
        return f.to_ndarray(format="rgb24")[:47, :63]
    y = f.planes[0]
    return np.frombuffer(y, np.uint8).reshape(y.height, y.line_size)[:47, :63]


@pytest.mark.parametrize("colour", [False, True])
def test_stored_images_are_the_decoders_images_of_the_encoded_bytes(colour):
    extra = {"colour": "rgb"} if colour else {}
    plain = expose(_scene(colour), CAM, clean_sensor(**BASE, **extra), 1, 0, "c")
    image8 = np.rint(plain / 257.0).astype(np.uint8)  # compression comes after every noise draw
    jpeg = expose(_scene(colour), CAM, clean_sensor(**BASE, **extra, compression="jpeg", jpeg_quality=85), 1, 0, "c")
    ref = np.asarray(Image.open(io.BytesIO(encode(image8, "jpeg", 85))))  # PIL's libjpeg, not OpenCV's
    assert ref.shape == jpeg.shape and np.abs(jpeg.astype(int) - ref.astype(int) * 257).max() <= 257
    h264 = expose(_scene(colour), CAM, clean_sensor(**BASE, **extra, compression="h264", h264_crf=20), 1, 0, "c")
    assert np.array_equal(h264, _pyav_decode(encode(image8, "h264", 20), colour).astype(np.uint16) * 257)
    assert _psnr(jpeg / 257, image8) > 35 and _psnr(h264 / 257, image8) > 30


def test_quality_orders_the_error_and_the_bits_are_reproducible():
    image8 = np.rint(_scene(False) * 255).astype(np.uint8)
    assert encode(image8, "h264", 30) == encode(image8, "h264", 30)
    assert len(encode(image8, "jpeg", 95)) > len(encode(image8, "jpeg", 20))
    coarse = np.asarray(Image.open(io.BytesIO(encode(image8, "jpeg", 10))))
    fine = np.asarray(Image.open(io.BytesIO(encode(image8, "jpeg", 95))))
    assert _psnr(fine, image8) > _psnr(coarse, image8) + 5
    assert np.array_equal(_pyav_decode(encode(image8, "h264", 0), False), image8)  # CRF 0: lossless
