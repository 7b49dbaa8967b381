"""The Blender world as an environment map, for renderers that draw the same sky.

``python -m horizon_bench.render.blender.envmap SPEC.json OUT.npz`` renders the world of
:class:`render.blender.scene.BlenderScene` (the physical sky times ``render.sky_band``'s gain)
through an equirectangular camera, with only the world built (``world_only``: no earth, hills,
buildings, trees or clouds; Mitsuba draws its clouds as geometry, ``render.mitsuba.clouds``), and
saves

- ``radiance``: (H, W, 3) linear RGB, top row the zenith, in ``sky_band``'s layout (column centre
  ``j`` at azimuth ``atan2(y, x) = 2 pi (0.5 - (j + 0.5) / W)`` in the z-up world, x east);
- ``path_radiance``: (``sky_band.COLUMNS``, 3), the haze's path radiance per azimuth.

Pixels average several samples, so the sun's disc keeps its energy (it spans a few pixels).
"""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import numpy as np
from horizon_bench.core.files import atomic_write_bytes
from horizon_bench.render.blender.sky import SAMPLES, bake_equirect, width_for
from horizon_bench.render.protocol import die_with_parent, while_parent_lives
from horizon_bench.scenes.spec import SequenceSpec, parse_spec


def bake_sky(spec: SequenceSpec, width: int | None = None, samples: int = SAMPLES) -> dict[str, np.ndarray]:
    """The spec's corrected sky as an equirectangular map (``width`` texels wide, by default
    :func:`width_for` the spec) and its haze path radiance."""
    width = width_for(spec) if width is None else width
    from horizon_bench.render.blender.scene import BlenderScene, Quality

    scene = BlenderScene(spec, Quality(samples=samples), world_only=True)
    bpy, sc = scene.bpy, scene.scene
    for ob in sc.collection.objects:  # the scene's own camera: nothing but the world may be seen
        ob.hide_render = True
    path = Path(scene._tmp.name) / "envmap.exr"
    rgb = bake_equirect(bpy, sc, path, (-90.0, 90.0), (width, width // 2), samples, None).astype(np.float32)
    return {"radiance": rgb, "path_radiance": np.asarray(scene.sky_band.path_radiance, np.float32)}


def save(path: str | Path, maps: dict[str, np.ndarray]) -> None:
    """Write the maps as one .npz file, atomically (parallel workers may bake the same one)."""
    buf = io.BytesIO()
    np.savez(buf, **maps)
    atomic_write_bytes(path, buf.getvalue())


if __name__ == "__main__":
    die_with_parent()  # started by render.mitsuba.sky: a bake of a killed run stops with it
    spec_path, out_path = sys.argv[1:3]
    width = int(sys.argv[3]) if len(sys.argv) > 3 else None
    maps = bake_sky(parse_spec(json.loads(Path(spec_path).read_text())), width)
    with while_parent_lives():  # an orphan writes nothing
        save(out_path, maps)
