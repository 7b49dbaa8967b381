"""The ``robust`` detector: its compiled kernels (``detector/region_kernels.py``) against plain numpy
references written here, and the detector end to end on analytic images (``scenes.synthetic``)."""

import math

import numpy as np
import pytest
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.detector.base import Detector, FrameInput, make_detector
from horizon_bench.detector.prior import line_prior
from horizon_bench.detector.region_kernels import cell_features, edge_profiles, fit_line_tukey, split_scores
from horizon_bench.detector.robust import Robust
from horizon_bench.scenes.attitude import Attitude, Mount, camera_down
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import flat_horizon_line
from horizon_bench.scenes.lines import HorizonLine, wrap_deg
from horizon_bench.scenes.synthetic import horizon_image

# A small camera with barrel distortion: the detector must handle it exactly, at test speed.
CAMERA = Camera.from_fov(160, 120, 60.0, -0.3, 0.1)
CAL = Calibration(CAMERA)


@pytest.fixture(scope="module", autouse=True)
def warm_kernels():
    """Compile (or load from numba's cache) the kernels once, outside any one test's time."""
    img = horizon_image(CAMERA, Attitude(0, 0, 0), seed=1)
    make_detector("robust").run(img, FrameInput(CAL, 0.0, 1.0, 1.0))
    make_detector("robust").run(img.astype(np.float32) / 65535.0, FrameInput(CAL))


# -- cell_features --------------------------------------------------------------------------------
def ref_cell_features(img, us, vs, half, stride, scale):
    """Mean and mean absolute deviation of the strided (2 half + 1)^2 samples, indices clipped."""
    h, w = img.shape
    offs = np.arange(-half, half + 1) * stride
    out = np.empty((len(us), 2))
    for c, (u, v) in enumerate(zip(us, vs, strict=True)):
        patch = img[np.ix_(np.clip(v + offs, 0, h - 1), np.clip(u + offs, 0, w - 1))].astype(float)
        m = patch.mean()
        out[c] = m / scale, np.abs(patch - m).mean() / scale
    return out


def test_cell_features_by_hand_at_a_corner():
    img = np.arange(25, dtype=np.float32).reshape(5, 5)
    # Rows and columns clip(-2, 0, 2) = (0, 0, 2): samples 0 0 2 / 0 0 2 / 10 10 12, mean 4.
    f = cell_features(img, np.array([0]), np.array([0]), 1, 2, 2.0)
    assert f[0] == pytest.approx([4.0 / 2.0, 40.0 / 9.0 / 2.0], rel=1e-12)


@pytest.mark.parametrize("dtype", [np.uint16, np.float32])
@pytest.mark.parametrize(("half", "stride"), [(1, 1), (1, 3), (2, 2)])
def test_cell_features_match_numpy(dtype, half, stride):
    gen = np.random.default_rng(7)
    h, w = 23, 31
    if dtype == np.uint16:
        img, scale = gen.integers(0, 65536, (h, w)).astype(np.uint16), 65535.0
    else:
        img, scale = gen.uniform(0.0, 1.0, (h, w)).astype(np.float32), 1.0
    # Centres everywhere, the four borders and corners among them (their samples clip).
    us = np.concatenate([gen.integers(0, w, 40), [0, w - 1, 0, w - 1, 1]]).astype(np.int64)
    vs = np.concatenate([gen.integers(0, h, 40), [0, 0, h - 1, h - 1, h - 2]]).astype(np.int64)
    got = cell_features(img, us, vs, half, stride, scale)
    np.testing.assert_allclose(got, ref_cell_features(img, us, vs, half, stride, scale), rtol=1e-12, atol=1e-15)
    assert got[:, 1].min() >= 0.0 and got[:, 1].max() > 0.0


# -- split_scores ---------------------------------------------------------------------------------
def ref_region_log_var(x, y, f, t, var_floor, plane, ridge):
    """log var of the brightness about its fitted plane (or its mean) + log var of the texture.

    The plane ``a + b x + c y`` minimises ``sum (f - a - b x - c y)^2 + ridge n (b^2 + c^2)`` and
    its "variance" is that minimum over n (the residuals with the slopes' penalty). With no ridge a
    region whose cells cannot fix a plane (fewer than three, or on a line) keeps its mean.
    """
    n = len(f)
    rss = float(np.sum((f - f.mean()) ** 2))
    if plane:
        a = np.column_stack([np.ones(n), x, y])
        if ridge == 0.0:
            beta, _, rank, _ = np.linalg.lstsq(a, f, rcond=None)
            if rank == 3:
                rss = float(np.sum((f - a @ beta) ** 2))
        else:
            pen = ridge * n * np.diag([0.0, 1.0, 1.0])
            beta = np.linalg.solve(a.T @ a + pen, a.T @ f)
            rss = float(np.sum((f - a @ beta) ** 2) + beta @ pen @ beta)
    var_t = float(np.mean((t - t.mean()) ** 2))
    return math.log(max(rss / n, var_floor)) + math.log(max(var_t, var_floor))


def ref_split_scores(xs, ys, feats, thetas, d_lo, d_step, n_bins, var_floor, min_cells, sky_plane, ground_plane, ridge):
    """Brute force: every angle and split, the cells assigned, each region fitted afresh."""
    n = len(xs)
    f, t = feats[:, 0], feats[:, 1]
    ll_one = -0.5 * n * ref_region_log_var(xs, ys, f, t, var_floor, sky_plane, ridge)
    scores = np.full((len(thetas), n_bins + 1), ll_one)
    contrast = np.zeros_like(scores)
    two = np.zeros(scores.shape, bool)
    for r, th in enumerate(thetas):
        bins = np.clip(np.floor((np.sin(th) * xs + np.cos(th) * ys - d_lo) / d_step), 0, n_bins - 1)
        for b in range(n_bins + 1):
            s = bins < b  # the sky: the cells before the split's boundary
            g = ~s
            ns, ng = int(s.sum()), int(g.sum())
            if ns < min_cells or ng < min_cells:
                continue
            lv_s = ref_region_log_var(xs[s], ys[s], f[s], t[s], var_floor, sky_plane, ridge)
            lv_g = ref_region_log_var(xs[g], ys[g], f[g], t[g], var_floor, ground_plane, ridge)
            scores[r, b] = -0.5 * (ns * lv_s + ng * lv_g)
            contrast[r, b] = f[s].mean() - f[g].mean()
            two[r, b] = True
    return scores, contrast, two, ll_one


def planted_cells(seed, n=30, exact_sky=False, flat_texture=False):
    """``n`` cells over the image, a sky with a gradient above the line ``y = 0.1 - 0.2 x``
    (roll about -11 deg) and a darker, textured ground below it."""
    gen = np.random.default_rng(seed)
    xs, ys = gen.uniform(-0.6, 0.6, n), gen.uniform(-0.45, 0.45, n)
    sky = ys + 0.2 * xs < 0.1
    f = np.where(sky, 0.8 - 0.3 * ys + 0.1 * xs, 0.45 + 0.2 * ys)
    if not exact_sky:
        f = f + gen.normal(0.0, 0.03, n)
    else:
        f = f + np.where(sky, 0.0, gen.normal(0.0, 0.03, n))
    t = np.full(n, 0.02) if flat_texture else np.where(sky, 0.005, 0.04) + gen.uniform(0.0, 0.01, n)
    return xs, ys, np.column_stack([f, t])


SPLIT_CASES = [
    # sky_plane, ground_plane, ridge, min_cells, var_floor
    (True, False, 0.0, 3, 1e-4),
    (True, True, 0.05, 3, 1e-4),
    (False, False, 0.0, 1, 1e-4),
    (False, True, 0.5, 5, 1e-3),
    (True, True, 0.0, 1, 1e-6),  # one- and two-cell regions: no plane, their mean
    (True, False, 0.05, 1, 1e-5),  # one-cell regions with a ridge: a plane all the same
]


@pytest.mark.parametrize("case", SPLIT_CASES, ids=lambda c: "sky{:d}-ground{:d}-ridge{:g}-min{}-floor{:g}".format(*c))
@pytest.mark.parametrize(
    "cells", [(0, False, False), (1, True, False), (2, False, True)], ids=["noisy", "exact-sky", "flat-texture"]
)
def test_split_scores_match_brute_force(case, cells):
    sky_plane, ground_plane, ridge, min_cells, var_floor = case
    seed, exact_sky, flat_texture = cells
    xs, ys, feats = planted_cells(seed, exact_sky=exact_sky, flat_texture=flat_texture)
    # Bins over [-0.5, 0.5): the cells beyond (|projection| up to 0.75) fall into the end bins.
    args = (xs, ys, feats, np.array([-0.35, -0.2, 0.0, 0.3]), -0.5, 0.1, 10, var_floor, min_cells,
            sky_plane, ground_plane, ridge)  # fmt: skip
    scores, contrast, two, ll_one = split_scores(*args)
    ref_scores, ref_contrast, ref_two, ref_one = ref_split_scores(*args)
    np.testing.assert_array_equal(two, ref_two)
    assert ll_one == pytest.approx(ref_one, rel=1e-9)
    np.testing.assert_allclose(scores, ref_scores, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(contrast, ref_contrast, rtol=1e-9, atol=1e-12)
    # The case is not trivial: some splits are one-region, others are not.
    assert (ref_contrast != 0).any() and (ref_scores == ref_one).any()


def test_split_scores_best_split_is_the_planted_one_and_its_contrast_signed():
    xs, ys, feats = planted_cells(0, n=60)
    planted_sky = ys + 0.2 * xs < 0.1
    thetas = np.radians(np.arange(-30.0, 31.0, 2.0))
    d_lo, d_step, n_bins = -0.8, 0.02, 80
    for inverted in (False, True):
        fe = np.column_stack([1.0 - feats[:, 0], feats[:, 1]]) if inverted else feats
        scores, contrast, _, ll_one = split_scores(xs, ys, fe, thetas, d_lo, d_step, n_bins, 1e-4, 3, True, False, 0.05)
        r, b = np.unravel_index(int(np.argmax(scores)), scores.shape)
        sky = np.sin(thetas[r]) * xs + np.cos(thetas[r]) * ys < d_lo + b * d_step
        np.testing.assert_array_equal(sky, planted_sky)
        assert scores[r, b] > ll_one
        assert (contrast[r, b] < -0.2) if inverted else (contrast[r, b] > 0.2)


# -- edge_profiles --------------------------------------------------------------------------------
def step_image(h, w, edges, levels):
    """Rows of ``levels[0]`` above ``edges[0]`` (a row coordinate), then ``levels[1]`` to
    ``edges[1]``, ...: each pixel the area-weighted mix of the levels it covers."""
    v = np.arange(h, dtype=float)[:, None]
    col = np.full((h, 1), float(levels[0]))
    for e, lo, hi in zip(edges, levels[:-1], levels[1:], strict=True):
        wgt = np.clip(v + 0.5 - e, 0.0, 1.0)  # the share of the pixel [v - 1/2, v + 1/2] below e
        col = col + wgt * (hi - lo)
    return np.repeat(col, w, axis=1).astype(np.float32)


def profiles(img, base_u, base_v, n, half_window, side_px=3, sign=1.0, first_share=0.35, camera=None):
    c = camera or Camera.from_fov(img.shape[1], img.shape[0], 60.0)
    return edge_profiles(
        img, c.fx, c.fy, c.cx, c.cy, c.k1, c.k2, c.has_distortion,
        np.asarray(base_u, float), np.asarray(base_v, float), float(n[0]), float(n[1]),
        half_window, side_px, sign, first_share,
    )  # fmt: skip


@pytest.mark.parametrize("edge", [30.0, 30.3, 30.5, 31.8, 27.2])
@pytest.mark.parametrize("inverted", [False, True])
def test_edge_profiles_find_a_step(edge, inverted):
    levels = (0.3, 0.8) if inverted else (0.8, 0.3)
    img = step_image(60, 80, [edge], levels)
    base_u = np.array([0.0, 10.5, 40.0, 79.0])  # the image's first and last columns among them
    pos, strength = profiles(img, base_u, np.full(4, 30.0), (0.0, 1.0), 8, sign=-1.0 if inverted else 1.0)
    np.testing.assert_allclose(pos, edge - 30.0, atol=0.2)
    assert np.all(strength > 0.8 * 0.5) and np.all(strength <= 0.5 + 1e-6)


def test_edge_profiles_along_a_slanted_normal():
    # The same step seen along a normal at 30 deg to the columns: the step lies 2.4 / cos(30 deg)
    # along it.
    img = step_image(60, 80, [32.4], (0.8, 0.3))
    n = (math.sin(math.radians(30.0)), math.cos(math.radians(30.0)))
    pos, _ = profiles(img, [20.0, 40.0, 55.0], [30.0, 30.0, 30.0], n, 8)
    np.testing.assert_allclose(pos, 2.4 / n[1], atol=0.2)


def test_edge_profiles_wrong_sign_finds_no_step():
    img = step_image(60, 80, [30.3], (0.8, 0.3))
    _, strength = profiles(img, [40.0], [30.0], (0.0, 1.0), 8, sign=-1.0)
    assert strength[0] <= 1e-6  # a darker sky is not there: no positive step


def test_edge_profiles_nan_where_the_profile_leaves_the_image():
    img = step_image(60, 80, [30.3], (0.8, 0.3))
    # From v = 30, a half window of 29 reaches rows 1 .. 59 (the last row, h - 1, is inside), 30
    # reaches row 0 and row 60 (outside); left of column 0 is outside, column 79 is not.
    pos, strength = profiles(img, [40.0, 40.0, -0.1, 79.0, 79.1], [30.0] * 5, (0.0, 1.0), 29)
    assert np.isfinite(pos[[0, 1, 3]]).all() and np.isnan(pos[[2, 4]]).all()
    assert np.isnan(strength[[2, 4]]).all()
    pos, _ = profiles(img, [40.0], [30.0], (0.0, 1.0), 30)
    assert np.isnan(pos[0])
    pos, _ = profiles(img, [40.0], [29.0], (0.0, 1.0), 29)  # rows 0 .. 58
    assert np.isfinite(pos[0])


@pytest.mark.parametrize("inverted", [False, True])
def test_edge_profiles_take_the_first_step_from_the_sky(inverted):
    # Sky 0.9, a hazy band of 0.7 from row 26.3, the ground 0.2 from row 36.3: steps of 0.2 (the
    # skyline) and 0.5; the weaker one is 0.4 of the stronger.
    levels = np.array([0.9, 0.7, 0.2])
    img = step_image(70, 40, [26.3, 36.3], 1.0 - levels if inverted else levels)
    sign = -1.0 if inverted else 1.0
    pos, strength = profiles(img, [20.0], [31.0], (0.0, 1.0), 12, sign=sign, first_share=0.35)
    # (A box of side_px samples either side sees a fractional edge's mixed pixel: the step is a
    # little below the full contrast.)
    assert pos[0] == pytest.approx(26.3 - 31.0, abs=0.2) and strength[0] == pytest.approx(0.2, rel=0.1)
    pos, strength = profiles(img, [20.0], [31.0], (0.0, 1.0), 12, sign=sign, first_share=0.45)
    assert pos[0] == pytest.approx(36.3 - 31.0, abs=0.2) and strength[0] == pytest.approx(0.5, rel=0.1)


def test_edge_profiles_through_the_distortion():
    # An analytic image of the distorting camera: its horizon is straight in ideal pixels; base
    # points 3.3 px on the ground side of it, end to end, find the step 3.3 px back to the sky.
    att = Attitude(0, -10.0, 10.0)
    img = horizon_image(CAMERA, att, seed=3, noise=0.0).astype(np.float32) / 65535.0
    prior = line_prior(CAMERA, flat_horizon_line(camera_down(att, Mount())))
    n, (e0, e1) = prior.pixel_line.normal, prior.endpoints
    base = e0 + np.linspace(0.05, 0.95, 9)[:, None] * (e1 - e0) + 3.3 * n[None, :]
    pos, _ = profiles(img, base[:, 0], base[:, 1], n, 10, camera=CAMERA)
    np.testing.assert_allclose(pos, -3.3, atol=0.2)
    # Read as if there were no distortion, the same profiles miss the curved edge.
    plain = Camera(CAMERA.width, CAMERA.height, CAMERA.fx, CAMERA.fy, CAMERA.cx, CAMERA.cy)
    pos_plain, _ = profiles(img, base[:, 0], base[:, 1], n, 10, camera=plain)
    assert np.nanmax(np.abs(pos_plain + 3.3)) > 1.0


# -- fit_line_tukey -------------------------------------------------------------------------------
def weighted_tls(pu, pv, w):
    """Weighted total least squares: the weighted centroid and the normal of the least scatter."""
    c = np.array([np.average(pu, weights=w), np.average(pv, weights=w)])
    d = np.column_stack([pu, pv]) - c
    _, vecs = np.linalg.eigh((d * w[:, None]).T @ d)
    return c, vecs[:, 0]


@pytest.mark.parametrize("angle_deg", [0.0, 17.0, -40.0, 86.0])
@pytest.mark.parametrize("noise", [0.0, 0.1])
def test_fit_line_tukey_ignores_gross_outliers(angle_deg, noise):
    gen = np.random.default_rng(11)
    a = math.radians(angle_deg)
    n = np.array([math.sin(a), math.cos(a)])  # to the ground, as the detector's normals
    p0 = np.array([80.0, 60.0])
    t = np.linspace(-70.0, 70.0, 41)
    pts = p0 + t[:, None] * np.array([n[1], -n[0]]) + gen.normal(0.0, noise, t.size)[:, None] * n
    outliers = np.array([3, 9, 20, 28, 35])
    pts[outliers] += np.array([25.0, 40.0, -30.0, 33.0, 60.0])[:, None] * n  # trees, field edges
    w = gen.uniform(0.5, 1.5, t.size)
    inl = np.setdiff1d(np.arange(t.size), outliers)

    cu, cv, nu, nv = fit_line_tukey(pts[:, 0], pts[:, 1], w, n[0], n[1], 1.0, 4)
    got_n, got_c = np.array([nu, nv]), np.array([cu, cv])
    ref_c, ref_n = weighted_tls(pts[inl, 0], pts[inl, 1], w[inl])
    ref_n = ref_n if ref_n @ n > 0 else -ref_n
    tol = 1e-9 if noise == 0.0 else 1e-3
    assert np.hypot(nu, nv) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(got_n, ref_n, atol=tol)
    assert got_n @ got_c == pytest.approx(ref_n @ ref_c, abs=tol * 100)  # the offset, px
    if noise == 0.0:
        np.testing.assert_allclose(got_n, n, atol=1e-9)
        assert abs((got_c - p0) @ n) < 1e-7
    # What the outliers do to a plain fit, so that the comparison above means something.
    all_c, all_n = weighted_tls(pts[:, 0], pts[:, 1], w)
    assert abs((all_c - p0) @ n) > 1.0 or abs(abs(all_n @ n) - 1.0) > 1e-3


def test_fit_line_tukey_orients_the_normal_like_the_given_one():
    pu = np.linspace(0.0, 100.0, 20)
    pv = 40.0 + 0.3 * pu
    w = np.ones(20)
    n = np.array([-0.3, 1.0]) / math.hypot(0.3, 1.0)
    for s in (1.0, -1.0):
        cu, cv, nu, nv = fit_line_tukey(pu, pv, w, s * n[0], s * n[1], 1.0, 3)
        np.testing.assert_allclose([nu, nv], s * n, atol=1e-12)
        assert (cu, cv) == pytest.approx((50.0, 55.0), abs=1e-9)


# -- the detector end to end ----------------------------------------------------------------------
def truth_of(att: Attitude) -> HorizonLine:
    return flat_horizon_line(camera_down(att, Mount()))


def check_valid(det) -> None:
    assert det.valid
    assert 0.0 <= det.score <= 1.0
    assert det.polyline_px, "a valid detection carries its distorted curve"


ATTITUDES = [Attitude(0, 3.0, 10.0), Attitude(0, -4.0, -25.0), Attitude(0, 8.0, 30.0), Attitude(0, -12.0, 5.0)]


@pytest.mark.parametrize("att", ATTITUDES, ids=lambda a: f"p{a.pitch_deg:g}r{a.roll_deg:g}")
@pytest.mark.parametrize("off", [(3.0, -3.0), (-3.0, 4.0)], ids=["off+-", "off-+"])
@pytest.mark.parametrize("inverted", [False, True], ids=["sky-brighter", "ground-brighter"])
def test_recovers_the_horizon_from_an_ahrs_prior_off_by_degrees(att, off, inverted):
    img = horizon_image(CAMERA, att, seed=2)
    if inverted:  # nothing may assume that the sky is the brighter
        img = 1.0 - img.astype(np.float32) / 65535.0
    truth = truth_of(att)
    frame = FrameInput(CAL, 0.0, att.pitch_deg + off[0], att.roll_deg + off[1])
    det = make_detector("robust").run(img, frame)
    check_valid(det)
    assert abs(wrap_deg(det.roll_deg - truth.roll_deg)) <= 0.5
    assert abs(det.pitch_deg - truth.pitch_deg) <= 0.5
    assert det.extra["sky_brighter"] is (not inverted)
    prior = truth_of(Attitude(0.0, frame.ahrs_pitch_deg, frame.ahrs_roll_deg))
    assert abs(prior.pitch_deg - truth.pitch_deg) > 2.0  # the prior really was off


@pytest.mark.parametrize("att", ATTITUDES[:2], ids=lambda a: f"p{a.pitch_deg:g}r{a.roll_deg:g}")
def test_without_ahrs_a_clean_horizon_is_still_found(att):
    img = horizon_image(CAMERA, att, seed=4)
    truth = truth_of(att)
    det = make_detector("robust").run(img, FrameInput(CAL))  # every angle NaN: no prior
    check_valid(det)
    assert abs(wrap_deg(det.roll_deg - truth.roll_deg)) <= 0.5
    assert abs(det.pitch_deg - truth.pitch_deg) <= 0.5


@pytest.mark.parametrize("pitch_deg", [60.0, -60.0, 35.0], ids=["sky-only", "ground-only", "sky-only-35"])
@pytest.mark.parametrize("inverted", [False, True])
def test_no_horizon_in_view_is_not_valid(pitch_deg, inverted):
    att = Attitude(0, pitch_deg, 0.0)
    img = horizon_image(CAMERA, att, seed=5)
    if inverted:
        img = 1.0 - img.astype(np.float32) / 65535.0
    det = make_detector("robust").run(img, FrameInput(CAL, 0.0, pitch_deg + 3.0, 2.0))
    assert not det.valid
    assert 0.0 <= det.score <= 1.0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_uniform_noise_does_not_break_it(seed):
    img = np.random.default_rng(seed).integers(0, 65536, (CAMERA.height, CAMERA.width)).astype(np.uint16)
    det = make_detector("robust").run(img, FrameInput(CAL, 0.0, 2.0, 3.0))
    assert 0.0 <= det.score <= 1.0
    if det.valid:
        assert math.isfinite(det.roll_deg) and math.isfinite(det.pitch_deg)


def test_a_constant_image_gets_the_same_answer_at_any_level():
    frame = FrameInput(CAL, 0.0, 2.0, 3.0)
    det = make_detector("robust")
    answers = {fill: det.run(np.full((CAMERA.height, CAMERA.width), fill, np.uint16), frame).valid
               for fill in (0, 1, 30000, 65535)}  # fmt: skip
    assert len(set(answers.values())) == 1, answers


def test_a_confident_clear_horizon_beats_noise():
    clear = make_detector("robust").run(
        horizon_image(CAMERA, Attitude(0, 2.0, 6.0), seed=6), FrameInput(CAL, 0.0, 4.0, 4.0)
    )
    img = np.random.default_rng(3).integers(0, 65536, (CAMERA.height, CAMERA.width)).astype(np.uint16)
    noise = make_detector("robust").run(img, FrameInput(CAL, 0.0, 4.0, 4.0))
    check_valid(clear)
    assert clear.score > 0.5 and (not noise.valid or noise.score < clear.score - 0.3)


def test_wrong_image_size_is_not_valid():
    det = make_detector("robust").run(np.zeros((10, 10), np.uint16), FrameInput(CAL, 0.0, 0.0, 0.0))
    assert not det.valid


def test_the_registry_builds_it_and_it_gives_a_confidence():
    det = make_detector("robust", ["cells=32", "sky_plane=false"])
    assert isinstance(det, Robust) and isinstance(det, Detector)
    assert Robust.confidence is True and Robust.name == "robust"
    assert det.params.cells == 32 and det.params.sky_plane is False


@pytest.mark.parametrize(
    ("pairs", "field"),
    [(["cells=2"], "cells"), (["roll_sigma_deg=0"], "roll_sigma_deg"), (["min_share=0.5"], "min_share"),
     (["window=-1"], "window"), (["colour=red"], "colour")],
)  # fmt: skip
def test_bad_parameters_are_refused_with_the_field_named(pairs, field):
    with pytest.raises(HorizonBenchError, match=rf"detector robust: {field} = "):
        make_detector("robust", pairs)


def test_an_image_that_contradicts_itself_falls_back_on_the_prior():
    # Pure noise: no edge follows any split, so the answer is the prior's own line, marked so.
    frame = FrameInput(CAL, 0.0, 4.0, 4.0)
    img = np.random.default_rng(5).integers(0, 65536, (CAMERA.height, CAMERA.width)).astype(np.uint16)
    det = make_detector("robust", {"min_agree": 0.9}).run(img, frame)
    prior = flat_horizon_line(camera_down(Attitude(0.0, 4.0, 4.0), CAL.mount))
    assert det.valid and det.extra["columns"]["fallback"]
    assert (det.line.nx, det.line.ny, det.line.d) == pytest.approx((prior.nx, prior.ny, prior.d), abs=1e-12)
    # A clear horizon's edge agrees with its line: no fallback, and the line is not the prior's.
    clear = make_detector("robust", {"min_agree": 0.5}).run(horizon_image(CAMERA, Attitude(0, 2.0, 6.0), seed=6), frame)
    assert clear.valid and not clear.extra["columns"]["fallback"]
    assert abs(clear.pitch_deg - prior.pitch_deg) > 1.0


def test_a_featureless_frame_keeps_the_prior_in_view_and_says_no_horizon_out_of_view():
    # A blank frame cannot deny a horizon the AHRS puts in view: the prior's line, flagged, with
    # a low confidence; with the prior's line out of the frame the answer is "no horizon".
    img = np.full((CAMERA.height, CAMERA.width), 30000, np.uint16)
    inside = make_detector("robust").run(img, FrameInput(CAL, 0.0, 2.0, 3.0))
    prior = flat_horizon_line(camera_down(Attitude(0.0, 2.0, 3.0), CAL.mount))
    assert inside.valid and inside.extra["columns"]["fallback"] and inside.score < 0.5
    assert (inside.line.nx, inside.line.ny, inside.line.d) == pytest.approx((prior.nx, prior.ny, prior.d), abs=1e-12)
    assert not make_detector("robust").run(img, FrameInput(CAL, 0.0, 60.0, 3.0)).valid
