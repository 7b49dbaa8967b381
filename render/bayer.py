"""A colour sensor behind a Bayer colour filter array, and OpenCV's demosaicing of its raw image.

Patterns are named by the colours of the top-left 2 x 2 block, row by row (``RGGB``: R at (0, 0),
G at (0, 1) and (1, 0), B at (1, 1)). OpenCV names its conversions by the second row's second and
third pixels instead, so ``RGGB`` is its ``BayerBG``. Demosaicing runs on the 16-bit mosaic with
``cv2.cvtColor``: ``bilinear`` (``COLOR_Bayer*2RGB``) or ``edge-aware`` (``COLOR_Bayer*2RGB_EA``);
OpenCV's VNG accepts only 8-bit input and is not offered.
"""

from __future__ import annotations

import cv2
import numpy as np

CHANNEL = {"R": 0, "G": 1, "B": 2}
OPENCV_NAME = {"RGGB": "BG", "BGGR": "RG", "GRBG": "GB", "GBRG": "GR"}
METHOD_SUFFIX = {"bilinear": "", "edge-aware": "_EA"}


def channel_map(pattern: str, height: int, width: int) -> np.ndarray:
    """The colour channel (0 R, 1 G, 2 B) each photosite of a ``pattern`` sensor sees, (H, W)."""
    block = np.array([[CHANNEL[pattern[0]], CHANNEL[pattern[1]]], [CHANNEL[pattern[2]], CHANNEL[pattern[3]]]])
    return np.tile(block, ((height + 1) // 2, (width + 1) // 2))[:height, :width]


def mosaic(rgb: np.ndarray, pattern: str) -> np.ndarray:
    """The raw mosaic (H, W) of an R, G, B image (H, W, 3): each photosite keeps its filter's colour."""
    out = np.empty(rgb.shape[:2], dtype=rgb.dtype)
    for dy in (0, 1):  # one strided copy per site of the 2 x 2 block: the same values as channel_map's pick
        for dx in (0, 1):
            out[dy::2, dx::2] = rgb[dy::2, dx::2, CHANNEL[pattern[2 * dy + dx]]]
    return out


def demosaic(raw: np.ndarray, pattern: str, method: str = "bilinear") -> np.ndarray:
    """OpenCV's demosaicing of a uint16 (or uint8) mosaic (H, W) into R, G, B (H, W, 3), same dtype."""
    code = getattr(cv2, f"COLOR_Bayer{OPENCV_NAME[pattern]}2RGB{METHOD_SUFFIX[method]}")
    return cv2.cvtColor(np.ascontiguousarray(raw), code)
