"""The sun's glare and bloom: light the lens and sensor spread around the sun's image.

A point spread function of the angle ``theta`` from the sun, in pixels ``r = theta sqrt(fx fy)``
(angles, so it holds for a distorted lens too and for a sun outside the frame), with two parts,
each normalised to unit energy over the plane:

- bloom, a Gaussian core of sigma ``bloom_px``: ``exp(-r^2 / 2 s^2) / (2 pi s^2)``;
- veiling glare, a power-law halo: ``(p - 1)(p - 2) / (2 pi r0^2) (1 + r / r0)^-p``, ``r0 =
  glare_px``, ``p = glare_power > 2`` (its integral over the plane is 1).

The sun's energy is its disc's radiance, ``sun_to_sky`` times the frame's median sky radiance
(the 99th percentile of the frame's luminance where it shows no sky), times its solid angle in
pixels, ``SUN_SOLID_ANGLE_SR fx fy``; ``bloom`` and ``glare`` are the shares of it spread by
each part: the light added over the whole plane is exactly ``(bloom + glare)`` times the sun's
energy (most of it off the frame when the sun is). It is added to the linear image before the
sensor clips. The sun's own image, where a renderer draws it, is left as drawn: it saturates the
sensor anyway, so taking the spread share out of it would change no stored pixel. The sun's direction is the spec's
(``render.sky_band.sun_direction``) turned into the camera frame through the frame's attitude and
mount (``scenes.attitude``). A sun below the horizon, or more than ``REACH_DEG`` from every
pixel's ray, adds nothing.
"""

from __future__ import annotations

import math

import numpy as np
from horizon_bench.render.sky_band import sun_direction
from horizon_bench.scenes.attitude import ENU_FROM_NED
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.spec import SensorSpec, SkySpec

SUN_RADIUS_DEG = 0.2665
SUN_SOLID_ANGLE_SR = 2.0 * math.pi * (1.0 - math.cos(math.radians(SUN_RADIUS_DEG)))
REACH_DEG = 45.0
SKY_PERCENTILE = 99.0  # the reference radiance of a frame that shows no sky


def sun_in_camera(sky: SkySpec, world_from_body: np.ndarray, body_from_camera: np.ndarray) -> np.ndarray | None:
    """The unit direction to the sun in the camera frame, or None when the sun is below the horizon."""
    if sky.sun_elevation_deg < 0.0:
        return None
    sun_ned = ENU_FROM_NED.T @ sun_direction(sky.sun_elevation_deg, sky.sun_azimuth_deg)
    return body_from_camera.T @ (world_from_body.T @ sun_ned)


def psf(r_px: np.ndarray, sensor: SensorSpec) -> np.ndarray:
    """The glare and bloom per unit of the sun's energy at ``r_px`` pixels from it (per pixel)."""
    r = np.asarray(r_px, dtype=np.float64)
    s, r0, p = sensor.bloom_px, sensor.glare_px, sensor.glare_power
    core = np.exp(-0.5 * (r / s) ** 2) / (2.0 * math.pi * s * s)
    halo = (p - 1.0) * (p - 2.0) / (2.0 * math.pi * r0 * r0) * (1.0 + r / r0) ** -p
    return sensor.bloom * core + sensor.glare * halo


def sun_energy(lum: np.ndarray, sky: np.ndarray | None, camera: Camera, sensor: SensorSpec) -> float:
    """The sun's energy on the sensor, in the image's radiance units times pixels."""
    ref = lum[sky] if sky is not None and sky.any() else None
    level = float(np.median(ref)) if ref is not None else float(np.percentile(lum, SKY_PERCENTILE))
    return disc_energy(camera, sensor, level)


def disc_energy(camera: Camera, sensor: SensorSpec, level: float = 1.0) -> float:
    """The sun disc's energy on the sensor (radiance units times pixels) for a reference sky
    radiance ``level``: ``sun_to_sky`` times that radiance over the disc's solid angle."""
    return sensor.sun_to_sky * level * SUN_SOLID_ANGLE_SR * camera.fx * camera.fy


def _sun_cosines(camera: Camera, sensor: SensorSpec, sun_cam: np.ndarray | None) -> np.ndarray | None:
    """Cosines (H, W) of every pixel's angle from the sun, or None when the sun adds no light."""
    if sun_cam is None or not sensor.spreads_sun:
        return None
    cos = np.clip(camera.pixel_rays() @ (sun_cam / np.linalg.norm(sun_cam)), -1.0, 1.0)
    if math.degrees(math.acos(float(cos.max()))) > REACH_DEG:
        return None
    return cos


def sun_glare(
    lum: np.ndarray, sky: np.ndarray | None, camera: Camera, sensor: SensorSpec, sun_cam: np.ndarray | None
) -> np.ndarray | None:
    """The glare and bloom (H, W) to add to the linear luminance ``lum``, or None when the sun adds none."""
    cos = _sun_cosines(camera, sensor, sun_cam)
    if cos is None:
        return None
    r_px = np.arccos(cos) * math.sqrt(camera.fx * camera.fy)
    return sun_energy(lum, sky, camera, sensor) * psf(r_px, sensor)


def glare_to_sky(camera: Camera, sensor: SensorSpec, sun_cam: np.ndarray | None, rays: np.ndarray) -> np.ndarray:
    """The glare and bloom that :func:`sun_glare` adds along unit ``rays`` (..., 3, camera frame), in
    units of the frame's reference sky radiance (its median sky, see :func:`sun_energy`): 1 doubles
    the light of a median sky there. Zero everywhere where the sun adds none."""
    rays = np.asarray(rays, dtype=np.float64)
    if _sun_cosines(camera, sensor, sun_cam) is None:
        return np.zeros(rays.shape[:-1])
    cos = np.clip(rays @ (sun_cam / np.linalg.norm(sun_cam)), -1.0, 1.0)
    r_px = np.arccos(cos) * math.sqrt(camera.fx * camera.fy)
    return disc_energy(camera, sensor) * psf(r_px, sensor)
