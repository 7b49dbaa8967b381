"""``render.vegetation``'s trees in Blender: per kind, a cloud of points (one per tree) whose
geometry-nodes modifier instances the kind's prototype mesh, scaled by (crown, crown, height) and
turned by the tree's yaw; the tree's albedo travels as an instance attribute to the material.
Instancing keeps the scene small and quick to build for a hundred thousand trees."""

from __future__ import annotations

import numpy as np
from horizon_bench.render.blender.materials import tree_material
from horizon_bench.render.blender.meshes import mesh_object
from horizon_bench.render.blender.nodes import link
from horizon_bench.render.vegetation import KINDS, Trees, curvature_matrix, prototype
from horizon_bench.scenes.horizon import Earth


class BlenderTrees:
    """The trees of a scene: built once, moved onto the earth under each frame's camera."""

    def __init__(self, bpy, scene, trees: Trees, material) -> None:
        self.bases: list[np.ndarray] = []
        self.points = []
        hidden = bpy.data.collections.new("tree-prototypes")  # not linked to the scene: never drawn itself
        for kind, name in enumerate(KINDS):
            sel = trees.kind == kind
            if not sel.any():
                continue
            verts, faces = prototype(kind)
            proto = mesh_object(bpy, scene, f"tree-{name}", verts, [faces], material, smooth=False)
            scene.collection.objects.unlink(proto)
            hidden.objects.link(proto)
            mesh = bpy.data.meshes.new(f"trees-{name}")
            mesh.vertices.add(int(sel.sum()))
            base = trees.xyz[sel]
            mesh.vertices.foreach_set("co", base.astype(np.float32).ravel())
            scale = np.c_[trees.crown_m[sel], trees.crown_m[sel], trees.height_m[sel]]
            for attr, kind_name, values in (("scale", "FLOAT_VECTOR", scale),
                                            ("yaw", "FLOAT", trees.yaw_rad[sel]),
                                            ("albedo", "FLOAT_VECTOR", trees.albedo[sel])):  # fmt: skip
                a = mesh.attributes.new(attr, kind_name, "POINT")
                a.data.foreach_set("vector" if kind_name == "FLOAT_VECTOR" else "value",
                                   np.asarray(values, np.float32).ravel())  # fmt: skip
            ob = bpy.data.objects.new(f"trees-{name}", mesh)
            scene.collection.objects.link(ob)
            mod = ob.modifiers.new("instances", "NODES")
            mod.node_group = _instancing(bpy, proto)
            self.bases.append(base)
            self.points.append(ob)

    def set_pose(self, earth: Earth, camera_xy: np.ndarray) -> None:
        """Every tree onto the earth as seen from a camera at ``camera_xy`` (x east, y north, m)."""
        m = curvature_matrix(earth, camera_xy)
        for base, ob in zip(self.bases, self.points, strict=True):
            moved = base @ m[:3, :3].T + m[:3, 3]
            ob.data.vertices.foreach_set("co", moved.astype(np.float32).ravel())
            ob.data.update()


def build_trees(bpy, scene, spec, trees: Trees, path_image) -> BlenderTrees | None:
    """The spec's trees in ``scene``; None when there are none."""
    if not len(trees):
        return None
    return BlenderTrees(bpy, scene, trees, tree_material(bpy, spec, path_image))


def _instancing(bpy, proto):
    """A geometry-nodes group: the points' prototype instances, scaled and turned per point, with
    the point's ``albedo`` kept on each instance (Cycles reads it as an instancer attribute)."""
    ng = bpy.data.node_groups.new(f"instance-{proto.name}", "GeometryNodeTree")
    ng.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    ng.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    nodes = ng.nodes
    inp, out = nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")
    info = nodes.new("GeometryNodeObjectInfo")
    info.inputs["Object"].default_value = proto
    place = nodes.new("GeometryNodeInstanceOnPoints")
    link(ng, inp.outputs[0], place.inputs["Points"])
    link(ng, info.outputs["Geometry"], place.inputs["Instance"])
    scale = nodes.new("GeometryNodeInputNamedAttribute")
    scale.data_type, scale.inputs["Name"].default_value = "FLOAT_VECTOR", "scale"
    link(ng, scale.outputs["Attribute"], place.inputs["Scale"])
    yaw = nodes.new("GeometryNodeInputNamedAttribute")
    yaw.data_type, yaw.inputs["Name"].default_value = "FLOAT", "yaw"
    euler = nodes.new("ShaderNodeCombineXYZ")
    link(ng, yaw.outputs["Attribute"], euler.inputs["Z"])
    turn = nodes.new("FunctionNodeEulerToRotation")
    link(ng, euler.outputs[0], turn.inputs[0])
    link(ng, turn.outputs[0], place.inputs["Rotation"])
    link(ng, place.outputs["Instances"], out.inputs[0])
    return ng
