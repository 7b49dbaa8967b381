"""The fixed-point sweep on a tiny labels-only sequence with analytic images: its rows, its bit
counts (summed here from the format file itself), a starved accumulator, the generous design's
agreement with the float detector, the Markdown section, and bad sweep files refused."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import pandas as pd
import pytest
from horizon_bench.benchmark.sweeps.files import sweep_kind
from horizon_bench.benchmark.sweeps.fixed_point import (
    fixed_point_section,
    frame_images,
    load_fixed_point_sweep,
    run_fixed_point_sweep,
)
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.detector.fpga.formats import FORMATS_DIR
from horizon_bench.scenes.sequence import read_sequence

SWEEP = """
name = "tiny-fxp"
formats = "FORMATS"
images = "analytic"
tolerance_deg = 0.02
[sequence]
preset = "paper-plains"
frames = 3
resolution = "160x120"
[words]
coordinates = [20]
trig = [16]
accumulator = [12]  # +-2047: far too few for 20 pairs of 16-bit differences
"""
SWEEPS = Path(__file__).parents[3] / "results" / "sweeps"
# Which format-file signals each group sets (restated here so the test checks the module).
SIGNALS = {"coordinates": ["coord"], "trig": ["euler_trig", "rot_trig"], "distortion": ["norm", "r2", "poly"],
           "accumulator": ["acc"]}  # fmt: skip


def wide_formats(path: Path, trig_addr: int = 18) -> Path:
    """The generous design with a 2^trig_addr-step Euler sine ROM (generous.toml's 2^21 steps take
    seconds to build for every design) as a format file of its own."""
    text = (FORMATS_DIR / "generous.toml").read_text()
    old = "[trig_addr]\nword = 21"
    assert old in text
    path.write_text(text.replace(old, f"[trig_addr]\nword = {trig_addr}"))
    return path


@pytest.fixture(scope="module")
def formats(tmp_path_factory) -> Path:
    return wide_formats(tmp_path_factory.mktemp("formats") / "wide.toml")


def sweep_text(formats: Path) -> str:
    return SWEEP.replace("FORMATS", str(formats))


@pytest.fixture(scope="module")
def swept(tmp_path_factory, formats) -> tuple[Path, pd.DataFrame]:
    tmp = tmp_path_factory.mktemp("fxp-sweep")
    (tmp / "s.toml").write_text(sweep_text(formats))
    seen: list[tuple[str, int, int]] = []
    csv = run_fixed_point_sweep(tmp / "s.toml", lambda *a: seen.append(a), data=tmp / "data", out_dir=tmp / "out")
    assert seen and seen[-1][1] == seen[-1][2]
    return csv, pd.read_csv(csv)


def test_rows_and_files(swept):
    csv, t = swept
    assert csv.name == "tiny-fxp.csv" and csv.with_suffix(".png").read_bytes()[:4] == b"\x89PNG"
    assert list(t.config[:4]) == ["base", "coordinates=20", "trig=16", "accumulator=12"]
    assert set(t.config) <= {"base", "coordinates=20", "trig=16", "accumulator=12", "combined"}
    assert (t.frames == 6).all() and (t.tolerance_deg == 0.02).all()
    # The design's words per group, as the CSV states them.
    base = t.iloc[0]
    assert (base.coordinates, base.trig, base.distortion, base.accumulator) == (30, 30, 30, 30)
    assert t.iloc[1].coordinates == 20 and t.iloc[1].trig == 30


def test_total_bits_are_the_format_files_sum(swept, formats):
    _, t = swept
    tables = tomllib.loads(formats.read_text())
    words = {sig: tab["word"] for sig, tab in tables.items() if isinstance(tab, dict) and "word" in tab}
    for row in t.itertuples():
        expect = dict(words)
        for group, sigs in SIGNALS.items():
            if getattr(row, group) != 30:  # every group signal is 30 bits wide in the file
                expect.update({s: getattr(row, group) for s in sigs})
        assert row.total_bits == sum(expect.values()), row.config


def test_generous_base_agrees_with_float(swept):
    _, t = swept
    base = t[t.config == "base"].iloc[0]
    assert base.valid_frames == base.float_valid_frames >= 5
    assert base.same_pct == 100.0 and base.overflow_total == 0 and base.keeps_float
    assert abs(base.roll_mae_deg - base.float_roll_mae_deg) < 1e-3  # the same picks; lines to rounding
    assert abs(base.pitch_mae_deg - base.float_pitch_mae_deg) < 1e-3


def test_narrow_accumulator_overflows_and_loses_accuracy(swept):
    _, t = swept
    narrow = t[t.config == "accumulator=12"].iloc[0]
    assert narrow.overflow_total > 0 and narrow.overflow_frames > 0
    assert not narrow.keeps_float and narrow.same_pct < 100.0
    worse = (
        narrow.valid_frames < narrow.float_valid_frames
        or max(narrow.roll_mae_deg - narrow.float_roll_mae_deg, narrow.pitch_mae_deg - narrow.float_pitch_mae_deg)
        > narrow.tolerance_deg
    )
    assert worse or math.isnan(narrow.roll_mae_deg)


def test_markdown_section(swept):
    csv, _ = swept
    md = fixed_point_section(csv)
    assert md.startswith("## Fixed point: what each bit costs") and "analytic images" in md
    assert fixed_point_section(csv, level=3).startswith("### Fixed point")
    assert "0.02 deg" in md and "| accumulator | acc | 30 |" in md and "Smallest whole configuration" in md
    assert md.count("\n|") >= 6  # header, rule and one row per group


def test_recognizes_sweep_kinds(tmp_path):
    (tmp_path / "f.toml").write_text(SWEEP)  # recognized by its [words] table, before any check
    assert sweep_kind(tmp_path / "f.toml") == "fixed-point"
    assert sweep_kind(SWEEPS / "fixed-point.toml") == "fixed-point"
    assert sweep_kind(SWEEPS / "gradient-sampling.toml") == "grid"
    assert sweep_kind(tmp_path / "missing.toml") == "grid"
    shipped = load_fixed_point_sweep(SWEEPS / "fixed-point.toml")  # the published sweep file is valid
    assert shipped.images == "rendered" and shipped.sequence.resolution == "640x480"
    # Another sweep's CSV, or none, gives no section (the leaderboard can ask every sweep).
    assert fixed_point_section(SWEEPS / "gradient-sampling.csv") == fixed_point_section(tmp_path / "no.csv") == ""


def test_file_images_are_read_as_stored(analytic_sequence):
    seq = read_sequence(analytic_sequence)
    files, analytic = frame_images(seq, False), frame_images(seq, True)
    assert len(files) == len(analytic) == len(seq.frames)
    assert files[0].shape == analytic[0].shape == (480, 640) and files[0].dtype == analytic[0].dtype


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (("tolerance_deg = 0.02", "tolerance_deg = -1.0"), r"tolerance_deg = -1\.0"),
        (("trig = [16]", "trig = [16]\ncolour = [3]"), r"words\.colour"),
        (('images = "analytic"', 'images = "analytic"\nsamples = 4'), r"samples.*Extra inputs"),
        (("trig = [16]", "trig = [0]"), r"words\.trig\.0 = 0"),
        (("coordinates = [20]", "coordinates = [12]"), r"words\.coordinates\.0 = 12 .*\[15, 31\] bits"),
        (('formats = "', 'formats = "nowhere'), r"formats.*nowhere"),
        (("frames = 3", "frames = 0"), r"sequence\.frames = 0"),
        (('name = "tiny-fxp"', 'name = "tiny-fxp"\nparams = { samples = 0 }'), r"params.*samples"),
        (("[words]", '[words]\ngrid = "all"'), r"words\.grid"),
    ],
)
def test_bad_sweep_files_are_refused(tmp_path, formats, change, message):
    bad = tmp_path / "bad.toml"
    text = sweep_text(formats).replace(*change)
    assert text != sweep_text(formats)
    bad.write_text(text)
    with pytest.raises(HorizonBenchError, match=message):
        load_fixed_point_sweep(bad)
