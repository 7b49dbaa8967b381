import json
import math
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from horizon_bench.benchmark.cli import app
from horizon_bench.core.locking import sequence_lock
from horizon_bench.scenes.attitude import Attitude, Mount, camera_down
from horizon_bench.scenes.calibration import load_calibration
from horizon_bench.scenes.horizon import sky_mask
from typer.testing import CliRunner

PRESETS = Path(__file__).resolve().parents[2] / "scenes" / "presets" / "cameras"
runner = CliRunner()


def test_camera_check_json():
    result = runner.invoke(app, ["camera", "check", str(PRESETS / "basler-dart-60.yaml"), "--json"])
    assert result.exit_code == 0, result.output
    info = json.loads(result.stdout)
    assert info["valid"] and info["width"] == 1280
    # The angle between the rays through the left and right edges at the principal point's row,
    # undistorted by OpenCV: a 60 deg pinhole, widened a little by the barrel lens.
    cam = load_calibration(PRESETS / "basler-dart-60.yaml").camera
    edges = np.array([[[-0.5, cam.cy]], [[cam.width - 0.5, cam.cy]]])
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-15)
    (xl, _), (xr, _) = cv2.undistortPointsIter(
        edges, cam.matrix, np.array([cam.k1, cam.k2, 0.0, 0.0]), None, None, criteria
    ).reshape(-1, 2)
    assert info["hfov_deg"] == pytest.approx(math.degrees(math.atan(-xl) + math.atan(xr)), abs=1e-9)
    assert 60.0 < info["hfov_deg"]
    assert info["fold_radius"] is None


def test_camera_check_table_reports_fold():
    result = runner.invoke(app, ["camera", "check", str(PRESETS / "paper-rig.toml"), "--camera", "cam1"])
    assert result.exit_code == 0, result.output
    assert "field of view" in result.stdout and "yaw 27.5" in result.stdout


def test_horizon_json_and_mask(tmp_path):
    calib = PRESETS / "basler-dart-60.yaml"
    mask_path = tmp_path / "mask.png"
    result = runner.invoke(
        app,
        [
            "horizon",
            "--calib",
            str(calib),
            "--yaw",
            "0",
            "--pitch",
            "5",
            "--roll",
            "0",
            "--json",
            "--mask",
            str(mask_path),
        ],
    )
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert out["visible"] and out["pitch_deg"] == pytest.approx(5.0) and out["roll_deg"] == pytest.approx(0.0)
    assert {"nx", "ny", "d", "polyline_px"} <= set(out)
    piece = np.array(out["polyline_px"][0])
    assert piece[:, 0].min() == pytest.approx(-0.5) and piece[:, 0].max() == pytest.approx(1279.5)
    mask = cv2.imread(str(mask_path), cv2.IMREAD_UNCHANGED)
    cal = load_calibration(calib)
    np.testing.assert_array_equal(mask, sky_mask(cal.camera, camera_down(Attitude(0, 5, 0), Mount())))


def test_horizon_spherical_is_lower_than_flat():
    calib = str(PRESETS / "basler-dart-60.yaml")
    args = ["horizon", "--calib", calib, "--yaw", "0", "--pitch", "0", "--roll", "0", "--json"]
    flat = json.loads(runner.invoke(app, args).stdout)
    sph = json.loads(runner.invoke(app, [*args, "--earth", "spherical", "--altitude", "1000"]).stdout)
    # The conic bows towards the image sides, so its TLS line sits a little below the dip.
    assert sph["dip_deg"] < sph["pitch_deg"] - flat["pitch_deg"] < 1.1 * sph["dip_deg"]
    assert sph["dip_deg"] == pytest.approx(1.015, abs=1e-3)


def _run(*args):
    return subprocess.run(
        [sys.executable, "-m", "horizon_bench.benchmark.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--yaw", "nan", "--pitch", "0", "--roll", "0"], "attitude.yaw_deg"),
        (["--yaw", "0", "--pitch", "inf", "--roll", "0"], "attitude.pitch_deg"),
        (["--yaw", "0", "--pitch", "0", "--roll", "0", "--earth", "spherical"], "altitude_m"),
        (["--yaw", "0", "--pitch", "0", "--roll", "0", "--earth", "spherical", "--altitude", "-5"], "altitude_m"),
    ],
)
def test_bad_input_is_one_line_without_traceback(args, needle):
    proc = _run("horizon", "--calib", str(PRESETS / "basler-dart-60.yaml"), *args)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0]


def test_bad_calibration_file_is_one_line(tmp_path):
    bad = tmp_path / "fold.toml"
    bad.write_text("width = 640\nheight = 480\nfx = 300.0\nfy = 300.0\ncx = 320.0\ncy = 240.0\nk1 = -0.5\n")
    proc = _run("camera", "check", str(bad))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "k1, k2" in proc.stderr and "folds at undistorted radius" in proc.stderr
    (tmp_path / "garbage.yaml").write_text("%YAML:1.0\n---\n: : :\n")
    proc = _run("camera", "check", str(tmp_path / "garbage.yaml"))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "garbage.yaml" in proc.stderr


@pytest.mark.parametrize(
    "args",
    [
        ["leaderboard", "--out", "{file}"],
        ["sweep", "results/sweeps/fixed-point.toml", "--out", "{file}"],
        ["generate", "sea", "--labels-only", "--out", "{file}"],
        ["generate", "sea", "--labels-only", "--out", "{file}/seq"],
        ["bench", "quality", "--out", "{tmp}"],
        ["bench", "quality", "--out", "{tmp}/missing/q.png"],
        ["show", "{tmp}", "0", "--out", "{file}/f.png"],
    ],
    ids=["leaderboard", "sweep", "generate", "generate-under-a-file", "quality-folder", "quality-no-folder", "show"],
)
def test_an_out_that_cannot_be_written_is_refused_before_any_work(tmp_path, args, here):
    """One line naming --out, before the suite, sweep, spec or sequence is even read (in this
    process: test_bad_input_is_one_line_without_traceback has the command line's own process)."""
    plain = tmp_path / "plain"
    plain.write_text("x")
    proc = here(*(a.format(file=plain, tmp=tmp_path) for a in args))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --out "), lines
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plain"] and plain.read_text() == "x"


@pytest.mark.slow
def test_wait_timeout_waits_that_long_then_refuses_naming_the_holder(tmp_path):
    seq = tmp_path / "seq"
    made = _run("generate", "sea", "--renderer", "analytic", "--frames", "2", "--resolution", "32x24", "--out", seq)
    assert made.returncode == 0, made.stderr
    with sequence_lock(seq, what="test"):
        proc = _run("detect", str(seq), "--detector", "ahrs-only", "--wait-timeout", "0.5")
    assert proc.returncode == 2, proc.stderr
    assert "at most 0.5 s" in proc.stderr and "still in use by another run after waiting 0.5 s" in proc.stderr
    assert not (seq / "detections").exists()
    bad = _run("detect", str(seq), "--wait-timeout", "-1")
    assert bad.returncode == 2 and bad.stderr.strip().splitlines() == [
        "error: --wait-timeout = -1.0 is not allowed: a finite number of seconds >= 0"
    ]
    assert _run("detect", str(seq), "--detector", "ahrs-only", "--wait-timeout", "5").returncode == 0


def test_generate_look_realistic_records_the_calibrated_camera_sky_and_land(tmp_path):
    out = tmp_path / "seq"
    res = runner.invoke(app, ["generate", "paper-plains", "--frames", "2", "--resolution", "64x48", "--labels-only",
                              "--look", "realistic", "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    spec = json.loads((out / "sequence.json").read_text())["spec"]
    assert spec["rig"]["sensor"]["response"] == "film" and spec["rig"]["sensor"]["bayer"] == "RGGB"
    assert spec["terrain"]["ground_detail"] == "rich" and spec["sky"]["aerosol_density"] == 10.0
    bad = runner.invoke(app, ["generate", "paper-plains", "--labels-only", "--look", "dusk", "--out", str(out)])
    assert bad.exit_code == 2 and "--look" in bad.output
