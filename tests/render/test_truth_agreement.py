"""Rendered sky masks against the analytic truth, on worlds without relief (Blender, small images)."""

import math

import cv2
import numpy as np
import pytest
from horizon_bench.core.tables import write_frames
from horizon_bench.render.dataset import RenderJob, render_pending
from horizon_bench.scenes.attitude import Attitude, camera_down
from horizon_bench.scenes.horizon import sky_mask, true_horizon
from horizon_bench.scenes.labels import make_labels, sequence_meta
from horizon_bench.scenes.sequence import read_sequence, write_json
from horizon_bench.scenes.spec import parse_spec
from scipy.spatial import cKDTree


def _spec(earth: str, k1: float, k2: float, altitude: float) -> dict:
    cams = [
        {"name": "cam0", "width": 128, "height": 96, "hfov_deg": 60.0, "k1": k1, "k2": k2, "mount": {"yaw_deg": -20.0}},
        # An off-centre principal point checks the render's lens shift.
        {
            "name": "cam1",
            "width": 128,
            "height": 96,
            "fx": 110.0,
            "fy": 110.0,
            "cx": 70.0,
            "cy": 41.0,
            "k1": k1,
            "k2": k2,
        },
    ]
    return {
        "name": "truth",
        "seed": 5,
        "frames": 2,
        "world": {"earth": earth},
        "terrain": {"kind": "plains", "relief_height_m": 0.0},
        "rig": {"cameras": cams},
        "flight": {"altitude_m": altitude, "segments": [{"kind": "turn", "duration_s": 10.0, "bank_deg": 20.0}]},
    }


def _boundary_midpoints(mask: np.ndarray) -> np.ndarray:
    """Midpoints between 4-neighbours of different class, in pixel coordinates (u, v)."""
    m = mask > 0
    pts = []
    v, u = np.nonzero(m[:, :-1] != m[:, 1:])
    pts.append(np.stack([u + 0.5, v], -1))
    v, u = np.nonzero(m[:-1, :] != m[1:, :])
    pts.append(np.stack([u, v + 0.5], -1))
    return np.concatenate(pts).astype(float)


@pytest.mark.parametrize(
    ("earth", "k1", "k2", "altitude"),
    [
        ("flat", 0.0, 0.0, 300.0),
        ("flat", -0.3, 0.08, 300.0),
        ("spherical", 0.0, 0.0, 100.0),
        ("spherical", -0.3, 0.08, 1000.0),
    ],
    ids=["flat", "flat-distorted", "sphere-100m", "sphere-1000m-distorted"],
)
def test_rendered_mask_agrees_with_the_analytic_horizon(tmp_path, earth, k1, k2, altitude):
    spec = parse_spec(_spec(earth, k1, k2, altitude))
    labels = make_labels(spec)
    write_frames(tmp_path / "frames.parquet", labels.frames)
    write_json(tmp_path / "sequence.json", sequence_meta(labels, {"name": "blender", "version": "test"}))
    assert render_pending(tmp_path, RenderJob(quality={"samples": 1})) == 4
    seq = read_sequence(tmp_path)
    for row in seq.frames.itertuples():
        cam = seq.calibration(row.camera).camera
        g = camera_down(Attitude(row.yaw_deg, row.pitch_deg, row.roll_deg), seq.true_mount(row.camera))
        dip = math.radians(row.dip_deg)
        truth = sky_mask(cam, g, dip)
        rendered = cv2.imread(str(tmp_path / row.mask), cv2.IMREAD_UNCHANGED)
        assert rendered.shape == truth.shape
        pieces = true_horizon(cam, g, dip, spacing_px=0.05).polyline_px
        curve = np.concatenate(pieces)
        tree = cKDTree(curve)
        # Mismatches only along the boundary.
        v, u = np.nonzero(rendered != truth)
        if len(u):
            assert tree.query(np.stack([u, v], -1).astype(float))[0].max() < 1.5
        # The rendered boundary sits on the analytic curve: mean distance under 0.5 px.
        mid = _boundary_midpoints(rendered)
        dist = tree.query(mid)[0]
        assert dist.mean() < 0.5, (row.camera, dist.mean())
        # The renderer's sky fraction against the analytic one (scenes.horizon's mask of the same
        # pixel centres): since they differ only along the boundary, by no more than a strip one
        # pixel wide along the curve.
        length_px = sum(float(np.hypot(*np.diff(p, axis=0).T).sum()) for p in pieces)
        assert abs(row.sky_fraction - (truth == 255).mean()) <= length_px / truth.size, row.camera
