"""How a sequence's pictures look, in the numbers issue #21 compares with real aerial footage.

Stable interface (other modules and the measurement of real footage rely on it; keep it):
``measure_image(image, sky, full_scale) -> dict``, ``measure_sequence(root_or_sequence,
frames=None) -> DataFrame`` (one row per frame x camera), ``summarize(df) -> DataFrame`` (medians
and 10/90 % per camera), ``sequence_appearance(root_or_sequence) -> dict``, ``REAL_FOOTAGE_BAND``,
``band_for`` and ``in_band``.

What is implemented, precisely (per image; every statistic is a ratio, so the units cancel):

- Luminance: the stored image as ``core.images.read_image`` returns it (the project's one reader:
  a colour file becomes luminance there), as float64 in stored units.
- Regions: the true sky mask of the frame (``masks/CAM/FRAME.png``, sky where >= 128) eroded by
  3 px with a 7 x 7 square (a pixel stays only if every pixel within 3 px in x and in y is of its
  region); the ground is the mask's complement, eroded the same way. The image border is not a
  boundary: pixels beyond it count as being of the region (``cv2.erode``'s default border), so
  only the sky-ground boundary erodes.
- ``michelson`` = (sky mean - ground mean) / (sky mean + ground mean).
- ``sky_cov`` = sky std (population, ddof 0) / sky mean.
- ``sky_grad`` = |mean over the sky pixels of the top third of the rows that hold sky - the same
  over the lowest tenth of those rows| / sky mean. The rows that hold sky are the image rows with
  at least one (eroded) sky pixel, n of them, top to bottom; the top third is the first
  ceil(n / 3), the lowest tenth the last ceil(n / 10); each mean is over the pixels, not the rows.
- ``sky_clipped`` = share of sky pixels >= 0.98 of full scale. Full scale is the largest value
  the stored format holds: 255 for 8 bits; for 16-bit files stored MSB-aligned with a bit depth b
  (the rig's ``sensor.bit_depth`` in sequence.json), (2^b - 1) * 2^(16 - b), e.g. 65520 for 12
  bits; 65535 for 16-bit files of a sequence that names no bit depth (imported footage).
- ``ground_edges`` = Canny edge pixels per ground pixel, counted over the (eroded) ground: the
  whole frame is scaled to its 1-99 % range (``numpy.percentile``, linear) in 8 bits,
  ``round(clip((L - p1) / (p99 - p1), 0, 1) * 255)`` (all 0 when p99 <= p1), blurred by
  ``cv2.GaussianBlur`` with sigma 1 px (OpenCV's kernel size for it, 7 x 7), then
  ``cv2.Canny(blurred, 50, 150)`` (3 x 3 Sobel, L1 gradient).

Further statistics: ``ground_cov`` (ground std / ground mean), ``sky_level`` and ``ground_level``
(the regions' means as fractions of full scale: how bright the picture is) and
``horizon_width_px``, the horizon's 10-90 % edge width: the mean luminance of the uneroded regions
in bins of whole-pixel distance from the mask's boundary (``cv2.distanceTransform``, L2), a pixel
at distance k lying k - 0.5 px off the boundary, from 8 px on the sky side to 8 px on the ground
side; its levels are the means of the three outermost bins of each side, and the width is the
distance between the profile's first crossings of 10 % and 90 % of the step, interpolated
linearly (NaN when the step is below 1 % of full scale). A sharp, pixel-sampled edge is 0.8 px.
A statistic whose region is empty is NaN.

Summaries (``summarize``) are over the images that show a horizon (``shows_horizon``: both regions
keep pixels after the erosion), as every frame of the real footage does: a camera pitched steeply
down shows ground nearer and in more detail than any forward-looking frame, and would move the
ground's figures away from what the band describes. A sequence none of whose images shows one is
summarized over all of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pandas as pd
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.images import read_image, read_mask
from horizon_bench.core.progress import Progress
from horizon_bench.scenes.sequence import Sequence, read_sequence

EROSION_PX = 3
CLIP_FRACTION = 0.98
CANNY_LOW, CANNY_HIGH = 50, 150
BLUR_SIGMA_PX = 1.0
PROFILE_PX = 8  # how far the horizon's edge profile reaches into each region
LEVEL_BINS = 3  # outermost bins of each side that give the profile's levels
MIN_STEP = 0.01  # of full scale: a smaller step has no width to measure

# The issue's five, then the others; the order of every table.
ISSUE_STATISTICS = ("michelson", "sky_cov", "sky_grad", "sky_clipped", "ground_edges")
STATISTICS = (*ISSUE_STATISTICS, "ground_cov", "sky_level", "ground_level", "horizon_width_px")


@dataclass(frozen=True)
class Band:
    """A closed range of a statistic's per-sequence median; None leaves a side open."""

    low: float | None = None
    high: float | None = None

    def holds(self, value: float) -> bool | None:
        """Whether ``value`` lies inside (None for a missing value)."""
        if value is None or not math.isfinite(value):
            return None
        return (self.low is None or value >= self.low) and (self.high is None or value <= self.high)

    def text(self) -> str:
        if self.low is None:
            return f"<= {self.high:g}"
        return f">= {self.low:g}" if self.high is None else f"{self.low:g}-{self.high:g}"


# The real footage's 10-90 % ranges over frames (issue #21, point 4): the band every clear-air
# preset's medians are to fall in at 640x480. Open water shows fewer edges (WATER_GROUND_EDGES).
REAL_FOOTAGE_BAND: dict[str, Band] = {
    "michelson": Band(0.2, 0.7),
    "sky_cov": Band(None, 0.19),
    "sky_grad": Band(None, 0.28),
    "sky_clipped": Band(None, 0.6),
    "ground_edges": Band(0.02, 0.13),
}
WATER_GROUND_EDGES = Band(0.005, None)


def band_for(statistic: str, water: bool = False) -> Band | None:
    """The real-footage band of ``statistic`` (None for one without a band); ``water``: open water."""
    if water and statistic == "ground_edges":
        return WATER_GROUND_EDGES
    return REAL_FOOTAGE_BAND.get(statistic)


def in_band(statistic: str, value: float, water: bool = False) -> bool | None:
    """Whether a median lies in the real-footage band (None: no band, or no value)."""
    band = band_for(statistic, water)
    return None if band is None else band.holds(value)


def full_scale(dtype: np.dtype, bit_depth: int | None = None) -> float:
    """The largest value a stored image holds: 255 for uint8; for uint16 MSB-aligned at
    ``bit_depth`` bits (None: 16), ``(2^b - 1) * 2^(16 - b)``."""
    if np.dtype(dtype) == np.uint8:
        return 255.0
    if np.dtype(dtype) != np.uint16:
        raise HorizonBenchError(f"image dtype {np.dtype(dtype)} is not allowed: images are uint8 or uint16")
    b = 16 if bit_depth is None else int(bit_depth)
    if not 1 <= b <= 16:
        raise HorizonBenchError(f"sensor.bit_depth = {b} is not allowed: must be 1 to 16 for a 16-bit image")
    return float((2**b - 1) * 2 ** (16 - b))


def _erode(region: np.ndarray) -> np.ndarray:
    kernel = np.ones((2 * EROSION_PX + 1, 2 * EROSION_PX + 1), np.uint8)
    return cv2.erode(region.astype(np.uint8), kernel).astype(bool)  # border counts as the region


def edge_image(lum: np.ndarray) -> np.ndarray:
    """Canny(50, 150) edges (bool) of a frame scaled to its 1-99 % range in 8 bits, blurred (sigma 1 px)."""
    p1, p99 = np.percentile(lum, [1.0, 99.0])
    if p99 > p1:
        scaled = np.rint(np.clip((lum - p1) / (p99 - p1), 0.0, 1.0) * 255.0).astype(np.uint8)
    else:
        scaled = np.zeros(lum.shape, np.uint8)
    blurred = cv2.GaussianBlur(scaled, (0, 0), BLUR_SIGMA_PX)
    return cv2.Canny(blurred, CANNY_LOW, CANNY_HIGH) > 0


def _ratio(a: float, b: float) -> float:
    return a / b if b > 0 and math.isfinite(a) else math.nan


def _sky_gradient(lum: np.ndarray, sky: np.ndarray, sky_mean: float) -> float:
    rows = np.flatnonzero(sky.any(axis=1))
    if rows.size == 0:
        return math.nan
    top, low = rows[: math.ceil(rows.size / 3)], rows[-math.ceil(rows.size / 10) :]
    top_mean = lum[top][sky[top]].mean()
    low_mean = lum[low][sky[low]].mean()
    return _ratio(abs(top_mean - low_mean), sky_mean)


def horizon_width(lum: np.ndarray, sky: np.ndarray, scale: float) -> float:
    """The horizon's 10-90 % edge width (px) across the boundary of the mask ``sky`` (uneroded)."""
    if sky.all() or not sky.any():
        return math.nan
    d_sky = cv2.distanceTransform(sky.astype(np.uint8), cv2.DIST_L2, 5)
    d_ground = cv2.distanceTransform((~sky).astype(np.uint8), cv2.DIST_L2, 5)
    dist = np.where(sky, -d_sky, d_ground)
    k = np.rint(dist).astype(int)
    positions, levels = [], []
    for step in [*range(-PROFILE_PX, 0), *range(1, PROFILE_PX + 1)]:
        sel = k == step
        if not sel.any():
            return math.nan
        positions.append(step - 0.5 * np.sign(step))
        levels.append(lum[sel].mean())
    pos, prof = np.array(positions), np.array(levels)
    sky_level, ground_level = prof[:LEVEL_BINS].mean(), prof[-LEVEL_BINS:].mean()
    step_size = sky_level - ground_level
    if abs(step_size) < MIN_STEP * scale:
        return math.nan
    frac = (sky_level - prof) / step_size  # 0 at the sky's level, 1 at the ground's
    return _crossing(pos, frac, 0.9) - _crossing(pos, frac, 0.1)


def _crossing(pos: np.ndarray, frac: np.ndarray, level: float) -> float:
    """Where ``frac`` first reaches ``level`` going from the sky side, interpolated linearly."""
    i = int(np.argmax(frac >= level))
    if i == 0:
        return float(pos[0])
    f0, f1 = frac[i - 1], frac[i]
    return float(pos[i - 1] + (level - f0) / (f1 - f0) * (pos[i] - pos[i - 1]))


def measure_image(image: np.ndarray, sky: np.ndarray, scale: float) -> dict[str, float]:
    """Every statistic of :data:`STATISTICS` for one luminance ``image`` (H x W, stored units),
    its true sky mask ``sky`` (bool, True = sky) and its full scale ``scale`` (stored units)."""
    lum = np.asarray(image, np.float64)
    sky = np.asarray(sky, bool)
    if lum.ndim != 2 or lum.shape != sky.shape:
        raise HorizonBenchError(f"image {lum.shape} and sky mask {sky.shape} must be one H x W size")
    sky_core, ground_core = _erode(sky), _erode(~sky)
    s, g = lum[sky_core], lum[ground_core]
    sky_mean = float(s.mean()) if s.size else math.nan
    ground_mean = float(g.mean()) if g.size else math.nan
    edges = edge_image(lum)
    return {
        "michelson": _ratio(sky_mean - ground_mean, sky_mean + ground_mean),
        "sky_cov": _ratio(float(s.std()), sky_mean) if s.size else math.nan,
        "sky_grad": _sky_gradient(lum, sky_core, sky_mean),
        "sky_clipped": float((s >= CLIP_FRACTION * scale).mean()) if s.size else math.nan,
        "ground_edges": float(edges[ground_core].mean()) if g.size else math.nan,
        "ground_cov": _ratio(float(g.std()), ground_mean) if g.size else math.nan,
        "sky_level": sky_mean / scale,
        "ground_level": ground_mean / scale,
        "horizon_width_px": horizon_width(lum, sky, scale),
    }


def shows_horizon(sky: np.ndarray) -> bool:
    """Whether the sky mask ``sky`` (bool, True = sky) keeps both sky and ground after the erosion."""
    sky = np.asarray(sky, bool)
    return bool(_erode(sky).any() and _erode(~sky).any())


def bit_depth(seq: Sequence) -> int | None:
    """The rig's sensor bit depth sequence.json records (None: not named, as in imported footage)."""
    sensor = seq.meta.get("spec", {}).get("rig", {}).get("sensor", {})
    value = sensor.get("bit_depth") if isinstance(sensor, dict) else None
    return int(value) if isinstance(value, int) and not isinstance(value, bool) else None


def is_open_water(seq: Sequence) -> bool:
    """Whether the sequence's ground is open water (its band of ``ground_edges`` is lower)."""
    terrain = seq.meta.get("spec", {}).get("terrain", {})
    return isinstance(terrain, dict) and terrain.get("kind") == "sea"


def sample_frames(numbers: list[int], frames: int | None) -> list[int]:
    """At most ``frames`` of the sorted frame ``numbers``, evenly spaced, first and last included (None: all)."""
    if frames is None or frames >= len(numbers):
        return list(numbers)
    if frames < 1:
        raise HorizonBenchError(f"--frames = {frames} is not allowed: must be at least 1")
    picks = np.unique(np.rint(np.linspace(0, len(numbers) - 1, frames)).astype(int))
    return [numbers[i] for i in picks]


def _open(root_or_sequence: str | Path | Sequence) -> Sequence:
    return root_or_sequence if isinstance(root_or_sequence, Sequence) else read_sequence(root_or_sequence)


def measure_sequence(
    root_or_sequence: str | Path | Sequence, frames: int | None = None, progress: Progress | None = None
) -> pd.DataFrame:
    """One row per frame and camera that has an image and a sky mask: ``frame``, ``camera``,
    ``horizon`` (:func:`shows_horizon`) and :data:`STATISTICS`; ``frames``: a sample of at most
    that many frames, evenly spaced (None: all). Reads only (no lock): images and masks through ``core.images``."""
    seq = _open(root_or_sequence)
    rows = seq.frames[seq.frames["image"].notna() & seq.frames["mask"].notna()]
    chosen = set(sample_frames(sorted(set(rows["frame"].astype(int))), frames))
    rows = rows[rows["frame"].astype(int).isin(chosen)]
    depth = bit_depth(seq)
    out = []
    for done, row in enumerate(rows.itertuples(index=False), start=1):
        cam = str(row.camera)
        entry = seq.meta["cameras"][cam]
        size = (int(entry["width"]), int(entry["height"]))
        image = read_image(seq.root / str(row.image), size)
        sky = read_mask(seq.root / str(row.mask), size)
        stats = measure_image(image, sky, full_scale(image.dtype, depth))
        out.append({"frame": int(row.frame), "camera": cam, "horizon": shows_horizon(sky), **stats})
        if progress:
            progress(f"appearance {seq.root.name}", done, len(rows))
    return pd.DataFrame(out, columns=["frame", "camera", "horizon", *STATISTICS])


def _summary_row(camera: str, df: pd.DataFrame, kept: pd.Series) -> dict[str, Any]:
    used = df[kept]
    row: dict[str, Any] = {"camera": camera, "frames": int(used["frame"].nunique()),
                           "no_horizon_images": int((~kept).sum())}  # fmt: skip
    for stat in STATISTICS:
        values = used[stat].to_numpy(float)
        values = values[np.isfinite(values)]
        q = np.percentile(values, [50.0, 10.0, 90.0]) if values.size else [math.nan] * 3
        row[stat], row[f"{stat}_p10"], row[f"{stat}_p90"] = (float(v) for v in q)
    return row


def summarize(df: pd.DataFrame) -> pd.DataFrame:
    """Medians over frames (column named as the statistic) and the 10 % and 90 % points
    (``STAT_p10``, ``STAT_p90``) of :func:`measure_sequence`'s rows that show a horizon (all of
    them where none of the sequence's does: decided once for the sequence): one row ``all`` (every
    camera) and, when there are several cameras, one per camera (NaN where a camera has none of the
    images kept); missing values are left out of each. ``frames``: the frames summarized;
    ``no_horizon_images``: the frame-camera images left out because they show no horizon. A table
    without a ``horizon`` column counts every image as showing one."""
    if "horizon" in df:
        if df["horizon"].isna().any():
            raise HorizonBenchError("the appearance table's horizon column must be bool, without missing values")
        shown = df["horizon"].astype(bool)
    else:
        shown = pd.Series(True, index=df.index)
    kept = shown if shown.any() else pd.Series(True, index=df.index)
    camera = df["camera"].astype(str)
    cams = sorted(camera.unique())
    rows = [_summary_row("all", df, kept)]
    if len(cams) > 1:
        for c in cams:
            sel = camera == c
            rows.append(_summary_row(c, df[sel], kept[sel]))
    return pd.DataFrame(rows)


def sequence_appearance(root_or_sequence: str | Path | Sequence, frames: int | None = None) -> dict[str, Any]:
    """A sequence's appearance in brief: ``open_water``, ``frames`` (those whose images the medians
    are over), ``no_horizon_images`` left out, ``medians`` over its images that show a horizon (:func:`summarize`;
    :data:`STATISTICS`), ``band`` (the real-footage band of each of the
    issue's five, as text) and ``in_band`` (each of their medians inside it, or None without a
    value); empty medians and marks when the sequence has no pictures with masks."""
    seq = _open(root_or_sequence)
    water = is_open_water(seq)
    bands = {s: band_for(s, water).text() for s in ISSUE_STATISTICS}
    df = measure_sequence(seq, frames)
    if df.empty:
        return {"open_water": water, "frames": 0, "no_horizon_images": 0, "medians": {}, "band": bands, "in_band": {}}
    all_row = summarize(df).iloc[0]
    medians = {s: float(all_row[s]) for s in STATISTICS}
    return {
        "open_water": water,
        "frames": int(all_row["frames"]),
        "no_horizon_images": int(all_row["no_horizon_images"]),
        "medians": medians,
        "band": bands,
        "in_band": {s: in_band(s, medians[s], water) for s in ISSUE_STATISTICS},
    }


def report(roots: list[str | Path], frames: int | None = None, progress: Progress | None = None) -> dict[str, Any]:
    """``horizon-bench appearance``: the real-footage ``band`` of each of the issue's statistics
    (as text) and, per sequence, its ``summarize`` rows (``cameras``: ``all`` first), each with
    ``in_band`` marks of its medians; ``frames`` as :func:`measure_sequence` takes it."""
    out = []
    for root in roots:
        seq = read_sequence(root)
        water = is_open_water(seq)
        summary = summarize(measure_sequence(seq, frames, progress))
        rows = []
        for rec in summary.to_dict("records"):
            rec["in_band"] = {s: in_band(s, rec[s], water) for s in ISSUE_STATISTICS}
            rows.append(rec)
        out.append({"sequence": str(root), "open_water": water, "cameras": rows})
    band = {s: REAL_FOOTAGE_BAND[s].text() for s in ISSUE_STATISTICS}
    return {"band": band, "water_ground_edges": WATER_GROUND_EDGES.text(), "sequences": out}
