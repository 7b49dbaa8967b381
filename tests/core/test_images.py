import cv2
import numpy as np
from horizon_bench.core.images import decode_image, grey, read_image, write_png
from PIL import Image


def test_colour_images_are_stored_in_rgb_order_and_read_as_their_luminance(tmp_path):
    rgb8 = np.zeros((6, 8, 3), np.uint8)
    rgb8[..., 0], rgb8[..., 1], rgb8[..., 2] = 200, 100, 10
    write_png(tmp_path / "a.png", rgb8, rgb=True)
    assert np.array_equal(np.asarray(Image.open(tmp_path / "a.png").convert("RGB")), rgb8)  # PIL: R, G, B
    rgb16 = np.random.default_rng(0).integers(0, 65536, (6, 8, 3)).astype(np.uint16)
    path = write_png(tmp_path / "b.png", rgb16, rgb=True)
    assert np.array_equal(cv2.imread(str(path), cv2.IMREAD_UNCHANGED)[..., ::-1], rgb16)  # 16 bits kept
    want = np.rint(rgb16 @ np.array([0.2126, 0.7152, 0.0722])).astype(np.uint16)  # Rec. 709 luminance
    assert np.array_equal(read_image(path), want) and np.array_equal(grey(rgb16), want)
    assert np.array_equal(decode_image(path.read_bytes(), "b.png"), want)
    assert np.array_equal(read_image(tmp_path / "a.png"), np.full((6, 8), round(0.2126 * 200 + 71.52 + 0.722)))


def test_without_rgb_three_channels_stay_in_opencvs_order(tmp_path):
    bgr = np.zeros((4, 4, 3), np.uint8)
    bgr[..., 0] = 255  # blue, as OpenCV's drawing makes it
    write_png(tmp_path / "c.png", bgr)
    assert np.asarray(Image.open(tmp_path / "c.png"))[0, 0].tolist() == [0, 0, 255]
    mono = np.arange(12, dtype=np.uint16).reshape(3, 4) * 5000
    write_png(tmp_path / "m.png", mono, rgb=True)  # a monochrome image is the same either way
    assert np.array_equal(read_image(tmp_path / "m.png"), mono)
