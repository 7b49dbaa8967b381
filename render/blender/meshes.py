"""Blender meshes from ``render.ground_mesh``'s arrays: the earth, the hills, the buildings."""

from __future__ import annotations

import numpy as np


def mesh_object(bpy, scene, name: str, verts: np.ndarray, faces: list[np.ndarray], material, smooth: bool = True):
    """A mesh from numpy arrays through foreach_set (bpy.ops would take minutes); ``smooth``
    shading for terrain, flat for boxes (whose corners must not round them)."""
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(verts))
    mesh.vertices.foreach_set("co", np.asarray(verts, np.float32).ravel())
    sizes = np.concatenate([np.full(len(f), f.shape[1]) for f in faces])
    idx = np.concatenate([np.asarray(f).ravel() for f in faces]).astype(np.int32)
    mesh.loops.add(len(idx))
    mesh.loops.foreach_set("vertex_index", idx)
    mesh.polygons.add(len(sizes))
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int32)
    mesh.polygons.foreach_set("loop_start", starts)
    mesh.polygons.foreach_set("use_smooth", np.full(len(sizes), smooth, dtype=bool))
    mesh.update(calc_edges=True)
    mesh.validate()
    mesh.materials.append(material)
    ob = bpy.data.objects.new(name, mesh)
    scene.collection.objects.link(ob)
    return ob


def set_vertices(ob, verts: np.ndarray) -> None:
    """Move a mesh's vertices (same count and order)."""
    ob.data.vertices.foreach_set("co", np.asarray(verts, np.float32).ravel())
    ob.data.update()
