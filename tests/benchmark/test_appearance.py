"""``benchmark.appearance``: issue #21's statistics against an independent computation on a small
synthetic image, the summary over frames, the real-footage band, and ``horizon-bench appearance``."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
from horizon_bench.benchmark import appearance as ap
from horizon_bench.benchmark.cli import app
from horizon_bench.benchmark.suite import make_sequence
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.images import read_image, read_mask
from horizon_bench.render.dataset import RenderJob
from horizon_bench.scenes.spec import load_spec, with_overrides
from scipy import ndimage
from typer.testing import CliRunner

from tests.conftest import made_once

runner = CliRunner()
W, H = 96, 72
FULL_12 = (2**12 - 1) * 16  # 12 bits stored MSB-aligned in 16


def _scene() -> tuple[np.ndarray, np.ndarray]:
    """A tilted horizon; a sky brightening upwards with some pixels clipped; a ground of blocks."""
    v, u = np.mgrid[0:H, 0:W]
    sky = v < 30 + 0.25 * (u - W / 2)
    gen = np.random.default_rng(5)
    sky_level = 30000 + 300 * (40 - v) + gen.normal(0, 400, (H, W))
    sky_level[:3, :20] = FULL_12  # over-exposed corner
    blocks = ((u // 12 + v // 9) % 2) * 22000 + 3000 + gen.normal(0, 150, (H, W))
    image = np.where(sky, sky_level, blocks)
    image = (np.clip(np.rint(image / 16), 0, 4095).astype(np.uint16) << 4).astype(np.uint16)
    return image, sky


def _percentile(values: np.ndarray, q: float) -> float:
    """The linear-interpolation percentile, from the sorted values."""
    s = np.sort(values.ravel())
    pos = (s.size - 1) * q / 100.0
    lo = math.floor(pos)
    hi = min(lo + 1, s.size - 1)
    return float(s[lo] + (pos - lo) * (s[hi] - s[lo]))


def _gauss_blur(img: np.ndarray) -> np.ndarray:
    """A sigma-1 Gaussian, 7 taps, from its formula, with the edge reflected as OpenCV does (dcb|abcd|cba)."""
    x = np.arange(-3, 4)
    k = np.exp(-(x**2) / 2.0)
    k /= k.sum()
    pad = np.pad(img.astype(np.float64), 3, mode="reflect")
    rows = sum(k[i] * pad[:, i : i + img.shape[1]] for i in range(7))
    out = sum(k[i] * rows[i : i + img.shape[0], :] for i in range(7))
    return np.floor(out + 0.5).astype(np.uint8)


def _expected(image: np.ndarray, sky: np.ndarray, full: float) -> dict[str, float]:
    lum = image.astype(np.float64)
    box = np.ones((7, 7), bool)
    sky_c = ndimage.binary_erosion(sky, box, border_value=1)
    gnd_c = ndimage.binary_erosion(~sky, box, border_value=1)
    s_vals, g_vals = lum[sky_c], lum[gnd_c]
    s_mean, g_mean = s_vals.sum() / s_vals.size, g_vals.sum() / g_vals.size
    s_std = math.sqrt(((s_vals - s_mean) ** 2).sum() / s_vals.size)
    g_std = math.sqrt(((g_vals - g_mean) ** 2).sum() / g_vals.size)
    sky_rows = [r for r in range(H) if sky_c[r].any()]
    n_top, n_low = -(-len(sky_rows) // 3), -(-len(sky_rows) // 10)
    top = [lum[r, c] for r in sky_rows[:n_top] for c in range(W) if sky_c[r, c]]
    low = [lum[r, c] for r in sky_rows[-n_low:] for c in range(W) if sky_c[r, c]]
    clipped = sum(1 for x in s_vals if x >= 0.98 * full)
    p1, p99 = _percentile(lum, 1), _percentile(lum, 99)
    scaled = np.floor(np.clip((lum - p1) / (p99 - p1), 0, 1) * 255 + 0.5).astype(np.uint8)
    edges = cv2.Canny(_gauss_blur(scaled), 50, 150) > 0
    return {
        "michelson": (s_mean - g_mean) / (s_mean + g_mean),
        "sky_cov": s_std / s_mean,
        "sky_grad": abs(np.mean(top) - np.mean(low)) / s_mean,
        "sky_clipped": clipped / s_vals.size,
        "ground_edges": np.count_nonzero(edges & gnd_c) / g_vals.size,
        "ground_cov": g_std / g_mean,
        "sky_level": s_mean / full,
        "ground_level": g_mean / full,
    }


def test_the_statistics_match_an_independent_computation():
    image, sky = _scene()
    got = ap.measure_image(image, sky, ap.full_scale(image.dtype, 12))
    want = _expected(image, sky, FULL_12)
    assert set(got) == set(ap.STATISTICS)
    for key in want:
        if key == "ground_edges":  # OpenCV's 8-bit blur is fixed point: a pixel's edge may flip
            assert got[key] == pytest.approx(want[key], abs=3 / np.count_nonzero(~sky)), key
        else:
            assert got[key] == pytest.approx(want[key], rel=1e-9), key
    assert 0.005 < got["sky_clipped"] < 0.2 and got["ground_edges"] > 0.01  # the scene exercises both


def test_full_scale_of_each_format():
    assert ap.full_scale(np.uint8) == 255.0
    assert ap.full_scale(np.uint16, 12) == 65520.0 and ap.full_scale(np.uint16, 8) == 65280.0
    assert ap.full_scale(np.uint16) == ap.full_scale(np.uint16, 16) == 65535.0
    with pytest.raises(Exception, match="bit_depth"):
        ap.full_scale(np.uint16, 17)


@pytest.mark.parametrize("ramp_px, width", [(0, 0.8), (5, 4.0)])
def test_horizon_width_of_a_known_edge(ramp_px, width):
    """A boundary between rows 35 and 36 (offset 0 at v = 35.5): a linear ramp of ``ramp_px`` across
    it has a 10-90 % width of 0.8 x ramp; a sharp, pixel-sampled step one of 0.8 px."""
    v = np.arange(H, dtype=float)[:, None] - 35.5
    frac = np.clip(v / ramp_px + 0.5, 0, 1) if ramp_px else (v > 0).astype(float)
    image = np.broadcast_to(50000 - 30000 * frac, (H, W))
    sky = np.broadcast_to(v < 0, (H, W))
    assert ap.horizon_width(image, sky, 65535.0) == pytest.approx(width, abs=1e-9)


def test_empty_regions_give_nan():
    image = np.full((H, W), 1000, np.uint16)
    all_sky = ap.measure_image(image, np.ones((H, W), bool), 65535.0)
    assert math.isnan(all_sky["michelson"]) and math.isnan(all_sky["ground_edges"])
    assert all_sky["sky_cov"] == 0.0 and all_sky["sky_grad"] == 0.0 and all_sky["sky_clipped"] == 0.0


def test_summary_medians_and_percentiles_per_camera():
    rng = np.random.default_rng(1)
    df = pd.DataFrame({"frame": np.repeat(np.arange(10), 2), "camera": ["a", "b"] * 10})
    for s in ap.STATISTICS:
        df[s] = rng.uniform(0, 1, len(df))
    df.loc[3, "sky_cov"] = np.nan  # left out
    out = ap.summarize(df).set_index("camera")
    assert list(out.index) == ["all", "a", "b"] and out.loc["all", "frames"] == 10
    for cam, rows in (("all", df), ("a", df[df.camera == "a"]), ("b", df[df.camera == "b"])):
        vals = rows["sky_cov"].dropna().to_numpy()
        assert out.loc[cam, "sky_cov"] == pytest.approx(_percentile(vals, 50))
        assert out.loc[cam, "sky_cov_p10"] == pytest.approx(_percentile(vals, 10))
        assert out.loc[cam, "sky_cov_p90"] == pytest.approx(_percentile(vals, 90))
    one = ap.summarize(df[df.camera == "a"])
    assert list(one.camera) == ["all"]


def test_summaries_leave_out_images_without_a_horizon_unless_none_has_one():
    df = pd.DataFrame({"frame": [0, 0, 1, 1, 2, 2], "camera": ["a", "b"] * 3,
                       "horizon": [True, False, True, True, False, False]})  # fmt: skip
    for s in ap.STATISTICS:
        df[s] = [0.1, 9.0, 0.3, 0.2, 9.0, 9.0]  # the images without a horizon stand far off
    out = ap.summarize(df).set_index("camera")
    # all: frames 0 and 1 (images a0, a1, b1); a: frames 0 and 1; b: frame 1 only
    assert out.loc["all", "ground_edges"] == pytest.approx(0.2) and out.loc["all", "frames"] == 2
    assert out.loc["all", "no_horizon_images"] == 3
    assert out.loc["a", "ground_edges"] == pytest.approx(0.2) and out.loc["a", "no_horizon_images"] == 1
    assert out.loc["b", "ground_edges"] == pytest.approx(0.2) and out.loc["b", "frames"] == 1
    none = ap.summarize(df[df.frame == 2]).set_index("camera")  # no image shows one: all of them
    assert none.loc["all", "ground_edges"] == pytest.approx(9.0) and none.loc["all", "frames"] == 1
    assert none.loc["all", "no_horizon_images"] == 0 and none.loc["b", "no_horizon_images"] == 0
    # Decided once for the sequence: a camera none of whose images shows one has nothing kept.
    down = df[df.frame != 1].reset_index(drop=True)  # b shows a horizon in neither frame 0 nor 2
    per = ap.summarize(down).set_index("camera")
    assert per.loc["all", "ground_edges"] == pytest.approx(0.1) and per.loc["all", "no_horizon_images"] == 3
    assert per.loc["b", "frames"] == 0 and math.isnan(per.loc["b", "ground_edges"])
    with pytest.raises(HorizonBenchError, match="horizon column"):
        ap.summarize(df.assign(horizon=df["horizon"].astype(object).where(df.frame != 0, None)))


def test_a_horizon_is_shown_only_where_both_regions_outlast_the_erosion():
    sky = np.zeros((H, W), bool)
    assert not ap.shows_horizon(sky) and not ap.shows_horizon(~sky)
    sky[: ap.EROSION_PX] = True  # a strip of sky the erosion removes
    assert not ap.shows_horizon(sky)
    sky[: ap.EROSION_PX + 1] = True  # one row more survives it (the image border is no boundary)
    assert ap.shows_horizon(sky)


def test_the_real_footage_band():
    assert ap.in_band("sky_cov", 0.19) and ap.in_band("sky_cov", 0.191) is False
    assert ap.in_band("michelson", 0.2) and ap.in_band("michelson", 0.71) is False
    assert ap.in_band("ground_edges", 0.01) is False and ap.in_band("ground_edges", 0.01, water=True)
    assert ap.in_band("ground_edges", 0.2, water=True) and ap.in_band("ground_edges", 0.14) is False
    assert ap.in_band("sky_clipped", math.nan) is None and ap.in_band("ground_cov", 0.1) is None
    assert ap.band_for("sky_grad").text() == "<= 0.28" and ap.band_for("michelson").text() == "0.2-0.7"


def test_sample_frames_is_evenly_spaced():
    assert ap.sample_frames(list(range(10)), 3) == [0, 4, 9]  # 4.5 rounds to even
    assert ap.sample_frames(list(range(0, 100, 10)), 4) == [0, 30, 60, 90]
    assert ap.sample_frames(list(range(5)), None) == list(range(5)) == ap.sample_frames(list(range(5)), 9)
    assert ap.sample_frames([2, 4, 8], 1) == [2]


def _render(folder):
    spec = with_overrides(load_spec("paper-plains"), frames=3, resolution=(96, 72), ahrs_tier="paper-like")
    make_sequence(folder / "seq", spec, RenderJob("analytic", quality={"samples": 1}))


def appearance_sequence(tmp_path_factory) -> Path:
    """A tiny analytic render (images and masks: paper-plains, 3 frames, 96x72, paper-like), made
    once per test run and shared with the leaderboard's tests; read it, or copy it to change it."""
    return made_once(tmp_path_factory, "appearance-paper-plains-96x72", _render) / "seq"


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    return appearance_sequence(tmp_path_factory)


def test_the_command_measures_the_sequence_as_the_library_does(rendered):
    res = runner.invoke(app, ["appearance", str(rendered), str(rendered), "--json", "--frames", "2"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert len(out["sequences"]) == 2 and out["band"]["sky_cov"] == "<= 0.19"
    cams = {c["camera"]: c for c in out["sequences"][0]["cameras"]}
    assert set(cams) == {"all", "cam0", "cam1"} and cams["all"]["frames"] == 2
    # frames 0 and 2 of cam0, measured here from the files
    frames = pd.read_parquet(rendered / "frames.parquet")
    values = []
    for frame in (0, 2):
        row = frames[(frames.frame == frame) & (frames.camera == "cam0")].iloc[0]
        image, sky = read_image(rendered / row.image), read_mask(rendered / row["mask"])
        values.append(ap.measure_image(image, sky, ap.full_scale(image.dtype, 12))["michelson"])
    assert cams["cam0"]["michelson"] == pytest.approx(np.median(values), rel=1e-12)
    assert cams["all"]["in_band"]["ground_edges"] is False  # flat analytic fields: no texture edge
    table = runner.invoke(app, ["appearance", str(rendered)])
    assert table.exit_code == 0 and "michelson" in table.stdout and "out" in table.stdout
    assert "0.02-0.13" in table.stdout and "cam1: median" in table.stdout


def test_check_reports_the_appearance_beside_the_picture_check(rendered):
    res = runner.invoke(app, ["check", str(rendered), "--json"])
    assert res.exit_code == 0, res.output
    looks = json.loads(res.stdout)["appearance"]
    direct = ap.sequence_appearance(rendered)
    assert looks["frames"] == 3 and looks["medians"]["sky_cov"] == pytest.approx(direct["medians"]["sky_cov"])
    assert looks["in_band"] == direct["in_band"] and looks["band"]["ground_edges"] == "0.02-0.13"
    text = runner.invoke(app, ["check", str(rendered)]).stdout
    assert "appearance, medians over 3 frame(s)" in text and "ground_edges 0.000 out (0.02-0.13)" in text


def test_an_image_without_a_horizon_is_measured_then_left_out_of_the_summary(rendered, tmp_path):
    seq = tmp_path / "seq"
    shutil.copytree(rendered, seq)
    frames = pd.read_parquet(seq / "frames.parquet")
    row = frames[(frames.frame == 1) & (frames.camera == "cam1")].iloc[0]
    cv2.imwrite(str(seq / row["mask"]), np.zeros(read_mask(seq / row["mask"]).shape, np.uint8))  # all ground
    table = ap.measure_sequence(seq)
    flags = {(int(r.frame), str(r.camera)): bool(r.horizon) for r in table.itertuples()}
    assert [k for k, shown in flags.items() if not shown] == [(1, "cam1")] and len(flags) == 6
    looks = ap.sequence_appearance(seq)
    assert looks["no_horizon_images"] == 1 and looks["frames"] == 3  # frame 1 stays through cam0
    kept = table[table.horizon]
    assert looks["medians"]["ground_edges"] == pytest.approx(float(np.median(kept.ground_edges)))
    assert looks["medians"]["sky_cov"] == pytest.approx(float(np.median(kept.sky_cov)))
