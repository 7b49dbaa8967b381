"""Sweep files of all three kinds (grid, fixed-point, hardware) are checked whole before any work:
a repeated value in a swept list, AHRS tiers given twice, and every other invalid key are each
one error line naming the file and the key, with what is allowed; no traceback, nothing written."""

from __future__ import annotations

from pathlib import Path

import pytest
from horizon_bench.benchmark.cli import run_cli

GRID = """name = "g"
ahrs = ["paper-like"]
[sequence]
preset = "paper-plains"
frames = 2
resolution = "64x48"
renderer = "analytic"
samples = 1
[grid]
samples = [10, 20]
"""
FIXED = """name = "f"
images = "analytic"
[sequence]
preset = "paper-plains"
frames = 2
resolution = "160x120"
[words]
trig = [12, 16]
"""
HARDWARE = (Path(__file__).parents[3] / "results" / "sweeps" / "hardware.toml").read_text()
KINDS = {"grid": GRID, "fixed": FIXED, "hardware": HARDWARE}
SEARCH = "[[searches]]\nsamples = 20\ndeg_step = 1.0\nshift_step_px = 5.0\n"


def refused(tmp_path: Path, capsys, kind: str, change: tuple[str, str]) -> str:
    """Run ``sweep`` on the ``kind`` file with ``change`` made; its one error line (asserted so)."""
    text = KINDS[kind].replace(*change)
    assert text != KINDS[kind]
    sweep = tmp_path / "s.toml"
    sweep.write_text(text)
    data, out = tmp_path / "data", tmp_path / "out"
    capsys.readouterr()
    assert run_cli(["sweep", str(sweep), "--data", str(data), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.err, captured.err
    assert lines[0].startswith(f"error: {sweep}: ")
    assert not data.exists() and not out.exists()  # refused before any rendering or publishing
    return lines[0]


@pytest.mark.parametrize(
    ("kind", "change", "says"),
    [
        ("grid", ('ahrs = ["paper-like"]', 'ahrs = ["paper-like", "paper-like"]'), "ahrs: 'paper-like' is repeated"),
        ("grid", ("samples = [10, 20]", "samples = [10, 20, 10]"), "grid.samples: 10 is repeated"),
        ("grid", ("samples = [10, 20]", "samples = [10, 20]\ndeg_step = [1, 1.0]"), "grid.deg_step: 1.0 is repeated"),
        ("fixed", ("trig = [12, 16]", "trig = [16, 16]"), "words.trig: 16 is repeated"),
        ("hardware", ("[[searches]]", SEARCH + "[[searches]]"), "searches: Search(samples=20, deg_step=1.0, shift"),
        ("hardware", ("default = {}", "default = {}\nsame = {}"), "designs 'default' and 'same' are the same design"),
    ],
)
def test_a_repeated_value_in_a_swept_list_is_refused(tmp_path, capsys, kind, change, says):
    line = refused(tmp_path, capsys, kind, change)
    assert says in line and ("every value of a swept list must be distinct" in line or "must differ" in line)


def test_tiers_given_in_the_sequence_and_the_sweep_are_refused(tmp_path, capsys):
    line = refused(tmp_path, capsys, "grid", ("samples = 1\n", 'samples = 1\nahrs = "typical"\n'))
    assert "sequence.ahrs = 'typical' is not allowed" in line and "ahrs = ['paper-like']" in line


@pytest.mark.parametrize(
    ("kind", "change", "says"),
    [
        (
            "grid",
            ("samples = 1\n", "samples = 1\ncolour = 2\n"),
            "sequence.colour = 2: Extra inputs are not permitted; allowed keys: preset, path, seed, frames",
        ),
        ("fixed", ("frames = 2\n", "frames = 2\ncolour = 2\n"), "sequence.colour = 2: Extra inputs"),
        ("hardware", ("frames = 12\n", "frames = 12\ncolour = 2\n"), "sequence.colour = 2: Extra inputs"),
        (
            "grid",
            ('ahrs = ["paper-like"]', 'ahrs = ["paper-like"]\nwat = 1'),
            "wat = 1: Extra inputs are not permitted; allowed keys: name, description, sequence, ahrs, detector, grid",
        ),
        (
            "grid",
            ('preset = "paper-plains"', 'preset = "../../x"'),
            "sequence.preset = '../../x' is not allowed: must be a name, not a path",
        ),
        ("fixed", ('preset = "paper-plains"', 'preset = "../../x"'), "sequence.preset = '../../x' is not allowed"),
        ("hardware", ('preset = "paper-plains"', 'preset = "../../x"'), "sequence.preset = '../../x' is not allowed"),
        (
            "grid",
            ('preset = "paper-plains"\nframes = 2\nresolution = "64x48"', 'path = "elsewhere"'),
            "sequence.path = 'elsewhere' is not allowed: a "
            "parameter sweep renders its sequence once per tier of ahrs: give sequence.preset",
        ),
        ("grid", ("samples = 1\n", "samples = []\n"), "sequence.samples: Input should be a valid integer (>= 1, <= "),
        ("fixed", ("frames = 2\n", "frames = 2\nsamples = []\n"), "sequence.samples: Input should be a valid integer"),
        ("grid", ("samples = [10, 20]", "samples = []"), "grid.samples: List should have at least 1 item"),
        ("grid", ('preset = "paper-plains"', 'preset = "nowhere"'), "sequence: nowhere: no such spec file or preset"),
        ("grid", ("samples = [10, 20]", "samples = [1]"), "grid: detector gradient-sampling: samples = 1"),
        # Images too narrow for the fixed-point formats: refused before the float run, not after it.
        (
            "fixed",
            ('resolution = "160x120"', 'resolution = "64x48"'),
            "sequence (camera cam0, 64x48): "
            "formats.inv_focal = '1/focal length = 0.0180422' is not allowed: ap_ufixed<22,-6,AP_RND,AP_SAT> holds "
            "[0, 0.015625]; the image, 64 px wide, is too narrow for the default formats",
        ),
        ("hardware", ('resolution = "640x480"', 'resolution = "64x48"'), "at least 74 px wide"),
    ],
)
def test_every_invalid_key_is_one_line_naming_it(tmp_path, capsys, kind, change, says):
    assert says in refused(tmp_path, capsys, kind, change)
