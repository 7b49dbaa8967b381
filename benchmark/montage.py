"""A picture of sequences beside each other (``horizon-bench appearance --montage``): one row per
sequence, a few of its frames as they look, to put renders next to real footage (issue #21).

What a picture holds, precisely:

- Rows: one per sequence, in the order given. Columns: ``tiles`` of its frames, evenly spaced
  over the frames that have an image, first and last included (``appearance.sample_frames``, the
  rule ``appearance --frames`` measures by); a sequence with fewer frames leaves the rest of its
  row empty. Each frame is shown from its first camera (sequence.json's order) that has an image.
- Tiles: the frame's luminance as ``appearance`` measures it (``core.images.read_image``: colour
  becomes luminance there) at 8 bits with full scale as 255, not stretched: ``L * 255 /
  full_scale`` (``appearance.full_scale``, so a 16-bit file of no named bit depth is divided by
  257); centre-cropped to the tile's aspect ratio (the kept width or height rounded to whole
  pixels, the cut split evenly, its odd pixel on the right or bottom), resized to the tile size
  by ``cv2.INTER_AREA`` in float32, then rounded and clipped to 0-255.
- Layout (px): ``GAP_PX`` of background around and between tiles; above each row's tiles a strip
  of ``LABEL_PX`` with the sequence directory's name, the camera and the frames shown
  (``cv2.putText``). Width ``GAP_PX + tiles * (tile_w + GAP_PX)``, height ``GAP_PX + rows *
  (LABEL_PX + tile_h + GAP_PX)``; 8-bit monochrome PNG, written atomically (``core.images.write_png``).

Reads only (no lock), as ``appearance`` does: ``scenes.sequence.read_sequence``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from horizon_bench.benchmark.appearance import bit_depth, full_scale, sample_frames
from horizon_bench.core.errors import InvalidParameterError
from horizon_bench.core.files import require_folder_of
from horizon_bench.core.images import read_image, write_png
from horizon_bench.scenes.sequence import Sequence, read_sequence

TILE_SIZE = (320, 240)  # (width, height) px of one tile
MAX_TILES = 16
TILE_PX_RANGE = (16, 4096)  # allowed tile width and height, px
GAP_PX = 4
LABEL_PX = 20
BACKGROUND, INK = 0, 255
FONT, FONT_SCALE, FONT_BASELINE_PX = cv2.FONT_HERSHEY_SIMPLEX, 0.5, 6  # baseline above the strip's foot


@dataclass(frozen=True)
class Row:
    """One sequence's row: its directory, the camera of each tile, the frames and their image files."""

    root: Path
    cameras: tuple[str, ...]
    frames: tuple[int, ...]
    images: tuple[Path, ...]
    sizes: tuple[tuple[int, int], ...]  # (W, H) px the camera of each tile records

    def label(self) -> str:
        cams = ", ".join(dict.fromkeys(self.cameras))
        return f"{self.root.name}: {cams}, frame{'s' * (len(self.frames) > 1)} {', '.join(map(str, self.frames))}"


def choose_row(seq: Sequence, tiles: int) -> Row:
    """The frames of ``seq`` a row of ``tiles`` shows (evenly spaced), each from its first camera with an image."""
    order = {name: i for i, name in enumerate(seq.camera_names)}
    rows = seq.frames[seq.frames["image"].notna()].copy()
    if rows.empty:
        raise InvalidParameterError("SEQ", str(seq.root), "must hold at least one image (render or import it first)")
    rows["_cam"] = rows["camera"].astype(str).map(order)
    first = rows.sort_values(["frame", "_cam"]).drop_duplicates("frame")
    picks = sample_frames(sorted(first["frame"].astype(int)), tiles)
    first = first.set_index(first["frame"].astype(int)).loc[picks]
    cams = tuple(str(c) for c in first["camera"])
    sizes = tuple((int(seq.meta["cameras"][c]["width"]), int(seq.meta["cameras"][c]["height"])) for c in cams)
    images = tuple(seq.root / str(p) for p in first["image"])
    return Row(seq.root, cams, tuple(picks), images, sizes)


def centre_crop(image: np.ndarray, aspect: float) -> np.ndarray:
    """The centre of ``image`` (H x W) with width / height = ``aspect``, cut on one axis only."""
    h, w = image.shape[:2]
    if w > h * aspect:
        keep = max(1, round(h * aspect))
        x0 = (w - keep) // 2
        return image[:, x0 : x0 + keep]
    keep = max(1, round(w / aspect))
    y0 = (h - keep) // 2
    return image[y0 : y0 + keep, :]


def tile_image(image: np.ndarray, scale: float, tile_size: tuple[int, int] = TILE_SIZE) -> np.ndarray:
    """A uint8 tile (``tile_size`` = (W, H) px) of a luminance ``image`` (stored units) whose full scale
    is ``scale`` (stored units) shown as 255: centre-cropped, resized by ``cv2.INTER_AREA``, not stretched."""
    tw, th = tile_size
    crop = centre_crop(np.asarray(image), tw / th).astype(np.float32) * np.float32(255.0 / scale)
    small = cv2.resize(crop, (tw, th), interpolation=cv2.INTER_AREA)
    return np.clip(np.rint(small), 0, 255).astype(np.uint8)


def _label(canvas: np.ndarray, text: str, x: int, y_foot: int, width: int) -> None:
    (w, _), _ = cv2.getTextSize(text, FONT, FONT_SCALE, 1)
    scale = FONT_SCALE * min(1.0, width / max(w, 1))  # a long name is drawn smaller, not cut
    cv2.putText(canvas, text, (x, y_foot - FONT_BASELINE_PX), FONT, scale, INK, 1, cv2.LINE_AA)


def _check(sequences: list[Path], tiles: int, out: Path, tile_size: tuple[int, int]) -> None:
    if not sequences:
        raise InvalidParameterError("SEQ", [], "name at least one sequence directory")
    if isinstance(tiles, bool) or not isinstance(tiles, int) or not 1 <= tiles <= MAX_TILES:
        raise InvalidParameterError("--tiles", tiles, f"must be a whole number from 1 to {MAX_TILES}")
    lo, hi = TILE_PX_RANGE
    if len(tile_size) != 2 or not all(isinstance(v, int) and lo <= v <= hi for v in tile_size):
        raise InvalidParameterError("tile_size", tile_size, f"must be (width, height), whole px from {lo} to {hi}")
    if out.is_dir():
        raise InvalidParameterError("--montage", str(out), "must name a PNG file, not an existing folder")
    if out.suffix.lower() != ".png":
        raise InvalidParameterError("--montage", str(out), "must name a .png file")
    require_folder_of(out, "--montage")


def montage(sequences: list[str | Path], tiles: int, out: str | Path, tile_size: tuple[int, int] = TILE_SIZE) -> Path:
    """Write the picture of ``sequences`` (one row each, in order; ``tiles`` frames a row, 1 to 16;
    ``tile_size`` (W, H) px) to the PNG file ``out``, atomically, and return its path."""
    out = Path(out)
    tile_size = tuple(tile_size)
    _check(list(sequences), tiles, out, tile_size)
    rows = [(seq, choose_row(seq, tiles)) for seq in map(read_sequence, sequences)]
    tw, th = tile_size
    canvas = np.full(
        (GAP_PX + len(rows) * (LABEL_PX + th + GAP_PX), GAP_PX + tiles * (tw + GAP_PX)), BACKGROUND, np.uint8
    )
    for r, (seq, row) in enumerate(rows):
        top = GAP_PX + r * (LABEL_PX + th + GAP_PX)
        _label(canvas, row.label(), GAP_PX, top + LABEL_PX, canvas.shape[1] - 2 * GAP_PX)
        depth = bit_depth(seq)
        for c, (path, size) in enumerate(zip(row.images, row.sizes, strict=True)):
            image = read_image(path, size)
            x = GAP_PX + c * (tw + GAP_PX)
            canvas[top + LABEL_PX : top + LABEL_PX + th, x : x + tw] = tile_image(
                image, full_scale(image.dtype, depth), tile_size
            )
    return write_png(out, canvas)
