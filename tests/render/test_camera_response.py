import numpy as np
import pytest
from horizon_bench.render.camera_response import linear_signal, tone_curve, tone_table
from horizon_bench.render.sensor import expose
from horizon_bench.scenes.camera import Camera

from tests.conftest import clean_sensor

X = np.array([0.0, 0.001, 0.0031308, 0.004, 0.01, 0.18, 0.5, 0.9, 1.0])


def _srgb(x):
    # IEC 61966-2-1, from the standard's constants.
    return np.array([12.92 * v if v <= 0.0031308 else 1.055 * v ** (1 / 2.4) - 0.055 for v in x])


def test_curves_follow_their_formulas():
    assert np.array_equal(tone_curve(X, "linear"), X)
    assert np.allclose(tone_curve(X, "srgb"), _srgb(X), rtol=0, atol=1e-15)
    assert tone_curve(np.array([0.18]), "srgb")[0] == pytest.approx(0.4614, abs=1e-4)  # mid grey at 46 %
    assert np.allclose(tone_curve(X, "gamma", 2.2), X ** (1 / 2.2))
    film = tone_curve(X, "film")
    k = 0.18**1.5
    assert np.allclose(film, (1 + k) * X**1.5 / (X**1.5 + k))
    assert film[0] == 0.0 and film[-1] == pytest.approx(1.0) and np.all(np.diff(film) > 0)
    assert film[5] == pytest.approx((1 + k) / 2)


@pytest.mark.parametrize("response", ["linear", "srgb", "gamma", "film"])
def test_linear_signal_undoes_the_curve(response):
    # The reference inverse: the forward curve, sampled finely and read backwards (np.interp).
    x = np.linspace(0.0, 1.0, 200001)
    y = tone_curve(x, response, 1.8)
    codes = np.array([0.0, 0.003, 0.04, 0.2, 0.54, 0.8, 0.97, 1.0])
    assert linear_signal(codes, response, 1.8) == pytest.approx(np.interp(codes, y, x), abs=2e-5)
    assert linear_signal(tone_curve(X, response, 1.8), response, 1.8) == pytest.approx(X, abs=1e-12)


@pytest.mark.parametrize("response", ["srgb", "gamma", "film"])
def test_the_stored_image_is_the_curve_of_the_exposed_signal(response):
    levels = np.array([0.002, 0.02, 0.1, 0.18, 0.4, 0.8])
    rad = np.repeat(levels, 40)[None, :].repeat(30, 0)  # 30 x 240, six patches
    s = clean_sensor(response=response, gamma=1.8, bit_depth=16, exposure_ev=0.0, full_well_e=1e6,
                   read_noise_e=0.0, vignetting=0.0)  # fmt: skip
    img = expose(rad, Camera.from_fov(240, 30, 60.0), s, 0, 0, "c").astype(float) / 65535.0
    got = img.reshape(30, 6, 40).mean(axis=(0, 2))
    want = {"srgb": _srgb(levels), "gamma": levels ** (1 / 1.8), "film": tone_curve(levels, "film")}[response]
    assert got == pytest.approx(want, abs=2e-4)


@pytest.mark.parametrize("response", ["linear", "srgb", "gamma", "film"])
@pytest.mark.parametrize(("size", "full_scale"), [(4096, 4095), (65536, 4095 << 4), (1024, 1023)])
def test_the_table_is_the_curve_of_every_integer_code(response, size, full_scale):
    table = tone_table(response, 1.8, size, full_scale)
    codes = np.random.default_rng(1).integers(0, size, (50, 100))  # any order, any shape
    assert table.shape == (size,) and not table.flags.writeable
    assert np.array_equal(table[codes], tone_curve(codes / float(full_scale), response, 1.8))
    x = np.minimum(np.arange(size) / full_scale, 1.0)  # codes above full scale clip, as the curve does
    want = {
        "linear": x,
        "srgb": _srgb(x),
        "gamma": x ** (1 / 1.8),
        "film": (1 + 0.18**1.5) * x**1.5 / (x**1.5 + 0.18**1.5),
    }
    assert np.allclose(table, want[response], rtol=0, atol=1e-14)


def test_a_table_needs_codes_and_a_full_scale():
    with pytest.raises(ValueError, match="full_scale = 0"):
        tone_table("film", 2.2, 10, 0)
