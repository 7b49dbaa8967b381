"""A straight line under k1/k2 distortion: the exact degree-5 polynomial (paper eq. 1, corrected).

The line ``p(t) = (u0, v0) + t (du, dv)`` in undistorted normalized coordinates has
``r^2 = A t^2 + B t + C`` with ``A = du^2 + dv^2``, ``B = 2 (u0 du + v0 dv)``, ``C = u0^2 + v0^2``,
and the distortion factor is the quartic ``alpha t^4 + beta t^3 + gamma t^2 + delta t + eps`` with

    alpha = k2 A^2                 beta  = 2 k2 A B
    gamma = k2 (2 A C + B^2) + k1 A   delta = 2 k2 B C + k1 B     eps = k2 C^2 + k1 C + 1

(the paper prints ``beta = k2 A B`` and ``a3 = beta u0 + gamma beta du``; both are typos). The
distorted coordinate is the quartic times ``u0 + t du``, a quintic with
``a5 = alpha du, a4 = alpha u0 + beta du, a3 = beta u0 + gamma du, a2 = gamma u0 + delta du,
a1 = delta u0 + eps du, a0 = eps u0``; the same with v for ``b_i``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.lines import HorizonLine


def distortion_quartic(p0: np.ndarray, direction: np.ndarray, k1: float, k2: float) -> np.ndarray:
    """Coefficients (alpha, beta, gamma, delta, eps) of ``1 + k1 r^2 + k2 r^4`` along the line."""
    u0, v0 = p0
    du, dv = direction
    a = du * du + dv * dv
    b = 2.0 * (u0 * du + v0 * dv)
    c = u0 * u0 + v0 * v0
    return np.array(
        [
            k2 * a * a,
            2.0 * k2 * a * b,
            k2 * (2.0 * a * c + b * b) + k1 * a,
            2.0 * k2 * b * c + k1 * b,
            k2 * c * c + k1 * c + 1.0,
        ]
    )


def quintic_coefficients(p0: np.ndarray, direction: np.ndarray, k1: float, k2: float) -> tuple[np.ndarray, np.ndarray]:
    """(a, b): coefficients a_0..a_5 and b_0..b_5 (lowest order first) of the distorted line."""
    alpha, beta, gamma, delta, eps = distortion_quartic(p0, direction, k1, k2)
    u0, v0 = p0
    du, dv = direction

    def coeffs(s0: float, ds: float) -> np.ndarray:
        return np.array(
            [
                eps * s0,
                delta * s0 + eps * ds,
                gamma * s0 + delta * ds,
                beta * s0 + gamma * ds,
                alpha * s0 + beta * ds,
                alpha * ds,
            ]
        )

    return coeffs(u0, du), coeffs(v0, dv)


def _real_roots(coeffs_low_first: np.ndarray, bound: float) -> np.ndarray:
    """Real roots in ``[-bound, bound]``. Leading terms that are negligible next to the others
    only add roots far beyond the bound, so they are dropped before solving."""
    c = np.asarray(coeffs_low_first, float)[::-1]
    big = np.max(np.abs(c), initial=0.0)
    keep = np.flatnonzero(np.abs(c) > 1e-15 * big)
    if keep.size == 0 or keep[0] == c.size - 1:
        return np.empty(0)
    roots = np.roots(c[keep[0] :])
    scale = np.maximum(1.0, np.abs(roots))
    real = roots[np.abs(roots.imag) <= 1e-7 * scale].real
    return np.sort(real[np.abs(real) <= bound])


@dataclass(frozen=True)
class DistortedLine:
    """The image of a straight undistorted line: ``u(t) = sum a_i t^i`` and ``v(t)`` in pixels."""

    camera: Camera
    p0: np.ndarray
    direction: np.ndarray
    a: np.ndarray  # normalized-coordinate coefficients, lowest order first
    b: np.ndarray

    @classmethod
    def from_line(cls, camera: Camera, line: HorizonLine) -> DistortedLine:
        """Parameterize ``line`` from its foot point, with unit direction ``(ny, -nx)``; t in normalized units."""
        p0, direction = line.foot, line.direction
        a, b = quintic_coefficients(p0, direction, camera.k1, camera.k2)
        return cls(camera, p0, direction, a, b)

    @property
    def pixel_coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        """Coefficients of u(t) and v(t) in pixels (lowest order first)."""
        # The pixel map is affine: the constant term maps as a point, the others as differences.
        pu, pv = self.camera.normalized_to_pixel(self.a, self.b)
        u0, v0 = self.camera.normalized_to_pixel(0.0, 0.0)
        pu[1:] -= u0
        pv[1:] -= v0
        return pu, pv

    def normalized(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Distorted normalized coordinates at parameter ``t``."""
        t = np.asarray(t, float)
        return np.polynomial.polynomial.polyval(t, self.a), np.polynomial.polynomial.polyval(t, self.b)

    def pixel(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates at parameter ``t``."""
        pu, pv = self.pixel_coefficients
        t = np.asarray(t, float)
        return np.polynomial.polynomial.polyval(t, pu), np.polynomial.polynomial.polyval(t, pv)

    def tangent(self, t) -> tuple[np.ndarray, np.ndarray]:
        """``(du/dt, dv/dt)`` in pixels per unit t (paper eq. 2)."""
        pu, pv = self.pixel_coefficients
        t = np.asarray(t, float)
        d = np.polynomial.polynomial.polyder
        return np.polynomial.polynomial.polyval(t, d(pu)), np.polynomial.polynomial.polyval(t, d(pv))

    def limits(self) -> list[tuple[float, float]]:
        """The t-intervals where the curve lies inside the image, in increasing t.

        Breakpoints are the real roots of the four border quintics (constant term included),
        plus the roots of ``r(t)^2 = r_max^2`` where ``r_max`` is the undistorted corner radius:
        past it the model is outside its calibrated, one-to-one range and may fold back.
        """
        cam = self.camera
        pu, pv = self.pixel_coefficients
        ul, ur, vt, vb = cam.bounds
        aa = self.direction @ self.direction
        bb = 2.0 * (self.p0 @ self.direction)
        cc = self.p0 @ self.p0
        r_max2 = cam.undistorted_corner_radius() ** 2 * (1.0 + 1e-9)
        # Beyond |t| = bound the line is farther out than r_max: nothing there is inside.
        bound = 2.0 * (np.sqrt(r_max2) + np.sqrt(cc)) / np.sqrt(aa) + 1.0
        breaks = [_real_roots(pu - np.eye(6)[0] * edge, bound) for edge in (ul, ur)]
        breaks += [_real_roots(pv - np.eye(6)[0] * edge, bound) for edge in (vt, vb)]
        breaks.append(_real_roots(np.array([cc - r_max2, bb, aa]), bound))
        ts = np.unique(np.concatenate(breaks))
        if ts.size < 2:
            return []
        mids = 0.5 * (ts[:-1] + ts[1:])
        u, v = self.pixel(mids)
        inside = cam.contains(u, v) & (aa * mids**2 + bb * mids + cc <= r_max2)
        intervals: list[tuple[float, float]] = []
        for i in np.flatnonzero(inside):
            t0, t1 = float(ts[i]), float(ts[i + 1])
            if intervals and intervals[-1][1] == t0:
                intervals[-1] = (intervals[-1][0], t1)
            else:
                intervals.append((t0, t1))
        return intervals

    def polyline(self, spacing_px: float = 2.0) -> list[np.ndarray]:
        """Dense pixel polylines (M, 2), one per inside interval, points about ``spacing_px`` apart."""
        out = []
        for t0, t1 in self.limits():
            ts = np.linspace(t0, t1, 64)
            u, v = self.pixel(ts)
            length = float(np.sum(np.hypot(np.diff(u), np.diff(v))))
            n = max(2, int(np.ceil(length / spacing_px)) + 1)
            ts = np.linspace(t0, t1, n)
            out.append(np.stack(self.pixel(ts), axis=-1))
        return out
