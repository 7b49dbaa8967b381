import cv2
import numpy as np
import pytest
from horizon_bench.detector.sky_mask import sky_mask_from_line
from horizon_bench.scenes.attitude import Attitude, Mount, camera_down
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import flat_horizon_line, sky_mask


@pytest.mark.parametrize(
    ("camera", "att"),
    [
        (Camera.from_fov(320, 240, 60.0), Attitude(0, 3, 12)),
        (Camera.from_fov(320, 240, 60.0, -0.35, 0.12), Attitude(0, -5, -30)),
        # The bowed horizon leaves through the top border and comes back: the sky is in two parts.
        (Camera(480, 360, 300.0, 300.0, 239.5, 179.5, -0.3, 0.05), Attitude(0, -35.0, 0)),
        # The same below the bottom border: the ground is in two parts, filled from both ends.
        (Camera(480, 360, 300.0, 300.0, 239.5, 179.5, -0.3, 0.05), Attitude(0, 35.0, 0)),
        (Camera.from_fov(320, 240, 60.0), Attitude(0, -60, 0)),  # all ground
        (Camera.from_fov(320, 240, 60.0), Attitude(0, 60, 0)),  # all sky
    ],
)
def test_flood_filled_mask_matches_the_true_mask(camera, att):
    g = camera_down(att, Mount())
    truth = sky_mask(camera, g)
    mask = sky_mask_from_line(camera, flat_horizon_line(g))
    assert mask.shape == truth.shape and mask.dtype == np.uint8
    assert (mask != truth).mean() < 0.002
    if att.pitch_deg == 35.0:
        parts, _ = cv2.connectedComponents((truth == 0).astype(np.uint8), connectivity=4)
        assert parts - 1 == 2
