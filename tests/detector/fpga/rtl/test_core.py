"""The Amaranth cores, simulated, equal the fixed-point emulation bit for bit (every candidate's sum and
count, the winner, and the overflow count of every signal), and take exactly the cycles their formula
says."""

from __future__ import annotations

import gc

import numpy as np
import pytest

pytest.importorskip("amaranth")

from horizon_bench.detector.fpga.rtl.core import CoreParams, cycles_per_frame
from horizon_bench.detector.fpga.rtl.reference import candidate_sums
from horizon_bench.detector.fpga.rtl.sim import simulate
from horizon_bench.detector.fpga.rtl.table1 import small_frames

SAMPLE_LANES = [CoreParams("speed", 2, split="samples"), CoreParams("speed", 3, split="samples")]
PARAMS = [CoreParams("speed", 1), CoreParams("speed", 2), CoreParams("speed", 3), *SAMPLE_LANES, CoreParams("area")]


@pytest.mark.parametrize("distort", [False, True], ids=["nodist", "dist"])
def test_reference_sums_pick_the_fast_paths_winner(distort):
    for roms, img, prior, res in small_frames(distort):
        sums = candidate_sums(roms, img, prior)
        assert res.valid and sums.best == (res.rotation, res.shift, res.acc, res.count)


@pytest.mark.parametrize("params", PARAMS, ids=lambda p: f"{p.strategy}{p.lanes}{p.split[0] if p.lanes > 1 else ''}")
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
        assert sim.overflows == {k: ref.overflows[k] for k in sim.overflows}
        assert sim.cycles == cycles_per_frame(roms, params)
        valid += res.valid
    assert valid >= 2


def _narrow(roms):
    """The frame's design with formats too narrow for it: differences, sums, addresses and (with
    distortion) normalized coordinates overflow."""
    import dataclasses

    from horizon_bench.detector.fpga.roms import build_roms
    from horizon_bench.scenes.attitude import Mount

    d = roms.design
    f = dict(d.formats)
    f["acc"] = dataclasses.replace(d["acc"], word=9, integer=9)
    f["diff"] = dataclasses.replace(d["diff"], word=10, integer=10)
    f["address"] = dataclasses.replace(d["address"], word=8, integer=8, overflow="WRAP")
    f["norm"] = dataclasses.replace(d["norm"], word=d["norm"].word - 4, integer=0)
    return build_roms(dataclasses.replace(d, formats=f), roms.camera, Mount(), roms.spec)


@pytest.mark.parametrize(
    "params",
    [CoreParams("speed", 2), CoreParams("speed", 3, split="samples"), CoreParams("area")],
    ids=["speed2r", "speed3s", "area"],
)
@pytest.mark.parametrize("distort", [False, True], ids=["nodist", "dist"])
def test_overflow_counters_equal_the_emulations_counts(distort, params):
    roms, img, prior, _ = small_frames(distort, n=1)[0]
    roms = _narrow(roms)
    ref = candidate_sums(roms, img, prior)
    sim = simulate(roms, params, img, prior)
    np.testing.assert_array_equal(sim.acc, ref.acc)
    assert sim.best == ref.best
    overflowing = {"acc", "diff", "address"} | ({"norm"} if distort else set())
    assert all(ref.overflows[k] > 0 for k in overflowing), ref.overflows
    assert sim.overflows == {k: ref.overflows[k] for k in sim.overflows}
    # Every search signal the emulation counts has a counter in the core.
    assert {k for k, v in ref.overflows.items() if v} <= set(sim.overflows)


def test_cycle_formula_at_another_size():
    """R = 3 rotations with 2 lanes (an idle lane in the last pass), 4 samples (3 sample lanes: an
    idle lane in the second group)."""
    import dataclasses

    from horizon_bench.detector.fpga.roms import build_roms
    from horizon_bench.scenes.attitude import Mount

    roms, img, prior, _ = small_frames(True, n=1)[0]
    spec = dataclasses.replace(roms.spec, samples=4, deg_range=1.0, shift_range_px=15.0)
    roms = build_roms(roms.design, roms.camera, Mount(), spec)
    ref = candidate_sums(roms, img, prior)
    for params in (CoreParams("speed", 2), CoreParams("speed", 3, split="samples"), CoreParams("area")):
        sim = simulate(roms, params, img, prior)
        assert sim.cycles == cycles_per_frame(roms, params)
        np.testing.assert_array_equal(sim.acc, ref.acc)
        assert sim.best == ref.best


@pytest.mark.slow
def test_simulation_equals_emulation_on_rendered_frames(tmp_path):
    """Blender frames (paper-plains at 160x120, its AHRS prior), not synthetic ones."""
    import dataclasses

    from horizon_bench.core.images import read_image
    from horizon_bench.core.tables import write_frames
    from horizon_bench.detector.fpga.fast import FastPath
    from horizon_bench.detector.fpga.formats import load_design
    from horizon_bench.detector.fpga.roms import build_roms
    from horizon_bench.detector.fpga.rtl.table1 import SMALL_SPEC
    from horizon_bench.render.dataset import RenderJob, render_pending
    from horizon_bench.scenes.labels import make_labels, sequence_meta
    from horizon_bench.scenes.sequence import read_sequence, write_json
    from horizon_bench.scenes.spec import load_spec, with_overrides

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
        assert sim.overflows == {k: ref.overflows[k] for k in sim.overflows}
        assert res.valid and ref.best == (res.rotation, res.shift, res.acc, res.count)
        compared += 1
    assert compared == 2


@pytest.mark.filterwarnings("ignore:.*created but never used")  # the refused core is never elaborated
def test_lane_parameters_are_checked():
    roms = small_frames(False, n=1)[0][0]  # 7 grid points: at most 3 sample lanes
    with pytest.raises(ValueError, match="split"):
        CoreParams("speed", 2, split="pixels")
    with pytest.raises(ValueError, match="at most"):
        from horizon_bench.detector.fpga.rtl.core import SearchCore

        SearchCore(roms, CoreParams("speed", 4, split="samples"))
    gc.collect()  # the refused core's "never used" warning fires here, under this test's filter
