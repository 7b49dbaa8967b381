"""The urban edge's buildings as every renderer draws them: their surface and their per-frame drop
with the earth's curvature (the geometry itself is ``render.ground_mesh.buildings_mesh``)."""

from __future__ import annotations

import numpy as np
from horizon_bench.render.ground_mesh import buildings_centre
from horizon_bench.scenes.horizon import Earth
from horizon_bench.scenes.spec import SequenceSpec

BUILDING_COLOR = (0.35, 0.34, 0.33)  # light concrete, linear RGB: sunlit faces stay below clipping
BUILDING_ROUGHNESS = 0.6  # a principled (dielectric, IOR 1.5) surface of this roughness


def buildings_drop_m(spec: SequenceSpec, earth: Earth, camera_xy: np.ndarray) -> float:
    """How far (m) the whole urban band sits below its flat-earth height for a camera at
    ``camera_xy`` (x east, y north): the curvature drop at the band's centre."""
    d = float(np.hypot(*(np.asarray(buildings_centre(spec)) - np.asarray(camera_xy, float)[:2])))
    return float(earth.drop_m(d))
