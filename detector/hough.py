"""A vision-only Hough detector (no AHRS prior) on a downscaled, blurred copy of the image.

Canny edges, then the first ``candidates`` lines of ``cv2.HoughLines``; each is ranked by its
support, the number of edge pixels within ``band_px`` of it times the absolute difference of
the mean brightness on its two sides (pixels farther than ``3 band_px`` from it). The winner's
edge pixels are refitted by total least squares in undistorted normalized coordinates of the
full frame; the normal is turned towards the darker side (the ground), and flipped back if that
makes ``|roll|`` exceed ``max_roll_deg``. Invalid without enough edges, contrast or inliers."""

from __future__ import annotations

import math
from typing import Annotated

import cv2
import numpy as np
from horizon_bench.detector.base import Detection, Detector, FrameInput, Params, normalize_image, size_mismatch
from horizon_bench.detector.prior import to_pixels
from horizon_bench.scenes.lines import fit_line_tls
from pydantic import Field


class HoughParams(Params):
    max_width: Annotated[int, Field(ge=64, le=8192)] = 640
    blur_sigma: Annotated[float, Field(ge=0.0, le=20.0)] = 1.5
    candidates: Annotated[int, Field(ge=1, le=100)] = 12
    band_px: Annotated[float, Field(gt=0.0, le=50.0)] = 4.0
    min_inliers: Annotated[int, Field(ge=2)] = 30
    min_contrast: Annotated[float, Field(ge=0.0, le=1.0)] = 0.01
    # The ground is the darker side, unless that would make |roll| > max_roll_deg: then the
    # aircraft is taken to be upright, as for ettinger (monochrome cannot tell the two apart).
    max_roll_deg: Annotated[float, Field(gt=0.0, le=180.0)] = 90.0


class Hough(Detector):
    name = "hough"
    Params = HoughParams
    uses_prior = False

    def detect(self, image: np.ndarray, frame: FrameInput) -> Detection:
        p = self.params
        cam = frame.calibration.camera
        img = normalize_image(image)
        if (mismatch := size_mismatch(img, cam)) is not None:
            return mismatch
        scale = min(1.0, p.max_width / cam.width)
        small = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA) if scale < 1 else img
        if p.blur_sigma > 0:
            small = cv2.GaussianBlur(small, (0, 0), p.blur_sigma)
        u8 = np.clip(small * 255.0, 0, 255).astype(np.uint8)
        med = float(np.median(u8))
        edges = cv2.Canny(u8, max(5.0, 0.4 * med), max(15.0, 1.0 * med), L2gradient=True)
        ev, eu = np.nonzero(edges)
        if len(eu) < p.min_inliers:
            return Detection(valid=False, extra={"reason": "no edges"})
        lines = cv2.HoughLines(edges, 1, math.radians(0.5), max(20, p.min_inliers // 2))
        if lines is None:
            return Detection(valid=False, extra={"reason": "no lines"})
        hh, ww = small.shape
        vv, uu = np.mgrid[0:hh, 0:ww]
        best = None
        for rho, theta in lines[: p.candidates, 0]:
            dist = uu * math.cos(theta) + vv * math.sin(theta) - rho
            a, b = small[dist < -3 * p.band_px], small[dist > 3 * p.band_px]
            if a.size < 50 or b.size < 50:
                continue
            contrast = abs(float(a.mean()) - float(b.mean()))
            near = np.abs(eu * math.cos(theta) + ev * math.sin(theta) - rho) < p.band_px
            support = int(near.sum()) * contrast
            if best is None or support > best[0]:
                best = (support, near, contrast)
        if best is None or best[2] < p.min_contrast or best[1].sum() < p.min_inliers:
            return Detection(valid=False, extra={"reason": "no horizon-like line"})
        _, near, contrast = best
        # Refit through the edge pixels in undistorted normalized coordinates of the full frame.
        u_full = (eu[near] + 0.5) / scale - 0.5
        v_full = (ev[near] + 0.5) / scale - 0.5
        x, y = cam.pixel_to_undistorted(u_full, v_full)
        pts = np.stack([x, y], -1)
        line = fit_line_tls(pts, pts.mean(0) + np.array([0.0, 1.0]))
        # Orient the normal towards the darker side (ground).
        rays = cam.pixel_rays()
        side = line.signed_distance(rays[..., 0] / rays[..., 2], rays[..., 1] / rays[..., 2]) > 0
        if side.all() or not side.any():
            return Detection(valid=False, extra={"reason": "line does not split the image"})
        if img[side].mean() > img[~side].mean():
            line = type(line)(-line.nx, -line.ny, -line.d)
        if abs(line.roll_deg) > p.max_roll_deg:
            line = type(line)(-line.nx, -line.ny, -line.d)
        px = to_pixels(cam, line)
        return Detection(valid=True, line=line, point_px=px.point, normal_px=px.normal, score=contrast)
