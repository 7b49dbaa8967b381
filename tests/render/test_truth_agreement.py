"""Rendered sky masks against the analytic truth, on worlds without relief (Blender, small images)."""

import math

import cv2
import numpy as np
import pytest
from horizon_bench.scenes.attitude import Attitude, camera_down
from horizon_bench.scenes.horizon import sky_mask, true_horizon
from horizon_bench.scenes.spec import parse_spec
from scipy.spatial import cKDTree

from tests.render.conftest import TRUTH_CASES, truth_spec


def boundary_midpoints(mask: np.ndarray) -> np.ndarray:
    """Midpoints between 4-neighbours of different class, in pixel coordinates (u, v)."""
    m = mask > 0
    pts = []
    v, u = np.nonzero(m[:, :-1] != m[:, 1:])
    pts.append(np.stack([u + 0.5, v], -1))
    v, u = np.nonzero(m[:-1, :] != m[1:, :])
    pts.append(np.stack([u, v + 0.5], -1))
    return np.concatenate(pts).astype(float)


@pytest.mark.slow
@pytest.mark.parametrize("case", TRUTH_CASES)
def test_rendered_mask_agrees_with_the_analytic_horizon(render_once, case):
    seq = render_once(f"blender-{case}", parse_spec(truth_spec(*TRUTH_CASES[case])), "blender", 1)
    assert len(seq.frames) == 4 and seq.frames["mask"].notna().all()  # 2 frames x 2 cameras
    for row in seq.frames.itertuples():
        cam = seq.calibration(row.camera).camera
        g = camera_down(Attitude(row.yaw_deg, row.pitch_deg, row.roll_deg), seq.true_mount(row.camera))
        dip = math.radians(row.dip_deg)
        truth = sky_mask(cam, g, dip)
        rendered = cv2.imread(str(seq.root / row.mask), cv2.IMREAD_UNCHANGED)
        assert rendered.shape == truth.shape
        pieces = true_horizon(cam, g, dip, spacing_px=0.05).polyline_px
        curve = np.concatenate(pieces)
        tree = cKDTree(curve)
        # Mismatches only along the boundary.
        v, u = np.nonzero(rendered != truth)
        if len(u):
            assert tree.query(np.stack([u, v], -1).astype(float))[0].max() < 1.5
        # The rendered boundary sits on the analytic curve: mean distance under 0.5 px.
        mid = boundary_midpoints(rendered)
        dist = tree.query(mid)[0]
        assert dist.mean() < 0.5, (row.camera, dist.mean())
        # The renderer's sky fraction against the analytic one (scenes.horizon's mask of the same
        # pixel centres): since they differ only along the boundary, by no more than a strip one
        # pixel wide along the curve.
        length_px = sum(float(np.hypot(*np.diff(p, axis=0).T).sum()) for p in pieces)
        assert abs(row.sky_fraction - (truth == 255).mean()) <= length_px / truth.size, row.camera
