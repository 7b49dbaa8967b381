"""A small recording (a video, an AHRS log at another rate, a calibration, labels for some frames)
imported, detected and scored; the truth checked against the labels and the AHRS against the log."""

import csv
import json
import math
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
from horizon_bench.benchmark.cli import app, run_cli
from horizon_bench.benchmark.scoring import score_one
from horizon_bench.detector.base import make_detector
from horizon_bench.detector.runner import run_on_sequence
from horizon_bench.scenes.attitude import Attitude, Mount, camera_down
from horizon_bench.scenes.calibration import Calibration, save_calibration
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import flat_horizon_line, true_horizon
from horizon_bench.scenes.sequence import read_sequence
from horizon_bench.scenes.synthetic import horizon_image
from typer.testing import CliRunner

runner = CliRunner()
CAMERA = Camera(320, 240, 260.0, 260.0, 159.5, 119.5, k1=-0.12, k2=0.01)
MOUNT = Mount(yaw_deg=4.0, pitch_deg=-3.0, roll_deg=1.0)
FPS = 8.0
FRAMES = 24
OFFSET_S = 0.75  # log time of the first frame
LOG_HZ = 50.0
BIAS = (0.0, -1.5, 2.0)  # the AHRS's yaw, pitch and roll error, degrees
LABELLED = list(range(0, FRAMES, 3))


def true_attitude(t):
    """Yaw crossing 180 deg, a rolling bank, a slow pitch wave (degrees)."""
    t = np.asarray(t, float)
    return 170.0 + 6.0 * t, 3.0 + 2.0 * np.cos(0.7 * t), 12.0 * np.sin(0.9 * t)


def ahrs_attitude(t):
    yaw, pitch, roll = true_attitude(t)
    return yaw + BIAS[0], pitch + BIAS[1], roll + BIAS[2]


def label_points(att: Attitude) -> tuple[np.ndarray, np.ndarray]:
    """Two points on the distorted true horizon near the image's left and right edges."""
    pieces = true_horizon(CAMERA, camera_down(att, MOUNT)).polyline_px
    poly = max(pieces, key=len)
    poly = poly[np.argsort(poly[:, 0])]
    return poly[3], poly[-4]


def write_recording(root: Path) -> dict:
    root.mkdir(parents=True, exist_ok=True)
    video = root / "cam.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), FPS, (CAMERA.width, CAMERA.height))
    assert writer.isOpened()
    for k in range(FRAMES):
        yaw, pitch, roll = true_attitude(k / FPS + OFFSET_S)
        img16 = horizon_image(CAMERA, Attitude(float(yaw), float(pitch), float(roll)), MOUNT, seed=k)
        writer.write(cv2.cvtColor((img16 >> 8).astype(np.uint8), cv2.COLOR_GRAY2BGR))
    writer.release()
    t = np.arange(0.0, 5.0, 1.0 / LOG_HZ)
    yaw, pitch, roll = ahrs_attitude(t)
    log = pd.DataFrame({"time": t, "yaw_deg": (yaw + 180.0) % 360.0 - 180.0, "pitch_deg": pitch, "roll_deg": roll})
    log.to_csv(root / "ahrs.csv", index=False)
    save_calibration(Calibration(CAMERA, MOUNT), root / "cam.toml")
    with (root / "labels.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["image", "x1", "y1", "x2", "y2"])
        for k in LABELLED:
            yaw, pitch, roll = true_attitude(k / FPS + OFFSET_S)
            left, right = label_points(Attitude(float(yaw), float(pitch), float(roll)))
            w.writerow([k, *left.round(4), *right.round(4)])
    return {"video": video, "ahrs": root / "ahrs.csv", "calib": root / "cam.toml", "labels": root / "labels.csv"}


def import_args(files: dict, out: Path, offset: float = OFFSET_S) -> list[str]:
    return ["import", "flight", "--video", str(files["video"]), "--ahrs", str(files["ahrs"]),
            "--calib", str(files["calib"]), "--labels", str(files["labels"]),
            "--time-offset", str(offset), "--out", str(out)]  # fmt: skip


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    return write_recording(tmp_path_factory.mktemp("flight") / "raw")


@pytest.fixture(scope="module")
def imported(recording, tmp_path_factory):
    out = tmp_path_factory.mktemp("seq") / "myflight"
    result = runner.invoke(app, import_args(recording, out))
    assert result.exit_code == 0, result.output
    assert "24 frame(s)" in result.output
    return out


def test_ahrs_columns_are_the_log_at_the_frame_times(imported):
    f = read_sequence(imported).frames.sort_values("frame")
    assert len(f) == FRAMES
    t = np.arange(FRAMES) / FPS + OFFSET_S
    np.testing.assert_allclose(f.t_s, t, atol=1e-9)
    yaw, pitch, roll = ahrs_attitude(t)
    # The log is sampled at 50 Hz; between samples the attitude is interpolated on the rotation group.
    assert np.abs(((f.ahrs_yaw_deg - yaw) + 180.0) % 360.0 - 180.0).max() < 1e-3
    np.testing.assert_allclose(f.ahrs_pitch_deg, pitch, atol=1e-3)
    np.testing.assert_allclose(f.ahrs_roll_deg, roll, atol=1e-3)


def test_truth_columns_are_the_labelled_horizon(imported):
    seq = read_sequence(imported)
    assert seq.meta["truth"] == "hand-labelled"
    assert seq.meta["cameras"]["cam0"]["mount"] == MOUNT.to_dict()
    f = seq.frames.sort_values("frame").set_index("frame")
    assert list(f.index[f.visible]) == LABELLED
    assert f.loc[~f.visible, "gt_roll_deg"].isna().all()
    for k in LABELLED:
        yaw, pitch, roll = true_attitude(k / FPS + OFFSET_S)
        att = Attitude(float(yaw), float(pitch), float(roll))
        exact = flat_horizon_line(camera_down(att, MOUNT))
        row = f.loc[k]
        assert row.gt_roll_deg == pytest.approx(exact.roll_deg, abs=1e-3)
        assert row.gt_pitch_deg == pytest.approx(exact.pitch_deg, abs=1e-3)
        # The attitude that puts the flat-earth horizon on the label is the true one.
        assert row.pitch_deg == pytest.approx(att.pitch_deg, abs=1e-3)
        assert row.roll_deg == pytest.approx(att.roll_deg, abs=1e-3)


def test_labels_are_undistorted_through_the_calibration(imported, recording):
    """Each label point, undistorted, lies on the truth line; read without the lens model it does not."""
    f = read_sequence(imported).frames.set_index("frame")
    labels = pd.read_csv(recording["labels"])
    far = 0.0
    for lab in labels.itertuples():
        row = f.loc[lab.image]
        for u, v in ((lab.x1, lab.y1), (lab.x2, lab.y2)):
            x, y = CAMERA.pixel_to_undistorted(u, v)
            assert abs(row.gt_nx * x + row.gt_ny * y - row.gt_d) < 1e-6
            xd, yd = CAMERA.pixel_to_normalized(u, v)
            far = max(far, abs(row.gt_nx * xd + row.gt_ny * yd - row.gt_d))
    assert far > 1e-3


def test_detect_and_score_the_imported_recording(imported):
    seq = read_sequence(imported)
    for name in ("ahrs-only", "gradient-sampling"):
        run_on_sequence(seq, make_detector(name), name)
    prior = score_one(seq, "ahrs-only")
    search = score_one(seq, "gradient-sampling")
    assert prior["frames"] == len(LABELLED) and prior["valid_frames"] == len(LABELLED)
    # The truth attitude is the labelled one, so the prior's attitude error is the AHRS's bias.
    assert prior["att_roll_mae_deg"] == pytest.approx(abs(BIAS[2]), abs=0.01)
    assert prior["att_pitch_mae_deg"] == pytest.approx(abs(BIAS[1]), abs=0.01)
    assert search["valid_frames"] >= len(LABELLED) - 1
    assert search["roll_mae_deg"] < prior["roll_mae_deg"] / 2
    for s in (prior, search):
        assert 0.0 <= s["auc_hlw"] <= s["auc_hlw_published"] <= 1.0
        assert s["published"]["kitti_auc"] == s["auc_hlw_published"]
        block = s["unlabelled"]
        assert block["frames"] == FRAMES - len(LABELLED)
    agree = search["unlabelled"]["agreement"]["ahrs-only"]
    assert agree["frames"] > 0 and agree["roll_mad_deg"] > 0.5  # the search moved off the biased prior
    stored = json.loads((imported / "scores" / "gradient-sampling.json").read_text())
    assert stored["auc_hlw_published"] == search["auc_hlw_published"]


def test_without_labels_every_detector_runs_and_scoring_reports_what_it_can(recording, tmp_path):
    out = tmp_path / "nolabels"
    args = import_args(recording, out)
    i = args.index("--labels")
    del args[i : i + 2]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    seq = read_sequence(out)
    assert seq.meta["truth"] == "none" and not seq.frames.visible.any()
    for name in ("ahrs-only", "gradient-sampling"):
        run_on_sequence(seq, make_detector(name), name)
    s = score_one(seq, "gradient-sampling")
    assert s["frames"] == 0 and "published" not in s
    block = s["unlabelled"]
    assert block["frames"] == FRAMES and block["validity_rate"] > 0.9
    assert math.isfinite(block["roll_jitter_deg"]) and block["agreement"]["ahrs-only"]["frames"] > 0


def _fails(args):
    """Run the command line in this process; returns its exit status."""
    return run_cli([str(a) for a in args])


def test_a_log_that_does_not_cover_a_frame_is_one_clear_line(recording, tmp_path, capsys):
    out = tmp_path / "late"
    assert _fails(import_args(recording, out, offset=3.5)) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "covers 0.000 to 4.980 s" in err and "frame" in err and "--time-offset" in err
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".late")]


def test_an_unreadable_video_is_one_clear_line(recording, tmp_path, capsys):
    bad = tmp_path / "broken.avi"
    bad.write_text("not a video")
    args = import_args({**recording, "video": bad}, tmp_path / "out")
    assert _fails(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "cannot be read as a video" in err
    assert not (tmp_path / "out").exists()


def test_labels_naming_other_images_are_one_clear_line(recording, tmp_path, capsys):
    folder = tmp_path / "frames"
    folder.mkdir()
    for k in range(3):
        cv2.imwrite(str(folder / f"img{k}.png"), np.full((CAMERA.height, CAMERA.width), 100, np.uint8))
    labels = tmp_path / "labels.csv"
    labels.write_text("image,x1,y1,x2,y2\nimg0.png,10,100,300,110\nother.png,10,100,300,110\n")
    out = tmp_path / "seq"
    args = ["import", "flight", "--images", str(folder), "--frame-rate", "8", "--ahrs", str(recording["ahrs"]),
            "--calib", str(recording["calib"]), "--labels", str(labels), "--out", str(out)]  # fmt: skip
    assert _fails(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "'other.png'" in err and "image file names" in err
    assert not out.exists()


def test_ahrs_column_guesses_and_units(tmp_path):
    from horizon_bench.benchmark.importers.ahrs_log import AhrsColumns, read_ahrs_log
    from horizon_bench.benchmark.importers.common import ImportInputError

    t = np.arange(10) * 0.1
    pd.DataFrame({"timestamp_ms": t * 1000, "Heading": t, "Theta": t, "Phi": t}).to_csv(tmp_path / "a.csv", index=False)
    with pytest.raises(ImportInputError, match=r"degrees or radians.*--ahrs-units"):
        read_ahrs_log(tmp_path / "a.csv")
    log = read_ahrs_log(tmp_path / "a.csv", AhrsColumns(units="rad"))
    np.testing.assert_allclose(log.t_s, t)  # milliseconds from the column's name
    np.testing.assert_allclose(log.roll_rad, t)
    pd.DataFrame({"when": t, "yaw": t, "pitch": t, "roll": t}).to_csv(tmp_path / "b.csv", index=False)
    with pytest.raises(ImportInputError, match=r"which column holds time.*--ahrs-time"):
        read_ahrs_log(tmp_path / "b.csv")
    log = read_ahrs_log(tmp_path / "b.csv", AhrsColumns(time="when", units="deg"))
    np.testing.assert_allclose(log.pitch_rad, np.radians(t))
    pd.DataFrame({"t": [0.0, 0.2, 0.1], "yaw": [0, 0, 0], "pitch": [0, 0, 0], "roll": [0, 0, 400]}).to_csv(
        tmp_path / "c.csv", index=False
    )
    with pytest.raises(ImportInputError, match="must increase strictly; data row 3"):
        read_ahrs_log(tmp_path / "c.csv")


def test_a_toml_names_several_cameras(recording, tmp_path):
    cfg = tmp_path / "flight.toml"
    raw = recording["video"].parent
    cfg.write_text(
        f'ahrs = "{raw / "ahrs.csv"}"\n'
        f'[[cameras]]\nname = "left"\ncalib = "{raw / "cam.toml"}"\nvideo = "{raw / "cam.avi"}"\n'
        f"time_offset_s = {OFFSET_S}\n"
        f'[[cameras]]\nname = "right"\ncalib = "{raw / "cam.toml"}"\nvideo = "{raw / "cam.avi"}"\n'
        f'labels = "{raw / "labels.csv"}"\ntime_offset_s = {OFFSET_S + 0.5}\n'
    )
    out = tmp_path / "two"
    result = runner.invoke(app, ["import", "flight", "--config", str(cfg), "--out", str(out)])
    assert result.exit_code == 0, result.output
    seq = read_sequence(out)
    assert seq.camera_names == ["left", "right"]
    f = seq.frames
    assert int(f[f.camera == "right"].visible.sum()) == len(LABELLED) and not f[f.camera == "left"].visible.any()
    right = f[f.camera == "right"].sort_values("frame")
    np.testing.assert_allclose(right.t_s, np.arange(FRAMES) / FPS + OFFSET_S + 0.5, atol=1e-9)


def test_a_toml_ahrs_columns_table_is_the_reader_options(tmp_path):
    from horizon_bench.benchmark.importers.ahrs_log import AhrsColumns
    from horizon_bench.benchmark.importers.common import ImportInputError
    from horizon_bench.benchmark.importers.flight import load_flight_config

    cfg = tmp_path / "flight.toml"
    cameras = '[[cameras]]\ncalib = "cam.toml"\nvideo = "cam.avi"\n'
    cfg.write_text(f'ahrs = "log.csv"\n[ahrs_columns]\ntime = "when"\nunits = "rad"\n{cameras}')
    _, log, columns = load_flight_config(cfg)
    assert columns == AhrsColumns(time="when", units="rad") and log == tmp_path / "log.csv"
    for table, field in (('units = "grad"', "ahrs_columns.units = 'grad'"), ('unit = "deg"', "ahrs_columns.unit")):
        cfg.write_text(f'ahrs = "log.csv"\n[ahrs_columns]\n{table}\n{cameras}')
        with pytest.raises(ImportInputError, match=rf"^{cfg}: {field}") as err:
            load_flight_config(cfg)
        assert "\n" not in str(err.value)


# -- Refusals, the times and label rules, file modes ---------------------------------------------


def refused(capsys, args, out: Path, *words: str) -> str:
    """Run the command line; it must exit 2 with one line on stderr holding ``words``, no traceback,
    and leave nothing at ``out`` (nor a hidden temporary beside it). Returns the line."""
    assert run_cli([str(a) for a in args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith("error: ") and all(w in err for w in words), err
    assert not out.exists()
    if out.parent.is_dir():
        assert not [p for p in out.parent.iterdir() if p.name.startswith(f".{out.name}.")]
    return err


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    """Three frames of the recording's camera as an image folder."""
    d = tmp_path_factory.mktemp("folder") / "frames"
    d.mkdir()
    for k in range(3):
        cv2.imwrite(str(d / f"img{k}.png"), np.full((CAMERA.height, CAMERA.width), 90 + k, np.uint8))
    return d


def folder_args(recording, folder: Path, out: Path, *extra) -> list[str]:
    return ["import", "flight", "--images", folder, "--ahrs", recording["ahrs"], "--calib", recording["calib"],
            *extra, "--out", out]  # fmt: skip


BINARY = bytes(range(256)) * 4


def _empty_ahrs(tmp_path, recording, folder):
    (tmp_path / "empty.csv").write_text("")
    args = folder_args(recording, folder, tmp_path / "out", "--frame-rate", "8")
    args[args.index("--ahrs") + 1] = tmp_path / "empty.csv"
    return args, ("AHRS log", "empty.csv", "empty")


ALLOWED = {"--frame-rate": "must be a finite number > 0", "--name": "1-128 of A-Z a-z 0-9 _ . + = @ , -"}


def _option(*option):
    def case(tmp_path, recording, folder):
        words = (f"{option[-2]} = ", "is not allowed", ALLOWED[option[-2]])
        return folder_args(recording, folder, tmp_path / "out", *option), words

    return case


def _out_under_a_file(tmp_path, recording, folder):
    (tmp_path / "afile").write_text("x")
    return folder_args(recording, folder, tmp_path / "afile" / "sub", "--frame-rate", "8"), ("--out", "afile/sub")


def _binary(flag, words):
    def case(tmp_path, recording, folder):
        (tmp_path / "binary.bin").write_bytes(BINARY)
        if flag == "--config":
            return ["import", "flight", "--config", tmp_path / "binary.bin", "--out", tmp_path / "out"], words
        return folder_args(
            recording, folder, tmp_path / "out", "--frame-rate", "8", flag, tmp_path / "binary.bin"
        ), words

    return case


def _toml(line, field, allowed):
    def case(tmp_path, recording, folder):
        cfg = tmp_path / "flight.toml"
        cfg.write_text(
            f'ahrs = "{recording["ahrs"]}"\n[[cameras]]\ncalib = "{recording["calib"]}"\nimages = "{folder}"\n{line}\n'
        )
        return ["import", "flight", "--config", cfg, "--out", tmp_path / "out"], (f"{cfg}: {field}", allowed)

    return case


@pytest.mark.parametrize(
    "case",
    [
        pytest.param(_empty_ahrs, id="empty-ahrs"),
        pytest.param(_option("--frame-rate", "0"), id="rate-0"),
        pytest.param(_option("--frame-rate", "-8"), id="rate-negative"),
        pytest.param(_option("--frame-rate", "nan"), id="rate-nan"),
        pytest.param(_option("--frame-rate", "8", "--name", "../../evil"), id="name-path"),
        pytest.param(_option("--frame-rate", "8", "--name", "a b"), id="name-space"),
        pytest.param(_option("--frame-rate", "8", "--name", ".."), id="name-dots"),
        pytest.param(_out_under_a_file, id="out-under-a-file"),
        pytest.param(_binary("--config", ("binary.bin", "TOML")), id="binary-config"),
        pytest.param(_binary("--times", ("--times", "binary.bin", "not a UTF-8 text file")), id="binary-times"),
        pytest.param(_binary("--labels", ("label file", "binary.bin", "not a UTF-8 text file")), id="binary-labels"),
        pytest.param(_toml('name = ".."', "cameras.0.name", ALLOWED["--name"]), id="toml-name"),
        pytest.param(_toml("frame_rate_hz = nan", "cameras.0.frame_rate_hz", "finite number"), id="toml-rate-nan"),
    ],
)
def test_bad_flight_input_is_one_line_naming_it(case, recording, folder, tmp_path, capsys):
    args, words = case(tmp_path, recording, folder)
    out = Path(args[args.index("--out") + 1])
    refused(capsys, args, out, *words)


@pytest.mark.parametrize(
    ("rows", "words"),
    [
        ("img0.png,0\nimg1.png,0.1\nimg2.png,0.2\nimg1.png,0.3\n", ("'img1.png' is listed twice", "rows 2 and 4")),
        ("img0.png,0\nimg1.png,0.3\nimg2.png,0.2\n", ("increase strictly", "'img2.png' (data row 3", "'img1.png'")),
        ("img0.png,0\nimg1.png,0\nimg2.png,0.2\n", ("increase strictly", "'img1.png' (data row 2")),
    ],
    ids=["listed-twice", "decreasing", "repeated-time"],
)
def test_times_list_each_image_once_increasing(rows, words, recording, folder, tmp_path, capsys):
    times = tmp_path / "times.csv"
    times.write_text("image,t_s\n" + rows)
    out = tmp_path / "out"
    refused(capsys, folder_args(recording, folder, out, "--times", times), out, f"--times {times}", *words)
    # The same times in another row order are fine: each image gets its own.
    times.write_text("image,t_s\nimg2.png,1.2\nimg0.png,1.0\nimg1.png,1.1\n")
    assert run_cli([str(a) for a in folder_args(recording, folder, out, "--times", times)]) == 0
    np.testing.assert_allclose(read_sequence(out).frames.sort_values("frame").t_s, [1.0, 1.1, 1.2])


@pytest.mark.parametrize("layout", ["headered", "hlw"])
def test_a_label_written_right_to_left_is_the_same_label(layout, recording, folder, tmp_path):
    """Two points carry no side: either order gives the truth with the ground below the line."""
    att = Attitude(0.0, 2.0, 15.0)
    left, right = label_points(att)
    seqs = []
    for order, (a, b) in (("ltr", (left, right)), ("rtl", (right, left))):
        labels = tmp_path / f"{order}.csv"
        if layout == "headered":
            labels.write_text(f"image,x1,y1,x2,y2\nimg1.png,{a[0]},{a[1]},{b[0]},{b[1]}\n")
        else:  # HLW's rows: from the image centre, y up, the image's edges at 0 and the width
            c = [(p[0] + 0.5 - CAMERA.width / 2, CAMERA.height / 2 - p[1] - 0.5) for p in (a, b)]
            labels.write_text(f"img1.png,{c[0][0]},{c[0][1]},{c[1][0]},{c[1][1]}\n")
        out = tmp_path / order
        assert (
            run_cli([str(a) for a in folder_args(recording, folder, out, "--frame-rate", "8", "--labels", labels)]) == 0
        )
        seqs.append(read_sequence(out).frames.set_index("frame").loc[1])
    cols = ["gt_nx", "gt_ny", "gt_d", "gt_roll_deg", "gt_pitch_deg", "roll_deg", "pitch_deg", "sky_fraction"]
    assert seqs[0][cols].tolist() == seqs[1][cols].tolist()
    exact = flat_horizon_line(camera_down(att, MOUNT))
    assert seqs[1].gt_ny > 0 and seqs[1].gt_roll_deg == pytest.approx(exact.roll_deg, abs=1e-3)


@pytest.mark.parametrize("umask", [0o022, 0o027])
def test_an_imported_sequence_has_the_modes_of_a_generated_one(umask, recording, folder, tmp_path):
    """Folders 0777 and files 0666 less the umask, as ordinary writes make them (not mkdtemp's 0700)."""
    import os
    import stat

    out = tmp_path / "seq"
    old = os.umask(umask)
    try:
        assert run_cli([str(a) for a in folder_args(recording, folder, out, "--frame-rate", "8")]) == 0
    finally:
        os.umask(old)
    paths = [out, *out.rglob("*")]
    assert any(p.is_file() for p in paths) and any(p.is_dir() for p in paths[1:])
    for p in paths:
        want = (0o777 if p.is_dir() else 0o666) & ~umask
        assert stat.S_IMODE(p.stat().st_mode) == want, (p, oct(p.stat().st_mode))
