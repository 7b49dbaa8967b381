"""HLW, SMD and KITTI-horizon: small files written here in each format, imported and scored."""

import math
import pickle
import shutil
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
import scipy.io
from horizon_bench.benchmark.cli import app
from horizon_bench.benchmark.importers.common import ImportInputError
from horizon_bench.benchmark.scoring import score_one
from horizon_bench.core import tables
from horizon_bench.scenes.attitude import Attitude, camera_down
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import flat_horizon_line
from horizon_bench.scenes.sequence import read_sequence
from horizon_bench.scenes.synthetic import horizon_image
from typer.testing import CliRunner

from tests.benchmark.importers.test_flight import refused

runner = CliRunner()
# KITTI-horizon's pickles hold numpy matrices, as the dataset's own processing script writes them.
pytestmark = pytest.mark.filterwarnings("ignore:the matrix subclass:PendingDeprecationWarning")


def edge_points(camera: Camera, line) -> tuple[np.ndarray, np.ndarray]:
    """Where a (pinhole) line crosses the left and right image edges, OpenCV pixels."""
    pts = []
    for u in (-0.5, camera.width - 0.5):
        x = (u - camera.cx) / camera.fx
        y = (line.d - line.nx * x) / line.ny
        pts.append(np.array([u, camera.cy + camera.fy * y]))
    return pts[0], pts[1]


def write_detections(root: Path, name: str, frames: pd.DataFrame, d_pitch_deg: float = 0.0) -> None:
    """Detections equal to the truth moved in pitch (a vertical shift near the centre)."""
    det = frames[["frame", "camera"]].copy()
    det["valid"] = True
    det["nx"], det["ny"] = frames.gt_nx.to_numpy(), frames.gt_ny.to_numpy()
    det["d"] = np.tan(np.arctan(frames.gt_d.to_numpy()) + math.radians(d_pitch_deg))
    det["roll_deg"], det["pitch_deg"] = frames.gt_roll_deg, frames.gt_pitch_deg + d_pitch_deg
    det["score"], det["runtime_s"] = 1.0, 0.0
    tables.write_detections(tables.detections_path(root, name), det)


# -- HLW -----------------------------------------------------------------------------------------

HLW_IMAGES = {"m1/a.jpg": (320, 240, 2.0, 5.0), "m1/b.jpg": (320, 240, -3.0, -8.0), "m2/c.jpg": (200, 300, 1.0, 12.0)}


@pytest.fixture(scope="module")
def hlw_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("hlw")
    rows = []
    for name, (w, h, pitch, roll) in HLW_IMAGES.items():
        cam = Camera.from_fov(w, h, 60.0)
        att = Attitude(0.0, pitch, roll)
        img = horizon_image(cam, att)
        (root / "images" / name).parent.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(root / "images" / name), cv2.cvtColor((img >> 8).astype(np.uint8), cv2.COLOR_GRAY2BGR))
        left, right = edge_points(cam, flat_horizon_line(camera_down(att, _forward())))
        # HLW: pixels from the image centre, y up, the image's edges at 0 and the width.
        hlw = [(p[0] + 0.5 - w / 2, h / 2 - (p[1] + 0.5)) for p in (left, right)]
        rows.append(f"{name},{hlw[0][0]:.6f},{hlw[0][1]:.6f},{hlw[1][0]:.6f},{hlw[1][1]:.6f}")
    (root / "metadata.csv").write_text("\n".join(rows) + "\n")
    (root / "split").mkdir()
    (root / "split" / "test.txt").write_text("m1/b.jpg\nm2/c.jpg\n")
    return root


def _forward():
    from horizon_bench.scenes.attitude import Mount

    return Mount()


def test_hlw_import_gives_the_labelled_lines(hlw_root, tmp_path):
    out = tmp_path / "hlw"
    result = runner.invoke(app, ["import", "hlw", str(hlw_root), "--split", "all", "--out", str(out)])
    assert result.exit_code == 0, result.output
    seq = read_sequence(out)
    assert seq.meta["truth"] == "dataset" and sorted(seq.camera_names) == ["hlw-200x300", "hlw-320x240"]
    f = seq.frames.set_index("source_image")
    for name, (w, h, pitch, roll) in HLW_IMAGES.items():
        exact = flat_horizon_line(camera_down(Attitude(0.0, pitch, roll), _forward()))
        assert f.loc[name, "gt_roll_deg"] == pytest.approx(exact.roll_deg, abs=1e-5)
        assert f.loc[name, "gt_pitch_deg"] == pytest.approx(exact.pitch_deg, abs=1e-5)
        assert f.loc[name, "camera"] == f"hlw-{w}x{h}"
    img = cv2.imread(str(out / f.loc["m2/c.jpg", "image"]), cv2.IMREAD_UNCHANGED)
    assert img.shape == (300, 200) and img.dtype == np.uint8


def test_hlw_scores_as_published(hlw_root, tmp_path):
    out = tmp_path / "hlw-test"
    result = runner.invoke(app, ["import", "hlw", str(hlw_root), "--out", str(out)])
    assert result.exit_code == 0, result.output
    seq = read_sequence(out)
    assert len(seq.frames) == 2  # the test split
    write_detections(out, "shifted", seq.frames, d_pitch_deg=1.0)
    s = score_one(seq, "shifted")
    # Reference: the detected and true lines' rows at the image edges, from the pitch shift alone.
    errors = []
    for row in seq.frames.itertuples():
        cam = seq.calibration(row.camera).camera
        from horizon_bench.scenes.lines import HorizonLine

        t = HorizonLine(row.gt_nx, row.gt_ny, row.gt_d)
        d = HorizonLine(row.gt_nx, row.gt_ny, math.tan(math.atan(row.gt_d) + math.radians(1.0)))
        gaps = [abs(a[1] - b[1]) for a, b in zip(edge_points(cam, d), edge_points(cam, t), strict=True)]
        errors.append(max(gaps) / cam.height)
    errors = sorted(errors)
    assert all(e < 0.25 for e in errors)
    # Two errors below the cut-off: points (e1, 1/2), (e2, 1), closed at (0.25, 1).
    x, y = [errors[0], errors[1], 0.25], [0.5, 1.0, 1.0]
    expected = sum((x[i + 1] - x[i]) * (y[i] + y[i + 1]) / 2 for i in range(2)) / 0.25
    assert s["auc_hlw_published"] == pytest.approx(expected, abs=1e-9)
    assert s["auc_hlw"] == pytest.approx(np.mean([1 - e / 0.25 for e in errors]), abs=1e-9)


def test_hlw_seven_columns_and_mismatches(hlw_root, tmp_path):
    root = tmp_path / "hlw2"
    (root / "split").mkdir(parents=True)
    (root / "images").symlink_to(hlw_root / "images")
    rows = [r.split(",") for r in (hlw_root / "metadata.csv").read_text().split()]
    sizes = {n: (w, h) for n, (w, h, _, _) in HLW_IMAGES.items()}
    (root / "metadata.csv").write_text(
        "\n".join(",".join([r[0], str(sizes[r[0]][1]), str(sizes[r[0]][0]), *r[1:]]) for r in rows) + "\n"
    )
    (root / "split" / "test.txt").write_text("m2/c.jpg\n")
    out = tmp_path / "ok"
    assert runner.invoke(app, ["import", "hlw", str(root), "--out", str(out)]).exit_code == 0
    assert read_sequence(out).frames.gt_roll_deg.iloc[0] == pytest.approx(12.0, abs=0.5)
    (root / "split" / "test.txt").write_text("m2/c.jpg\nm3/missing.jpg\n")
    from horizon_bench.benchmark.importers.hlw import import_hlw

    with pytest.raises(ImportInputError, match="have no label"):
        import_hlw(root, tmp_path / "bad")
    assert not (tmp_path / "bad").exists()
    (root / "metadata.csv").write_text(f"m2/c.jpg,240,320,{','.join(rows[2][1:])}\n")
    (root / "split" / "test.txt").write_text("m2/c.jpg\n")
    with pytest.raises(ImportInputError, match="image size 240 x 320"):
        import_hlw(root, tmp_path / "bad")
    assert not (tmp_path / "bad").exists()


# -- SMD -----------------------------------------------------------------------------------------

SMD_W, SMD_H, SMD_N = 480, 270, 6


def _smd_truth(k: int) -> tuple[float, float, float, float]:
    """X, Y (MATLAB pixels, the centre column) and the normal of frame k's horizon."""
    angle = math.radians(-2.0 + 0.8 * k)
    return (SMD_W + 1) / 2.0, 120.0 + 3.0 * k, -math.sin(angle), math.cos(angle)


@pytest.fixture(scope="module")
def smd_files(tmp_path_factory):
    root = tmp_path_factory.mktemp("smd")
    video = root / "MVI_0001_VIS.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (SMD_W, SMD_H))
    v, u = np.mgrid[0:SMD_H, 0:SMD_W].astype(float)
    for k in range(SMD_N):
        x, y, nx, ny = _smd_truth(k)
        sea = nx * (u - (x - 1)) + ny * (v - (y - 1)) > 0
        writer.write(cv2.cvtColor(np.where(sea, 60, 200).astype(np.uint8), cv2.COLOR_GRAY2BGR))
    writer.release()
    entries = np.empty((1, SMD_N), dtype=[("X", "O"), ("Y", "O"), ("Nx", "O"), ("Ny", "O")])
    for k in range(SMD_N):
        entries[0, k] = tuple(np.array([[c]]) for c in _smd_truth(k))
    gt = root / "MVI_0001_VIS_HorizonGT.mat"
    scipy.io.savemat(str(gt), {"structXML": entries})
    return video, gt


def test_smd_import_and_errors(smd_files, tmp_path):
    from horizon_bench.benchmark.published_metrics import angle_to_rows_deg, row_at

    video, gt = smd_files
    out = tmp_path / "smd"
    result = runner.invoke(app, ["import", "smd", str(video), "--gt", str(gt), "--out", str(out)])
    assert result.exit_code == 0, result.output
    seq = read_sequence(out)
    cam = seq.calibration("cam0").camera
    f = seq.frames.sort_values("frame")
    assert len(f) == SMD_N and f.visible.all() and seq.meta["frame_rate_hz"] == pytest.approx(30.0)
    for row in f.itertuples():
        _, y, nx, ny = _smd_truth(row.frame)
        assert row_at(cam, row.gt_nx, row.gt_ny, row.gt_d, (SMD_W - 1) / 2) == pytest.approx(y - 1, abs=1e-9)
        assert row.gt_ny > 0  # the sea (ground) is below
        expected = math.degrees(math.atan2(nx, ny))  # a normal's angle equals its line's angle to the rows
        assert angle_to_rows_deg(cam, row.gt_nx, row.gt_ny) == pytest.approx(expected, abs=1e-9)
    write_detections(out, "shifted", f, d_pitch_deg=0.5)
    s = score_one(seq, "shifted")["published"]
    # A pitch shift of 0.5 deg at the centre column moves the line by about fy tan(0.5 deg) px.
    assert s["smd_position_px_mean"] == pytest.approx(cam.fy * math.tan(math.radians(0.5)), rel=0.02)
    assert s["smd_angle_deg_mean"] < 0.05


def test_smd_truth_longer_than_the_video_is_refused(smd_files, tmp_path):
    video, _ = smd_files
    entries = np.empty((1, SMD_N + 3), dtype=[("X", "O"), ("Y", "O"), ("Nx", "O"), ("Ny", "O")])
    for k in range(SMD_N + 3):
        entries[0, k] = tuple(np.array([[c]]) for c in _smd_truth(k))
    gt = tmp_path / "long.mat"
    scipy.io.savemat(str(gt), {"structXML": entries})
    result = runner.invoke(app, ["import", "smd", str(video), "--gt", str(gt), "--out", str(tmp_path / "x")])
    assert isinstance(result.exception, ImportInputError) and "9 frames" in str(result.exception)
    assert not (tmp_path / "x").exists()


# -- KITTI-horizon -------------------------------------------------------------------------------

K = np.array([[721.5377, 0.0, 609.5593], [0.0, 721.5377, 172.854], [0.0, 0.0, 1.0]])
ORIG_W, ORIG_H, TARGET_W, TARGET_H, SCALE = 1242, 375, 1250, 380, 0.5


def kitti_frame(pitch: float, roll: float) -> dict:
    """A frame as process_kitti_horizon_raw.py stores it, its horizon from gravity and K."""
    g = camera_down(Attitude(0.0, pitch, roll), _forward())
    h = np.linalg.inv(K).T @ g
    pad_w1, pad_h1 = (TARGET_W - ORIG_W) // 2, (TARGET_H - ORIG_H) // 2
    pad = (pad_w1, TARGET_W - ORIG_W - pad_w1, pad_h1, TARGET_H - ORIG_H - pad_h1)
    p1, p2 = np.cross(h, [1.0, 0.0, 0.0]), np.cross(h, [1.0, 0.0, -ORIG_W])
    p1, p2 = p1 / p1[2], p2 / p2[2]
    for p in (p1, p2):
        p[0] += pad[0]
        p[1] += pad[2]
        p[:2] *= SCALE
    w, hgt = int(TARGET_W * SCALE), int(TARGET_H * SCALE)
    v, u = np.mgrid[0:hgt, 0:w].astype(float) + 0.5
    line = np.cross(p1, p2)
    ground = line[0] * u + line[1] * v + line[2]
    ground *= np.sign(line[0] * (w / 2) + line[1] * hgt + line[2])
    image = np.where(ground > 0, 70.0, 190.0).astype(np.float32)[None].repeat(3, 0)
    return {"image": image, "horizon_hom": line, "horizon_p1": p1, "horizon_p2": p2, "offset": 0.0,
            "angle": 0.0, "padding": pad, "G": np.matrix(g).T, "K": np.matrix(K)}  # fmt: skip


@pytest.fixture(scope="module")
def kitti_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("kitti")
    folder = root / "2011_09_26" / "0011"
    folder.mkdir(parents=True)
    for k in range(4):
        with (folder / f"{k:06d}.pkl").open("wb") as fh:
            pickle.dump(kitti_frame(1.0 + 0.3 * k, -2.0 + k), fh, -1)
    return root


def test_kitti_horizon_import_matches_gravity(kitti_root, tmp_path):
    from horizon_bench.benchmark.published_metrics import gravity_angle_deg

    out = tmp_path / "kitti"
    args = ["import", "kitti-horizon", str(kitti_root), "--date", "2011_09_26", "--drive", "0011", "--out", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    seq = read_sequence(out)
    cam = seq.calibration("cam2").camera
    assert (cam.width, cam.height) == (625, 190) and cam.fx == pytest.approx(K[0, 0] * SCALE)
    f = seq.frames.sort_values("frame")
    assert f.t_s.tolist() == [0.0, 0.1, 0.2, 0.3]
    for row in f.itertuples():
        g = camera_down(Attitude(0.0, 1.0 + 0.3 * row.frame, -2.0 + row.frame), _forward())
        truth_g = np.array([[g[0], g[1], -g[2]]])  # (nx, ny, d) of the line g . (x, y, 1) = 0, up to scale
        angle = gravity_angle_deg(np.array([[row.gt_nx, row.gt_ny, row.gt_d]]), truth_g)
        # Within the quarter pixel by which the dataset's edge-based coordinates and K differ.
        assert angle[0] < 0.05
    write_detections(out, "shifted", f, d_pitch_deg=2.0)
    s = score_one(seq, "shifted")
    assert s["published"]["kitti_auc"] == s["auc_hlw_published"] < 1.0
    # Every gravity direction is 2 deg off: the curve is the step at 2 deg, area (5 - 2) / 5.
    assert s["published"]["kitti_angle_auc"] == pytest.approx(0.6, abs=1e-6)


def test_kitti_pickles_may_hold_only_numpy(kitti_root, tmp_path):
    import os

    folder = tmp_path / "d" / "x"
    folder.mkdir(parents=True)

    class Evil:
        def __reduce__(self):
            return (os.getcwd, ())

    with (folder / "000000.pkl").open("wb") as fh:
        pickle.dump({"image": Evil()}, fh)
    from horizon_bench.benchmark.importers.kitti_horizon import import_kitti_horizon

    with pytest.raises(ImportInputError, match="refusing to load"):
        import_kitti_horizon(tmp_path, "d", "x", tmp_path / "out")
    assert not (tmp_path / "out").exists()


# -- Refusals ------------------------------------------------------------------------------------


def _write_kitti(folder: Path, frames: dict[str, dict]) -> None:
    folder.mkdir(parents=True)
    for name, data in frames.items():
        with (folder / name).open("wb") as fh:
            pickle.dump(data, fh, -1)


def _kitti_with(**changes):
    def case(tmp_path):
        _write_kitti(tmp_path / "k" / "d" / "x", {"000000.pkl": {**kitti_frame(1.0, 0.0), **changes}})
        return ["import", "kitti-horizon", tmp_path / "k", "--date", "d", "--drive", "x"]

    return case


def _hlw_binary_metadata(tmp_path):
    (tmp_path / "h" / "split").mkdir(parents=True)
    (tmp_path / "h" / "metadata.csv").write_bytes(bytes(range(256)) * 4)
    return ["import", "hlw", tmp_path / "h"]


def _smd_string_x(tmp_path):
    entries = np.empty((1, 1), dtype=[("X", "O"), ("Y", "O"), ("Nx", "O"), ("Ny", "O")])
    entries[0, 0] = ("abc", np.array([[120.0]]), np.array([[0.0]]), np.array([[1.0]]))
    scipy.io.savemat(str(tmp_path / "gt.mat"), {"structXML": entries})
    return ["import", "smd", tmp_path / "nothing.avi", "--gt", tmp_path / "gt.mat"]


@pytest.mark.parametrize(
    ("case", "words"),
    [
        pytest.param(_hlw_binary_metadata, ("metadata.csv", "not a UTF-8 text file"), id="hlw-binary-metadata"),
        pytest.param(_kitti_with(K=np.float64(721.5)), ("000000.pkl", "K must be 3 x 3"), id="kitti-scalar-K"),
        pytest.param(_kitti_with(padding=(4, 4, 2)), ("000000.pkl", "padding must hold 4 numbers"), id="kitti-padding"),
        pytest.param(_kitti_with(image="abc"), ("000000.pkl", "image must hold numbers"), id="kitti-string-image"),
        pytest.param(_kitti_with(scale="half"), ("000000.pkl", "scale must hold numbers"), id="kitti-string-scale"),
        pytest.param(_smd_string_x, ("gt.mat", "structXML(1).X must hold numbers"), id="smd-string-X"),
    ],
)
def test_malformed_dataset_files_are_one_line_naming_the_field(case, words, tmp_path, capsys):
    out = tmp_path / "out"
    refused(capsys, [*case(tmp_path), "--out", out], out, *words)


@pytest.mark.parametrize("names", [("0.pkl", "000000.pkl"), ("000007.pkl", "7.pkl")])
def test_kitti_two_files_of_one_frame_are_refused(names, tmp_path, capsys):
    _write_kitti(tmp_path / "k" / "d" / "x", {n: kitti_frame(1.0, 0.0) for n in names})
    out = tmp_path / "out"
    args = ["import", "kitti-horizon", tmp_path / "k", "--date", "d", "--drive", "x", "--out", out]
    frame = int(Path(names[0]).stem)
    refused(capsys, args, out, f"{names[0]} and {names[1]} are both frame {frame}")


@pytest.mark.parametrize("how", ["dot-dot", "absolute", "symlink", "symlinked-folder", "all-split"])
def test_hlw_images_outside_the_dataset_are_refused(how, hlw_root, tmp_path, capsys):
    root = tmp_path / "hlw"
    shutil.copytree(hlw_root, root)
    outside = tmp_path / "outside.jpg"
    shutil.copy(root / "images" / "m1" / "a.jpg", outside)
    name = {"dot-dot": "../../outside.jpg", "absolute": str(outside), "all-split": "../../outside.jpg"}.get(how)
    if how == "symlink":  # a file of images/ that is a link out of it
        name = "m1/link.jpg"
        (root / "images" / name).symlink_to(outside)
    if how == "symlinked-folder":
        name = "m3/outside.jpg"
        (root / "images" / "m3").symlink_to(tmp_path)
    metadata = (root / "metadata.csv").read_text()
    (root / "metadata.csv").write_text(metadata + f"{name},{metadata.splitlines()[0].split(',', 1)[1]}\n")
    (root / "split" / "test.txt").write_text(f"m1/b.jpg\n{name}\n")
    out = tmp_path / "out"
    split = ["--split", "all"] if how == "all-split" else []
    listed = "metadata.csv" if how == "all-split" else "test.txt"
    refused(capsys, ["import", "hlw", root, *split, "--out", out], out, listed, repr(name), "lies outside")
    # A link that stays inside images/ is an image of the dataset.
    (root / "images" / "m1" / "again.jpg").symlink_to(root / "images" / "m1" / "a.jpg")
    (root / "metadata.csv").write_text(metadata + f"m1/again.jpg,{metadata.splitlines()[0].split(',', 1)[1]}\n")
    (root / "split" / "test.txt").write_text("m1/again.jpg\n")
    assert runner.invoke(app, ["import", "hlw", str(root), "--out", str(out)]).exit_code == 0
    assert read_sequence(out).frames.source_image.tolist() == ["m1/again.jpg"]
