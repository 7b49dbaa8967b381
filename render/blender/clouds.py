"""Blender's cloud deck: ``render.clouds``' two sheets as meshes with its opacity and albedo tiles.

Each sheet's material mixes a transparent BSDF with a white diffuse one (hazed like the ground,
``render.blender.materials.haze``) by the tile's opacity. Seen from below (Backfacing), each sheet shines with
``render.clouds.underside_radiance``, the light diffused through the cloud from above, kept out of
light sampling as Mitsuba's is: the base adds it to its diffuse reflection of the ground's light;
the top, seen from below only through a gap in the base, is the cloud's body and shows that light
alone (lit by a two-bounce path instead, it came out as a salt-and-pepper grey at 4 samples).
Cycles writes the depth and object index of the first surface whose alpha (here the opacity)
reaches the view layer's threshold, set to ``render.clouds.SKY_OPACITY``, so
``render.blender.readback`` reads a cloud of opacity above it as sky and a thinner edge as
whatever lies behind. Those labels come from a pass of their own (one unjittered sample per pixel,
no bounces) in which each sheet's opacity is 0 or 1 by that rule: in the image pass a camera path
may bounce off a thin edge before any label is written.
"""

from __future__ import annotations

from horizon_bench.render.blender.materials import haze
from horizon_bench.render.blender.meshes import mesh_object
from horizon_bench.render.blender.nodes import float_image, link
from horizon_bench.render.blender.readback import CLOUD_MATERIALS, CLOUD_PASS_INDEX, LABELS_NODE
from horizon_bench.render.clouds import SKY_OPACITY, cloud_deck, sheets, underside_radiance
from horizon_bench.scenes.spec import SequenceSpec


def build_clouds(bpy, scene, spec: SequenceSpec, path_image, irradiance_rgb) -> list:
    """The spec's cloud sheets as objects (none without cover), and the passes that label them;
    ``irradiance_rgb`` (3,) is the world's horizontal irradiance (``render.blender.sky.bake_irradiance``)."""
    deck = cloud_deck(spec.sky, spec.seed)
    if deck is None:
        return []
    layer = scene.view_layers[0]
    layer.use_pass_object_index = True
    layer.pass_alpha_threshold = SKY_OPACITY
    opacity = float_image(bpy, "clouds-opacity", deck.opacity)  # row 0 at v = 0, as render.clouds lays it out
    underside = float_image(bpy, "clouds-underside", underside_radiance(deck, irradiance_rgb))
    objects = []
    for name, verts, tris, albedo in sheets(spec, deck):
        mat = _sheet_material(bpy, spec, name, opacity, float_image(bpy, f"{name}-albedo", albedo),
                              deck.period_m, path_image, underside)  # fmt: skip
        ob = mesh_object(bpy, scene, name, verts, [tris], mat, smooth=False)
        ob.pass_index = CLOUD_PASS_INDEX
        objects.append(ob)
    scene[CLOUD_MATERIALS] = [ob.active_material.name for ob in objects]
    return objects


def _math(nt, operation: str, a, b):
    node = nt.nodes.new("ShaderNodeMath")
    node.operation = operation
    for i, v in enumerate((a, b)):
        if isinstance(v, float):
            node.inputs[i].default_value = v
        else:
            link(nt, v, node.inputs[i])
    return node


def _sheet_material(bpy, spec: SequenceSpec, name: str, opacity_image, albedo_image, period_m: float, path_image,
                    underside_image):  # fmt: skip
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    mat.cycles.emission_sampling = "NONE"  # the haze's emission lights nothing (as the ground's)
    nt = mat.node_tree
    for n in list(nt.nodes):
        nt.nodes.remove(n)
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    geo = nt.nodes.new("ShaderNodeNewGeometry")
    uv = nt.nodes.new("ShaderNodeVectorMath")
    uv.operation = "SCALE"
    uv.inputs["Scale"].default_value = 1.0 / period_m
    link(nt, geo.outputs["Position"], uv.inputs[0])
    textures = []
    for image in (opacity_image, albedo_image, underside_image):
        tex = nt.nodes.new("ShaderNodeTexImage")
        tex.image, tex.interpolation, tex.extension = image, "Linear", "REPEAT"
        link(nt, uv.outputs[0], tex.inputs["Vector"])
        textures.append(tex)
    diffuse = nt.nodes.new("ShaderNodeBsdfDiffuse")
    link(nt, textures[1].outputs["Color"], diffuse.inputs["Color"])
    clear = nt.nodes.new("ShaderNodeBsdfTransparent")
    clear.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    mix = nt.nodes.new("ShaderNodeMixShader")
    bw = nt.nodes.new("ShaderNodeRGBToBW")
    link(nt, textures[0].outputs["Color"], bw.inputs[0])
    # The labels pass (render.blender.readback) sets this to 1: opacity 0 or 1 by the sky rule, so
    # a camera path crosses a thin edge or stops at cloud, never bounces off it before its label.
    labels = nt.nodes.new("ShaderNodeValue")
    labels.name = LABELS_NODE
    labels.outputs[0].default_value = 0.0
    step = _math(nt, "GREATER_THAN", bw.outputs[0], SKY_OPACITY)
    toward = _math(nt, "SUBTRACT", step.outputs[0], bw.outputs[0])
    scaled = _math(nt, "MULTIPLY", toward.outputs[0], labels.outputs[0])
    fac = _math(nt, "ADD", scaled.outputs[0], bw.outputs[0])
    link(nt, fac.outputs[0], mix.inputs["Fac"])
    link(nt, clear.outputs[0], mix.inputs[1])
    # Seen from below, a sheet shines with the light diffused through the cloud (the sheets face up).
    glow = nt.nodes.new("ShaderNodeEmission")
    link(nt, textures[2].outputs["Color"], glow.inputs["Color"])
    if name == "clouds-base":  # the base also reflects the ground's light
        link(nt, geo.outputs["Backfacing"], glow.inputs["Strength"])
        surface = nt.nodes.new("ShaderNodeAddShader")
        link(nt, diffuse.outputs[0], surface.inputs[0])
        link(nt, glow.outputs["Emission"], surface.inputs[1])
    else:  # the top seen from below through a gap is the cloud's body: its diffused light alone
        surface = nt.nodes.new("ShaderNodeMixShader")
        link(nt, geo.outputs["Backfacing"], surface.inputs["Fac"])
        link(nt, diffuse.outputs[0], surface.inputs[1])
        link(nt, glow.outputs["Emission"], surface.inputs[2])
    link(nt, haze(nt, spec, surface.outputs[0], path_image), mix.inputs[2])
    link(nt, mix.outputs[0], out.inputs["Surface"])
    return mat
