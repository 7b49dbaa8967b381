"""The sequence's picture files, one reader and one writer: 16-bit (or 8-bit) monochrome or RGB
images and 8-bit sky masks (255 = sky, 0 = ground), as PNG. Every other part reads and writes
through here, so an unreadable or mis-sized file is refused the same way everywhere, and a colour
image becomes grey the same way everywhere: its luminance, :data:`LUMA` (the project's one
definition of luminance)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.files import atomic_write_bytes

# Rec. 709 / sRGB luminance weights of linear R, G, B: the project's one definition of luminance.
LUMA = np.array([0.2126, 0.7152, 0.0722])


def write_png(path: str | Path, image: np.ndarray, rgb: bool = False) -> Path:
    """Write a uint8 or uint16 image as PNG, atomically: monochrome (H, W), or 3 channels in
    OpenCV's B, G, R order, or in R, G, B order with ``rgb`` (a colour camera's image)."""
    img = np.asarray(image)
    if img.dtype not in (np.uint8, np.uint16) or not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] == 3)):
        raise HorizonBenchError(
            f"{path}: PNG images must be uint8 or uint16, H x W or H x W x 3; got {img.dtype} {img.shape}"
        )
    if rgb and img.ndim == 3:
        # OpenCV writes B, G, R: the file then holds R, G, B (cvtColor: a reversed copy, faster)
        img = cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_RGB2BGR)
    ok, buf = cv2.imencode(".png", img)
    if not ok:
        raise HorizonBenchError(f"{path}: PNG encoding failed")
    return atomic_write_bytes(path, buf.tobytes())


def _checked(img: np.ndarray | None, where: str | Path, size: tuple[int, int] | None, what: str) -> np.ndarray:
    if img is None:
        raise HorizonBenchError(f"{where}: missing or unreadable {what}")
    if size is not None and (img.shape[1], img.shape[0]) != tuple(size):
        raise HorizonBenchError(
            f"{where}: {what} is {img.shape[1]}x{img.shape[0]} pixels; the sequence's camera is {size[0]}x{size[1]}"
        )
    return img


def _read(path: Path, flags: int, size: tuple[int, int] | None, what: str) -> np.ndarray:
    return _checked(cv2.imread(str(path), flags), path, size, what)


def grey(image_rgb: np.ndarray) -> np.ndarray:
    """The luminance (:data:`LUMA`) of a uint8 or uint16 R, G, B image (H, W, 3), rounded to its dtype."""
    lum = np.asarray(image_rgb, dtype=np.float64) @ LUMA
    return np.clip(np.rint(lum), 0, np.iinfo(image_rgb.dtype).max).astype(image_rgb.dtype)


def _grey(img: np.ndarray) -> np.ndarray:
    # OpenCV reads B, G, R(, A): the same luminance as every other colour image of the project.
    return grey(img[..., 2::-1]) if img.ndim == 3 else img


def read_image(path: str | Path, size: tuple[int, int] | None = None) -> np.ndarray:
    """An image as stored (uint8 or uint16, colour turned to grey), checked against ``size`` (W, H)."""
    return _grey(_read(Path(path), cv2.IMREAD_UNCHANGED, size, "image"))


def decode_image(data: bytes, where: str, size: tuple[int, int] | None = None) -> np.ndarray:
    """:func:`read_image` of a file's bytes (sent to another machine); ``where`` names it in errors."""
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED) if data else None
    return _grey(_checked(img, where, size, "image"))


def read_mask(path: str | Path, size: tuple[int, int] | None = None) -> np.ndarray:
    """A sky mask as a boolean array, True = sky, checked against ``size`` (W, H)."""
    return _read(Path(path), cv2.IMREAD_GRAYSCALE, size, "mask") >= 128


def decode_mask(data: bytes, where: str, size: tuple[int, int] | None = None) -> np.ndarray:
    """:func:`read_mask` of a file's bytes (sent to another machine); ``where`` names it in errors."""
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_GRAYSCALE) if data else None
    return _checked(img, where, size, "mask") >= 128
