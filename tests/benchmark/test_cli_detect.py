import json
import math
import shutil

import cv2
import pandas as pd
from horizon_bench.benchmark.cli import app
from horizon_bench.benchmark.machine import machine
from typer.testing import CliRunner

runner = CliRunner()


def test_detect_then_show(analytic_sequence, tmp_path):
    seq = shutil.copytree(analytic_sequence, tmp_path / "seq")
    res = runner.invoke(app, ["detect", str(seq), "--detector", "gradient-sampling"])
    assert res.exit_code == 0, res.output
    assert len(pd.read_parquet(seq / "detections" / "gradient-sampling.parquet")) == 12
    named = runner.invoke(
        app, ["detect", str(seq), "--detector", "gradient-sampling", "--param", "samples=10", "--name", "gs10"]
    )
    assert named.exit_code == 0, named.output
    assert json.loads((seq / "detections" / "gs10.json").read_text())["params"]["samples"] == 10
    out = tmp_path / "f.png"
    shown = runner.invoke(app, ["show", str(seq), "2", "--camera", "cam1", "--out", str(out)])
    assert shown.exit_code == 0, shown.output
    img = cv2.imread(str(out))
    assert img.shape == (480, 640, 3)
    # The three horizons are drawn in blue, red and cyan over a grey image.
    b, g, r = img[..., 0].astype(int), img[..., 1].astype(int), img[..., 2].astype(int)
    assert ((b > 200) & (r < 60) & (g < 160)).sum() > 100  # truth, blue
    assert ((r > 200) & (b < 60) & (g < 60)).sum() > 100  # AHRS, red
    assert ((b > 200) & (g > 200) & (r < 60)).sum() > 100  # detected, cyan


def test_bench_detect_json_has_the_ratios():
    res = runner.invoke(app, ["bench", "detect", "--repeats", "5", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    for key in ("detect_ms", "detect_nodist_ms", "remap_ms"):
        assert math.isfinite(out[key]) and out[key] > 0  # measured times
    # The ratios are the quotients of the measured times, not separately measured figures.
    assert out["ratio_distortion"] == out["detect_ms"] / out["detect_nodist_ms"]
    assert out["ratio_remap"] == out["detect_ms"] / out["remap_ms"]
    # The README's point: the whole search costs a small part of one full-frame remap (0.016 measured).
    assert out["ratio_remap"] < 0.5
    assert out["machine"] == machine()
