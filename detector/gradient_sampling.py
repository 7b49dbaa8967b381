"""The paper's gradient-sampling search (section 2.4 and its Algorithm), with native distortion.

Base points lie on the AHRS prior line elongated to ``length_factor`` times the image width,
centred on the middle of its visible part. For every rotation about that centre and every shift
along the rotated normal, a sky set H and a ground set L of points lie ``gap_steps`` shift steps
on either side of the candidate line; both are distorted to pixel positions (in the native
variant) and read at the nearest pixel. A candidate's score is the mean of ``img(H) - img(L)``
over the pairs whose both points lie in the image; the best candidate wins.

Lines live in ideal pixels (the pinhole image of the camera matrix, see ``detector.prior``);
the normal points to the ground, so H is at ``shift - gap`` and L at ``shift + gap``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Annotated

import numpy as np
from horizon_bench.detector.base import Detection, Detector, FrameInput, Params, raw_image, size_mismatch
from horizon_bench.detector.kernels import search_kernel
from horizon_bench.detector.prior import PixelLine, Prior, ahrs_prior, from_pixels
from horizon_bench.scenes.camera import Camera
from pydantic import Field, model_validator

# The most candidate lines one search may try (about 10 s per frame in the compiled kernel).
MAX_CANDIDATES = 1_000_000


class GradientSamplingParams(Params):
    samples: Annotated[int, Field(ge=2, le=4096)] = 20
    deg_range: Annotated[float, Field(ge=0.0, le=90.0)] = 15.0
    deg_step: Annotated[float, Field(gt=0.0, le=90.0)] = 1.0
    shift_range_px: Annotated[float, Field(ge=0.0, le=10000.0)] = 120.0
    shift_step_px: Annotated[float, Field(gt=0.0, le=1000.0)] = 5.0
    gap_steps: Annotated[int, Field(ge=1, le=100)] = 1
    length_factor: Annotated[float, Field(gt=0.0, le=10.0)] = 2.0
    min_pairs: Annotated[int, Field(ge=1)] = 3
    # The best mean sky-ground difference, in full-scale units, must reach this for a valid
    # detection; it must clear the largest difference that noise alone makes over all candidates.
    min_contrast: Annotated[float, Field(ge=0.0, le=1.0)] = 0.03
    # None: native distortion handling when the camera has distortion, straight lines otherwise.
    distortion: bool | None = None

    @model_validator(mode="after")
    def _bounded_search(self) -> GradientSamplingParams:
        # Each bound passes alone, yet tiny steps together ask for billions of candidates (GiB of memory).
        rotations = 2 * math.floor(self.deg_range / self.deg_step + 1e-9) + 1
        shifts = 2 * self.shift_steps + 1
        if rotations * shifts > MAX_CANDIDATES:
            raise ValueError(
                f"deg_range {self.deg_range:g} / deg_step {self.deg_step:g} and shift_range_px {self.shift_range_px:g}"
                f" / shift_step_px {self.shift_step_px:g} give {rotations} x {shifts} ="
                f" {rotations * shifts:.3g} candidate lines; at most {MAX_CANDIDATES:.0e} are allowed"
                " (raise deg_step or shift_step_px)"
            )
        return self

    @property
    def shift_steps(self) -> int:
        """K: the candidates lie at k shift steps from the prior, for k in -K..K."""
        return math.floor(self.shift_range_px / self.shift_step_px + 1e-9)


@dataclass(frozen=True)
class SearchGrid:
    """The candidate set in ideal pixels around one prior."""

    center: np.ndarray  # (2,)
    normal: np.ndarray  # (2,) unit, to the ground
    offsets: np.ndarray  # (samples,) base points along the line, px from the centre
    angles_rad: np.ndarray  # (R,)
    shift_steps: int  # candidates at k * step for k in -K..K
    step_px: float
    gap_steps: int

    @property
    def shifts_px(self) -> np.ndarray:
        return np.arange(-self.shift_steps, self.shift_steps + 1) * self.step_px


def search_grid(prior: Prior, camera: Camera, p: GradientSamplingParams) -> SearchGrid:
    """The rotations, shifts and base points of the Algorithm for a valid prior."""
    n_rot = math.floor(p.deg_range / p.deg_step + 1e-9)
    angles = np.radians(np.arange(-n_rot, n_rot + 1) * p.deg_step)
    half = 0.5 * p.length_factor * camera.width
    return SearchGrid(
        center=prior.center,
        normal=prior.pixel_line.normal,
        offsets=np.linspace(-half, half, p.samples),
        angles_rad=angles,
        shift_steps=p.shift_steps,
        step_px=p.shift_step_px,
        gap_steps=p.gap_steps,
    )


def candidate_line(grid: SearchGrid, rot_index: int, shift_index: int) -> PixelLine:
    """The candidate line of a rotation and a shift index (0 .. 2K) in ideal pixels."""
    a = grid.angles_rad[rot_index]
    c, s = math.cos(a), math.sin(a)
    n = np.array([c * grid.normal[0] - s * grid.normal[1], s * grid.normal[0] + c * grid.normal[1]])
    shift = (shift_index - grid.shift_steps) * grid.step_px
    return PixelLine(grid.center + shift * n, n)


def search_reference(img: np.ndarray, camera: Camera, grid: SearchGrid, distort: bool, min_pairs: int):
    """The Algorithm written plainly, candidate by candidate: (rotation index, shift index, score, scores)."""
    h, w = img.shape
    n0 = grid.normal
    d0 = np.array([n0[1], -n0[0]])
    scores = np.full((len(grid.angles_rad), 2 * grid.shift_steps + 1), -np.inf)
    best = (-1, -1, -np.inf)
    gap = grid.gap_steps * grid.step_px
    for r, a in enumerate(grid.angles_rad):
        c, s = math.cos(a), math.sin(a)
        n = np.array([c * n0[0] - s * n0[1], s * n0[0] + c * n0[1]])
        d = np.array([c * d0[0] - s * d0[1], s * d0[0] + c * d0[1]])
        rotated = grid.center[None, :] + grid.offsets[:, None] * d[None, :]
        for k, shift in enumerate(grid.shifts_px):
            sky = rotated + (shift - gap) * n
            ground = rotated + (shift + gap) * n
            if distort:
                sky = np.stack(camera.undistorted_to_pixel(*camera.pixels_to_normalized(sky).T), -1)
                ground = np.stack(camera.undistorted_to_pixel(*camera.pixels_to_normalized(ground).T), -1)
            su, sv = np.floor(sky[:, 0] + 0.5).astype(int), np.floor(sky[:, 1] + 0.5).astype(int)
            gu, gv = np.floor(ground[:, 0] + 0.5).astype(int), np.floor(ground[:, 1] + 0.5).astype(int)
            ok = (su >= 0) & (su < w) & (sv >= 0) & (sv < h) & (gu >= 0) & (gu < w) & (gv >= 0) & (gv < h)
            if ok.sum() < min_pairs:
                continue
            total = 0.0
            for i in np.flatnonzero(ok):
                total += float(img[sv[i], su[i]]) - float(img[gv[i], gu[i]])
            score = total / ok.sum()
            scores[r, k] = score
            if score > best[2]:
                best = (r, k, score)
    return best[0], best[1], best[2], scores


@functools.lru_cache(maxsize=32)
def ideal_extent(camera: Camera, distort: bool) -> tuple[float, float, float, float]:
    """(u0, u1, v0, v1): a box in ideal pixels that holds every point imaged inside the frame."""
    ul, ur, vt, vb = camera.bounds
    if not distort:
        return ul, ur, vt, vb
    s = np.linspace(0.0, 1.0, 257)
    u = np.concatenate([ul + s * (ur - ul), ul + s * (ur - ul), np.full_like(s, ul), np.full_like(s, ur)])
    v = np.concatenate([np.full_like(s, vt), np.full_like(s, vb), vt + s * (vb - vt), vt + s * (vb - vt)])
    x, y = camera.pixel_to_undistorted(u, v)
    iu, iv = camera.normalized_to_pixel(x, y)
    # The border's image bounds the region (the radial map is monotonic); a pixel of margin
    # covers the sampling between border points.
    return float(iu.min() - 1), float(iu.max() + 1), float(iv.min() - 1), float(iv.max() + 1)


def search_fast(img: np.ndarray, camera: Camera, grid: SearchGrid, distort: bool, min_pairs: int):
    """The compiled search on a raw 2-D image: (rotation index, shift index, score in image units)."""
    box = ideal_extent(camera, distort)
    r, k, score = search_kernel(
        img,
        camera.fx, camera.fy, camera.cx, camera.cy, camera.k1, camera.k2, distort,
        grid.center[0], grid.center[1], grid.normal[0], grid.normal[1],
        grid.offsets, grid.angles_rad, grid.shift_steps, grid.step_px, grid.gap_steps, min_pairs,
        *box,
    )  # fmt: skip
    return int(r), int(k), float(score)


class GradientSampling(Detector):
    """The paper's method: AHRS prior, then the gradient-sampling search with native distortion."""

    name = "gradient-sampling"
    Params = GradientSamplingParams

    def uses_distortion(self, camera: Camera) -> bool:
        p = self.params.distortion
        return camera.has_distortion if p is None else bool(p)

    def search(self, image: np.ndarray, camera: Camera, prior: Prior, distort: bool) -> Detection:
        """Run the search around ``prior`` on ``image`` (already normalized or not)."""
        if not prior.valid:
            return Detection(valid=False, extra={"reason": "prior off the image"})
        img, full_scale = raw_image(image)
        if (mismatch := size_mismatch(img, camera)) is not None:
            return mismatch
        grid = search_grid(prior, camera, self.params)
        r, k, score = search_fast(img, camera, grid, distort, self.params.min_pairs)
        score /= full_scale
        if r < 0 or not score >= self.params.min_contrast:
            return Detection(valid=False, score=score if r >= 0 else math.nan, extra={"reason": "no contrast"})
        best = candidate_line(grid, r, k)
        return Detection(
            valid=True,
            line=from_pixels(camera, best),
            point_px=best.point,
            normal_px=best.normal,
            score=score,
            extra={
                "rotation_deg": math.degrees(grid.angles_rad[r]),
                "shift_px": float(grid.shifts_px[k]),
                "shift_index": k - grid.shift_steps,
            },
        )

    def detect(self, image: np.ndarray, frame: FrameInput) -> Detection:
        cal = frame.calibration
        prior = ahrs_prior(cal, frame.ahrs_yaw_deg, frame.ahrs_pitch_deg, frame.ahrs_roll_deg)
        return self.search(image, cal.camera, prior, self.uses_distortion(cal.camera))
