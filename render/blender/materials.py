"""Blender materials: land (fields, woods), water, buildings, trees, each with the haze's aerial perspective."""

from __future__ import annotations

import numpy as np
from horizon_bench.core.seeding import rng
from horizon_bench.render.blender.nodes import float_image, link, map_range
from horizon_bench.render.buildings import BUILDING_COLOR, BUILDING_ROUGHNESS
from horizon_bench.render.field_texture import tile_size_m
from horizon_bench.render.land_texture import WOODS_RGB, LandTiles
from horizon_bench.render.water import FOAM_ALBEDO, WATER_COLOR, WATER_IOR, water_roughness
from horizon_bench.render.wave_texture import foam_sharp_distance_m, sea_tile, wave_tile_m
from horizon_bench.scenes.spec import SequenceSpec


def ground_material(bpy, spec: SequenceSpec, name: str, kind: str, path_image, tiles: LandTiles | None = None):
    """Land or water with aerial perspective: a mix towards the sky at the horizon by
    ``1 - exp(-distance / visibility)`` (the sky texture adds none to geometry); the rich land
    draws ``tiles``."""
    mat, out = _hazy_material(bpy, name)
    nt = mat.node_tree
    if kind == "sea":
        surface = water(nt, spec)
    elif spec.terrain.ground_detail == "rich":
        surface = rich_land(bpy, nt, tiles)
    else:
        surface = land(nt, spec, kind)
    link(nt, haze(nt, spec, surface, path_image), out.inputs["Surface"])
    return mat


def _hazy_material(bpy, name: str):
    """An empty node material and its output, for a surface that ``haze`` will mix with path radiance."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    # The haze is an emission, but path radiance lights nothing else. Kept out of light sampling,
    # it also spares Cycles a pass over every emissive triangle of the earth and the hills after
    # any object moves: 2.2 s of each 64x48 frame's 2.3 s on 2 cores before, 0.05 s now.
    mat.cycles.emission_sampling = "NONE"
    nt = mat.node_tree
    for n in list(nt.nodes):
        nt.nodes.remove(n)
    return mat, nt.nodes.new("ShaderNodeOutputMaterial")


def haze(nt, spec: SequenceSpec, surface, path_image):
    """Path radiance: the sky just above the horizon in the direction of view, the radiance an
    infinitely long hazy path tends to. Over the finite distance to the ground it stays below
    that sky: L = L_ground T + L_path (1 - T), T = exp(-distance / visibility). On camera rays
    only, as Mitsuba's ``render.mitsuba.haze``: the haze is what lies between the camera and what it
    sees, not a glow that lights the ground and the clouds' undersides on bounce rays."""
    geo = nt.nodes.new("ShaderNodeNewGeometry")
    flip = nt.nodes.new("ShaderNodeVectorMath")
    flip.operation = "SCALE"
    flip.inputs["Scale"].default_value = -1.0
    link(nt, geo.outputs["Incoming"], flip.inputs[0])
    path = nt.nodes.new("ShaderNodeTexEnvironment")
    path.image = path_image
    path.interpolation = "Linear"
    link(nt, flip.outputs[0], path.inputs["Vector"])
    emit = nt.nodes.new("ShaderNodeEmission")
    link(nt, path.outputs["Color"], emit.inputs["Color"])
    cam = nt.nodes.new("ShaderNodeCameraData")
    scale = nt.nodes.new("ShaderNodeMath")
    scale.operation = "MULTIPLY"
    scale.inputs[1].default_value = -1.0 / (1000.0 * spec.sky.haze_visibility_km)
    link(nt, cam.outputs["View Distance"], scale.inputs[0])
    ex = nt.nodes.new("ShaderNodeMath")
    ex.operation = "EXPONENT"
    link(nt, scale.outputs[0], ex.inputs[0])
    fac = nt.nodes.new("ShaderNodeMath")
    fac.operation = "SUBTRACT"
    fac.inputs[0].default_value = 1.0
    link(nt, ex.outputs[0], fac.inputs[1])
    ray = nt.nodes.new("ShaderNodeLightPath")
    gated = nt.nodes.new("ShaderNodeMath")
    gated.operation = "MULTIPLY"
    link(nt, fac.outputs[0], gated.inputs[0])
    link(nt, ray.outputs["Is Camera Ray"], gated.inputs[1])
    mix = nt.nodes.new("ShaderNodeMixShader")
    link(nt, gated.outputs[0], mix.inputs["Fac"])
    link(nt, surface, mix.inputs[1])
    link(nt, emit.outputs["Emission"], mix.inputs[2])
    return mix.outputs[0]


def land(nt, spec: SequenceSpec, kind: str):
    """Fields: Voronoi cells of ``field_size_m`` with random albedo, fine noise, and for
    ``mixed`` terrain large dark patches of woodland. World position drives every texture."""
    t = spec.terrain
    geo = nt.nodes.new("ShaderNodeNewGeometry")
    offset = rng(spec.seed, "terrain", "texture").uniform(-1e4, 1e4, 3)
    shift = nt.nodes.new("ShaderNodeVectorMath")
    shift.operation = "ADD"
    shift.inputs[1].default_value = (float(offset[0]), float(offset[1]), 0.0)
    link(nt, geo.outputs["Position"], shift.inputs[0])
    fields = nt.nodes.new("ShaderNodeTexVoronoi")
    fields.inputs["Scale"].default_value = 1.0 / t.field_size_m
    link(nt, shift.outputs[0], fields.inputs["Vector"])
    ramp = nt.nodes.new("ShaderNodeMapRange")
    ramp.data_type = "FLOAT"
    # Vegetation reflects about a tenth of visible light: the sky is the brighter side.
    lo, hi = 0.1 * (1 - t.field_contrast), 0.1 * (1 + t.field_contrast)
    ramp.inputs["To Min"].default_value = lo
    ramp.inputs["To Max"].default_value = hi
    bw = nt.nodes.new("ShaderNodeRGBToBW")
    link(nt, fields.outputs["Color"], bw.inputs[0])
    link(nt, bw.outputs[0], ramp.inputs["Value"])
    detail = nt.nodes.new("ShaderNodeTexNoise")
    detail.inputs["Scale"].default_value = 0.2
    detail.inputs["Detail"].default_value = 4.0
    link(nt, shift.outputs[0], detail.inputs["Vector"])
    grain = nt.nodes.new("ShaderNodeMath")
    grain.operation = "MULTIPLY_ADD"
    grain.inputs[1].default_value = 0.12
    grain.inputs[2].default_value = 0.94
    link(nt, detail.outputs["Fac"], grain.inputs[0])
    albedo = nt.nodes.new("ShaderNodeMath")
    albedo.operation = "MULTIPLY"
    link(nt, ramp.outputs[0], albedo.inputs[0])
    link(nt, grain.outputs[0], albedo.inputs[1])
    value = albedo.outputs[0]
    if kind in ("mixed", "hills"):
        woods = nt.nodes.new("ShaderNodeTexNoise")
        woods.inputs["Scale"].default_value = 1.0 / (12.0 * t.field_size_m)
        link(nt, shift.outputs[0], woods.inputs["Vector"])
        mask = map_range(nt, woods.outputs["Fac"], 0.52, 0.56)
        mixw = nt.nodes.new("ShaderNodeMix")
        mixw.data_type = "FLOAT"
        link(nt, mask, mixw.inputs["Factor"])
        link(nt, value, mixw.inputs["A"])
        mixw.inputs["B"].default_value = 0.06
        value = mixw.outputs["Result"]
    tint = nt.nodes.new("ShaderNodeCombineColor")
    for ch, w in (("Red", 0.9), ("Green", 1.05), ("Blue", 0.6)):
        m = nt.nodes.new("ShaderNodeMath")
        m.operation = "MULTIPLY"
        m.inputs[1].default_value = w
        link(nt, value, m.inputs[0])
        link(nt, m.outputs[0], tint.inputs[ch])
    bsdf = nt.nodes.new("ShaderNodeBsdfDiffuse")
    link(nt, tint.outputs[0], bsdf.inputs["Color"])
    return bsdf.outputs["BSDF"]


def _land_images(bpy, tiles: LandTiles) -> list[tuple[object, float]]:
    """The rich land's three tiles as Blender images with their periods in metres, made once per
    scene (the earth and the hills share them)."""
    names = ("land-fields", "land-detail", "land-woods")
    if all(n in bpy.data.images for n in names):
        return [(bpy.data.images[n], float(bpy.data.images[n]["period_m"])) for n in names]
    out = []
    for name, values, period in zip(names, (tiles.fields, tiles.detail, tiles.woods),
                                    (tiles.fields_m, tiles.detail_m, tiles.woods_m), strict=True):  # fmt: skip
        img = float_image(bpy, name, values)  # row 0 at v = 0, as render.land_texture lays it out
        img["period_m"] = period
        out.append((img, period))
    return out


def rich_land(bpy, nt, tiles: LandTiles):
    """The rich land: ``render.land_texture``'s tiles by world position, combined by its formula
    ``lerp(fields * detail_0, WOODS_RGB * detail_1, woods)``, the same world as Mitsuba's."""
    geo = nt.nodes.new("ShaderNodeNewGeometry")
    colours = []
    for img, period in _land_images(bpy, tiles):
        uv = nt.nodes.new("ShaderNodeVectorMath")
        uv.operation = "SCALE"
        uv.inputs["Scale"].default_value = 1.0 / period
        link(nt, geo.outputs["Position"], uv.inputs[0])
        tex = nt.nodes.new("ShaderNodeTexImage")
        tex.image, tex.interpolation, tex.extension = img, "Linear", "REPEAT"
        link(nt, uv.outputs[0], tex.inputs["Vector"])
        colours.append(tex.outputs["Color"])
    fields, detail, woods = colours
    split = nt.nodes.new("ShaderNodeSeparateColor")
    link(nt, detail, split.inputs["Color"])
    ground = _vector_op(nt, "MULTIPLY", fields, split.outputs["Red"])
    trees = _vector_op(nt, "MULTIPLY", tuple(map(float, WOODS_RGB)), split.outputs["Green"])
    cover = nt.nodes.new("ShaderNodeSeparateColor")
    link(nt, woods, cover.inputs["Color"])
    step = _vector_op(nt, "SUBTRACT", trees, ground)
    mix = nt.nodes.new("ShaderNodeVectorMath")
    mix.operation = "MULTIPLY_ADD"  # ground + woods * (trees - ground)
    link(nt, step, mix.inputs[0])
    link(nt, cover.outputs["Red"], mix.inputs[1])
    link(nt, ground, mix.inputs[2])
    bsdf = nt.nodes.new("ShaderNodeBsdfDiffuse")
    link(nt, mix.outputs[0], bsdf.inputs["Color"])
    return bsdf.outputs["BSDF"]


def _vector_op(nt, operation: str, a, b):
    """A vector-math node of two inputs, each a socket or a constant vector; its output."""
    node = nt.nodes.new("ShaderNodeVectorMath")
    node.operation = operation
    for socket, value in ((node.inputs[0], a), (node.inputs[1], b)):
        if isinstance(value, tuple):
            socket.default_value = value
        else:
            link(nt, value, socket)
    return node.outputs[0]


def water(nt, spec: SequenceSpec):
    """Open water: a dark dielectric on ``render.wave_texture``'s tile by world position (the
    same sea as Mitsuba's): its resolved wave slopes tilt the normal, its whitecaps mix in diffuse
    foam, and the slopes finer than the tile stay microfacets of Cox and Munk's roughness
    (``render.water``), which see the camera less grazingly and mask and shadow each other, so the
    distant sea reflects less of the bright horizon sky than a mirror would, as real seas do."""
    from horizon_bench.render.blender import require_bpy

    bpy, state = require_bpy(), spec.terrain.sea_state
    tile = sea_tile(state, spec.seed, wave_tile_m(state, tile_size_m(spec.terrain)))  # Mitsuba's side too
    name = "sea-waves"
    if name not in bpy.data.images:  # R, G: the normal's tilt -dh/dx, -dh/dy; B: foam
        float_image(bpy, name, np.concatenate([-tile.slopes, tile.foam[..., None]], -1))
    geo = nt.nodes.new("ShaderNodeNewGeometry")
    uv = nt.nodes.new("ShaderNodeVectorMath")
    uv.operation = "SCALE"
    uv.inputs["Scale"].default_value = 1.0 / tile.tile_m
    link(nt, geo.outputs["Position"], uv.inputs[0])
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image, tex.interpolation, tex.extension = bpy.data.images[name], "Linear", "REPEAT"
    link(nt, uv.outputs[0], tex.inputs["Vector"])
    split = nt.nodes.new("ShaderNodeSeparateColor")
    link(nt, tex.outputs["Color"], split.inputs["Color"])
    tilt = nt.nodes.new("ShaderNodeCombineXYZ")
    link(nt, split.outputs["Red"], tilt.inputs["X"])
    link(nt, split.outputs["Green"], tilt.inputs["Y"])
    # n = normalize(N - dh/dx e - dh/dy n): the tangent frame east, north (a normal map's, as Mitsuba's uv gives).
    normal = nt.nodes.new("ShaderNodeVectorMath")
    normal.operation = "NORMALIZE"
    link(nt, _vector_op(nt, "ADD", geo.outputs["Normal"], tilt.outputs[0]), normal.inputs[0])
    bsdf = nt.nodes.new("ShaderNodeBsdfPrincipled")
    bsdf.inputs["Base Color"].default_value = (*WATER_COLOR, 1.0)
    bsdf.inputs["Roughness"].default_value = water_roughness(state, tile.resolved_mss)
    bsdf.inputs["IOR"].default_value = WATER_IOR
    link(nt, normal.outputs[0], bsdf.inputs["Normal"])
    foam = nt.nodes.new("ShaderNodeBsdfDiffuse")
    foam.inputs["Color"].default_value = (*FOAM_ALBEDO, 1.0)
    # Far off, the foam's mean: lerp(mean, tile, min(1, (sharp / d)^2)) (render.wave_texture).
    cam = nt.nodes.new("ShaderNodeCameraData")
    near = nt.nodes.new("ShaderNodeMath")
    near.operation, near.use_clamp = "DIVIDE", True
    near.inputs[0].default_value = foam_sharp_distance_m(spec) ** 2
    square = nt.nodes.new("ShaderNodeMath")
    square.operation = "MULTIPLY"
    link(nt, cam.outputs["View Distance"], square.inputs[0])
    link(nt, cam.outputs["View Distance"], square.inputs[1])
    link(nt, square.outputs[0], near.inputs[1])
    seen = nt.nodes.new("ShaderNodeMix")
    seen.data_type = "FLOAT"
    seen.inputs["A"].default_value = float(tile.foam.mean())
    link(nt, near.outputs[0], seen.inputs["Factor"])
    link(nt, split.outputs["Blue"], seen.inputs["B"])
    mix = nt.nodes.new("ShaderNodeMixShader")
    link(nt, seen.outputs["Result"], mix.inputs["Fac"])
    link(nt, bsdf.outputs["BSDF"], mix.inputs[1])
    link(nt, foam.outputs["BSDF"], mix.inputs[2])
    return mix.outputs[0]


def _albedo_material(bpy, spec: SequenceSpec, path_image, name: str, attribute_type: str):
    """A diffuse material ``name`` whose colour is the ``albedo`` attribute of ``attribute_type``
    (Blender's ``ShaderNodeAttribute`` type: ``"INSTANCER"`` per instance, ``"GEOMETRY"`` per
    vertex), with the same aerial perspective as the ground."""
    mat, out = _hazy_material(bpy, name)
    nt = mat.node_tree
    attr = nt.nodes.new("ShaderNodeAttribute")
    attr.attribute_type, attr.attribute_name = attribute_type, "albedo"
    bsdf = nt.nodes.new("ShaderNodeBsdfDiffuse")
    link(nt, attr.outputs["Vector"], bsdf.inputs["Color"])
    link(nt, haze(nt, spec, bsdf.outputs["BSDF"], path_image), out.inputs["Surface"])
    return mat


def tree_material(bpy, spec: SequenceSpec, path_image):
    """Tree crowns and trunks (``render.vegetation``): each tree's own dark albedo, read from its
    instance's ``albedo`` attribute, with the same aerial perspective as the ground."""
    return _albedo_material(bpy, spec, path_image, "trees", "INSTANCER")


def building_material(bpy, spec: SequenceSpec, path_image):
    """Concrete (``render.buildings``) with the same aerial perspective as the ground."""
    mat, out = _hazy_material(bpy, "buildings")
    nt = mat.node_tree
    bsdf = nt.nodes.new("ShaderNodeBsdfPrincipled")
    bsdf.inputs["Base Color"].default_value = (*BUILDING_COLOR, 1.0)
    bsdf.inputs["Roughness"].default_value = BUILDING_ROUGHNESS
    link(nt, haze(nt, spec, bsdf.outputs["BSDF"], path_image), out.inputs["Surface"])
    return mat


def farmstead_material(bpy, spec: SequenceSpec, path_image):
    """Farm buildings' walls and roofs (``render.farmsteads``): each face's own albedo, read from
    the mesh's per-vertex ``albedo`` attribute, with the same aerial perspective as the ground."""
    return _albedo_material(bpy, spec, path_image, "farmsteads", "GEOMETRY")
