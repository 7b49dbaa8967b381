"""Hand labels: two image points per frame on the visible horizon, in a CSV.

Two layouts are read:

- HLW's own (``metadata.csv`` of Horizon Lines in the Wild): no header, one row
  ``image, left_x, left_y, right_x, right_y`` per image, the points in pixels relative to the image
  centre with y pointing **up**; HLW v2 adds the two image dimensions after the name (7 columns),
  in either order, which are checked against the image.
- A headered CSV in OpenCV pixels (centre of the top-left pixel at (0, 0), v down): columns
  ``image`` (or ``name``/``frame``) and ``x1, y1, x2, y2`` (or ``left_x, left_y, right_x, right_y``).

HLW's centred coordinates address the continuous image whose edges are at 0 and the width, so a
point ``(x, y)`` is the OpenCV pixel ``(W / 2 + x - 0.5, H / 2 - y - 0.5)``.

Neither layout says on which side of the two points the ground lies; the sky is above the horizon,
so the ground is taken to be below the line whichever point is written first (a label written right
to left is the same label; :func:`benchmark.importers.common.line_from_points`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from horizon_bench.benchmark.importers.common import ImportInputError, read_csv_rows

NAME_COLUMNS = ("image", "name", "frame", "file")
POINT_COLUMNS = (("x1", "y1", "x2", "y2"), ("left_x", "left_y", "right_x", "right_y"))


@dataclass(frozen=True)
class PointLabel:
    """One label as read; ``centred`` says HLW's centred, y-up coordinates."""

    name: str
    left: tuple[float, float]
    right: tuple[float, float]
    centred: bool
    size: tuple[float, float] | None = None  # the two dimension columns of HLW v2, as written

    def pixels(self, width: int, height: int, where: str = "") -> tuple[np.ndarray, np.ndarray]:
        """Both points in OpenCV pixels of an image ``width`` x ``height``."""
        if self.size is not None and sorted(self.size) != sorted((float(width), float(height))):
            raise ImportInputError(
                f"{where}: label of {self.name!r} gives the image size {self.size[0]:g} x {self.size[1]:g},"
                f" the image is {width} x {height}"
            )
        if not self.centred:
            return np.array(self.left, float), np.array(self.right, float)

        def conv(p):
            return np.array([width / 2.0 + p[0] - 0.5, height / 2.0 - p[1] - 0.5])

        return conv(self.left), conv(self.right)


def _floats(values: list[str], path: Path, row: int) -> list[float]:
    try:
        out = [float(v) for v in values]
    except ValueError:
        raise ImportInputError(f"{path}: row {row} has a non-numeric coordinate ({', '.join(values)})") from None
    if not all(np.isfinite(out)):
        raise ImportInputError(f"{path}: row {row} has a non-finite coordinate ({', '.join(values)})")
    return out


def read_point_labels(path: str | Path) -> dict[str, PointLabel]:
    """Labels by image name (or frame number as written), in file order; duplicates are refused."""
    p = Path(path)
    if not p.is_file():
        raise ImportInputError(f"{p}: no such label file")
    rows = read_csv_rows(p, "label file")
    if not rows:
        raise ImportInputError(f"{p}: the label file is empty")
    header = None
    try:
        [float(v) for v in rows[0][1:]]
    except ValueError:
        header = [c.lower() for c in rows[0]]
    labels: dict[str, PointLabel] = {}
    if header is not None:
        name_col = next((header.index(c) for c in NAME_COLUMNS if c in header), None)
        point_cols = next(([header.index(c) for c in cols] for cols in POINT_COLUMNS if set(cols) <= set(header)), None)
        if name_col is None or point_cols is None:
            raise ImportInputError(
                f"{p}: header {', '.join(rows[0])} must name the image (image/name/frame) and the points"
                " (x1, y1, x2, y2 or left_x, left_y, right_x, right_y); or use HLW's header-less rows"
            )
        body, first = rows[1:], 2
    else:
        body, first = rows, 1
    for k, r in enumerate(body, start=first):
        if header is not None:
            if len(r) < len(header):
                raise ImportInputError(f"{p}: row {k} has {len(r)} fields, the header {len(header)}")
            name = r[name_col]
            x1, y1, x2, y2 = _floats([r[i] for i in point_cols], p, k)
            label = PointLabel(name, (x1, y1), (x2, y2), centred=False)
        elif len(r) == 5:
            name = r[0]
            x1, y1, x2, y2 = _floats(r[1:], p, k)
            label = PointLabel(name, (x1, y1), (x2, y2), centred=True)
        elif len(r) == 7:
            name = r[0]
            a, b, x1, y1, x2, y2 = _floats(r[1:], p, k)
            label = PointLabel(name, (x1, y1), (x2, y2), centred=True, size=(a, b))
        else:
            raise ImportInputError(
                f"{p}: row {k} has {len(r)} fields; HLW rows are image, left x, left y, right x, right y"
                " (5 fields, or 7 with the image size after the name)"
            )
        if name in labels:
            raise ImportInputError(f"{p}: image {name!r} is labelled twice (rows with the same name)")
        labels[name] = label
    return labels


def match_labels(labels: dict[str, PointLabel], names: list[str], path: str | Path, what: str) -> dict[str, PointLabel]:
    """The labels keyed by the recording's names; every label must name one of them."""
    known = set(names)
    unknown = [n for n in labels if n not in known]
    if unknown:
        shown = ", ".join(repr(n) for n in unknown[:3])
        raise ImportInputError(
            f"{path}: {len(unknown)} label(s) name images that are not in the {what} (e.g. {shown});"
            f" names must be {'frame numbers' if what == 'video' else 'the image file names'}"
        )
    return labels
