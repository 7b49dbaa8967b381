"""Sky/ground mask from a detected horizon (paper: "Sky-Ground Separation in Distorted Images").

The distorted horizon curve is drawn as a barrier; the ground is flood-filled from inner points
next to the first and last points of each piece of the curve on the image, so a ground split in
two parts (the curve leaves the image and comes back) is filled from both. Barrier pixels go to
the side their centre lies on.
"""

from __future__ import annotations

import cv2
import numpy as np
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon_curve import DistortedLine
from horizon_bench.scenes.lines import HorizonLine

SKY, GROUND = 255, 0


def _is_ground(camera: Camera, line: HorizonLine, u, v) -> np.ndarray:
    x, y = camera.pixel_to_undistorted(np.asarray(u, float), np.asarray(v, float))
    return line.signed_distance(x, y) > 0


def _seeds(camera: Camera, piece: np.ndarray, line: HorizonLine) -> list[tuple[int, int]]:
    """Pixels on the ground side next to both ends of a curve piece."""
    out = []
    for end, nxt in ((piece[0], piece[min(3, len(piece) - 1)]), (piece[-1], piece[max(-4, -len(piece))])):
        t = nxt - end
        t = t / max(float(np.hypot(*t)), 1e-9)
        perp = np.array([-t[1], t[0]])
        for step in (3.0, 6.0, 12.0):
            for sign in (1.0, -1.0):
                p = end + sign * step * perp + 2.0 * t
                u, v = round(p[0]), round(p[1])
                if 0 <= u < camera.width and 0 <= v < camera.height and _is_ground(camera, line, u, v):
                    out.append((u, v))
                    break
            else:
                continue
            break
    return out


def sky_mask_from_line(camera: Camera, line: HorizonLine) -> np.ndarray:
    """uint8 (height, width) mask of a horizon line: 255 sky, 0 ground."""
    pieces = DistortedLine.from_line(camera, line).polyline(spacing_px=1.0)
    h, w = camera.height, camera.width
    if not pieces:
        ground = bool(_is_ground(camera, line, camera.cx, camera.cy))
        return np.full((h, w), GROUND if ground else SKY, np.uint8)
    canvas = np.zeros((h, w), np.uint8)
    for piece in pieces:
        cv2.polylines(canvas, [np.round(piece).astype(np.int32).reshape(-1, 1, 2)], False, 1, 1, cv2.LINE_8)
    for piece in pieces:
        for u, v in _seeds(camera, piece, line):
            if canvas[v, u] == 0:
                cv2.floodFill(canvas, None, (u, v), 2, flags=4)
    bv, bu = np.nonzero(canvas == 1)
    canvas[bv, bu] = np.where(_is_ground(camera, line, bu, bv), 2, 3)
    return np.where(canvas == 2, GROUND, SKY).astype(np.uint8)
