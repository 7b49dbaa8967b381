"""The Blender world: the physical sky times ``render.sky_band``'s horizon-band gain.

Clouds are geometry (``render.blender.clouds``, from ``render.clouds``), not part of the world, so
that they stand along and below the horizon as well and Mitsuba's baked sky carries none of them.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from horizon_bench.render import sky_band
from horizon_bench.render.blender.nodes import float_image, link
from horizon_bench.render.blender.readback import read_rgb, render_still
from horizon_bench.render.sky_band import horizontal_irradiance
from horizon_bench.scenes.spec import SequenceSpec

WORLD_MAP_RESOLUTION = 256
# The environment map's bake (render.blender.envmap) and the clouds' irradiance (bake_irradiance):
WIDTH = 2048  # the widest bake: texels finer than this add nothing at the project's image sizes
MIN_WIDTH = 256
SAMPLES = 16


def width_for(spec: SequenceSpec) -> int:
    """The bake's width in texels for ``spec``'s cameras: a power of two with at least one texel
    per pixel where the rig's pixels are densest in angle (a pinhole's image edge, ``f / cos^2``
    of the edge's angle, per radian), between :data:`MIN_WIDTH` and :data:`WIDTH`. A finer map
    than the pixels only costs bake time: a 48x36 test render needs 512 texels, not 2048."""
    densest = 0.0
    for cam in (c.camera() for c in spec.rig.cameras):
        edge = max(cam.cx, cam.width - cam.cx, cam.cy, cam.height - cam.cy)
        densest = max(densest, max(cam.fx, cam.fy) + edge**2 / min(cam.fx, cam.fy))
    needed = 2.0 * math.pi * densest
    return int(min(WIDTH, max(MIN_WIDTH, 2 ** math.ceil(math.log2(needed)))))


def sky_node(nt, spec: SequenceSpec, location=(0, 0)):
    sky = nt.nodes.new("ShaderNodeTexSky")
    sky.location = location
    # Multiple scattering keeps the clear sky brightest near the horizon, as real skies are;
    # single scattering darkens a band just above it, which moves the visible edge up.
    sky.sky_type = "MULTIPLE_SCATTERING"
    s = spec.sky
    sky.sun_elevation = math.radians(s.sun_elevation_deg)
    # Blender turns the sun clockwise from +y (north) towards +x (east): an azimuth.
    sky.sun_rotation = math.radians(s.sun_azimuth_deg)
    sky.altitude = float(min(spec.flight.altitude_m, 99_000.0))
    sky.aerosol_density = s.aerosol_density
    sky.air_density = 1.0
    sky.ozone_density = 1.0
    sky.sun_disc = s.sun_elevation_deg > -1.0
    return sky


def build_world(bpy, scene, spec: SequenceSpec, tmp: Path):
    """The world; returns the corrected band (``sky_band.Band``) and the haze path-radiance image."""
    world = bpy.data.worlds.new("sky")
    scene.world = world
    world.use_nodes = True
    # The sky is no longer a bare sky texture, so Cycles samples it from an importance map: a
    # coarse one costs far less per frame (4.2 s -> 2.0 s at 640x480) and no visible noise.
    world.cycles.sample_map_resolution = WORLD_MAP_RESOLUTION
    nt = world.node_tree
    for n in list(nt.nodes):
        nt.nodes.remove(n)
    sky = sky_node(nt, spec)
    bg = nt.nodes.new("ShaderNodeBackground")
    out = nt.nodes.new("ShaderNodeOutputWorld")
    link(nt, sky.outputs["Color"], bg.inputs["Color"])
    link(nt, bg.outputs["Background"], out.inputs["Surface"])
    s = spec.sky
    band = sky_band.correct(bake_band(bpy, scene, tmp), sky_band.sun_direction(s.sun_elevation_deg, s.sun_azimuth_deg))
    gain = nt.nodes.new("ShaderNodeTexEnvironment")
    gain.image = float_image(bpy, "sky-gain", band.gain)
    gain.interpolation = "Linear"
    mult = nt.nodes.new("ShaderNodeMix")
    mult.data_type = "RGBA"
    mult.blend_type = "MULTIPLY"
    mult.inputs["Factor"].default_value = 1.0
    link(nt, sky.outputs["Color"], mult.inputs["A"])
    link(nt, gain.outputs["Color"], mult.inputs["B"])
    link(nt, mult.outputs["Result"], bg.inputs["Color"])
    # Haze path radiance per azimuth, on two equal rows: any elevation reads the horizontal's.
    path_image = float_image(bpy, "sky-path", np.repeat(band.path_radiance[None], 2, axis=0))
    return band, path_image


def bake_band(bpy, sc, tmp: Path) -> np.ndarray:
    """The sky model's radiance on ``sky_band``'s band of elevations (rows x columns x RGB,
    bottom row first): one sample per pixel centre through an equirectangular camera laid out
    like an environment map, before any geometry exists."""
    size = (sky_band.COLUMNS, sky_band.band_rows())
    return bake_equirect(bpy, sc, Path(tmp) / "band.exr", sky_band.BAND_DEG, size, 1, 0.01)[::-1].astype(np.float64)


def bake_equirect(bpy, sc, path: Path, latitudes_deg, size, samples: int, filter_width) -> np.ndarray:
    """The world through an equirectangular camera over ``latitudes_deg`` (its columns as the
    environment maps', ``size`` = (W, H)), top row first; ``filter_width`` None keeps the scene's."""
    data = bpy.data.cameras.new("sky-bake")
    data.type = "PANO"
    data.panorama_type = "EQUIRECTANGULAR"
    data.latitude_min, data.latitude_max = (math.radians(x) for x in latitudes_deg)
    data.longitude_min, data.longitude_max = -math.pi, math.pi
    cam = bpy.data.objects.new("sky-bake", data)
    sc.collection.objects.link(cam)
    cam.rotation_euler = (math.pi / 2, 0.0, -math.pi / 2)  # equirectangular axes of the world
    saved = (sc.camera, sc.render.resolution_x, sc.render.resolution_y, sc.cycles.samples, sc.cycles.filter_width)
    sc.camera = cam
    sc.render.resolution_x, sc.render.resolution_y = size
    sc.cycles.samples = samples
    if filter_width is not None:
        sc.cycles.filter_width = filter_width
    sc.cycles.seed = 0
    try:
        render_still(bpy, sc, path)
        rgb = read_rgb(path)
    finally:
        sc.camera, sc.render.resolution_x, sc.render.resolution_y, sc.cycles.samples, sc.cycles.filter_width = saved
        bpy.data.objects.remove(cam)
        bpy.data.cameras.remove(data)
    return rgb


def bake_irradiance(bpy, sc, spec: SequenceSpec, tmp: Path) -> np.ndarray:
    """The world's horizontal irradiance (3,) from above (``sky_band.horizontal_irradiance``), the
    sun included: the upper half of ``render.blender.envmap.bake_sky``'s map, at its width and samples, so that both
    renderers light the clouds' undersides alike. Call it before any geometry exists."""
    width = width_for(spec)
    upper = bake_equirect(bpy, sc, Path(tmp) / "upper.exr", (0.0, 90.0), (width, width // 4), SAMPLES, None)
    return horizontal_irradiance(upper, 90.0, 0.0)
