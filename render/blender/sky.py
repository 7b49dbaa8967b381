"""The Blender world: the physical sky times ``render.sky_band``'s horizon-band gain, and clouds."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from horizon_bench.core.seeding import rng
from horizon_bench.render import sky_band
from horizon_bench.render.blender.nodes import float_image, link, map_range
from horizon_bench.render.blender.readback import read_rgb, render_still
from horizon_bench.scenes.spec import SequenceSpec

WORLD_MAP_RESOLUTION = 256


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
    color = mult.outputs["Result"]
    cover = spec.sky.cloud_cover
    if cover > 0.0:
        color = clouds(nt, spec, color, cover)
    link(nt, color, bg.inputs["Color"])
    # Haze path radiance per azimuth, on two equal rows: any elevation reads the horizontal's.
    path_image = float_image(bpy, "sky-path", np.repeat(band.path_radiance[None], 2, axis=0))
    return band, path_image


def bake_band(bpy, sc, tmp: Path) -> np.ndarray:
    """The sky model's radiance on ``sky_band``'s band of elevations (rows x columns x RGB,
    bottom row first): one sample per pixel centre through an equirectangular camera laid out
    like an environment map, before any geometry exists."""
    data = bpy.data.cameras.new("sky-band")
    data.type = "PANO"
    data.panorama_type = "EQUIRECTANGULAR"
    data.latitude_min, data.latitude_max = (math.radians(x) for x in sky_band.BAND_DEG)
    data.longitude_min, data.longitude_max = -math.pi, math.pi
    cam = bpy.data.objects.new("sky-band", data)
    sc.collection.objects.link(cam)
    cam.rotation_euler = (math.pi / 2, 0.0, -math.pi / 2)  # equirectangular axes of the world
    saved = (sc.camera, sc.render.resolution_x, sc.render.resolution_y, sc.cycles.samples, sc.cycles.filter_width)
    sc.camera = cam
    sc.render.resolution_x, sc.render.resolution_y = sky_band.COLUMNS, sky_band.band_rows()
    sc.cycles.samples, sc.cycles.filter_width = 1, 0.01
    sc.cycles.seed = 0
    path = Path(tmp) / "band.exr"
    try:
        render_still(bpy, sc, path)
        rgb = read_rgb(path)
    finally:
        sc.camera, sc.render.resolution_x, sc.render.resolution_y, sc.cycles.samples, sc.cycles.filter_width = saved
        bpy.data.objects.remove(cam)
        bpy.data.cameras.remove(data)
    return rgb[::-1].astype(np.float64)


def clouds(nt, spec: SequenceSpec, sky_color, cover: float):
    """A cloud layer in the world shader: noise on the layer plane, above the horizon only."""
    coord = nt.nodes.new("ShaderNodeTexCoord")
    sep = nt.nodes.new("ShaderNodeSeparateXYZ")
    link(nt, coord.outputs["Generated"], sep.inputs[0])
    # Project the view direction on a plane a fixed height up: (x / z, y / z).
    zc = nt.nodes.new("ShaderNodeMath")
    zc.operation = "MAXIMUM"
    zc.inputs[1].default_value = 0.02
    link(nt, sep.outputs["Z"], zc.inputs[0])
    comb = nt.nodes.new("ShaderNodeCombineXYZ")
    for axis in ("X", "Y"):
        div = nt.nodes.new("ShaderNodeMath")
        div.operation = "DIVIDE"
        link(nt, sep.outputs[axis], div.inputs[0])
        link(nt, zc.outputs[0], div.inputs[1])
        link(nt, div.outputs[0], comb.inputs[axis])
    noise = nt.nodes.new("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = 1.5
    noise.inputs["Detail"].default_value = 6.0
    noise.noise_dimensions = "4D"  # first: Blender 5 adds the "W" input only to a 4D noise
    noise.inputs["W"].default_value = float(rng(spec.seed, "clouds").uniform(0, 100))
    link(nt, comb.outputs[0], noise.inputs["Vector"])
    dense = map_range(nt, noise.outputs["Fac"], 0.75 - 0.35 * cover, 0.85 - 0.35 * cover)
    above = map_range(nt, sep.outputs["Z"], 0.02, 0.08)
    fac = nt.nodes.new("ShaderNodeMath")
    fac.operation = "MULTIPLY"
    link(nt, dense, fac.inputs[0])
    link(nt, above, fac.inputs[1])
    mix = nt.nodes.new("ShaderNodeMix")
    mix.data_type = "RGBA"
    link(nt, fac.outputs[0], mix.inputs["Factor"])
    link(nt, sky_color, mix.inputs["A"])
    mix.inputs["B"].default_value = (9.0, 9.0, 9.5, 1.0)
    return mix.outputs["Result"]
