"""The sequence's picture files, one reader and one writer: 16-bit (or 8-bit) monochrome images
and 8-bit sky masks (255 = sky, 0 = ground), as PNG. Every other part reads and writes through
here, so an unreadable or mis-sized file is refused the same way everywhere."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.files import atomic_write_bytes


def write_png(path: str | Path, image: np.ndarray) -> Path:
    """Write a uint8 or uint16 image (monochrome, or BGR with 3 channels) as PNG, atomically."""
    img = np.asarray(image)
    if img.dtype not in (np.uint8, np.uint16) or not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] == 3)):
        raise HorizonBenchError(
            f"{path}: PNG images must be uint8 or uint16, H x W or H x W x 3; got {img.dtype} {img.shape}"
        )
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


def _grey(img: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(img[..., :3], cv2.COLOR_BGR2GRAY) if img.ndim == 3 else img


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
