"""The Horizon-UAV layout: tiny frames, masks and a slope/offset label file written here, imported,
checked against the lines they were drawn from and measured by the appearance statistics."""

from pathlib import Path

import cv2
import numpy as np
import pytest
from horizon_bench.benchmark.appearance import measure_sequence
from horizon_bench.benchmark.cli import run_cli
from horizon_bench.benchmark.importers.common import ImportInputError
from horizon_bench.benchmark.importers.horizon_uav import import_horizon_uav
from horizon_bench.scenes.sequence import read_sequence, verify_files

from tests.benchmark.importers.test_flight import refused

W, H = 64, 48
SKY, GROUND = 200, 50
# name: (slope, offset as the dataset writes it: the row at column 0 over the height)
LINES = {"clip-a_0.png": (0.0, 0.5), "clip-a_10.png": (0.25, 0.4), "clip-b_0.png": (-0.4, 0.7)}


def sky_of(slope: float, offset: float) -> np.ndarray:
    """Sky (True) above the row ``slope * x + offset * H`` at each pixel centre."""
    v, u = np.mgrid[0:H, 0:W]
    return v < slope * u + offset * H


def write_set(root: Path, land: bool = False, flags: dict[str, str] | None = None, masks: bool = True) -> Path:
    """A Horizon-UAV folder: grey frames in two flat tones, RGB masks (sky or land white) and label.csv."""
    (root / "images").mkdir(parents=True)
    mask_dir = root / "masks" / ("land" if land else "sky")
    if masks:
        mask_dir.mkdir(parents=True)
    header = "filename,has_horizon,slope,offset" if flags else "filename,slope,offset"
    rows = [header]
    for name, (slope, offset) in LINES.items():
        sky = sky_of(slope, offset)
        cv2.imwrite(str(root / "images" / name), np.where(sky, SKY, GROUND).astype(np.uint8))
        if masks:
            white = ~sky if land else sky
            cv2.imwrite(str(mask_dir / name), np.repeat(np.where(white, 255, 0).astype(np.uint8)[..., None], 3, 2))
        flag = f"{flags.get(name, 'true')}," if flags else ""
        rows.append(f"{name},{flag}{slope!r},{offset!r}")
    (root / "label.csv").write_text("\n".join(rows) + "\n")
    return root


def label_row_at(cam, row, u: float) -> float:
    """The imported truth line's image row at column ``u`` of the (distortion-free) camera."""
    x = (u - cam.cx) / cam.fx
    return cam.cy + cam.fy * (row.gt_d - row.gt_nx * x) / row.gt_ny


def test_import_keeps_each_line_and_hand_mask_and_the_appearance_reads_them(tmp_path):
    root = write_set(tmp_path / "set")
    out = tmp_path / "seq"
    assert run_cli(["import", "horizon-uav", str(root), "--out", str(out), "--hfov-deg", "50"]) == 0
    seq = read_sequence(out)
    f = seq.frames
    assert seq.meta["truth"] == "dataset" and seq.camera_names == [f"uav-{W}x{H}"]
    assert list(f.source_image) == list(LINES) and list(f.frame) == [0, 1, 2] and f.visible.all()
    cam = seq.calibration(f"uav-{W}x{H}").camera
    assert cam.fx == pytest.approx((W / 2) / np.tan(np.radians(25.0)))
    for row in f.itertuples():
        slope, offset = LINES[row.source_image]
        for u in (0.0, W - 1.0, 17.0):  # the label's own row, y = slope x + offset H
            assert label_row_at(cam, row, u) == pytest.approx(slope * u + offset * H, abs=1e-9)
        sky = cv2.imread(str(out / row.mask), cv2.IMREAD_UNCHANGED)
        assert sky.dtype == np.uint8 and sky.ndim == 2
        np.testing.assert_array_equal(sky, np.where(sky_of(slope, offset), 255, 0))
        given = root / "images" / row.source_image
        image, written = (cv2.imread(str(p), cv2.IMREAD_UNCHANGED) for p in (out / row.image, given))
        np.testing.assert_array_equal(image, written)
    assert verify_files(seq, "mask")[1] == [] and f.mask_sha256.notna().all()
    stats = measure_sequence(out)
    # Two flat tones split by the hand mask: the contrast is the formula's, the sky without spread.
    assert len(stats) == 3
    np.testing.assert_allclose(stats.michelson, (SKY - GROUND) / (SKY + GROUND), atol=1e-12)
    np.testing.assert_allclose(stats.sky_cov, 0.0, atol=1e-12)


def test_land_masks_a_frame_without_horizon_and_a_set_without_masks(tmp_path):
    root = write_set(tmp_path / "land", land=True, flags={"clip-a_10.png": "false"})
    out = import_horizon_uav(root, tmp_path / "seq", limit=2)
    f = read_sequence(out).frames
    assert len(f) == 2 and list(f.visible) == [True, False] and np.isnan(f.gt_nx.iloc[1])
    for row in f.itertuples():
        expected = np.where(sky_of(*LINES[row.source_image]), 255, 0)
        np.testing.assert_array_equal(cv2.imread(str(out / row.mask), cv2.IMREAD_UNCHANGED), expected)
    bare = import_horizon_uav(write_set(tmp_path / "bare", masks=False), tmp_path / "bare-seq")
    f = read_sequence(bare).frames
    assert f["mask"].isna().all() and f.visible.all() and measure_sequence(bare).empty


def test_bad_sets_are_refused_in_one_line_and_leave_nothing(tmp_path, capsys):
    root = write_set(tmp_path / "set")
    out = tmp_path / "seq"
    args = ["import", "horizon-uav", str(root), "--out", str(out)]
    (root / "masks" / "sky" / "clip-b_0.png").unlink()
    refused(capsys, args, out, "no mask clip-b_0.png", "'clip-b_0.png'")
    cv2.imwrite(str(root / "masks" / "sky" / "clip-b_0.png"), np.zeros((H, W + 2), np.uint8))
    refused(capsys, args, out, "clip-b_0.png", f"{W + 2} x {H} px", f"{W} x {H}")
    (root / "masks" / "sky" / "clip-b_0.png").unlink()
    (root / "images" / "clip-b_0.png").unlink()
    refused(capsys, args, out, "label.csv", "'clip-b_0.png'", "not in")
    text = (root / "label.csv").read_text()
    (root / "label.csv").write_text(text.replace("clip-a_10.png,0.25", "clip-a_10.png,steep"))
    refused(capsys, args, out, "data row 2", "slope 'steep'", "finite number")
    (root / "label.csv").write_text("filename,slope\nclip-a_0.png,0\n")
    refused(capsys, args, out, "filename, slope, offset")
    (root / "label.csv").write_text("filename,has_horizon,slope,offset\nclip-a_0.png,maybe,0,0.5\n")
    refused(capsys, args, out, "has_horizon 'maybe'", "true or false")
    (root / "label.csv").write_text(text.splitlines()[0] + "\n" + text.splitlines()[1] + "\n" + text.splitlines()[1])
    refused(capsys, args, out, "'clip-a_0.png' is labelled twice")
    with pytest.raises(ImportInputError, match="--hfov-deg 180: must be"):
        import_horizon_uav(root, out, hfov_deg=180.0)
