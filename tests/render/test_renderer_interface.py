"""The renderer interface, the worker protocol, one way to create a sequence and shared images
(all with the analytic renderer: no Blender or Mitsuba needed)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.render.base import REGISTRY, renderer_class, renderer_info
from horizon_bench.render.chunk import LOG_DIR, run_chunk_streaming
from horizon_bench.render.create import create_or_open
from horizon_bench.render.dataset import RenderJob, pending, render_pending
from horizon_bench.render.ground_mesh import earth_mesh
from horizon_bench.render.protocol import VERSION, ItemRecord, RecordReader, RecordWriter
from horizon_bench.render.settings import render_settings
from horizon_bench.render.share import donors, picture_key
from horizon_bench.render.water import water_roughness
from horizon_bench.scenes.sequence import read_sequence
from horizon_bench.scenes.spec import load_spec, parse_spec, with_overrides


def _spec(tier="good", misalignment=None, frames=2, preset="sea"):
    s = with_overrides(load_spec(preset), frames=frames, resolution=(48, 36), ahrs_tier=tier)
    if misalignment is not None:
        data = s.resolved()
        data["ahrs"]["misalignment"] = misalignment
        s = parse_spec(data)
    return s


def _make(root, spec, samples=1):
    info = renderer_info("analytic")
    seq, _ = create_or_open(root, spec, info, render_settings(info, samples, False, False))
    return seq


def _record(**kw):
    base = dict(frame=0, camera="cam0", image="images/cam0/000000.png", mask="masks/cam0/000000.png",
                image_sha256="a" * 64, mask_sha256="b" * 64, sky_fraction=0.5,
                visibility={"horizon_contrast": float("nan"), "horizon_seen": False})  # fmt: skip
    return ItemRecord(**{**base, **kw})


def test_the_registry_names_every_renderer():
    assert set(REGISTRY) == {"blender", "mitsuba", "analytic"}
    assert renderer_info("analytic")["name"] == "analytic"
    with pytest.raises(HorizonBenchError, match=r"not available.*analytic"):
        renderer_class("povray")


def test_records_round_trip_and_a_torn_last_line_waits(tmp_path):
    path = tmp_path / "r.jsonl"
    w = RecordWriter(path)
    w.write(_record())
    w.write(_record(frame=1))
    w.close()
    with open(path, "a") as fh:
        fh.write('{"frame": 2, "cam')  # a worker killed mid-write
    r = RecordReader(path)
    got = r.read_new()
    assert [g.frame for g in got] == [0, 1] and got[0].version == VERSION
    assert math.isnan(got[0].to_result()["horizon_contrast"]) and got[0].to_result()["image"].endswith(".png")
    assert r.read_new() == []
    bad = json.dumps({**json.loads(path.read_text().splitlines()[0]), "version": VERSION + 1})
    with pytest.raises(HorizonBenchError, match="version"):
        ItemRecord.from_dict(json.loads(bad))


def test_generate_analytic_end_to_end_and_check_passes(tmp_path):
    out = tmp_path / "seq"
    base = [sys.executable, "-m", "horizon_bench.benchmark.cli"]
    r = subprocess.run([*base, "generate", "hills", "--frames", "3", "--resolution", "64x48", "--renderer",
                        "analytic", "--out", str(out)], capture_output=True, text=True)  # fmt: skip
    assert r.returncode == 0, r.stderr
    seq = read_sequence(out)
    assert seq.meta["renderer"]["name"] == "analytic"
    assert seq.meta["render_settings"]["renderer"]["name"] == "analytic"
    assert seq.frames.image_sha256.notna().all() and pending(out) == []
    assert (out / LOG_DIR / "render-000000.log").is_file()
    r = subprocess.run([*base, "check", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert seq.frames.horizon_seen.astype(bool).all()
    # Mask = exact truth at every pixel centre.
    from horizon_bench.core.images import read_image

    row = seq.frames.iloc[0]
    mask = read_image(out / row["mask"], (64, 48))
    assert abs((mask == 255).mean() - row["sky_fraction"]) < 1e-12
    assert abs(row["sky_fraction"] - row["sky_fraction_analytic"]) < 0.02


def test_a_failing_worker_shows_the_last_lines_of_its_log(tmp_path):
    root = tmp_path / "seq"
    _make(root, _spec())
    job = {"renderer": "analytic", "quality": {}, "exr": False, "threads": 0}
    with pytest.raises(HorizonBenchError, match=r"(?s)worker failed.*render-000000\.log.*KeyError"):
        list(run_chunk_streaming(str(root), [(0, "no-such-camera")], job))


def test_one_rule_for_the_same_sequence(tmp_path):
    root = tmp_path / "seq"
    spec = _spec()
    _make(root, spec)
    seq, made = create_or_open(root, spec, renderer_info("analytic"),
                               render_settings(renderer_info("analytic"), 1, False, False))  # fmt: skip
    assert not made
    # Nothing rendered yet: other settings are taken.
    _make(root, spec, samples=4)
    assert read_sequence(root).meta["render_settings"]["samples"] == 4
    render_pending(root, RenderJob("analytic"))
    with pytest.raises(HorizonBenchError, match=r"samples 4 \(now 1\).*--restart"):
        _make(root, spec, samples=1)
    with pytest.raises(HorizonBenchError, match="different sequence"):
        _make(root, _spec(frames=3))
    info = renderer_info("analytic")
    seq, made = create_or_open(root, _spec(frames=3), info, render_settings(info, 1, False, False), restart=True)
    assert made and len(seq.frames) == 3 * len(spec.rig.cameras)


def test_images_are_shared_between_ahrs_tiers_only_where_the_true_poses_match(tmp_path):
    mis = {"yaw_deg": 0.2, "pitch_deg": -0.3, "roll_deg": 0.1}
    a, b, c = tmp_path / "good", tmp_path / "poor", tmp_path / "poor-turned"
    _make(a, _spec("good", mis))
    render_pending(a, RenderJob("analytic"))
    _make(b, _spec("poor", mis))  # another prior, the same camera
    _make(c, _spec("poor", {"yaw_deg": 0.2, "pitch_deg": -0.3, "roll_deg": 0.6}))  # the camera turned
    assert picture_key(read_sequence(a).meta) == picture_key(read_sequence(b).meta)
    assert donors(b) == [a] and donors(c) == []
    twin = tmp_path / "twin"  # the very same sequence again: rendered on its own
    _make(twin, _spec("good", mis))
    assert a not in donors(twin)
    assert render_pending(b, RenderJob("analytic")) == 4
    fa, fb = read_sequence(a).frames, read_sequence(b).frames
    pd.testing.assert_series_equal(fa.image_sha256, fb.image_sha256)
    assert (a / fa.image[0]).stat().st_ino == (b / fb.image[0]).stat().st_ino  # a hard link
    assert not np.array_equal(fa.ahrs_roll_deg, fb.ahrs_roll_deg)  # the labels differ
    pd.testing.assert_series_equal(fa.horizon_seen, fb.horizon_seen)  # the picture check, shared too
    pd.testing.assert_series_equal(fa.sky_fraction, fb.sky_fraction)
    assert not (b / LOG_DIR).exists()  # no worker ran
    render_pending(c, RenderJob("analytic"))
    fc = read_sequence(c).frames
    assert (c / fc.image[0]).stat().st_ino != (a / fa.image[0]).stat().st_ino
    assert not (fc.image_sha256 == fa.image_sha256).all()
    # A damaged donor file is never shared: its checksum does not match.
    d = tmp_path / "typical"
    (a / fa.image[1]).unlink()
    (a / fa.image[1]).write_bytes(b"not a png")
    _make(d, _spec("typical", mis))
    render_pending(d, RenderJob("analytic"))
    fd = read_sequence(d).frames
    assert fd.image_sha256[1] == fb.image_sha256[1]  # rendered again, the same picture
    assert (d / fd.image[1]).stat().st_ino != (a / fa.image[1]).stat().st_ino


def test_the_suite_records_its_renderer(tmp_path):
    from horizon_bench.benchmark.suite import SequenceEntry, generate_sequence, sequence_dir

    entry = SequenceEntry(preset="sea", frames=1, resolution="32x24", samples=1, renderer="analytic")
    root = sequence_dir(tmp_path, entry)
    assert root.name.endswith("-analytic")
    generate_sequence(entry, root, 1, None)
    meta = read_sequence(root).meta
    assert meta["renderer"]["name"] == "analytic" and meta["render_settings"]["renderer"]["name"] == "analytic"
    assert SequenceEntry(preset="sea").key.endswith("spp")  # Blender's names stay as they were


def test_one_curvature_and_one_water_roughness():
    data = with_overrides(load_spec("sea"), frames=1).resolved()
    data["world"]["earth"] = "spherical"
    spec = parse_spec(data)
    verts, _ = earth_mesh(spec)
    earth = spec.world.model()
    ring = verts[1:]
    r = np.hypot(ring[:, 0], ring[:, 1])
    np.testing.assert_allclose(ring[:, 2], -earth.drop_m(r), rtol=0, atol=1e-6)
    assert ring[:, 2].min() < -100.0
    assert water_roughness(0) == math.sqrt(math.sqrt(0.003))
    assert water_roughness(4) > water_roughness(2)
