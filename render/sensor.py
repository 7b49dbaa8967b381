"""The camera's response: linear radiance to stored pixel values.

The raw machine-vision sensor (``scenes.spec.RAW_MONO``, the clean look): luminance (Rec. 709 weights) times
``2^exposure_ev`` is the fraction of full well each pixel collects, dimmed towards the corners by
vignetting (``(1 - v) + v cos^4`` of the ray's angle off axis). Photon shot noise is Poisson in
electrons, read noise Gaussian; the result is quantized to ``bit_depth`` bits and stored
MSB-aligned in 16 bits, as many cameras deliver it.

The camera beyond it (``SensorSpec``), in a camera's order: the sun's glare and bloom added to
the linear image (``render.glare``); the exposure, fixed or metered from the frame
(``render.exposure``); an RGB sensor, each channel with its own shot and read noise, optionally
as a Bayer mosaic whose raw image (quantized by the ADC) OpenCV demosaics (``render.bayer``),
optionally an HDR capture whose light is locally tone mapped before the well clips it
(``render.local_tone``, off unless ``local_tone`` > 0); a monochrome camera stores the luminance
of that colour image; the ISP's tone curve (``render.camera_response``), quantized again to
``bit_depth``; and optionally an encoder on the 8-bit image (``render.compression``), decoded
back and stored at 16 bits (``x 257``).
Every draw comes from a generator seeded by the sequence seed, the frame and the camera.

The exposure of one frame is fixed or metered from that frame alone; the auto-exposure's lag
across frames (``exposure_lag_s``) needs the EV of the previous frame, which a chunk rendered in
its own process does not have: ``render.exposure_lag`` develops those frames in order, in the
dataset writer, and passes each frame's ``follow`` (its metered EV to the lagged one) here.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
from horizon_bench.core.images import LUMA
from horizon_bench.core.seeding import rng
from horizon_bench.render import bayer, camera_response, compression, exposure, glare, local_tone
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.spec import RAW_MONO, SensorSpec

__all__ = ["LUMA", "expose", "expose_with_ev", "is_raw_mono", "vignetting"]


@functools.lru_cache(maxsize=8)
def vignetting(camera: Camera, strength: float) -> np.ndarray:
    """Relative illumination per pixel: ``(1 - strength) + strength cos^4(angle off axis)``
    (read-only; kept per camera, since unprojecting every pixel costs a tenth of a second at 1280x960)."""
    cos = camera.pixel_rays()[..., 2]
    out = (1.0 - strength) + strength * cos**4
    out.flags.writeable = False
    return out


def is_raw_mono(sensor: SensorSpec) -> bool:
    """True for the raw monochrome sensor (the clean look's): linear, fixed exposure, no colour, encoder,
    glare or local tone mapping."""
    return all(getattr(sensor, k) == v for k, v in RAW_MONO.items())


def expose(
    radiance_rgb: np.ndarray,
    camera: Camera,
    sensor: SensorSpec,
    seed: int,
    frame: int,
    camera_name: str,
    sun_cam: np.ndarray | None = None,
    sky: np.ndarray | None = None,
) -> np.ndarray:
    """A uint16 image from linear RGB radiance (H, W, 3) or luminance (H, W): (H, W) monochrome, or
    (H, W, 3) R, G, B for ``colour = "rgb"``. ``sun_cam`` is the unit direction to the sun in the
    camera frame (None: no sun) and ``sky`` the sky mask (H, W bool), both for the sun's glare."""
    return expose_with_ev(radiance_rgb, camera, sensor, seed, frame, camera_name, sun_cam, sky)[0]


def expose_with_ev(
    radiance_rgb: np.ndarray,
    camera: Camera,
    sensor: SensorSpec,
    seed: int,
    frame: int,
    camera_name: str,
    sun_cam: np.ndarray | None = None,
    sky: np.ndarray | None = None,
    follow: Callable[[float], float] | None = None,
) -> tuple[np.ndarray, float]:
    """:func:`expose`, and the EV it exposed at. ``follow`` maps the frame's own metered EV to the
    EV used (the auto-exposure's lag, ``render.exposure_lag``); None: the metered EV itself."""
    if not is_raw_mono(sensor):
        return _camera(radiance_rgb, camera, sensor, seed, frame, camera_name, sun_cam, sky, follow)
    lum = radiance_rgb @ LUMA if radiance_rgb.ndim == 3 else radiance_rgb
    signal = np.clip(lum * 2.0**sensor.exposure_ev, 0.0, None) * vignetting(camera, sensor.vignetting)
    dn = _adc(signal, sensor, rng(seed, "sensor", frame, camera_name))
    return (dn << (16 - sensor.bit_depth)).astype(np.uint16), float(sensor.exposure_ev)


def _camera(
    radiance: np.ndarray,
    camera: Camera,
    sensor: SensorSpec,
    seed: int,
    frame: int,
    camera_name: str,
    sun_cam: np.ndarray | None,
    sky: np.ndarray | None,
    follow: Callable[[float], float] | None,
) -> tuple[np.ndarray, float]:
    colour = sensor.colour == "rgb" or sensor.bayer != "none"
    if radiance.ndim == 2:
        radiance = np.repeat(radiance[..., None], 3, -1) if colour else radiance
    elif not colour:
        radiance = radiance @ LUMA
    radiance = np.asarray(radiance, dtype=np.float64)
    lum = radiance @ LUMA if radiance.ndim == 3 else radiance
    spread = glare.sun_glare(lum, sky, camera, sensor, sun_cam)
    if spread is not None:  # the sun is white: the same spread light in every channel
        radiance = radiance + (spread[..., None] if radiance.ndim == 3 else spread)
        lum = lum + spread
    vig = vignetting(camera, sensor.vignetting)
    ev = exposure.auto_ev(lum * vig, sensor) if sensor.exposure == "auto" else float(sensor.exposure_ev)
    if follow is not None:
        ev = follow(ev)
    if sensor.bayer != "none" and sensor.local_tone == 0.0:
        # Each photosite sees one channel: pick it before the per-pixel arithmetic, which is
        # elementwise, so the mosaic is the very one of the full image at a third of the cost.
        signal = bayer.mosaic(radiance, sensor.bayer)
        signal *= 2.0**ev
        np.clip(signal, 0.0, None, out=signal)
        signal *= vig
    else:
        signal = np.clip(radiance * 2.0**ev, 0.0, None) * (vig[..., None] if radiance.ndim == 3 else vig)
        signal = local_tone.local_tone_map(signal, sensor.local_tone)  # on light the well has not clipped yet
        if sensor.bayer != "none":
            signal = bayer.mosaic(signal, sensor.bayer)
    raw = _adc(signal, sensor, rng(seed, "sensor", frame, camera_name))
    levels = 2**sensor.bit_depth - 1
    shift = 16 - sensor.bit_depth
    if sensor.bayer != "none":
        code = bayer.demosaic((raw << shift).astype(np.uint16), sensor.bayer, sensor.demosaic)
        full, codes = levels << shift, 65536  # a demosaiced value may be any uint16
    else:
        code, full, codes = raw, levels, levels + 1
    eight_bit = sensor.compression != "none"  # the encoders take the 8-bit view of the stored value
    if sensor.colour == "mono" and code.ndim == 3:  # the luminance of the colour image: not an integer code
        image = _stored(camera_response.tone_curve((code / float(full)) @ LUMA, sensor.response, sensor.gamma),
                        sensor.bit_depth, eight_bit)  # fmt: skip
    else:  # an integer code: its stored value from a table, bit for bit the formula's
        image = _stored_table(sensor.response, sensor.gamma, sensor.bit_depth, full, codes, eight_bit)[code]
    if not eight_bit:
        return image, ev
    quality = sensor.jpeg_quality if sensor.compression == "jpeg" else sensor.h264_crf
    decoded = compression.compress(image, sensor.compression, quality).astype(np.uint16)
    decoded *= 257
    return decoded, ev


def _stored(coded: np.ndarray, bit_depth: int, eight_bit: bool) -> np.ndarray:
    """The stored value of code values ``coded`` (share of full scale): quantized to ``bit_depth``
    bits, MSB-aligned in 16 (uint16), or that value's 8-bit view for the encoder (uint8)."""
    levels = 2**bit_depth - 1
    image = (np.clip(np.rint(coded * levels), 0, levels).astype(np.uint32) << (16 - bit_depth)).astype(np.uint16)
    return np.rint(image / 257.0).astype(np.uint8) if eight_bit else image


def _adc(signal: np.ndarray, sensor: SensorSpec, gen: np.random.Generator) -> np.ndarray:
    """The ADC's codes (uint32, 0 .. 2^bit_depth - 1) of the exposed light ``signal`` (share of full
    scale; overwritten in place): the well clips it, Poisson shot noise in electrons, Gaussian read
    noise (one definition for the raw monochrome sensor and the camera)."""
    electrons = np.minimum(signal, 1.0, out=signal)
    electrons *= sensor.full_well_e
    noisy = gen.poisson(electrons).astype(np.float64)
    read = gen.standard_normal(electrons.shape)
    read *= sensor.read_noise_e
    noisy += read
    levels = 2**sensor.bit_depth - 1
    noisy /= sensor.full_well_e
    noisy *= levels
    np.rint(noisy, out=noisy)
    np.clip(noisy, 0, levels, out=noisy)
    return noisy.astype(np.uint32)


@functools.lru_cache(maxsize=16)
def _stored_table(
    response: str, gamma: float, bit_depth: int, full_scale: int, codes: int, eight_bit: bool = False
) -> np.ndarray:
    """:func:`_stored` of the tone curve of every integer code ``0 .. codes - 1`` over ``full_scale``;
    read-only, kept per curve."""
    table = _stored(camera_response.tone_table(response, gamma, codes, full_scale), bit_depth, eight_bit)
    table.flags.writeable = False
    return table
