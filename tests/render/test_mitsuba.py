"""Mitsuba against Blender on the same spec and seed (small images): the same sky mask up to the
boundary, flat and spherical earth, with and without distortion; both show a clear horizon at
its label; Mitsuba's images are reproducible."""

import json
import math
import subprocess
import sys

import cv2
import numpy as np
import pytest
from scipy.spatial import cKDTree

from render.dataset import RenderJob, render_pending
from render.mitsuba.sky import sky_path
from scenes.attitude import Attitude, camera_down
from scenes.horizon import true_horizon
from scenes.labels import make_labels, sequence_meta
from scenes.sequence import read_sequence, write_json
from scenes.spec import load_spec, parse_spec, with_overrides
from scenes.tables import write_frames
from tests.render.test_truth_agreement import _boundary_midpoints, _spec

pytest.importorskip("mitsuba")
SKY_WIDTH = 256  # a coarse bake: the masks do not depend on it, and it takes seconds


def _sequence(root, spec, renderer: str, samples: int):
    labels = make_labels(spec)
    write_frames(root / "frames.parquet", labels.frames)
    write_json(root / "sequence.json", sequence_meta(labels, {"name": renderer, "version": "test"}))
    if renderer == "mitsuba":
        spec_file = root / "spec.json"
        spec_file.write_text(json.dumps(spec.resolved()))
        out = sky_path(root, spec)
        out.parent.mkdir(parents=True, exist_ok=True)
        cmd = [sys.executable, "-m", "render.blender.envmap", str(spec_file), str(out), str(SKY_WIDTH)]
        subprocess.run(cmd, check=True, capture_output=True)
    render_pending(root, RenderJob(renderer=renderer, quality={"samples": samples}))
    return read_sequence(root)


@pytest.mark.parametrize(
    ("earth", "k1", "k2", "altitude"),
    [("flat", 0.0, 0.0, 300.0), ("flat", -0.3, 0.08, 300.0), ("spherical", 0.0, 0.0, 100.0),
     ("spherical", -0.3, 0.08, 1000.0)],
    ids=["flat", "flat-distorted", "sphere-100m", "sphere-1000m-distorted"],
)  # fmt: skip
def test_mitsuba_and_blender_masks_differ_only_along_the_boundary(tmp_path, earth, k1, k2, altitude):
    spec = parse_spec({**_spec(earth, k1, k2, altitude), "frames": 1})
    seqs = {r: _sequence(tmp_path / r, spec, r, 1) for r in ("blender", "mitsuba")}
    for row in seqs["mitsuba"].frames.itertuples():
        seq = seqs["mitsuba"]
        cam = seq.calibration(row.camera).camera
        g = camera_down(Attitude(row.yaw_deg, row.pitch_deg, row.roll_deg), seq.true_mount(row.camera))
        curve = np.concatenate(true_horizon(cam, g, math.radians(row.dip_deg), spacing_px=0.05).polyline_px)
        tree = cKDTree(curve)
        masks = {r: cv2.imread(str(s.root / row.mask), cv2.IMREAD_UNCHANGED) for r, s in seqs.items()}
        v, u = np.nonzero(masks["mitsuba"] != masks["blender"])
        if len(u):
            assert tree.query(np.stack([u, v], -1).astype(float))[0].max() < 1.5, row.camera
        dist = tree.query(_boundary_midpoints(masks["mitsuba"]))[0]
        assert dist.mean() <= 0.5, (row.camera, dist.mean())


def test_both_renderers_show_a_clear_horizon_at_its_label(tmp_path):
    spec = with_overrides(load_spec("paper-plains"), frames=1, resolution=(128, 96))
    for renderer in ("blender", "mitsuba"):
        for row in _sequence(tmp_path / renderer, spec, renderer, 4).frames.itertuples():
            assert row.horizon_seen, (renderer, row.camera)
            assert abs(row.edge_offset_px) <= 0.5, (renderer, row.camera, row.edge_offset_px)


def test_mitsuba_images_are_reproducible(tmp_path):
    spec = parse_spec({**_spec("spherical", -0.3, 0.08, 300.0), "frames": 1})
    a = _sequence(tmp_path / "a", spec, "mitsuba", 2).frames
    b = _sequence(tmp_path / "b", spec, "mitsuba", 2).frames
    assert list(a.image_sha256) == list(b.image_sha256)
    assert list(a.mask_sha256) == list(b.mask_sha256)
