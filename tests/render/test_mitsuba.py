"""Mitsuba against Blender on the same spec and seed (small images): the same sky mask up to the
boundary, flat and spherical earth, with and without distortion; on clear presets both show their
horizon at its label and the gradient-sampling search finds the same horizon on both; Mitsuba's
images are reproducible and have exactly the samples per pixel asked for."""

import math

import cv2
import numpy as np
import pytest
from horizon_bench.detector.base import FrameInput, make_detector
from horizon_bench.detector.runner import read_image
from horizon_bench.render import visibility
from horizon_bench.render.dataset import RenderJob, render_pending
from horizon_bench.scenes.attitude import Attitude, camera_down
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.horizon import true_horizon
from horizon_bench.scenes.labels import make_labels
from horizon_bench.scenes.sequence import read_sequence
from horizon_bench.scenes.spec import load_spec, parse_spec, with_overrides
from scipy.spatial import cKDTree

from tests.render.conftest import TRUTH_CASES, labelled, truth_spec
from tests.render.test_truth_agreement import boundary_midpoints

pytest.importorskip("mitsuba")


def _sequence(root, spec, renderer: str, samples: int, sky_bake):
    """A sequence of ``spec`` rendered afresh at ``root`` (its sky bake shared: ``sky_bake``)."""
    labelled(root, spec, renderer)
    if renderer == "mitsuba":
        sky_bake(root, spec)
    render_pending(root, RenderJob(renderer=renderer, quality={"samples": samples}))
    return read_sequence(root)


# Blender's renders are test_truth_agreement's (the same spec, rendered once: render_once).
@pytest.mark.slow
@pytest.mark.parametrize("case", TRUTH_CASES)
def test_mitsuba_and_blender_masks_differ_only_along_the_boundary(render_once, case):
    spec = parse_spec(truth_spec(*TRUTH_CASES[case]))
    seqs = {r: render_once(f"{r}-{case}", spec, r, 1) for r in ("blender", "mitsuba")}
    assert len(seqs["mitsuba"].frames) == 4 and seqs["mitsuba"].frames["mask"].notna().all()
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
        dist = tree.query(boundary_midpoints(masks["mitsuba"]))[0]
        assert dist.mean() <= 0.5, (row.camera, dist.mean())


def _clear_spec(preset: str, earth: str, look: str | None = None):
    """A clear preset at 160x120, one frame, on a flat or spherical earth, with two cameras: the
    preset's distorted lens and the same lens without distortion (``look``: a named look over it)."""
    data = with_overrides(load_spec(preset), frames=1, resolution=(160, 120), look=look).model_dump(mode="python")
    cam = data["rig"]["cameras"][0]
    data["rig"]["cameras"] = [cam, {**cam, "name": "pinhole", "k1": 0.0, "k2": 0.0}]
    data["world"]["earth"] = earth
    return parse_spec(data)


# The search at the paper's rotations, on the true attitude and mount, with 1 px shifts and a 1 px
# gap: its centre candidate is the label, and an edge displaced by half a pixel in either picture
# moves the answer by a step (0.4 deg of pitch, 1 deg of roll at 160x120). The paper's own search
# from the AHRS prior is checked for its pitch alone: its neighbouring 1 deg turns score alike
# within the pixel noise, and the noise, different in any two renders, picks one of them.
# The geometry is compared in the clean look: on the default look's textured land the search from
# the truth can take a field edge for the horizon, in one renderer's noise and not the other's (the
# detector's weakness, not the renderers'); the default look's picture check is the next test's.
DECISIVE_SEARCH = {"shift_step_px": 1.0, "shift_range_px": 20.0}


@pytest.mark.slow
@pytest.mark.parametrize("earth", ["flat", "spherical"])
@pytest.mark.parametrize("preset", ["paper-plains", "sea"])
def test_both_renderers_show_the_horizon_and_give_the_same_detection(tmp_path, sky_bake, preset, earth):
    spec = _clear_spec(preset, earth, look="clean")
    assert spec.rig.cameras[0].k1 != 0.0
    seqs = {r: _sequence(tmp_path / r, spec, r, 4, sky_bake) for r in ("blender", "mitsuba")}
    detector = make_detector("gradient-sampling", DECISIVE_SEARCH)
    paper = make_detector("gradient-sampling", {})
    found, from_prior = {}, {}
    for renderer, seq in seqs.items():
        # The picture check (render.visibility), held to its clear-air bound on the flat earth too.
        assert visibility.summary(seq, seq.frames)["failures"] == [], renderer
        for row in seq.frames.itertuples():
            assert row.horizon_seen, (renderer, row.camera)
            assert abs(row.edge_offset_px) <= visibility.CLEAR_AIR_MAX_OFFSET_PX, (renderer, row.edge_offset_px)
            cal = Calibration(seq.calibration(row.camera).camera, seq.true_mount(row.camera), row.camera)
            truth = FrameInput(cal, row.yaw_deg, row.pitch_deg, row.roll_deg)
            det = detector.detect(read_image(seq, row.image, row.camera), truth)
            assert det.valid, (renderer, row.camera, det.extra)
            found[renderer, row.camera] = det
            prior = FrameInput(seq.calibration(row.camera), row.ahrs_yaw_deg, row.ahrs_pitch_deg, row.ahrs_roll_deg)
            from_prior[renderer, row.camera] = paper.detect(read_image(seq, row.image, row.camera), prior)
    for cam in spec.rig.cameras:
        b, m = found["blender", cam.name], found["mitsuba", cam.name]
        assert abs(b.roll_deg - m.roll_deg) <= 0.1, (cam.name, b.roll_deg, m.roll_deg)
        assert abs(b.pitch_deg - m.pitch_deg) <= 0.1, (cam.name, b.pitch_deg, m.pitch_deg)
        # The paper's own search from the AHRS prior: the same pitch on both (its roll moves in
        # whole 1 deg turns, and neighbouring turns score alike within the pixel noise; README).
        b, m = from_prior["blender", cam.name], from_prior["mitsuba", cam.name]
        assert b.valid and m.valid and abs(b.pitch_deg - m.pitch_deg) <= 0.1, (cam.name, b.pitch_deg, m.pitch_deg)


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["paper-plains", "sea"])
def test_mitsuba_shows_the_horizon_at_the_label_in_the_default_look(tmp_path, sky_bake, preset):
    # Film curve, Bayer mosaic, JPEG, rich land or whitecaps: in linear light the step stays at the label.
    spec = _clear_spec(preset, "spherical")
    assert (spec.rig.sensor.response, spec.rig.sensor.compression) == ("film", "jpeg")
    seq = _sequence(tmp_path, spec, "mitsuba", 4, sky_bake)
    assert visibility.summary(seq, seq.frames)["failures"] == []
    for row in seq.frames.itertuples():
        assert row.horizon_seen and abs(row.edge_offset_px) <= 0.5, (row.camera, row.edge_offset_px)


@pytest.mark.slow
def test_mitsuba_images_are_reproducible(tmp_path, sky_bake):
    spec = parse_spec({**truth_spec("spherical", -0.3, 0.08, 300.0), "frames": 1})
    a = _sequence(tmp_path / "a", spec, "mitsuba", 2, sky_bake).frames
    b = _sequence(tmp_path / "b", spec, "mitsuba", 2, sky_bake).frames
    assert a.image_sha256.notna().all() and len(a) == 2
    assert list(a.image_sha256) == list(b.image_sha256)
    assert list(a.mask_sha256) == list(b.mask_sha256)


@pytest.mark.slow
def test_mitsuba_draws_the_urban_edge_buildings():
    from horizon_bench.render.mitsuba.scene import MitsubaScene
    from horizon_bench.render.sky_band import COLUMNS
    from horizon_bench.render.warp import overscan_for
    from horizon_bench.scenes.attitude import world_from_body

    sky = {"radiance": np.ones((32, 64, 3), np.float32), "path_radiance": np.ones((COLUMNS, 3), np.float32)}
    depth = {}
    for density in (0.0, 0.35):
        data = with_overrides(load_spec("urban-edge"), frames=1, resolution=(96, 72)).model_dump(mode="python")
        data["terrain"]["building_density"] = density
        spec = parse_spec(data)
        row = make_labels(spec).frames.iloc[0]
        scene = MitsubaScene(spec, sky)
        r_wb = world_from_body(*(math.radians(row[c]) for c in ("yaw_deg", "pitch_deg", "roll_deg")))
        scene.set_pose(np.array([row.north_m, row.east_m, -row.altitude_m]), r_wb, spec.rig.cameras[0].mount.model())
        depth[density] = scene.render(overscan_for(spec.rig.cameras[0].camera()), (0, "cam0"))[1]
    ground = depth[0.0] > 0
    nearer = ground & (depth[0.35] < 0.99 * depth[0.0])
    # The band of buildings ahead hides the ground behind it in a good share of the picture.
    assert nearer.mean() > 0.02, nearer.mean()


def test_mitsuba_renders_exactly_the_samples_asked_for():
    import mitsuba as mi
    from horizon_bench.render.mitsuba import choose_variant

    choose_variant(quiet=True)
    from horizon_bench.render.mitsuba.scene import pixel_sampler

    kinds = {n: pixel_sampler(n)["type"] for n in range(1, 300)}
    assert [n for n, k in kinds.items() if k == "ldsampler"] == [4, 16, 64, 256]
    for n in range(1, 300):
        assert mi.load_dict(pixel_sampler(n)).sample_count() == n, (n, kinds[n])
