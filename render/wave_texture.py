"""The sea's waves as one seeded, periodic tile (numpy) that every renderer draws: wave slopes from
a wind sea's spectrum and whitecap foam on its breaking crests.

Heights are a Gaussian field of the Pierson-Moskowitz wavenumber spectrum
``F(k) = (alpha / 2) k^-3 exp(-1.25 (k_p / k)^2)`` (``render.water.peak_wavenumber``) spread as
``cos^2`` about a seeded wind direction, synthesized by FFT on a tile of whole peak wavelengths
(so it repeats seamlessly) up to ``RESOLVED_BAND`` peak wavenumbers. The slopes ``dh/dx, dh/dy`` give
the resolved normals ``normalize(-dh/dx, -dh/dy, 1)``; the slopes of shorter waves stay in the
BSDF's roughness (``render.water.water_roughness`` of the tile's resolved mean square slope).
Whitecaps: where the crests of the energetic waves (those below ``BREAKING_BAND`` peak
wavenumbers) are sharpest, i.e. where the Jacobian of their horizontal (choppy) displacement is
lowest (Tessendorf 2001), over the share of the surface ``render.water.whitecap_coverage`` gives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from horizon_bench.core.seeding import rng
from horizon_bench.render.water import peak_wavenumber, whitecap_coverage
from horizon_bench.scenes.spec import SequenceSpec

PM_ALPHA = 0.0081  # Phillips' constant of the Pierson-Moskowitz spectrum
TILE_PEAK_WAVELENGTHS = 8  # peak wavelengths per tile side
TEXELS = 1024
# Waves up to this many times the peak wavenumber break into whitecaps (shorter ones ride on them).
BREAKING_BAND = 8.0
# Waves up to this many times the peak wavenumber (10 m long at sea state 4) are drawn in the tile:
# a few pixels wide near the camera at 250 m; the shorter ones, which a pixel would alias into
# sample noise, stay microfacets of the BSDF's roughness.
RESOLVED_BAND = 8.0
# A whitecap's size (m) along the range: beyond the distance where it shrinks below a pixel the
# renderers draw the foam's mean coverage instead of its tile, which a few samples per pixel would
# otherwise turn into speckle (a pixel there averages many whitecaps, as a camera's does).
FOAM_PATCH_M = 4.0


@dataclass(frozen=True)
class SeaTile:
    """One tile of the sea: slopes (texels, texels, 2) as ``dh/dx, dh/dy`` (x east along columns,
    y north along rows, row 0 at v = 0), whitecap foam (texels, texels) in [0, 1], both float32,
    over ``tile_m`` metres."""

    slopes: np.ndarray
    foam: np.ndarray
    tile_m: float

    @property
    def resolved_mss(self) -> float:
        """The mean square slope the tile's normals carry."""
        return float(np.mean(np.sum(self.slopes.astype(np.float64) ** 2, -1)))

    def normals(self) -> np.ndarray:
        """Tangent-space normals (texels, texels, 3) ``normalize(-dh/dx, -dh/dy, 1)``, z up,
        encoded ``(n + 1) / 2`` as normal maps are, float32."""
        n = np.concatenate([-self.slopes, np.ones_like(self.slopes[..., :1])], -1).astype(np.float64)
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
        return (0.5 * (n + 1.0)).astype(np.float32)


def wave_tile_m(sea_state: int, multiple_of_m: float | None = None) -> float:
    """The side (m) of the repeating wave tile, ``TILE_PEAK_WAVELENGTHS`` peak wavelengths; with
    ``multiple_of_m`` the nearest side that divides it, so the waves repeat in step with another
    tile of that size."""
    side = TILE_PEAK_WAVELENGTHS * 2.0 * math.pi / peak_wavenumber(sea_state)
    if multiple_of_m is None:
        return side
    return multiple_of_m / max(1, round(multiple_of_m / side))


def foam_sharp_distance_m(spec: SequenceSpec) -> float:
    """The distance (m) within which a whitecap spans a pixel of the finest camera along the range,
    ``sqrt(FOAM_PATCH_M altitude / pixel angle)`` (flat sea, the depression ``altitude / d``);
    beyond it the renderers weight the foam tile by ``(that / d)^2`` against its mean."""
    pixel_rad = 1.0 / max(c.camera().fx for c in spec.rig.cameras)
    return math.sqrt(FOAM_PATCH_M * max(spec.flight.altitude_m, 1.0) / pixel_rad)


def spectrum(k: np.ndarray, sea_state: int) -> np.ndarray:
    """The Pierson-Moskowitz omnidirectional wavenumber spectrum F(k) (m^3: m^2 of height variance
    per rad/m) at wavenumbers ``k`` (rad/m, > 0)."""
    kp = peak_wavenumber(sea_state)
    return 0.5 * PM_ALPHA * k**-3.0 * np.exp(-1.25 * (kp / k) ** 2)


def sea_tile(sea_state: int, seed: int, tile_m: float, texels: int = TEXELS) -> SeaTile:
    """The sea's slopes and whitecaps over a tile of ``tile_m`` metres (see the module's text)."""
    gen = rng(seed, "terrain", "waves")
    wind = gen.uniform(0.0, 2.0 * math.pi)
    dk = 2.0 * math.pi / tile_m
    kx, ky = np.meshgrid(np.fft.fftfreq(texels, 1.0 / texels) * dk, np.fft.fftfreq(texels, 1.0 / texels) * dk)
    k = np.hypot(kx, ky)
    # The DC term out; waves up to RESOLVED_BAND peak wavenumbers (and the tile's Nyquist).
    resolved = (k > 0.0) & (k < min(math.pi * texels / tile_m, RESOLVED_BAND * peak_wavenumber(sea_state)))
    safe = np.where(resolved, k, 1.0)
    # Height variance per wavevector cell: F(k) D(theta) / k dk^2, D = cos^2 / pi over the circle.
    psi = np.where(resolved, spectrum(safe, sea_state) * np.cos(np.arctan2(ky, kx) - wind) ** 2 / (math.pi * safe), 0.0)
    # The real part of a complex Gaussian sum keeps half its variance: draw twice the variance.
    amp = np.sqrt(psi * dk * dk) * (gen.standard_normal(k.shape) + 1j * gen.standard_normal(k.shape))
    amp *= texels * texels  # numpy's inverse FFT divides by the texel count

    def field(weight: np.ndarray) -> np.ndarray:
        return np.fft.ifft2(weight * amp).real

    slopes = np.stack([field(1j * kx), field(1j * ky)], -1)
    # Choppy crests of the breaking band: x' = x - grad-direction displacement (Gerstner's sign),
    # whose Jacobian falls below 1 on crests, the more the sharper the crest.
    band = resolved & (k < BREAKING_BAND * peak_wavenumber(sea_state))
    hxx, hyy, hxy = (field(np.where(band, w / safe, 0.0)) for w in (kx * kx, ky * ky, kx * ky))
    jacobian = (1.0 - hxx) * (1.0 - hyy) - hxy * hxy
    return SeaTile(slopes.astype(np.float32), _foam(jacobian, whitecap_coverage(sea_state)), tile_m)


def _foam(jacobian: np.ndarray, coverage: float) -> np.ndarray:
    """Foam rising from 0 to 1 across the Jacobian's quantiles ``coverage / 2 .. 3 coverage / 2``,
    so that its mean is about ``coverage`` and each whitecap has a soft rim."""
    if coverage <= 0.0:
        return np.zeros(jacobian.shape, np.float32)
    lo, hi = np.quantile(jacobian, [0.5 * coverage, min(1.0, 1.5 * coverage)])
    return np.clip((hi - jacobian) / max(hi - lo, 1e-12), 0.0, 1.0).astype(np.float32)
