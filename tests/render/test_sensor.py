import zlib

import cv2
import numpy as np
import pytest
from horizon_bench.render.bayer import channel_map
from horizon_bench.render.camera_response import tone_curve
from horizon_bench.render.exposure import auto_ev
from horizon_bench.render.sensor import expose, vignetting
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.spec import SensorSpec, SpecError, parse_spec

from tests.conftest import clean_sensor

CAM = Camera.from_fov(64, 48, 60.0)


def test_noise_is_seeded_per_frame_and_camera():
    rad = np.full((48, 64, 3), 4.0)
    s = clean_sensor()
    a = expose(rad, CAM, s, seed=1, frame=3, camera_name="cam0")
    assert np.array_equal(a, expose(rad, CAM, s, seed=1, frame=3, camera_name="cam0"))
    assert not np.array_equal(a, expose(rad, CAM, s, seed=1, frame=4, camera_name="cam0"))
    assert not np.array_equal(a, expose(rad, CAM, s, seed=1, frame=3, camera_name="cam1"))


def test_exposure_bit_depth_and_shot_noise():
    s = clean_sensor(bit_depth=12, exposure_ev=-4.0, full_well_e=10_000.0, read_noise_e=0.0, vignetting=0.0)
    lum = np.full((200, 200), 0.5 * 16.0)  # half of full well after -4 EV
    img = expose(lum, Camera.from_fov(200, 200, 60.0), s, seed=0, frame=0, camera_name="c")
    assert np.all(img % 16 == 0)  # 12 bits, MSB-aligned in 16
    dn = img.astype(float) / 16.0
    assert dn.mean() == pytest.approx(0.5 * 4095, rel=0.01)
    # Poisson: variance in electrons equals the mean (5000 e-).
    electrons = dn / 4095 * 10_000.0
    assert electrons.var() == pytest.approx(5000.0, rel=0.1)


def test_read_noise_and_vignetting():
    s = clean_sensor(bit_depth=16, exposure_ev=0.0, full_well_e=1000.0, read_noise_e=20.0, vignetting=0.0)
    img = expose(np.full((100, 100), 0.3), Camera.from_fov(100, 100, 60.0), s, seed=2, frame=0, camera_name="c")
    electrons = img.astype(float) / 65535.0 * 1000.0
    assert electrons.std() == pytest.approx(np.sqrt(300.0 + 20.0**2), rel=0.1)
    v = vignetting(Camera.from_fov(101, 101, 90.0), 1.0)
    assert v[50, 50] == pytest.approx(1.0) and v[0, 0] < v[50, 0] < 1.0


def _today(radiance_rgb, camera, sensor, seed, frame, camera_name):
    """Today's expose(), written out independently: the default camera must reproduce it bit for bit."""
    lum = radiance_rgb @ np.array([0.2126, 0.7152, 0.0722]) if radiance_rgb.ndim == 3 else radiance_rgb
    cos = camera.pixel_rays()[..., 2]
    vig = (1.0 - sensor.vignetting) + sensor.vignetting * cos**4
    electrons = np.minimum(np.clip(lum * 2.0**sensor.exposure_ev, 0.0, None) * vig, 1.0) * sensor.full_well_e
    gen = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(
        zlib.crc32(b"sensor"), frame, zlib.crc32(camera_name.encode())))))  # fmt: skip
    noisy = gen.poisson(electrons).astype(np.float64) + sensor.read_noise_e * gen.standard_normal(electrons.shape)
    levels = 2**sensor.bit_depth - 1
    dn = np.clip(np.rint(noisy / sensor.full_well_e * levels), 0, levels).astype(np.uint32)
    return (dn << (16 - sensor.bit_depth)).astype(np.uint16)


@pytest.mark.parametrize("sensor", [clean_sensor(), clean_sensor(bit_depth=16, exposure_ev=-2.0, vignetting=0.5)])
def test_the_default_camera_is_todays_sensor_bit_for_bit(sensor):
    rad = np.random.default_rng(4).uniform(0.0, 60.0, (48, 64, 3))
    for r in (rad, rad[..., 1]):
        assert np.array_equal(expose(r, CAM, sensor, 7, 2, "cam1"), _today(r, CAM, sensor, 7, 2, "cam1"))


@pytest.mark.parametrize(
    ("field", "value", "needle"),
    [
        ("response", "log", "rig.sensor.response"),
        ("gamma", 0.5, "rig.sensor.gamma"),
        ("exposure", "manual", "rig.sensor.exposure"),
        ("meter_target", 0.0, "rig.sensor.meter_target"),
        ("colour", "cmyk", "rig.sensor.colour"),
        ("bayer", "RGBG", "rig.sensor.bayer"),
        ("demosaic", "vng", "rig.sensor.demosaic"),
        ("compression", "png", "rig.sensor.compression"),
        ("jpeg_quality", 101, "rig.sensor.jpeg_quality"),
        ("h264_crf", 52, "rig.sensor.h264_crf"),
        ("glare", 0.6, "rig.sensor.glare"),
        ("glare_power", 2.0, "rig.sensor.glare_power"),
        ("local_tone", 1.5, "rig.sensor.local_tone"),
    ],
)
def test_bad_camera_settings_name_the_field(field, value, needle):
    with pytest.raises(SpecError) as err:
        parse_spec({"rig": {"cameras": [{"name": "c", "hfov_deg": 60.0}], "sensor": {field: value}}}, "my.toml")
    assert str(err.value).startswith("my.toml: ") and needle in str(err.value) and "\n" not in str(err.value)


def test_auto_exposure_limits_must_be_ordered():
    with pytest.raises(SpecError, match=r"my\.toml: .*auto_min_ev \(3\.0\) must be at most auto_max_ev \(1\.0\)"):
        parse_spec({"rig": {"cameras": [{"name": "c", "hfov_deg": 60.0}],
                            "sensor": {"auto_min_ev": 3.0, "auto_max_ev": 1.0}}}, "my.toml")  # fmt: skip


def test_an_rgb_sensor_has_independent_shot_noise_per_channel():
    s = clean_sensor(
        colour="rgb", bit_depth=16, exposure_ev=0.0, full_well_e=10_000.0, read_noise_e=0.0, vignetting=0.0
    )
    rad = np.broadcast_to(np.array([0.2, 0.5, 0.8]), (100, 100, 3))
    img = expose(rad, Camera.from_fov(100, 100, 60.0), s, seed=3, frame=0, camera_name="c")
    electrons = img.reshape(-1, 3).astype(float) / 65535.0 * 10_000.0
    assert electrons.mean(0) == pytest.approx([2000.0, 5000.0, 8000.0], rel=0.01)
    assert electrons.var(0) == pytest.approx([2000.0, 5000.0, 8000.0], rel=0.1)  # Poisson, channel by channel
    assert abs(np.corrcoef(electrons.T)[0, 1]) < 0.05


def test_a_monochrome_bayer_camera_stores_the_luminance_of_its_colour_image():
    rad = np.random.default_rng(0).uniform(0.0, 0.9, (48, 64, 3))
    common = {"bayer": "RGGB", "exposure_ev": 0.0, "vignetting": 0.0, "bit_depth": 12}
    mono = expose(rad, CAM, clean_sensor(colour="mono", **common), 1, 0, "c")
    rgb = expose(rad, CAM, clean_sensor(colour="rgb", **common), 1, 0, "c")
    lum = rgb.astype(float) @ np.array([0.2126, 0.7152, 0.0722])
    assert mono.shape == (48, 64) and rgb.shape == (48, 64, 3)
    assert np.abs(mono - lum).max() <= 16.0 + 1e-9  # one 12-bit step: each channel was rounded apart


def _colour_camera_by_formula(rad, camera, sensor, seed, frame, camera_name):
    """The colour camera (no sun, no local tone) written out stage by stage as it was before its
    tables: the tone curve's formula on every pixel, the mosaic picked from the full image."""
    colour = sensor.colour == "rgb" or sensor.bayer != "none"
    rad = np.asarray(rad, dtype=np.float64) if colour else rad @ np.array([0.2126, 0.7152, 0.0722])
    lum = rad @ np.array([0.2126, 0.7152, 0.0722]) if rad.ndim == 3 else rad
    cos = camera.pixel_rays()[..., 2]
    vig = (1.0 - sensor.vignetting) + sensor.vignetting * cos**4
    ev = auto_ev(lum * vig, sensor) if sensor.exposure == "auto" else sensor.exposure_ev
    signal = np.clip(rad * 2.0**ev, 0.0, None) * (vig[..., None] if rad.ndim == 3 else vig)
    if sensor.bayer != "none":
        signal = np.take_along_axis(signal, channel_map(sensor.bayer, *signal.shape[:2])[..., None], axis=2)[..., 0]
    electrons = np.minimum(signal, 1.0) * sensor.full_well_e
    gen = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(
        zlib.crc32(b"sensor"), frame, zlib.crc32(camera_name.encode())))))  # fmt: skip
    noisy = gen.poisson(electrons).astype(np.float64) + sensor.read_noise_e * gen.standard_normal(electrons.shape)
    levels, shift = 2**sensor.bit_depth - 1, 16 - sensor.bit_depth
    raw = np.clip(np.rint(noisy / sensor.full_well_e * levels), 0, levels).astype(np.uint32)
    if sensor.bayer != "none":
        name = {"RGGB": "BG", "BGGR": "RG", "GRBG": "GB", "GBRG": "GR"}[sensor.bayer]
        code = getattr(cv2, f"COLOR_Bayer{name}2RGB" + ("_EA" if sensor.demosaic == "edge-aware" else ""))
        value = cv2.cvtColor((raw << shift).astype(np.uint16), code) / float(levels << shift)
    else:
        value = raw / float(levels)
    if sensor.colour == "mono" and value.ndim == 3:
        value = value @ np.array([0.2126, 0.7152, 0.0722])
    coded = tone_curve(value, sensor.response, sensor.gamma)
    image = (np.clip(np.rint(coded * levels), 0, levels).astype(np.uint32) << shift).astype(np.uint16)
    if sensor.compression == "none":
        return image
    image8 = np.rint(image / 257.0).astype(np.uint8)
    bgr = image8[..., ::-1] if image8.ndim == 3 else image8
    buf = cv2.imencode(".jpg", np.ascontiguousarray(bgr), [cv2.IMWRITE_JPEG_QUALITY, sensor.jpeg_quality])[1]
    decoded = cv2.imdecode(buf, cv2.IMREAD_COLOR if image8.ndim == 3 else cv2.IMREAD_GRAYSCALE)
    return (decoded[..., ::-1] if image8.ndim == 3 else decoded).astype(np.uint16) * 257


@pytest.mark.parametrize(
    "fields",
    [
        {},  # the realistic look's camera: film curve, metered, RGGB edge-aware, JPEG 90
        {"compression": "none"},
        {"compression": "none", "bayer": "none"},
        {"compression": "none", "bayer": "none", "colour": "mono", "response": "gamma", "gamma": 1.7},
        {"compression": "none", "colour": "mono"},  # the luminance of the demosaiced image: no table
        {"compression": "none", "bayer": "GBRG", "demosaic": "bilinear", "response": "srgb", "bit_depth": 10},
        {"compression": "none", "bit_depth": 16, "exposure": "fixed", "exposure_ev": 1.0, "vignetting": 0.4},
        {"bayer": "GRBG", "bit_depth": 8, "response": "linear"},
    ],
)
def test_the_colour_camera_is_its_formula_bit_for_bit(fields):
    # Odd sizes: the mosaic's last row and column hold only half of the 2 x 2 block.
    camera = Camera.from_fov(63, 47, 60.0)
    rad = np.random.default_rng(5).uniform(0.0, 2.0, (47, 63, 3)) * np.linspace(0.05, 1.0, 63)[:, None]
    s = SensorSpec(**fields)
    got = expose(rad, camera, s, 9, 4, "cam2")
    assert got.dtype == np.uint16 and np.array_equal(got, _colour_camera_by_formula(rad, camera, s, 9, 4, "cam2"))
    assert np.array_equal(expose(rad.astype(np.float32), camera, s, 9, 4, "cam2"),
                          _colour_camera_by_formula(rad.astype(np.float32), camera, s, 9, 4, "cam2"))  # fmt: skip
