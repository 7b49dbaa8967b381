"""``benchmark.montage`` (``horizon-bench appearance --montage``): the picture's layout, each tile
against its frame cropped and resized here with OpenCV directly, the frames chosen, the labels,
and the errors on bad input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
from horizon_bench.benchmark import montage as mt
from horizon_bench.benchmark.cli import run_cli
from horizon_bench.core.errors import InvalidParameterError
from horizon_bench.core.images import write_png
from horizon_bench.core.tables import write_frames
from horizon_bench.scenes.sequence import read_sequence

from tests.conftest import write_analytic_sequence

TILE = (64, 48)  # (W, H) px: 4:3


@pytest.fixture(scope="module")
def seqs(tmp_path_factory) -> dict[str, Path]:
    """Seven frames each: two cameras at 4:3, one camera wider (16:9), two cameras square."""
    base = tmp_path_factory.mktemp("montage")
    return {
        "plains": write_analytic_sequence(base / "plains-96x72", "paper-plains", frames=7, resolution=(96, 72)),
        "wide": write_analytic_sequence(base / "wide-128x72", "wide-fov", frames=7, resolution=(128, 72)),
        "square": write_analytic_sequence(base / "square-80x80", "sea", frames=7, resolution=(80, 80)),
    }


def _full_scale(seq: Path) -> float:
    """(2^b - 1) * 2^(16 - b) for the rig's bit depth b: 16-bit files stored MSB-aligned."""
    b = json.loads((seq / "sequence.json").read_text())["spec"]["rig"]["sensor"]["bit_depth"]
    return float((2**b - 1) * 2 ** (16 - b))


def _expected_tile(seq: Path, frame: int, camera: str = "cam0") -> np.ndarray:
    """The frame's stored luminance over full scale as 255, its centre at 4:3, resized by INTER_AREA."""
    img = cv2.imread(str(seq / f"images/{camera}/{frame:06d}.png"), cv2.IMREAD_UNCHANGED)
    assert img.ndim == 2
    h, w = img.shape
    if w * 3 > h * 4:  # too wide: keep the middle round(4 h / 3) columns
        keep = round(h * 4 / 3)
        img = img[:, (w - keep) // 2 : (w - keep) // 2 + keep]
    elif w * 3 < h * 4:  # too tall: keep the middle round(3 w / 4) rows
        keep = round(w * 3 / 4)
        img = img[(h - keep) // 2 : (h - keep) // 2 + keep, :]
    assert img.shape[1] * 3 == img.shape[0] * 4
    scaled = img.astype(np.float32) * np.float32(255.0 / _full_scale(seq))
    small = cv2.resize(scaled, TILE, interpolation=cv2.INTER_AREA)
    return np.clip(np.rint(small), 0, 255).astype(np.uint8)


def _tile(picture: np.ndarray, row: int, col: int) -> np.ndarray:
    gap, label, (tw, th) = mt.GAP_PX, mt.LABEL_PX, TILE
    y = gap + row * (label + th + gap) + label
    x = gap + col * (tw + gap)
    return picture[y : y + th, x : x + tw]


def _read(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert img is not None and img.dtype == np.uint8 and img.ndim == 2
    return img


def test_layout_tiles_and_labels(seqs, tmp_path):
    out = mt.montage([seqs["plains"], seqs["wide"], seqs["square"]], 3, tmp_path / "m.png", TILE)
    assert out == tmp_path / "m.png"
    pic = _read(out)
    gap, label = mt.GAP_PX, mt.LABEL_PX
    assert pic.shape == (gap + 3 * (label + 48 + gap), gap + 3 * (64 + gap))
    for r, name in enumerate(["plains", "wide", "square"]):  # rows in the order given
        for c, frame in enumerate([0, 3, 6]):  # 7 frames, 3 tiles: the ends and the middle
            assert np.array_equal(_tile(pic, r, c), _expected_tile(seqs[name], frame)), (name, frame)
        top = gap + r * (label + 48 + gap)
        assert (pic[top : top + label, gap:-gap] > 128).sum() > 50  # the row's label is drawn in its strip
    # the gaps hold only background: the left edge, between the first two tiles (below the label), under the last row
    band = slice(gap + label, gap + label + 48)
    assert not pic[:, :gap].any() and not pic[band, gap + 64 : 2 * gap + 64].any() and not pic[-gap:].any()


def test_first_camera_and_not_another(seqs, tmp_path):
    pic = _read(mt.montage([seqs["plains"]], 1, tmp_path / "m.png", TILE))
    assert np.array_equal(_tile(pic, 0, 0), _expected_tile(seqs["plains"], 0, "cam0"))
    assert not np.array_equal(_tile(pic, 0, 0), _expected_tile(seqs["plains"], 0, "cam1"))


@pytest.mark.parametrize(("tiles", "frames"), [(2, [0, 6]), (4, [0, 2, 4, 6]), (5, [0, 2, 3, 4, 6]), (7, [*range(7)])])
def test_frames_evenly_spaced(seqs, tmp_path, tiles, frames):
    pic = _read(mt.montage([seqs["wide"]], tiles, tmp_path / "m.png", TILE))
    candidates = [_expected_tile(seqs["wide"], f) for f in range(7)]
    shown = [[f for f in range(7) if np.array_equal(_tile(pic, 0, c), candidates[f])] for c in range(tiles)]
    assert shown == [[f] for f in frames]  # each tile is that frame and no other


def test_more_tiles_than_frames_leaves_the_row_empty(seqs, tmp_path):
    pic = _read(mt.montage([seqs["wide"]], 9, tmp_path / "m.png", TILE))
    assert pic.shape[1] == mt.GAP_PX + 9 * (64 + mt.GAP_PX)
    assert np.array_equal(_tile(pic, 0, 6), _expected_tile(seqs["wide"], 6))
    assert not _tile(pic, 0, 7).any() and not _tile(pic, 0, 8).any()


def test_colour_frame_shown_as_its_luminance(seqs, tmp_path):
    seq = tmp_path / "colour"
    shutil.copytree(seqs["wide"], seq)
    v, u = np.mgrid[0:72, 0:128]
    rgb = np.stack([40000 + 200 * u, 60000 - 500 * v, 3000 + 100 * u], axis=-1).astype(np.uint16)
    write_png(seq / "images/cam0/000000.png", rgb, rgb=True)
    pic = _read(mt.montage([seq], 1, tmp_path / "m.png", TILE))
    lum = np.rint(rgb @ np.array([0.2126, 0.7152, 0.0722]))  # Rec. 709, rounded to the stored units
    crop = lum[:, 16:112].astype(np.float32) * np.float32(255.0 / _full_scale(seq))
    want = np.clip(np.rint(cv2.resize(crop, TILE, interpolation=cv2.INTER_AREA)), 0, 255).astype(np.uint8)
    assert np.array_equal(_tile(pic, 0, 0), want)
    green = cv2.resize(rgb[:, 16:112, 1].astype(np.float32) * np.float32(255.0 / _full_scale(seq)), TILE)
    assert np.abs(want.astype(float) - green).max() > 20  # a single channel would not pass


@pytest.mark.parametrize("tiles", [0, 17, -1, 2.5, True])
def test_tiles_out_of_range(seqs, tmp_path, tiles):
    with pytest.raises(InvalidParameterError, match=r"--tiles .* from 1 to 16") as err:
        mt.montage([seqs["plains"]], tiles, tmp_path / "m.png", TILE)
    assert err.value.field == "--tiles"
    assert not (tmp_path / "m.png").exists()


def test_bad_sequences_and_outputs(seqs, tmp_path):
    with pytest.raises(InvalidParameterError, match="at least one sequence") as err:
        mt.montage([], 2, tmp_path / "m.png", TILE)
    assert err.value.field == "SEQ"
    with pytest.raises(InvalidParameterError, match="not an existing folder") as err:
        mt.montage([seqs["plains"]], 2, tmp_path, TILE)
    assert err.value.field == "--montage"
    with pytest.raises(InvalidParameterError, match=r"\.png") as err:
        mt.montage([seqs["plains"]], 2, tmp_path / "m.jpg", TILE)
    assert err.value.field == "--montage"
    with pytest.raises(InvalidParameterError, match="tile_size") as err:
        mt.montage([seqs["plains"]], 2, tmp_path / "m.png", (8, 48))
    assert err.value.field == "tile_size"
    bare = tmp_path / "labels-only"
    shutil.copytree(seqs["plains"], bare)
    frames = pd.read_parquet(bare / "frames.parquet")
    frames["image"] = pd.Series(pd.NA, index=frames.index, dtype="string")
    write_frames(bare / "frames.parquet", frames)
    with pytest.raises(InvalidParameterError, match="at least one image") as err:
        mt.montage([seqs["plains"], bare], 2, tmp_path / "m.png", TILE)
    assert err.value.field == "SEQ" and str(bare) in str(err.value)
    assert not (tmp_path / "m.png").exists()


def test_command_writes_the_picture_and_still_prints_the_table(seqs, tmp_path, capsys):
    out = tmp_path / "cli.png"
    assert run_cli(["appearance", str(seqs["plains"]), str(seqs["wide"]), "--montage", str(out), "--tiles", "2"]) == 0
    printed = capsys.readouterr()
    assert f"montage written to {out}\n" in printed.err
    assert "appearance" in printed.out and "michelson" in printed.out  # the statistics table, as before
    pic = _read(out)
    assert pic.shape == (mt.GAP_PX + 2 * (mt.LABEL_PX + 240 + mt.GAP_PX), mt.GAP_PX + 2 * (320 + mt.GAP_PX))
    out.unlink()
    assert run_cli(["appearance", str(seqs["wide"]), "--montage", str(out), "--tiles", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["sequences"][0]["sequence"] == str(seqs["wide"])  # still one JSON
    assert _read(out).shape == (mt.GAP_PX + mt.LABEL_PX + 240 + mt.GAP_PX, mt.GAP_PX + 320 + mt.GAP_PX)
    assert run_cli(["appearance", str(seqs["plains"]), "--montage", str(out), "--tiles", "17"]) == 2
    assert "--tiles = 17 is not allowed" in capsys.readouterr().err
    assert run_cli(["appearance", str(seqs["plains"]), "--tiles", "3"]) == 2  # no picture to lay out
    assert "--tiles = 3 is not allowed" in capsys.readouterr().err


def test_each_row_is_labelled_with_its_sequence_camera_and_frames(seqs):
    assert mt.choose_row(read_sequence(seqs["plains"]), 3).label() == "plains-96x72: cam0, frames 0, 3, 6"
    assert mt.choose_row(read_sequence(seqs["wide"]), 1).label() == "wide-128x72: cam0, frame 0"
