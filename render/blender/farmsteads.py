"""``render.farmsteads``' buildings in Blender: one mesh (walls and gable roofs, flat-shaded)
whose per-vertex ``albedo`` attribute the material reads, its vertices moved onto the earth under
each frame's camera by the trees' affine curvature matrix."""

from __future__ import annotations

import numpy as np
from horizon_bench.render.blender.materials import farmstead_material
from horizon_bench.render.blender.meshes import mesh_object, set_vertices
from horizon_bench.render.farmsteads import Buildings, merged_mesh
from horizon_bench.render.vegetation import curvature_matrix
from horizon_bench.scenes.horizon import Earth


class BlenderFarmsteads:
    """The farm buildings of a scene: built once, moved onto the earth under each frame's camera."""

    def __init__(self, bpy, scene, buildings: Buildings, material) -> None:
        verts, faces, albedo = merged_mesh(buildings)
        self.base = verts.astype(np.float64)
        self.ob = mesh_object(bpy, scene, "farmsteads", verts, [faces], material, smooth=False)
        attr = self.ob.data.attributes.new("albedo", "FLOAT_VECTOR", "POINT")
        attr.data.foreach_set("vector", np.asarray(albedo, np.float32).ravel())

    def set_pose(self, earth: Earth, camera_xy: np.ndarray) -> None:
        """Every building onto the earth as seen from a camera at ``camera_xy`` (x east, y north, m)."""
        m = curvature_matrix(earth, camera_xy)
        set_vertices(self.ob, self.base @ m[:3, :3].T + m[:3, 3])


def build_farmsteads(bpy, scene, spec, buildings: Buildings, path_image) -> BlenderFarmsteads | None:
    """The spec's farm buildings in ``scene``; None when there are none."""
    if not len(buildings):
        return None
    return BlenderFarmsteads(bpy, scene, buildings, farmstead_material(bpy, spec, path_image))
