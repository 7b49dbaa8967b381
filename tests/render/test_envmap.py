"""The sky bake's scene (``render.blender.envmap``): only the world is built, never the earth,
its trees, buildings or clouds, which the bake would have to hide."""

from __future__ import annotations

import pytest
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.scenes.spec import load_spec, with_overrides


def test_a_world_only_scene_holds_its_camera_alone_and_cannot_be_posed():
    pytest.importorskip("bpy")
    import numpy as np
    from horizon_bench.render.blender.scene import BlenderScene, Quality
    from horizon_bench.scenes.attitude import Mount

    spec = with_overrides(load_spec("cumulus"), frames=1, resolution=(32, 24))
    spec = spec.model_copy(update={"terrain": spec.terrain.model_copy(update={"trees": True})})
    assert spec.terrain.trees and spec.terrain.farmsteads and spec.sky.cloud_cover > 0  # all of them left out
    scene = BlenderScene(spec, Quality(samples=1), world_only=True)
    assert [ob.name for ob in scene.scene.collection.objects] == [scene.camera.name]
    assert scene.scene.world is not None and scene.sky_band is not None
    with pytest.raises(HorizonBenchError, match="world-only"):
        scene.set_pose(np.zeros(3), np.eye(3), Mount(0.0, 0.0, 0.0))
