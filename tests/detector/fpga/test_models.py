"""The fast path equals the apytypes model bit for bit; generous formats pick the float detector's
candidate on analytic images; a deliberately narrow design counts its overflows."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from horizon_bench.detector.base import FrameInput, make_detector
from horizon_bench.detector.fpga import apy_model
from horizon_bench.detector.fpga.fast import FastPath
from horizon_bench.detector.fpga.formats import Format, load_design
from horizon_bench.detector.fpga.roms import SearchSpec, build_roms
from horizon_bench.detector.frames import detection_row
from horizon_bench.scenes.attitude import Attitude, Mount
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.synthetic import horizon_image

PAPER_CAM = Camera.from_fov(1928, 1208, 60.0, -0.08, 0.02)
SMALL_CAM = Camera.from_fov(640, 480, 60.0, -0.1, 0.02)
WIDE_CAM = Camera.from_fov(640, 360, 110.0, -0.25, 0.05)


def frames(camera: Camera, n: int, seed: int):
    """Analytic frames and AHRS priors a few degrees off the truth."""
    gen = np.random.default_rng(seed)
    for i in range(n):
        att = Attitude(float(gen.uniform(-180, 180)), float(gen.uniform(-6, 8)), float(gen.uniform(-30, 30)))
        img = horizon_image(camera, att, seed=seed * 100 + i)
        yield img, att.pitch_deg + float(gen.normal(0, 3)), att.roll_deg + float(gen.normal(0, 3))


def narrow_design():
    # Too few accumulator bits for 20 pairs of 16-bit differences (ap_fixed<14,14> holds +-8191),
    # and coordinates of +-1024 px, which base lines three image widths long leave.
    base = load_design("default")
    formats = {**base.formats, "acc": Format(14, 14, True, "TRN", "SAT"), "coord": Format(17, 11, True, "RND", "WRAP")}
    return dataclasses.replace(base, formats=formats, name="narrow")


CASES = [
    ("default", PAPER_CAM, Mount(), SearchSpec()),
    pytest.param("generous", PAPER_CAM, Mount(), SearchSpec(), marks=pytest.mark.slow),
    ("default", SMALL_CAM, Mount(27.5, 2.0, 1.0), SearchSpec()),
    ("default", SMALL_CAM, Mount(), SearchSpec(distort=False)),
    ("default", WIDE_CAM, Mount(), SearchSpec(samples=12, deg_step=2.0, gap_steps=2)),
    ("narrow", SMALL_CAM, Mount(), SearchSpec()),
]


@pytest.mark.parametrize(("design", "camera", "mount", "spec"), CASES, ids=lambda x: str(x)[:30])
def test_fast_path_is_bit_identical_to_apytypes(design, camera, mount, spec):
    d = narrow_design() if design == "narrow" else load_design(design)
    roms = build_roms(d, camera, mount, spec)
    fast = FastPath(roms)
    valid = 0
    for img, pitch, roll in frames(camera, 4, seed=len(design) + camera.width):
        a = dataclasses.asdict(apy_model.run_frame(d, roms, img, pitch, roll))
        b = dataclasses.asdict(fast.run(img, pitch, roll))
        assert a == b
        valid += a["valid"]
    assert valid >= 3


@pytest.mark.slow
def test_narrow_design_counts_overflows():
    d = narrow_design()
    roms = build_roms(d, SMALL_CAM, Mount(), SearchSpec(length_factor=3.0))  # base lines reach +-960 px
    img, pitch, roll = next(frames(SMALL_CAM, 1, seed=3))
    res = FastPath(roms).run(img, pitch, roll)
    assert res.overflows["acc"] > 0 and res.overflows["coord"] > 0
    assert res.overflows == apy_model.run_frame(d, roms, img, pitch, roll).overflows
    # The generous design has none on the same frame.
    g = load_design("generous")
    assert sum(FastPath(build_roms(g, SMALL_CAM, Mount(), SearchSpec())).run(img, pitch, roll).overflows.values()) == 0


@pytest.mark.slow
@pytest.mark.parametrize("camera", [PAPER_CAM, SMALL_CAM], ids=["1928x1208", "640x480"])
def test_generous_formats_choose_the_float_candidate(camera):
    cal = Calibration(camera)
    fl = make_detector("gradient-sampling")
    fx = make_detector("gradient-sampling-fxp", {"formats": "generous"})
    same = total = 0
    for img, pitch, roll in frames(camera, 24, seed=11):
        frame = FrameInput(cal, 0.0, pitch, roll)
        a, b = fl.detect(img, frame), fx.detect(img, frame)
        assert a.valid == b.valid
        if not a.valid:
            continue
        total += 1
        # Candidate indices (1 deg rotation steps, 5 px shift steps).
        ka = (round(a.extra["rotation_deg"]), round(a.extra["shift_px"] / 5.0))
        kb = (round(b.extra["rotation_deg"]), round(b.extra["shift_px"] / 5.0))
        same += ka == kb
        # Where they differ, the fixed-point choice is a neighbouring candidate.
        assert abs(ka[0] - kb[0]) <= 1 and abs(ka[1] - kb[1]) <= 1
        assert abs(a.roll_deg - b.roll_deg) < 1.01 and abs(a.pitch_deg - b.pitch_deg) < 0.5
    assert total >= 20 and same >= 0.95 * total, f"{same} of {total}"


def test_detector_reports_overflow_columns():
    cal = Calibration(SMALL_CAM)
    img, pitch, roll = next(frames(SMALL_CAM, 1, seed=3))
    det = make_detector("gradient-sampling-fxp", {"formats": "default"})
    res = det.run(img, FrameInput(cal, 0.0, pitch, roll))
    row = detection_row(type("Row", (), {"frame": 0, "camera": "cam0"})(), res)
    assert row["ovf_total"] == 0 and "ovf_acc" in row and row["valid"]
    # The apytypes model behind the same interface gives the same line.
    ref = make_detector("gradient-sampling-fxp", {"model": "apytypes"}).run(img, FrameInput(cal, 0.0, pitch, roll))
    assert (ref.line.nx, ref.line.ny, ref.line.d) == (res.line.nx, res.line.ny, res.line.d)


def test_bad_parameters_are_refused():
    from horizon_bench.core.errors import HorizonBenchError

    with pytest.raises(HorizonBenchError, match="formats"):
        make_detector("gradient-sampling-fxp", {"formats": "no-such-design"})
    with pytest.raises(HorizonBenchError, match="samples"):
        make_detector("gradient-sampling-fxp", {"samples": 1})
    # A constant that does not fit its format is a design error naming the signal.
    base = load_design("default")
    tiny = dataclasses.replace(base, formats={**base.formats, "focal": Format(12, 10, False)})  # below 1024 px
    with pytest.raises(ValueError, match=r"formats\.focal"):
        build_roms(tiny, PAPER_CAM, Mount(), SearchSpec())


@pytest.mark.parametrize(
    ("design", "camera", "signal", "too"),
    [
        ("default", Camera.from_fov(64, 48, 60.0), "inv_focal", "narrow"),
        ("generous", Camera.from_fov(64, 48, 60.0), "inv_focal", "narrow"),
        ("default", Camera.from_fov(160, 120, 110.0), "inv_focal", "narrow"),  # wide angle: a shorter focal length
        ("narrow", PAPER_CAM, "coord", "wide"),
    ],
    ids=["default-64px", "generous-64px", "default-160px-110deg", "narrow-coord-1928px"],
)
def test_an_image_its_formats_do_not_fit_is_refused_with_the_width_they_take(design, camera, signal, too):
    import re

    from horizon_bench.core.errors import InvalidParameterError

    d = narrow_design() if design == "narrow" else load_design(design)
    if design == "generous":  # its other formats, with default.toml's 2^14-step sine ROM (2^21 take seconds)
        d = dataclasses.replace(d, formats={**d.formats, "trig_addr": load_design("default")["trig_addr"]})
    with pytest.raises(InvalidParameterError) as refused:
        build_roms(d, camera, Mount(), SearchSpec())
    msg = str(refused.value)
    bound = "at least" if too == "narrow" else "at most"
    found = re.fullmatch(
        rf"formats\.{signal} = '.+' is not allowed: ap_u?fixed<.+> holds \[-?[\d.]+, [\d.]+\]; the image, "
        rf"{camera.width} px wide, is too {too} for the {design} formats: at its field of view, its .+ fits images "
        rf"{bound} (\d+) px wide \(or give {signal} more integer bits\)",
        msg,
    )
    assert found, msg
    # The width it names is the limit: the same lens there fits, one pixel beyond it does not (the
    # height rounded up, so that the width decides).
    width = int(found.group(1))
    build_roms(d, camera.scaled(width, math.ceil(width * camera.height / camera.width)), Mount(), SearchSpec())
    beyond = width - 1 if too == "narrow" else width + 1
    with pytest.raises(InvalidParameterError, match=rf"formats\.{signal}"):
        build_roms(d, camera.scaled(beyond, math.ceil(beyond * camera.height / camera.width)), Mount(), SearchSpec())


def test_detect_on_images_too_narrow_for_the_formats_is_one_error_line(tmp_path, capsys):
    from horizon_bench.benchmark.cli import run_cli

    from tests.conftest import write_analytic_sequence

    root = write_analytic_sequence(tmp_path / "seq", frames=1, resolution=(64, 48))
    capsys.readouterr()
    assert run_cli(["detect", str(root), "--detector", "gradient-sampling-fxp"]) == 2
    err = capsys.readouterr().err
    # The last line; the lines before it are the progress bar's (stderr is no terminal here).
    last = err.strip().splitlines()[-1]
    assert "Traceback" not in err and last.startswith("error: formats.inv_focal") and err.count("error:") == 1
    assert "the image, 64 px wide, is too narrow for the default formats" in last and "at least 74 px wide" in last
    assert not (root / "detections" / "gradient-sampling-fxp.parquet").exists()
