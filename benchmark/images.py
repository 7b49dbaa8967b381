"""PNG files of the dataset: 16-bit monochrome images and 8-bit masks (255 = sky)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from scenes.errors import HorizonBenchError
from scenes.files import atomic_write_bytes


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
