"""A sequence spec as a Blender scene: physical sky, haze, clouds, terrain, earth and camera.

World axes in Blender: x east, y north, z up (the NED world turned over); the earth is a plane
or a camera-relative spherical cap under the camera, so its horizon is exact for every frame.
The camera renders the pinhole overscan of ``render.warp``; depth marks the sky (no hit).

The parts live by job: ``quality`` (render settings), ``sky`` (world node graphs), ``materials``
(land, water, haze, trees), ``meshes`` (from ``render.ground_mesh``'s arrays: earth, hills, buildings),
``trees`` (``render.vegetation``'s trees, instanced), ``farmsteads`` (``render.farmsteads``' buildings),
``camera`` (axes, intrinsics, pose) and ``readback`` (the EXR Cycles writes).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.seeding import sub_seed
from horizon_bench.render.blender import require_bpy
from horizon_bench.render.blender.camera import BLENDER_FROM_NED, camera_matrix, new_camera, set_intrinsics, set_matrix
from horizon_bench.render.blender.clouds import build_clouds
from horizon_bench.render.blender.farmsteads import build_farmsteads
from horizon_bench.render.blender.materials import building_material, ground_material
from horizon_bench.render.blender.meshes import mesh_object, set_vertices
from horizon_bench.render.blender.quality import Quality, apply
from horizon_bench.render.blender.readback import SKY_DEPTH, read_rgb_depth, render_still
from horizon_bench.render.blender.sky import bake_irradiance, build_world
from horizon_bench.render.blender.trees import build_trees
from horizon_bench.render.buildings import buildings_drop_m
from horizon_bench.render.farmsteads import place_buildings
from horizon_bench.render.ground_mesh import RELIEF_GAP_M, buildings_mesh, earth_mesh, relief_mesh
from horizon_bench.render.land_texture import cached_land_tiles
from horizon_bench.render.vegetation import cached_trees
from horizon_bench.render.warp import Overscan
from horizon_bench.scenes.attitude import Mount
from horizon_bench.scenes.spec import SequenceSpec
from horizon_bench.scenes.terrain import relief_z_m

__all__ = ["BLENDER_FROM_NED", "SKY_DEPTH", "BlenderScene", "Quality"]


class BlenderScene:
    """Builds the scene for a spec once; then renders poses."""

    def __init__(self, spec: SequenceSpec, quality: Quality = Quality(), threads: int = 0,
                 root: Path | None = None, world_only: bool = False) -> None:  # fmt: skip
        """``world_only``: the sky alone, without the earth or anything on it (an environment
        map's bake hides them all: building them would only cost time)."""
        self.bpy = bpy = require_bpy()
        self.spec = spec
        # The rich land's tiles, from the sequence's cache when it has one (render.land_texture).
        rich = spec.terrain.ground_detail == "rich" and not world_only
        self._tiles = cached_land_tiles(root, spec) if rich else None
        bpy.ops.wm.read_factory_settings(use_empty=True)
        self.scene = sc = bpy.context.scene
        apply(sc, quality, threads)
        self._tmp = tempfile.TemporaryDirectory(prefix="hb-blender-")
        self.sky_band, self._path_image = build_world(bpy, sc, spec, Path(self._tmp.name))
        self.world_only = world_only
        self.ground = self.relief = self.buildings = self.trees = self.farmsteads = None
        self.clouds = []
        self.cloud_irradiance = None  # the horizontal irradiance (3,) on the clouds' tops, with clouds
        if world_only:
            self.camera = new_camera(bpy, sc)
            return
        # The light on the clouds' tops, baked while the world is all there is.
        if spec.sky.cloud_cover > 0.0:
            self.cloud_irradiance = bake_irradiance(bpy, sc, spec, Path(self._tmp.name))
        self.ground = self._build_ground()
        self.relief = self._build_relief()
        self.buildings = self._build_buildings()
        if spec.terrain.trees and spec.terrain.kind != "sea":
            self.trees = build_trees(bpy, sc, spec, cached_trees(root, spec, self._tiles), self._path_image)
        if spec.terrain.farmsteads and spec.terrain.kind != "sea":
            self.farmsteads = build_farmsteads(bpy, sc, spec, place_buildings(spec, self._tiles),
                                               self._path_image)  # fmt: skip
        self.clouds = build_clouds(bpy, sc, spec, self._path_image, self.cloud_irradiance)
        self.camera = new_camera(bpy, sc)

    def _build_ground(self):
        """The earth: a huge disc, or a spherical cap reaching past the horizon of the highest frame."""
        mat = ground_material(self.bpy, self.spec, "ground", self.spec.terrain.kind, self._path_image, self._tiles)
        verts, tris = earth_mesh(self.spec)
        return mesh_object(self.bpy, self.scene, "earth", verts, [tris], mat)

    def _build_relief(self):
        """Hills: a polar height-field mesh around the flight; None for terrain without relief."""
        relief = relief_mesh(self.spec)
        if relief is None:
            return None
        verts, tris = relief
        self._relief_base = verts
        mat = ground_material(self.bpy, self.spec, "relief", self.spec.terrain.kind, self._path_image, self._tiles)
        ob = mesh_object(self.bpy, self.scene, "relief", verts, [tris], mat)
        self.ground.location.z = -RELIEF_GAP_M  # under the relief's faded rim, so the two never fight
        return ob

    def _build_buildings(self):
        mesh = buildings_mesh(self.spec)
        if mesh is None:
            return None
        mat = building_material(self.bpy, self.spec, self._path_image)
        return mesh_object(self.bpy, self.scene, "buildings", mesh[0], [mesh[1]], mat, smooth=False)

    # -- per frame -------------------------------------------------------------------------------
    def set_pose(self, position_ned: np.ndarray, world_from_body: np.ndarray, mount: Mount) -> None:
        """Place the camera, and the earth under it (so the horizon is exact for this position)."""
        if self.world_only:
            raise HorizonBenchError("a world-only BlenderScene (a sky bake's) has no earth to pose over")
        pos_b = BLENDER_FROM_NED @ np.asarray(position_ned, float)
        set_matrix(self.camera, camera_matrix(position_ned, world_from_body, mount))
        self.ground.location.x = float(pos_b[0])
        self.ground.location.y = float(pos_b[1])
        earth = self.spec.world.model()
        if self.relief is not None:
            # The same hills every frame, on the earth's curvature as seen from this camera.
            hills = self._relief_base.copy()
            hills[:, 2] = relief_z_m(hills[:, 2], hills[:, 0], hills[:, 1], pos_b[:2], earth)
            set_vertices(self.relief, hills)
        if self.buildings is not None:
            self.buildings.location.z = -buildings_drop_m(self.spec, earth, pos_b[:2])
        if self.trees is not None:
            self.trees.set_pose(earth, pos_b[:2])
        if self.farmsteads is not None:
            self.farmsteads.set_pose(earth, pos_b[:2])

    def set_camera(self, over: Overscan) -> None:
        set_intrinsics(self.scene, self.camera, over)

    def render(self, seed_key: tuple) -> tuple[np.ndarray, np.ndarray]:
        """Render the current pose: linear RGB (H, W, 3) and depth (H, W), float32, top row first."""
        self.scene.cycles.seed = sub_seed(self.spec.seed, "cycles", *seed_key)
        path = Path(self._tmp.name) / "frame.exr"
        render_still(self.bpy, self.scene, path)
        return read_rgb_depth(path)
