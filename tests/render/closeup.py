"""The small world and the close-up render shared by the tests of the 3D objects on the rich land
(trees, farmsteads): a short flight over it seen by one camera, its small land tiles (cached where
the renderers read them), one 96x72 pinhole view of 40 deg, one sample per pixel from Mitsuba or
Blender, and the rays of its pixel centres."""

from __future__ import annotations

import io
import math
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from horizon_bench.render.base import Pose
from horizon_bench.render.land_texture import LandTiles, land_tiles, tiles_path
from horizon_bench.render.warp import Overscan
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.spec import SequenceSpec, parse_spec

SMALL = {"field_texels": 256, "detail_texels": 64, "woods_texels": 128}  # tiles that build in a second
WIDTH, HEIGHT = 96, 72


def rich_land_spec(name: str, kind: str, relief_m: float, objects: dict, flight: dict, *, seed: int = 5,
                   earth: str = "spherical", width: int = 320) -> SequenceSpec:  # fmt: skip
    """Nine frames at 1 Hz over the rich land (fields of 40 m) of terrain ``kind`` with ``relief_m``
    of relief and the 3D ``objects`` (terrain switches, e.g. ``{"trees": True}``), flown as
    ``flight``, seen by one 40 deg camera ``width`` px wide (4:3)."""
    return parse_spec({
        "name": name, "seed": seed, "frames": 9, "frame_rate_hz": 1.0, "world": {"earth": earth},
        "terrain": {"kind": kind, "relief_height_m": relief_m, "field_size_m": 40.0, "ground_detail": "rich",
                    **objects},
        "flight": flight,
        "rig": {"cameras": [{"name": "c", "hfov_deg": 40.0, "width": width, "height": width * 3 // 4}]},
    })  # fmt: skip


def small_tiles(spec: SequenceSpec) -> LandTiles:
    """The land tiles of ``spec`` at the ``SMALL`` sizes."""
    return land_tiles(spec.terrain, spec.seed, **SMALL)


def cache_small_tiles(root: Path, spec: SequenceSpec) -> LandTiles:
    """The ``SMALL`` land tiles of ``spec``, written where the renderers of the sequence at ``root``
    read their cached tiles (so a test does not build full-size ones)."""
    tiles = small_tiles(spec)
    buf = io.BytesIO()
    np.savez(buf, **{f.name: getattr(tiles, f.name) for f in fields(LandTiles)})
    path = tiles_path(root, spec)
    path.parent.mkdir(parents=True)
    path.write_bytes(buf.getvalue())
    return tiles


def closeup_view() -> Overscan:
    """The close-up's view: a 96x72 pinhole camera of 40 deg horizontal field, no overscan."""
    f = (WIDTH / 2) / math.tan(math.radians(20.0))
    cx, cy = (WIDTH - 1) / 2, (HEIGHT - 1) / 2
    return Overscan(Camera(WIDTH, HEIGHT, f, f, cx, cy), WIDTH, HEIGHT, f, cx, cy)


def render_depth_and_sky(renderer: str, spec: SequenceSpec, over: Overscan, pose: Pose,
                         root: Path) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Depth (m, per pixel) and the sky mask (True where a ray hits nothing) of ``spec`` seen in
    ``over`` from ``pose``, rendered by ``renderer`` (``"mitsuba"``, under a uniform sky, or
    ``"blender"``) at one sample; the test is skipped where the renderer is not installed."""
    if renderer == "mitsuba":
        pytest.importorskip("mitsuba")
        from horizon_bench.render.mitsuba.scene import MitsubaScene

        sky = {"radiance": np.ones((32, 64, 3), np.float32), "path_radiance": np.ones((64, 3), np.float32)}
        scene = MitsubaScene(spec, sky, root=root)
        scene.set_pose(pose.position_ned, pose.world_from_body, pose.mount)
        _, depth = scene.render(over, pose.seed_key)
        return depth, depth <= 0.0
    if renderer != "blender":
        raise ValueError(f"renderer = {renderer!r}: must be 'mitsuba' or 'blender'")
    pytest.importorskip("bpy")
    from horizon_bench.render.blender.renderer import BlenderRenderer

    out = BlenderRenderer.from_spec(spec, {"samples": 1}, root=root).render(pose, over)
    return out.depth, out.sky


def pixel_rays(over: Overscan, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """The rays through the view's pixel centres: in the camera frame with z = 1, (H, W, 3), and
    their world-down (NED z) components, (H, W) (positive: the ray points below the horizontal)."""
    u, v = np.meshgrid(np.arange(float(WIDTH)), np.arange(float(HEIGHT)))
    xy = over.pinhole.pixels_to_normalized(np.stack([u, v], -1))  # the pinhole: undistorted
    rays = np.concatenate([xy, np.ones_like(u)[..., None]], -1)
    return rays, (rays @ (pose.world_from_body @ pose.mount.body_from_camera()).T)[..., 2]
