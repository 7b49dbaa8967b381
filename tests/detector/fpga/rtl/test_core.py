"""The Amaranth cores, simulated, equal the fixed-point emulation bit for bit (every candidate's sum and
count, and the winner), and take exactly the cycles their formula says."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("amaranth")

from detector.fpga.rtl.core import CoreParams, cycles_per_frame
from detector.fpga.rtl.reference import candidate_sums
from detector.fpga.rtl.sim import simulate
from detector.fpga.rtl.table1 import small_frames

PARAMS = [CoreParams("speed", 1), CoreParams("speed", 2), CoreParams("speed", 3), CoreParams("area")]


@pytest.mark.parametrize("distort", [False, True], ids=["nodist", "dist"])
def test_reference_sums_pick_the_fast_paths_winner(distort):
    for roms, img, prior, res in small_frames(distort):
        sums = candidate_sums(roms, img, prior)
        assert res.valid and sums.best == (res.rotation, res.shift, res.acc, res.count)


@pytest.mark.parametrize("params", PARAMS, ids=lambda p: f"{p.strategy}{p.lanes}")
@pytest.mark.parametrize("distort", [False, True], ids=["nodist", "dist"])
def test_simulation_equals_emulation_bit_for_bit(distort, params):
    valid = 0
    for roms, img, prior, res in small_frames(distort):
        ref = candidate_sums(roms, img, prior)
        sim = simulate(roms, params, img, prior)
        assert sim.seen.all(), "every candidate reported once"
        np.testing.assert_array_equal(sim.acc, ref.acc)
        np.testing.assert_array_equal(sim.count, ref.count)
        assert sim.best == ref.best
        assert sim.cycles == cycles_per_frame(roms, params)
        valid += res.valid
    assert valid >= 2


def test_cycle_formula_at_another_size():
    """R = 3 rotations with 2 lanes (an idle lane in the last pass), 4 samples."""
    import dataclasses

    from detector.fpga.roms import build_roms
    from scenes.attitude import Mount

    roms, img, prior, _ = small_frames(True, n=1)[0]
    spec = dataclasses.replace(roms.spec, samples=4, deg_range=1.0, shift_range_px=15.0)
    roms = build_roms(roms.design, roms.camera, Mount(), spec)
    ref = candidate_sums(roms, img, prior)
    for params in (CoreParams("speed", 2), CoreParams("area")):
        sim = simulate(roms, params, img, prior)
        assert sim.cycles == cycles_per_frame(roms, params)
        np.testing.assert_array_equal(sim.acc, ref.acc)
        assert sim.best == ref.best


def test_simulation_equals_emulation_on_rendered_frames(tmp_path):
    """Blender frames (paper-plains at 160x120, its AHRS prior), not synthetic ones."""
    import dataclasses

    from detector.fpga.fast import FastPath
    from detector.fpga.formats import load_design
    from detector.fpga.roms import build_roms
    from detector.fpga.rtl.table1 import SMALL_SPEC
    from render.dataset import RenderJob, render_pending
    from scenes.images import read_image
    from scenes.labels import make_labels, sequence_meta
    from scenes.sequence import read_sequence, write_json
    from scenes.spec import load_spec, with_overrides
    from scenes.tables import write_frames

    spec = with_overrides(load_spec("paper-plains"), frames=1, resolution=(160, 120), ahrs_tier="typical")
    labels = make_labels(spec)
    write_frames(tmp_path / "frames.parquet", labels.frames)
    write_json(tmp_path / "sequence.json", sequence_meta(labels, {"name": "blender", "version": "test"}))
    render_pending(tmp_path, RenderJob(quality={"samples": 1}))
    seq = read_sequence(tmp_path)
    compared = 0
    for row in seq.frames.itertuples():
        cal = seq.calibration(row.camera)
        roms = build_roms(load_design("default"), cal.camera, cal.mount, dataclasses.replace(SMALL_SPEC, distort=True))
        img = read_image(seq.root / row.image)
        res = FastPath(roms).run(img, row.ahrs_pitch_deg, row.ahrs_roll_deg)
        prior = (*res.prior_center, *res.prior_normal)
        ref = candidate_sums(roms, img, prior)
        # The speed core here (both strategies are checked on synthetic frames above).
        sim = simulate(roms, CoreParams("speed", 2), img, prior)
        np.testing.assert_array_equal(sim.acc, ref.acc)
        np.testing.assert_array_equal(sim.count, ref.count)
        assert sim.best == ref.best
        assert res.valid and ref.best == (res.rotation, res.shift, res.acc, res.count)
        compared += 1
    assert compared == 2
