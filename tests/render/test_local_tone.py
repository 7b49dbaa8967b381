import math

import numpy as np
import pytest
from horizon_bench.render.local_tone import MAX_GAIN, PIVOT, base_radius_px, guided_self, local_tone_map
from horizon_bench.render.sensor import expose
from horizon_bench.scenes.camera import Camera

from tests.conftest import clean_sensor


def _guided_by_loops(p: np.ndarray, r: int, eps: float) -> np.ndarray:
    """He et al.'s self-guided filter written out window by window (windows cut at the border)."""
    h, w = p.shape
    a, b = np.zeros_like(p), np.zeros_like(p)
    for i in range(h):
        for j in range(w):
            win = p[max(0, i - r) : i + r + 1, max(0, j - r) : j + r + 1]
            var = win.var()
            a[i, j] = var / (var + eps)
            b[i, j] = (1.0 - a[i, j]) * win.mean()
    q = np.zeros_like(p)
    for i in range(h):
        for j in range(w):
            sl = (slice(max(0, i - r), i + r + 1), slice(max(0, j - r), j + r + 1))
            q[i, j] = a[sl].mean() * p[i, j] + b[sl].mean()
    return q


def test_the_guided_filter_matches_its_definition_window_by_window():
    p = np.random.default_rng(3).normal(0.0, 1.0, (11, 14))
    p[:, 7:] += 4.0  # a strong step as well as noise
    for r, eps in ((1, 0.1), (2, 1.0), (3, 0.01)):
        assert np.allclose(guided_self(p, r, eps), _guided_by_loops(p, r, eps), atol=1e-9)


def test_uniform_regions_keep_a_power_of_their_contrast_to_mid_grey():
    img = np.full((120, 160), 0.02)
    img[:, 80:] = 0.6
    r = base_radius_px(120, 160)
    for s in (0.3, 0.7):
        out = local_tone_map(img, s)
        for level, cols in ((0.02, slice(0, 80 - 2 * r - 1)), (0.6, slice(80 + 2 * r + 1, 160))):
            expected = min(PIVOT**s * level ** (1.0 - s), MAX_GAIN * level)
            assert out[:, cols] == pytest.approx(expected, rel=1e-9)
    deep = local_tone_map(np.full((40, 40), 1e-3), 1.0)  # 7.5 stops under the pivot: the gain's cap
    assert deep == pytest.approx(MAX_GAIN * 1e-3, rel=1e-9)


def test_fine_texture_keeps_its_log_contrast_while_its_level_is_lifted():
    x = np.arange(160)
    texture = 1.0 + 0.05 * np.sin(2.0 * math.pi * x / 3.0)
    img = np.broadcast_to(0.02 * texture, (120, 160)).copy()
    out = local_tone_map(img, 0.7)
    core = (slice(20, 100), slice(20, 140))
    log_in, log_out = np.log2(img[core]), np.log2(out[core])
    assert log_out.mean() - log_in.mean() == pytest.approx(0.7 * (math.log2(PIVOT) - math.log2(0.02)), rel=0.01)
    assert log_out.std() == pytest.approx(log_in.std(), rel=0.03)


def test_colour_keeps_its_hue_and_zero_strength_is_the_identity():
    rgb = np.random.default_rng(1).uniform(0.01, 0.9, (48, 64, 3))
    out = local_tone_map(rgb, 0.5)
    ratio = out / rgb
    assert np.allclose(ratio, ratio[..., :1]) and not np.allclose(ratio, 1.0)  # one gain for all channels
    assert np.array_equal(local_tone_map(rgb, 0.0), rgb)
    with pytest.raises(ValueError, match=r"sensor\.local_tone = 1\.5 .* 0 to 1"):
        local_tone_map(rgb, 1.5)


def test_the_sensor_maps_the_light_before_the_well_clips_it():
    cam = Camera.from_fov(64, 48, 60.0)
    rad = np.full((48, 64), 0.05)
    rad[:, 40:] = 4.0  # four times full scale: a plain sensor clips it
    plain = clean_sensor(bit_depth=16, exposure_ev=0.0, read_noise_e=0.0, full_well_e=1e6, vignetting=0.0)
    hdr = plain.model_copy(update={"local_tone": 0.5})
    a, b = (expose(rad, cam, s, 0, 0, "c").astype(float) / 65535.0 for s in (plain, hdr))
    assert a[:, :20].mean() == pytest.approx(0.05, rel=0.01) and a[:, 50:].min() > 0.995  # clipped
    assert b[:, :20].mean() == pytest.approx(math.sqrt(PIVOT * 0.05), rel=0.01)
    assert b[:, 50:].mean() == pytest.approx(math.sqrt(PIVOT * 4.0), rel=0.01)  # below full scale: not clipped
