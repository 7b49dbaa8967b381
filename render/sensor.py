"""The camera's monochrome response: linear radiance to stored pixel values.

Luminance (Rec. 709 weights) times ``2^exposure_ev`` is the fraction of full well each pixel
collects, dimmed towards the corners by vignetting (``(1 - v) + v cos^4`` of the ray's angle
off axis). Photon shot noise is Poisson in electrons, read noise Gaussian; the result is
quantized to ``bit_depth`` bits and stored MSB-aligned in 16 bits, as many cameras deliver it.
Every draw comes from a generator seeded by the sequence seed, the frame and the camera.
"""

from __future__ import annotations

import functools

import numpy as np
from horizon_bench.core.seeding import rng
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.spec import SensorSpec

LUMA = np.array([0.2126, 0.7152, 0.0722])


@functools.lru_cache(maxsize=8)
def vignetting(camera: Camera, strength: float) -> np.ndarray:
    """Relative illumination per pixel: ``(1 - strength) + strength cos^4(angle off axis)``
    (read-only; kept per camera, since unprojecting every pixel costs a tenth of a second at 1280x960)."""
    cos = camera.pixel_rays()[..., 2]
    out = (1.0 - strength) + strength * cos**4
    out.flags.writeable = False
    return out


def expose(
    radiance_rgb: np.ndarray, camera: Camera, sensor: SensorSpec, seed: int, frame: int, camera_name: str
) -> np.ndarray:
    """A uint16 image from linear RGB radiance (H, W, 3) or luminance (H, W)."""
    lum = radiance_rgb @ LUMA if radiance_rgb.ndim == 3 else radiance_rgb
    signal = np.clip(lum * 2.0**sensor.exposure_ev, 0.0, None) * vignetting(camera, sensor.vignetting)
    electrons = np.minimum(signal, 1.0) * sensor.full_well_e
    gen = rng(seed, "sensor", frame, camera_name)
    noisy = gen.poisson(electrons).astype(np.float64) + sensor.read_noise_e * gen.standard_normal(electrons.shape)
    levels = 2**sensor.bit_depth - 1
    dn = np.clip(np.rint(noisy / sensor.full_well_e * levels), 0, levels).astype(np.uint32)
    return (dn << (16 - sensor.bit_depth)).astype(np.uint16)
