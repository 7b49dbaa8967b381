import hashlib
import re

import pytest
from horizon_bench.core.errors import HorizonBenchError, InvalidParameterError
from horizon_bench.scenes import ahrs_model
from horizon_bench.scenes.presets import preset_names, preset_path
from horizon_bench.scenes.spec import (
    AHRS_TIERS,
    CLEAN_LOOK,
    AhrsSpec,
    SensorSpec,
    SequenceSpec,
    SpecError,
    load_spec,
    load_toml_model,
    parse_spec,
    with_overrides,
)
from pydantic import ValidationError

REQUIRED_PRESETS = {"paper-plains", "sea", "hills", "urban-edge", "low-sun", "haze", "wide-fov", "aggressive"}


def test_all_presets_validate():
    assert REQUIRED_PRESETS <= set(preset_names())
    for name in preset_names():
        spec = load_spec(name)
        assert spec.name == name
        assert load_spec(preset_path(name)) == spec


def test_paper_plains_is_the_papers_setting():
    s = load_spec("paper-plains")
    assert s.frames == 1220 and s.frame_rate_hz == 8.0 and s.ahrs.tier == "paper-like"
    cams = [c.camera() for c in s.rig.cameras]
    assert [(c.width, c.height) for c in cams] == [(1280, 960)] * 2
    assert [c.mount.yaw_deg for c in s.rig.cameras] == [-27.5, 27.5]
    assert cams[0].fov_deg()[0] == pytest.approx(61.3, abs=0.2)  # 60 deg pinhole, mild barrel


def test_wide_fov_is_about_120_degrees():
    cam = load_spec("wide-fov").rig.cameras[0].camera()
    assert 115 < cam.fov_deg()[0] < 130 and cam.k1 < -0.15


@pytest.mark.parametrize(
    ("data", "needles"),
    [
        ({"frames": 0}, ["frames = 0", "greater than or equal to 1"]),
        ({"sky": {"sun_elevation_deg": 95}}, ["sky.sun_elevation_deg = 95", "less than or equal to 90"]),
        ({"flight": {"altitude_m": 10}}, ["flight.altitude_m = 10", "30"]),
        ({"terrain": {"kind": "desert"}}, ["terrain.kind = 'desert'", "plains"]),
        ({"ahrs": {"tier": "perfect"}}, ["ahrs.tier = 'perfect'", "paper-like"]),
        ({"rig": {"cameras": [{"name": "c", "hfov_deg": 60, "k1": -1.5}]}}, ["rig.cameras.0", "folds"]),
        ({"rig": {"cameras": [{"name": "c"}]}}, ["hfov_deg or all of fx, fy, cx, cy"]),
        ({"flight": {"imu_rate_hz": 150}}, ["whole multiple of frame_rate_hz"]),
        ({"flight": {"segments": [{"kind": "turn", "duration_s": 5}]}}, ["non-zero bank_deg"]),
        ({"colour": "red"}, ["colour", "Extra inputs are not permitted"]),
    ],
)
def test_errors_name_field_value_and_range(data, needles):
    with pytest.raises(SpecError) as err:
        parse_spec(data, "my.toml")
    msg = str(err.value)
    assert msg.startswith("my.toml: ")
    for n in needles:
        assert n in msg


def test_malformed_and_missing_files(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("frames = \n")
    with pytest.raises(SpecError, match="malformed TOML"):
        load_spec(bad)
    with pytest.raises(SpecError, match="no such spec file or preset"):
        load_spec("no-such-preset")


def test_overrides_shrink_and_keep_the_lens():
    s = load_spec("paper-plains")
    small = with_overrides(s, frames=5, resolution=(320, 240), ahrs_tier="good", seed=9)
    assert (small.frames, small.seed, small.ahrs.tier) == (5, 9, "good")
    assert small.rig.cameras[0].camera().fov_deg() == pytest.approx(s.rig.cameras[0].camera().fov_deg())
    wide = load_spec("wide-fov")
    w2 = with_overrides(wide, resolution=(480, 270))
    assert w2.rig.cameras[0].camera().fov_deg() == pytest.approx(wide.rig.cameras[0].camera().fov_deg(), rel=1e-9)


def test_one_list_of_ahrs_tiers():
    # The named tiers have their parameter sets, in the same order; "custom" is only for specs.
    assert AHRS_TIERS == ("good", "typical", "poor", "paper-like")
    assert tuple(ahrs_model.TIERS) == AHRS_TIERS
    # A tier outside them is refused, the message naming the field and every allowed tier in order.
    allowed = " or ".join([", ".join(f"'{x}'" for x in AHRS_TIERS), "'custom'"])
    with pytest.raises(ValidationError, match=re.escape(f"tier\n  Input should be {allowed}")):
        AhrsSpec(tier="excellent")


def test_load_toml_model_reports_one_line_per_failure(tmp_path):
    path = tmp_path / "s.toml"
    with pytest.raises(SpecError, match=r"s\.toml: no such thing file"):
        load_toml_model(path, SequenceSpec, "thing", SpecError)
    path.write_text("frames = \n")
    with pytest.raises(HorizonBenchError, match=r"s\.toml: malformed TOML"):
        load_toml_model(path, SequenceSpec, "thing")
    path.write_bytes(b"name = '\xff'\n")
    with pytest.raises(HorizonBenchError, match="malformed TOML"):
        load_toml_model(path, SequenceSpec, "thing")
    path.write_text("frames = 0\n[sky]\nsun_elevation_deg = 95\n")
    with pytest.raises(SpecError) as err:
        load_toml_model(path, SequenceSpec, "thing", SpecError)
    msg = str(err.value)
    assert "\n" not in msg and "frames = 0" in msg and "sky.sun_elevation_deg = 95" in msg
    text = b"frames = 3\nseed = 5\n"
    path.write_bytes(text)
    spec, raw = load_toml_model(path, SequenceSpec, "thing")
    assert (spec.frames, spec.seed) == (3, 5)
    assert hashlib.sha256(raw).hexdigest() == hashlib.sha256(text).hexdigest()


def test_a_named_look_sets_its_fields_and_nothing_else():
    base = load_spec("paper-plains")
    real = with_overrides(base, look="realistic")
    assert (real.rig.sensor.response, real.rig.sensor.exposure, real.rig.sensor.colour) == ("film", "auto", "rgb")
    assert real.terrain.ground_detail == "rich" and real.sky.aerosol_density == 10.0
    # What no look names stays the spec's: the flight, the lens, the sun, the sensor's bit depth.
    assert (real.flight, real.rig.cameras, real.sky.sun_elevation_deg) == (
        base.flight,
        base.rig.cameras,
        base.sky.sun_elevation_deg,
    )
    assert real.rig.sensor.bit_depth == base.rig.sensor.bit_depth and real.terrain.kind == base.terrain.kind
    clean = with_overrides(real, look="clean")
    assert (clean.rig.sensor.response, clean.rig.sensor.exposure, clean.terrain.ground_detail) == (
        "linear",
        "fixed",
        "plain",
    )
    assert clean.rig.sensor == base.rig.sensor.model_copy(update=CLEAN_LOOK["sensor"])
    # The realistic look is the defaults: a preset that sets none of its fields is already in it.
    assert real == base and SensorSpec().response == "film" and real.rig.sensor == SensorSpec()
    assert clean.sky == real.sky  # a look's camera and land only: a hazy preset stays hazy
    with pytest.raises(InvalidParameterError, match="look"):
        with_overrides(base, look="dusk")
