"""A simulated AHRS prior over labelled footage: its errors against the tier's own parameters, its
determinism, what sequence.json records, the refusals, and a prior-based detector scored on it."""

import json
import math

import numpy as np
import pandas as pd
import pytest
from horizon_bench.benchmark.importers.common import ImportInputError
from horizon_bench.benchmark.importers.hlw import import_hlw
from horizon_bench.benchmark.importers.horizon_uav import import_horizon_uav
from horizon_bench.benchmark.importers.simulated_ahrs import (
    PRIOR_COLUMNS,
    SimulatedAhrs,
    clip_of_name,
    from_options,
    prior_source,
    simulate_prior,
)
from horizon_bench.benchmark.scoring import score_one
from horizon_bench.core.errors import InvalidParameterError
from horizon_bench.detector.base import make_detector
from horizon_bench.detector.runner import run_on_sequence
from horizon_bench.scenes import ahrs_model
from horizon_bench.scenes.attitude import Attitude, Mount, camera_down
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import attitude_from_line, flat_horizon_line
from horizon_bench.scenes.sequence import read_sequence
from horizon_bench.scenes.spec import AhrsSpec

from tests.benchmark.importers.test_flight import recording, refused  # noqa: F401  (recording: a fixture)
from tests.benchmark.importers.test_horizon_uav import write_set
from tests.benchmark.importers.test_public_datasets import hlw_root, kitti_root, smd_files  # noqa: F401  (fixtures)

# KITTI-horizon's pickles hold numpy matrices, as the dataset's own processing script writes them.
pytestmark = pytest.mark.filterwarnings("ignore:the matrix subclass:PendingDeprecationWarning")
CLIPS = 600
RAMP_DPS = 20.0  # the airframe rolls at this rate within each clip


def synthetic_frames(cal: Calibration, misalignment) -> tuple[pd.DataFrame, np.ndarray]:
    """CLIPS clips of two labelled frames (t = 0 and 1 s) whose labels are what a camera on the
    true (misaligned) mount sees at the airframe attitude returned beside them (pitch, roll deg)."""
    gen = np.random.default_rng(5)
    pitch = np.repeat(gen.uniform(-8, 8, CLIPS), 2)
    roll = np.repeat(gen.uniform(-10, 10, CLIPS), 2) + np.tile([0.0, RAMP_DPS], CLIPS)
    mount = ahrs_model.true_mount(cal.mount, misalignment)
    lines = [flat_horizon_line(camera_down(Attitude(0.0, p, r), mount)) for p, r in zip(pitch, roll, strict=True)]
    gt = np.array([(ln.nx, ln.ny, ln.d) for ln in lines])
    label_pitch, label_roll = attitude_from_line(*gt.T, cal.mount.body_from_camera())  # as the importers write it
    frames = pd.DataFrame({
        "frame": np.arange(2 * CLIPS), "camera": "cam0", "t_s": np.tile([0.0, 1.0], CLIPS), "labelled": True,
        "gt_nx": gt[:, 0], "gt_ny": gt[:, 1], "gt_d": gt[:, 2],
        "yaw_deg": 0.0, "pitch_deg": label_pitch, "roll_deg": label_roll,
        "ahrs_yaw_deg": math.nan, "ahrs_pitch_deg": math.nan, "ahrs_roll_deg": math.nan,
    })  # fmt: skip
    return frames, np.stack([np.zeros_like(pitch), pitch, roll], -1)


@pytest.mark.parametrize("tier", ["paper-like", "good"])
def test_the_priors_errors_follow_the_tier(tier):
    cal = Calibration(Camera.from_fov(160, 120, 60.0), Mount(yaw_deg=20.0, pitch_deg=-5.0))
    spec = ahrs_model.resolve(AhrsSpec(tier=tier))
    frames, body = synthetic_frames(cal, spec.misalignment)
    clips = [f"clip-{k // 2}" for k in range(len(frames))]
    prior = simulate_prior(frames, {"cam0": cal}, SimulatedAhrs(tier, seed=3), clips)
    err = prior[["ahrs_yaw_deg", "ahrs_pitch_deg", "ahrs_roll_deg"]].to_numpy() - body
    # The misalignment is in the label, not in the error: the prior is the airframe's attitude plus
    # bias, drift and noise; independent clips give independent drift, so over the clips the error
    # of an axis has the bias as its mean and sqrt(drift^2 + noise^2) as its spread.
    for k, axis in enumerate(("yaw", "pitch", "roll")):
        a = getattr(spec, axis)
        sigma = math.hypot(a.drift_sigma_deg, a.noise_deg)
        first = err[0::2, k]
        assert abs(first.mean() - a.bias_deg) < 5 * sigma / math.sqrt(CLIPS), (axis, first.mean())
        assert abs(first.std() - sigma) < 5 * sigma / math.sqrt(2 * CLIPS), (axis, first.std())
    # Latency: a second later the prior reads the roll latency_s earlier, so it lags the ramp.
    lag = err[1::2, 2].mean() - spec.roll.bias_deg
    roll_sigma = math.hypot(spec.roll.drift_sigma_deg, spec.roll.noise_deg)
    assert lag == pytest.approx(-RAMP_DPS * spec.latency_s, abs=5 * roll_sigma / math.sqrt(CLIPS))
    # An unlabelled frame reads the clip's labels' attitude (here held from t = 1 s back to 0 s),
    # with the same draws: the prior moves by the label's change and nothing else.
    few, few_clips = frames.iloc[:4].copy(), clips[:4]
    few.loc[0, "labelled"] = False
    again = simulate_prior(few, {"cam0": cal}, SimulatedAhrs(tier, seed=3), few_clips)
    moved = again.ahrs_roll_deg.to_numpy() - prior.ahrs_roll_deg.to_numpy()[:4]
    np.testing.assert_allclose(moved, [RAMP_DPS, RAMP_DPS * spec.latency_s, 0.0, 0.0], atol=1e-9)
    few.loc[1, "labelled"] = False
    with pytest.raises(ImportInputError, match=r"1 clip.*'clip-0'"):
        simulate_prior(few, {"cam0": cal}, SimulatedAhrs(tier, seed=3), few_clips)


def test_same_seed_same_bytes_another_seed_another_prior_and_sequence_json_says_simulated(tmp_path):
    root = write_set(tmp_path / "set")
    runs = {}
    for label, sim in (("a", SimulatedAhrs("typical", 7)), ("b", SimulatedAhrs("typical", 7)),
                       ("c", SimulatedAhrs("typical", 8)), ("none", None)):  # fmt: skip
        runs[label] = import_horizon_uav(root, tmp_path / label, simulated=sim)
    parquet = {k: (p / "frames.parquet").read_bytes() for k, p in runs.items()}
    assert parquet["a"] == parquet["b"] and parquet["a"] != parquet["c"]
    seq, plain = read_sequence(runs["a"]), read_sequence(runs["none"])
    assert seq.meta["spec"]["ahrs"] == {"tier": "typical", "simulated": True, "seed": 7, "model": "output", "clips": 2}
    assert json.loads((runs["none"] / "sequence.json").read_text())["spec"]["ahrs"] == {"tier": "none"}
    assert prior_source(seq.meta) == "simulated (typical)" and prior_source(plain.meta) == "none"
    assert plain.frames[["ahrs_pitch_deg", "ahrs_roll_deg"]].isna().all().all()
    f = seq.frames
    assert f[["ahrs_yaw_deg", "ahrs_pitch_deg", "ahrs_roll_deg"]].notna().all().all()
    # Only the prior differs from the import without it.
    same = [c for c in plain.frames.columns if not c.startswith("ahrs_")]
    pd.testing.assert_frame_equal(f[same], plain.frames[same])
    assert np.all(np.abs(f.ahrs_roll_deg - f.roll_deg) < 5.0)
    # clip-a_0 and clip-a_10 are one clip: they share the drift, clip-b_0 draws its own.
    assert [clip_of_name(n) for n in ("clip-a_0", "clip-a_10", "clip-b_0", "plain", "x_y")] == [
        "clip-a", "clip-a", "clip-b", "plain", "x_y"]  # fmt: skip


def test_a_prior_based_detector_runs_and_scores_on_the_simulated_prior(hlw_root, tmp_path):  # noqa: F811
    out = import_hlw(hlw_root, tmp_path / "hlw", split=None, simulated=SimulatedAhrs("paper-like"))
    seq = read_sequence(out)
    for name in ("ahrs-only", "gradient-sampling"):
        run_on_sequence(seq, make_detector(name), name)
    prior, search = score_one(seq, "ahrs-only"), score_one(seq, "gradient-sampling")
    f = seq.frames
    # The prior-only answer errs by the prior's error (bias about 4.8 deg roll, -6.9 deg pitch, drift).
    roll_err = float(np.abs(f.ahrs_roll_deg - f.roll_deg).mean())
    assert 2.0 < roll_err < 8.0
    assert prior["valid_frames"] == search["valid_frames"] == len(f) == 3
    assert search["roll_mae_deg"] < prior["roll_mae_deg"]


def test_bad_tier_seed_and_a_measured_log_are_refused(capsys, recording, tmp_path):  # noqa: F811
    with pytest.raises(InvalidParameterError, match=r"--simulated-ahrs.*good, typical, poor, paper-like"):
        SimulatedAhrs("great")
    with pytest.raises(InvalidParameterError, match="--seed"):
        from_options(None, 3)
    with pytest.raises(InvalidParameterError, match="--seed"):
        SimulatedAhrs("good", -1)
    assert from_options(None, None) is None and from_options("good", None) == SimulatedAhrs("good", 0)
    out = tmp_path / "seq"
    base = ["import", "flight", "--video", recording["video"], "--calib", recording["calib"], "--out", out]
    refused(capsys, [*base, "--labels", recording["labels"], "--simulated-ahrs", "okay"], out, "--simulated-ahrs",
            "paper-like")  # fmt: skip
    refused(capsys, [*base, "--ahrs", recording["ahrs"], "--simulated-ahrs", "good"], out, "measured AHRS log")
    refused(capsys, [*base, "--simulated-ahrs", "good"], out, "no frame has a label")
    with pytest.raises(ImportInputError, match="no frame has a label"):
        import_horizon_uav(write_set(tmp_path / "set", flags=dict.fromkeys(("clip-a_0.png", "clip-a_10.png",
                           "clip-b_0.png"), "false")), tmp_path / "u", simulated=SimulatedAhrs("good"))  # fmt: skip


def test_a_labelled_recording_without_a_log_gets_the_prior_on_its_labelled_frames(capsys, recording, tmp_path):  # noqa: F811
    from horizon_bench.benchmark.cli import run_cli

    out = tmp_path / "seq"
    args = ["import", "flight", "--video", recording["video"], "--calib", recording["calib"], "--labels",
            recording["labels"], "--simulated-ahrs", "good", "--seed", "4", "--out", out]  # fmt: skip
    assert run_cli([str(a) for a in args]) == 0
    assert "AHRS prior simulated (good, seed 4)" in capsys.readouterr().out
    seq = read_sequence(out)
    f = seq.frames
    assert seq.meta["spec"]["ahrs"]["seed"] == 4 and seq.meta["spec"]["source"]["ahrs_log"] is None
    assert f[["ahrs_yaw_deg", "ahrs_pitch_deg", "ahrs_roll_deg"]].notna().all().all() and (~f.labelled).any()
    # The good tier: every labelled frame's prior within a degree of its label's attitude.
    assert np.abs((f.ahrs_roll_deg - f.roll_deg)[f.labelled]).max() < 1.5


@pytest.mark.parametrize("dataset", ["smd", "kitti-horizon"])
def test_a_video_or_drive_is_one_clip_whose_frames_share_the_drift(dataset, request, capsys, tmp_path):
    from horizon_bench.benchmark.cli import run_cli

    out = tmp_path / "seq"
    if dataset == "smd":
        video, gt = request.getfixturevalue("smd_files")
        args = ["import", "smd", video, "--gt", gt]
    else:
        args = ["import", "kitti-horizon", request.getfixturevalue("kitti_root"), "--date", "2011_09_26", "--drive",
                "0011"]  # fmt: skip
    assert run_cli([str(a) for a in [*args, "--simulated-ahrs", "typical", "--seed", "2", "--out", out]]) == 0
    seq = read_sequence(out)
    assert seq.meta["spec"]["ahrs"]["clips"] == 1 and "simulated (typical" in capsys.readouterr().out
    f = seq.frames
    assert f[["ahrs_yaw_deg", "ahrs_pitch_deg", "ahrs_roll_deg"]].notna().all().all()
    spec = ahrs_model.resolve(AhrsSpec(tier="typical"))
    assert abs((f.ahrs_roll_deg - f.roll_deg).mean() - spec.roll.bias_deg) < 3 * spec.roll.drift_sigma_deg


def test_frames_of_one_clip_share_the_drift():
    """300 frames at 30 Hz of a level, still airframe in one clip: from frame to frame the error
    moves by the white noise alone (the drift's 30 s correlation time spans the whole 10 s)."""
    cal = Calibration(Camera.from_fov(160, 120, 60.0))
    spec = ahrs_model.resolve(AhrsSpec(tier="typical"))
    line = flat_horizon_line(camera_down(Attitude(0.0, 0.0, 0.0), ahrs_model.true_mount(cal.mount, spec.misalignment)))
    n = 300
    frames = pd.DataFrame({
        "frame": np.arange(n), "camera": "cam0", "t_s": np.arange(n) / 30.0, "labelled": True,
        "gt_nx": line.nx, "gt_ny": line.ny, "gt_d": line.d, "yaw_deg": 0.0, "pitch_deg": 0.0, "roll_deg": 0.0,
        "ahrs_yaw_deg": math.nan, "ahrs_pitch_deg": math.nan, "ahrs_roll_deg": math.nan,
    })  # fmt: skip
    one = simulate_prior(frames, {"cam0": cal}, SimulatedAhrs("typical", 1), ["clip"] * n)
    apart = simulate_prior(frames, {"cam0": cal}, SimulatedAhrs("typical", 1), [str(i) for i in range(n)])
    for column, axis in zip(PRIOR_COLUMNS, ("yaw", "pitch", "roll"), strict=True):
        a = getattr(spec, axis)
        assert np.diff(one[column].to_numpy()).std() == pytest.approx(math.sqrt(2) * a.noise_deg, rel=0.15), axis
        # Each frame its own clip: fresh drift every frame, steps of sqrt(2 (drift^2 + noise^2)).
        sigma = math.sqrt(2) * math.hypot(a.drift_sigma_deg, a.noise_deg)
        assert np.diff(apart[column].to_numpy()).std() == pytest.approx(sigma, rel=0.15), axis
