"""A sequence spec as a Mitsuba 3 scene: the same world as ``render.blender.scene``.

World axes x east, y north, z up (as in the Blender scene). The sky is the Blender world baked
once into an environment map (``render.blender.envmap``: the physical sky with
``render.sky_band``'s correction); clouds are geometry (``render.mitsuba.clouds``); haze is mixed
per sample on camera rays (``render.mitsuba.haze``); the earth is a camera-centred spherical cap or a
huge flat disc (``render.ground_mesh``; built once and moved as an instance, so that the BVH rebuilt
per frame holds only what changes shape), with the flight's one relief from ``scenes.terrain``
dropped with the earth's curvature as seen from the camera, the urban edge's buildings
(``render.buildings``), the land's albedo a seeded texture tile (``render.field_texture``; with
``ground_detail = "rich"`` the three tiles of ``render.land_texture``, ``render.mitsuba.land``) and the
sea's waves a seeded normal-map tile (``render.wave_texture``). A distorted camera renders its own
pixels (``render.mitsuba.camera``) in the vectorized variants, and the pinhole overscan of
``render.warp`` in ``scalar_rgb``; the sky mask and depth come from a separate pass of one
unjittered sample at each pixel centre, so no label is averaged across the horizon.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from horizon_bench.core.seeding import sub_seed
from horizon_bench.render.buildings import BUILDING_COLOR, BUILDING_ROUGHNESS, buildings_drop_m
from horizon_bench.render.farmsteads import merged_mesh as buildings_merged_mesh
from horizon_bench.render.farmsteads import place_buildings
from horizon_bench.render.field_texture import field_albedo, tile_size_m
from horizon_bench.render.ground_mesh import RELIEF_GAP_M, buildings_mesh, earth_mesh, quads_to_triangles, relief_mesh
from horizon_bench.render.land_texture import cached_land_tiles, periods_m
from horizon_bench.render.mitsuba import choose_variant, require_mitsuba
from horizon_bench.render.mitsuba.clouds import CloudHits, cloud_labels, cloud_shapes
from horizon_bench.render.mitsuba.land import land_texture
from horizon_bench.render.mitsuba.sea import foam_weight
from horizon_bench.render.sky_band import horizontal_irradiance, sun_direction
from horizon_bench.render.sun_disc import split_sun
from horizon_bench.render.vegetation import cached_trees, curvature_matrix, merged_mesh
from horizon_bench.render.warp import Overscan
from horizon_bench.render.water import FOAM_ALBEDO, WATER_COLOR, WATER_IOR, water_roughness
from horizon_bench.render.wave_texture import foam_sharp_distance_m, sea_tile, wave_tile_m
from horizon_bench.scenes.attitude import ENU_FROM_NED, Mount
from horizon_bench.scenes.spec import SequenceSpec
from horizon_bench.scenes.terrain import relief_z_m

# Mitsuba's camera looks along +z with +y up and +x to the left; OpenCV's x is right, y down.
MITSUBA_CAM_FROM_CV = np.diag([-1.0, -1.0, 1.0])
# Mitsuba's environment map is y-up with u = atan2(x, -z) / 2 pi; sky_band's layout (the baked
# map's) has azimuth atan2(y, x) = 2 pi (0.5 - u) in the z-up world: local (x, y, z) -> (z, x, y).
ENVMAP_TO_WORLD = [[0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
NEAR_CLIP, FAR_CLIP = 0.05, 1e9


def pixel_sampler(samples: int) -> dict:
    """The image pass's sampler for ``samples`` per pixel: Mitsuba's low-discrepancy ``ldsampler``
    where it keeps the count (powers of 4 from 4: it rounds others up), else ``multijitter``
    (stratified on a grid of ``floor(sqrt(n))`` columns, where the count fills that grid: it
    rounds others up), else independent samples. At 4 per pixel the ldsampler leaves 1.5 times
    less noise on the ground than independent samples, at 16 2.5 times, for the same time; at 2,
    multijitter 1.15 times less (README, "Renderers")."""
    n = int(samples)
    if n >= 4 and n & (n - 1) == 0 and (n.bit_length() - 1) % 2 == 0:
        return {"type": "ldsampler", "sample_count": n}
    columns = math.isqrt(n)
    if n == columns * -(-n // columns):
        return {"type": "multijitter", "sample_count": n}
    return {"type": "independent", "sample_count": n}


# Blender's images (and Mitsuba's through an overscan) are resampled from the pinhole render by
# the warp, bilinearly: on average a filter of variance 1/6 px^2 per axis on top of the pixel.
# A camera Mitsuba traces in its own pixels skips the warp, so its box-filtered pixels came out
# noisier (paper-plains' ground_edges 0.132 against Blender's 0.104). The same variance as a
# three-tap kernel [a, 1 - 2a, a], 2a = 1/6, costs a few milliseconds; a non-box film filter in
# Mitsuba costs 0.7-0.9 s a frame at 1280x960.
RESAMPLE_TAPS = np.array([1.0, 10.0, 1.0], np.float32) / 12.0


def resample_blur(rgb: np.ndarray) -> np.ndarray:
    """The warp's average blur (:data:`RESAMPLE_TAPS` along both axes, edges replicated) on an image
    (H, W, 3) rendered in the camera's own pixels."""
    return cv2.sepFilter2D(np.ascontiguousarray(rgb, np.float32), -1, RESAMPLE_TAPS, RESAMPLE_TAPS,
                           borderType=cv2.BORDER_REPLICATE)  # fmt: skip


def _envmap(mi, radiance: np.ndarray) -> dict:
    """An environment emitter of a baked map (H, W, 3) in ``render.sky_band``'s layout."""
    return {"type": "envmap", "bitmap": mi.Bitmap(np.ascontiguousarray(radiance, np.float32)),
            "to_world": mi.ScalarTransform4f(ENVMAP_TO_WORLD)}  # fmt: skip


@dataclass(frozen=True)
class Quality:
    """Render quality: samples per pixel and light bounces (``denoise`` is Blender's alone).

    One bounce is the sun's and the sky's direct light: on paper-plains at 64 samples two more
    bounces brightened the ground by 0.05 % and cost 15 % of the render (README, "Renderers")."""

    samples: int = 4
    denoise: bool = False
    max_bounces: int = 1


class MitsubaScene:
    """Builds the scene for a spec once; then renders poses."""

    def __init__(self, spec: SequenceSpec, sky: dict[str, np.ndarray], quality: Quality = Quality(),
                 threads: int = 0, root: Path | None = None) -> None:  # fmt: skip
        self.mi = mi = require_mitsuba()
        self.variant = choose_variant()
        import drjit as dr
        from horizon_bench.render.mitsuba.haze import HazeIntegrator
        from horizon_bench.render.mitsuba.sun_sky_path import SunSkyPath

        if threads:
            dr.set_thread_count(threads)
        self.spec, self.quality, self.root = spec, quality, root
        self._albedo = None
        self._tiles = None
        # The rich land's uv unit is its fields' period; its woods repeat at an incommensurate
        # period, so its uv is counted from the world's origin (float32 keeps millimetres at 100 km).
        self.rich = spec.terrain.ground_detail == "rich" and spec.terrain.kind != "sea"
        self.tile_m = periods_m(spec.terrain)[0] if self.rich else tile_size_m(spec.terrain)
        self._earth_base, faces = earth_mesh(spec)
        relief = relief_mesh(spec)
        # The earth only moves with the camera: it is built once inside a shape group and moved as
        # an instance, so each frame's BVH rebuild covers the hills and buildings alone (new
        # texture coordinates need no rebuild).
        shapes = {"earth_group": {"type": "shapegroup", "earth_mesh": self._mesh("earth", self._earth_base, faces,
                                                                                   self._ground_bsdf())},
                  "earth": {"type": "instance", "shapegroup": {"type": "ref", "id": "earth_group"}}}  # fmt: skip
        self._relief_base = None
        if relief is not None:
            self._relief_base = relief[0]
            shapes["relief"] = self._mesh("relief", relief[0], relief[1], self._ground_bsdf())
        buildings = buildings_mesh(spec)
        self._buildings_base = None
        if buildings is not None:
            self._buildings_base = buildings[0]
            concrete = mi.load_dict({"type": "principled", "base_color": {"type": "rgb", "value": list(BUILDING_COLOR)},
                                     "roughness": BUILDING_ROUGHNESS})  # fmt: skip
            shapes["buildings"] = self._mesh("buildings", buildings[0], quads_to_triangles(buildings[1]), concrete,
                                             texcoords=False, smooth=False)  # fmt: skip
        self.trees = self.rich and spec.terrain.trees
        if self.trees:
            shapes.update(self._trees())
        self.farmsteads = self.rich and spec.terrain.farmsteads
        if self.farmsteads:
            verts, faces, albedo = buildings_merged_mesh(place_buildings(spec, self._land_tiles()))
            self.farmsteads = len(faces) > 0
            shapes.update(self._coloured_group("farmsteads", verts, faces, albedo) if self.farmsteads else {})
        sky_map = sky["radiance"][..., :3]
        clouds, deck = cloud_shapes(mi, spec, horizontal_irradiance(sky_map))
        depth = quality.max_bounces + 1
        if deck is None and self.variant.startswith("llvm"):  # the sun a light of its own (render.sun_disc)
            sun = split_sun(sky_map, sun_direction(spec.sky.sun_elevation_deg, spec.sky.sun_azimuth_deg))
            inner = SunSkyPath(depth, sun.direction, sun.irradiance, mi.load_dict(_envmap(mi, sky_map)))
            sky_map = sun.sky
        else:  # clouds (their gaps need volpath), or scalar_rgb, where the tracer's masks are Python bools
            inner = mi.load_dict({"type": "volpath" if deck is not None else "path", "max_depth": depth})
        self.scene = mi.load_dict({"type": "scene", "sky": _envmap(mi, sky_map), **shapes, **clouds})
        self.params = mi.traverse(self.scene)
        cloud_hits = CloudHits(mi, deck) if deck is not None else None
        self.haze = HazeIntegrator(sky["path_radiance"], 1000.0 * spec.sky.haze_visibility_km, inner, cloud_hits)
        self.labels = cloud_labels(mi, deck, mi.load_dict({"type": "aov", "aovs": "dd.y:depth"}))
        self._sensors: dict[Overscan, tuple] = {}
        self._to_world = np.eye(4)

    # -- building --------------------------------------------------------------------------------
    def _ground_bsdf(self):
        """The ground's BSDF; its texture's uv unit is a field tile (``render.field_texture``)."""
        mi, t = self.mi, self.spec.terrain
        if t.kind == "sea":
            # The wave tile (render.wave_texture) repeats a whole number of times per texture tile (the mesh's uv unit).
            repeats = self.tile_m / wave_tile_m(t.sea_state, self.tile_m)
            tile = sea_tile(t.sea_state, self.spec.seed, self.tile_m / repeats)

            normals = {"type": "bitmap", "bitmap": mi.Bitmap(tile.normals()), "raw": True, "filter_type": "bilinear",
                       "wrap_mode": "repeat", "to_uv": mi.ScalarTransform3f().scale([repeats, repeats])}  # fmt: skip
            water = {"type": "normalmap", "normalmap": normals, "bsdf": {
                "type": "principled", "base_color": {"type": "rgb", "value": list(WATER_COLOR)},
                "roughness": water_roughness(t.sea_state, tile.resolved_mss), "eta": WATER_IOR}}  # fmt: skip
            foam = {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(FOAM_ALBEDO)}}
            weight = foam_weight(mi, tile, repeats, foam_sharp_distance_m(self.spec))
            return mi.load_dict({"type": "blendbsdf", "weight": weight, "bsdf_0": water, "bsdf_1": foam})
        if t.ground_detail == "rich":
            if self._albedo is None:
                self._albedo = land_texture(mi, self._land_tiles())
            return mi.load_dict({"type": "diffuse", "reflectance": self._albedo})
        if self._albedo is None:
            self._albedo = mi.Bitmap(field_albedo(t, self.spec.seed))
        return mi.load_dict({"type": "diffuse", "reflectance": {
            "type": "bitmap", "bitmap": self._albedo, "raw": True, "filter_type": "bilinear",
            "wrap_mode": "repeat"}})  # fmt: skip

    def _land_tiles(self):
        """The rich land's tiles, built once per scene (from the sequence's cache when it has one)."""
        if self._tiles is None:
            self._tiles = cached_land_tiles(self.root, self.spec)
        return self._tiles

    def _trees(self) -> dict:
        """The trees (``render.vegetation``) as one mesh in a shape group, so the BVH is built once
        and each frame moves them onto the earth under the camera by one affine matrix."""
        verts, faces, albedo = merged_mesh(cached_trees(self.root, self.spec, self._land_tiles()))
        if not len(faces):
            self.trees = False
            return {}
        return self._coloured_group("trees", verts, faces, albedo)

    def _coloured_group(self, name: str, verts: np.ndarray, faces: np.ndarray, albedo: np.ndarray) -> dict:
        """A flat-shaded diffuse mesh of per-vertex albedo in a shape group, instanced as ``name``
        (its ``to_world`` set per frame)."""
        bsdf = self.mi.load_dict({"type": "diffuse", "reflectance": {"type": "mesh_attribute", "name": "vertex_color"}})
        mesh = self._mesh(name, verts, faces, bsdf, texcoords=False, smooth=False)
        mesh.add_attribute("vertex_color", 3, self.mi.Float(np.ascontiguousarray(albedo).ravel()))
        return {f"{name}_group": {"type": "shapegroup", f"{name}_mesh": mesh},
                name: {"type": "instance", "shapegroup": {"type": "ref", "id": f"{name}_group"}}}  # fmt: skip

    def _mesh(self, name: str, verts: np.ndarray, faces: np.ndarray, bsdf, texcoords: bool = True,
              smooth: bool = True):  # fmt: skip
        mi = self.mi
        props = mi.Properties()
        props["bsdf"] = bsdf
        # Smooth vertex normals for terrain, face normals for boxes, as in Blender (render.blender.meshes).
        mesh = mi.Mesh(name, len(verts), len(faces), props=props, has_vertex_normals=smooth,
                       has_vertex_texcoords=texcoords)  # fmt: skip
        p = mi.traverse(mesh)
        p["vertex_positions"] = mi.Float(np.ascontiguousarray(verts, np.float32).ravel())
        p["faces"] = mi.UInt32(np.ascontiguousarray(faces, np.uint32).ravel())
        if texcoords:
            p["vertex_texcoords"] = mi.Float(np.zeros(2 * len(verts), np.float32))
        p.update()
        return mesh

    def _set_texcoords(self, key: str, world_xy: np.ndarray, origin_xy: np.ndarray) -> None:
        """Texture coordinates in tiles from a tile corner near the camera (small numbers where
        the texture is seen up close, so float32 keeps its detail)."""
        uv = (world_xy - origin_xy) / self.tile_m
        self.params[key] = self.mi.Float(np.ascontiguousarray(uv, np.float32).ravel())

    def _set_vertices(self, name: str, verts: np.ndarray, origin_xy: np.ndarray) -> None:
        """Positions and texture coordinates of a mesh at the scene's top level."""
        self.params[f"{name}.vertex_positions"] = self.mi.Float(np.ascontiguousarray(verts, np.float32).ravel())
        self._set_texcoords(f"{name}.vertex_texcoords", verts[:, :2], origin_xy)

    def _sensor_pair(self, over: Overscan):
        """Two sensors: the image (jittered samples) and the labels (one sample at each pixel
        centre); the calibrated camera's own (``render.mitsuba.camera``) in the vectorized variants
        when it has distortion, else pinholes of the overscan."""
        if over not in self._sensors:
            mi = self.mi
            jittered = pixel_sampler(self.quality.samples)
            centres = {"type": "stratified", "sample_count": 1, "jitter": False}
            if not over.is_identity and self.variant.startswith("llvm"):
                from horizon_bench.render.mitsuba.camera import calibrated_sensor

                self._sensors[over] = (calibrated_sensor(over.camera, jittered),
                                       calibrated_sensor(over.camera, centres, pixel_format=None))  # fmt: skip
                return self._sensors[over]
            base = {
                "type": "perspective",
                "fov_axis": "x",
                "fov": math.degrees(2.0 * math.atan(over.width / (2.0 * over.f))),
                # Offsets in film widths and heights; positive moves the principal point left/up.
                "principal_point_offset_x": (over.width / 2.0 - (over.cx + 0.5)) / over.width,
                "principal_point_offset_y": (over.height / 2.0 - (over.cy + 0.5)) / over.height,
                "near_clip": NEAR_CLIP,
                "far_clip": FAR_CLIP,
            }
            film = {"type": "hdrfilm", "width": over.width, "height": over.height, "rfilter": {"type": "box"}}
            image = mi.load_dict({**base, "film": {**film, "pixel_format": "rgb"}, "sampler": jittered})
            labels = mi.load_dict({**base, "film": film, "sampler": centres})
            self._sensors[over] = (image, labels)
        return self._sensors[over]

    def in_camera(self, over: Overscan) -> bool:
        """True when :meth:`render` draws the camera's own (distorted) image rather than ``over``."""
        from horizon_bench.render.mitsuba.camera import CalibratedCamera

        return isinstance(self._sensor_pair(over)[0], CalibratedCamera)

    # -- per frame -------------------------------------------------------------------------------
    def set_pose(self, position_ned: np.ndarray, world_from_body: np.ndarray, mount: Mount) -> None:
        """Place the camera, the earth under it, and the hills on its curvature."""
        pos = ENU_FROM_NED @ np.asarray(position_ned, float)
        m = np.eye(4)
        m[:3, :3] = ENU_FROM_NED @ world_from_body @ mount.body_from_camera() @ MITSUBA_CAM_FROM_CV
        m[:3, 3] = pos
        self._to_world = m
        origin = np.zeros(2) if self.rich else self.tile_m * np.floor(pos[:2] / self.tile_m)
        earth = self.spec.world.model()
        gap = 0.0
        if self._relief_base is not None:
            gap = RELIEF_GAP_M
            hills = self._relief_base.copy()  # the same hills every frame, on the curvature seen from here
            hills[:, 2] = relief_z_m(hills[:, 2], hills[:, 0], hills[:, 1], pos[:2], earth)
            self._set_vertices("relief", hills, origin)
        if self._buildings_base is not None:
            blocks = self._buildings_base - np.array([0.0, 0.0, buildings_drop_m(self.spec, earth, pos[:2])])
            self.params["buildings.vertex_positions"] = self.mi.Float(np.ascontiguousarray(blocks, np.float32).ravel())
        self.params["earth.to_world"] = self.mi.ScalarTransform4f().translate([float(pos[0]), float(pos[1]), -gap])
        for group in ("trees", "farmsteads"):
            if getattr(self, group):
                self.params[f"{group}.to_world"] = self.mi.ScalarTransform4f(curvature_matrix(earth, pos[:2]).tolist())
        self._set_texcoords("earth_group.earth_mesh.vertex_texcoords", self._earth_base[:, :2] + pos[:2], origin)
        self.params.update()

    def render(self, over: Overscan, seed_key: tuple) -> tuple[np.ndarray, np.ndarray]:
        """Render the current pose: linear RGB (H, W, 3) and depth (H, W, 0 where a ray hit
        nothing), float32, top row first; in the camera's own pixels when :meth:`in_camera`."""
        mi = self.mi
        import drjit as dr

        image, labels = self._sensor_pair(over)
        own_pixels = self.in_camera(over)
        for sensor in (image, labels):
            if own_pixels:
                sensor.set_to_world(self._to_world)
                continue
            p = mi.traverse(sensor)
            p["to_world"] = mi.ScalarTransform4f(self._to_world.tolist())
            p.update()
        # An opaque seed: as a literal it would make each frame's kernel a new one to compile.
        seed = sub_seed(self.spec.seed, "mitsuba", *seed_key)
        seed = dr.opaque(mi.UInt32, seed) if self.variant.startswith("llvm") else seed
        rgb = np.array(mi.render(self.scene, sensor=image, integrator=self.haze, seed=seed,
                                 spp=self.quality.samples), dtype=np.float32)[..., :3]  # fmt: skip
        depth = np.array(mi.render(self.scene, sensor=labels, integrator=self.labels, seed=0, spp=1), np.float32)
        if own_pixels:
            rgb = resample_blur(rgb)
        return rgb, depth[..., 0]
