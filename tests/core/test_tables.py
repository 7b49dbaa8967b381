"""The sequence tables' typed readers and writers: what goes in comes out, and a malformed,
truncated or foreign file is one line naming the file and the column."""

import re

import numpy as np
import pandas as pd
import pytest
from horizon_bench.core import tables
from horizon_bench.core.errors import HorizonBenchError, SequenceError
from horizon_bench.scenes.labels import make_labels
from horizon_bench.scenes.spec import load_spec, with_overrides


def _frames() -> pd.DataFrame:
    # Labels only: image and mask are null in every row, as before rendering.
    return make_labels(with_overrides(load_spec("sea"), frames=3, resolution=(64, 48))).frames


def _detections() -> pd.DataFrame:
    return pd.DataFrame({
        "frame": [0, 0, 1, 1], "camera": ["cam0", "cam1", "cam0", "cam1"], "valid": [True, False, True, True],
        "nx": [0.1, np.nan, 0.0, -0.2], "ny": [0.995, np.nan, 1.0, 0.98], "d": [0.01, np.nan, -0.2, 0.05],
        "roll_deg": [5.7, np.nan, 0.0, -11.5], "pitch_deg": [0.6, np.nan, -11.3, 2.9], "score": [0.2, np.nan, 0.1, 0.3],
        "runtime_s": [1e-3, 2e-3, 1e-3, 1e-3], "polyline_px": ["[[[0.0, 1.5], [63.0, 2.5]]]", "[]", "[]", "[]"],
        "image_sha256": pd.Series(["ab" * 32, None, "cd" * 32, "ef" * 32], dtype="string"),
        "overflows": [0, 0, 3, 0],  # a detector's own column rides along
    })  # fmt: skip


def _scores() -> pd.DataFrame:
    return pd.DataFrame({
        "frame": [0, 1], "camera": ["cam0", "cam0"], "visible": [True, True], "seen": [True, False],
        "valid": [True, False], "roll_err_deg": [0.3, np.nan], "pitch_err_deg": [-0.1, np.nan],
        "hlw_error": [0.004, np.nan], "center_err_px": [1.2, np.nan], "mask_error_pct": [0.5, 100.0],
        "att_roll_err_deg": [0.3, np.nan], "att_pitch_err_deg": [-0.1, np.nan],
    })  # fmt: skip


TABLES = {
    "frames": (_frames, tables.write_frames, tables.read_frames, "visible"),
    "detections": (_detections, tables.write_detections, tables.read_detections, "valid"),
    "scores": (_scores, tables.write_scores, tables.read_scores, "seen"),
}


@pytest.mark.parametrize("which", TABLES)
def test_each_table_round_trips(tmp_path, which):
    make, write, read, _ = TABLES[which]
    df = make()
    path = write(tmp_path / "t.parquet", df)
    back = read(path)
    pd.testing.assert_frame_equal(back, df)
    # An ordinary Parquet file: pandas reads the same table without the project's reader.
    pd.testing.assert_frame_equal(pd.read_parquet(path), df)
    assert not [p.name for p in tmp_path.iterdir() if p.name != "t.parquet"]  # no temporary file left


def test_the_frames_schema_is_the_documented_one():
    # docs/design.md's table of frames.parquet columns is the contract users read.
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / "docs" / "design.md").read_text(encoding="utf-8")
    section = doc.split("`frames.parquet` has one row per frame and camera")[1].split("\n\n", 2)[1]
    documented = re.findall(r"`([a-z_0-9]+)`", "".join(line.split("|")[1] for line in section.splitlines()[2:]))
    assert tuple(documented) == tables.FRAMES.names


def _write_raw(path, df: pd.DataFrame):
    df.to_parquet(path, index=False)  # around the checked writer, as another program could
    return path


def _one_line(exc: pytest.ExceptionInfo, path) -> str:
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith(f"{path}: ")
    assert isinstance(exc.value, SequenceError) and isinstance(exc.value, HorizonBenchError)
    return msg[len(f"{path}: ") :]


@pytest.mark.parametrize("which", TABLES)
def test_a_missing_column_names_it(tmp_path, which):
    make, _, read, column = TABLES[which]
    path = _write_raw(tmp_path / "t.parquet", make().drop(columns=[column]))
    with pytest.raises(tables.TableError) as exc:
        read(path)
    assert _one_line(exc, path) == f"not a {which} table, missing column(s) {column}"


@pytest.mark.parametrize(
    ("which", "column", "value", "says"),
    [
        ("detections", "valid", "yes", "column 'valid' of the detections table is large_string, must be boolean"),
        ("detections", "frame", 0.5, "column 'frame' of the detections table is double, must be integer"),
        ("detections", "nx", "0.1", "column 'nx' of the detections table is large_string, must be number"),
        ("detections", "camera", 7, "column 'camera' of the detections table is int64, must be text"),
        ("frames", "visible", 1, "column 'visible' of the frames table is int64, must be boolean"),
        ("scores", "mask_error_pct", True, "column 'mask_error_pct' of the scores table is bool, must be number"),
    ],
)
def test_a_column_of_the_wrong_kind_names_it(tmp_path, which, column, value, says):
    make, _, read, _ = TABLES[which]
    df = make()
    df[column] = value
    path = _write_raw(tmp_path / "t.parquet", df)
    with pytest.raises(tables.TableError) as exc:
        read(path)
    assert _one_line(exc, path) == says


def test_missing_values_only_where_the_schema_allows_them(tmp_path):
    df = _detections()
    df["camera"] = pd.Series(["cam0", None, "cam0", "cam1"], dtype="string")
    path = _write_raw(tmp_path / "t.parquet", df)
    with pytest.raises(tables.TableError) as exc:
        tables.read_detections(path)
    assert _one_line(exc, path) == "column 'camera' of the detections table has missing values"
    df = _frames()
    assert df["image"].isna().all()  # null until rendered: allowed
    df["camera"] = None
    path = _write_raw(tmp_path / "f.parquet", df)
    with pytest.raises(tables.TableError) as exc:
        tables.read_frames(path)
    assert _one_line(exc, path) == "column 'camera' of the frames table holds no values"


@pytest.mark.parametrize("which", TABLES)
def test_a_truncated_file_is_one_line(tmp_path, which):
    make, write, read, _ = TABLES[which]
    path = write(tmp_path / "t.parquet", make())
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(tables.TableError) as exc:
        read(path)
    assert _one_line(exc, path).startswith("not a readable Parquet table (")


@pytest.mark.parametrize("content", [b"frame,camera,valid\n0,cam0,true\n", b"", b"PAR1"])
def test_a_file_that_is_not_parquet_is_one_line(tmp_path, content):
    path = tmp_path / "t.parquet"
    path.write_bytes(content)
    with pytest.raises(tables.TableError) as exc:
        tables.read_detections(path)
    assert _one_line(exc, path).startswith("not a readable Parquet table (")


def test_a_missing_file_is_one_line(tmp_path):
    with pytest.raises(tables.TableError) as exc:
        tables.read_scores(tmp_path / "none.parquet")
    assert _one_line(exc, tmp_path / "none.parquet") == "no such scores table"


@pytest.mark.parametrize("which", TABLES)
def test_a_repeated_frame_and_camera_is_refused_by_reader_and_writer(tmp_path, which):
    make, write, read, _ = TABLES[which]
    df = make()
    twice = pd.concat([df, df.iloc[[1]]], ignore_index=True)  # a row counted twice
    f, c = df.frame.iloc[1], df.camera.iloc[1]
    says = f"frame {f}, camera {c} appears more than once in the {which} table (2 rows share their frame and camera)"
    path = _write_raw(tmp_path / "t.parquet", twice)
    with pytest.raises(tables.TableError) as exc:
        read(path)
    assert _one_line(exc, path) == f"{says}; each must appear once"
    good = write(tmp_path / "good.parquet", df)
    before = good.read_bytes()
    with pytest.raises(tables.TableError, match=re.escape(says)):
        write(good, twice)
    assert good.read_bytes() == before


def test_a_writer_refuses_a_malformed_table_and_leaves_the_old_file(tmp_path):
    path = tables.write_detections(tmp_path / "t.parquet", _detections())
    before = path.read_bytes()
    with pytest.raises(tables.TableError, match=re.escape(f"{path}: not a detections table, missing column(s) score")):
        tables.write_detections(path, _detections().drop(columns=["score"]))
    bad = _detections()
    bad["polyline_px"] = 3  # an optional column is checked when present
    with pytest.raises(tables.TableError, match="column 'polyline_px' of the detections table is int64, must be text"):
        tables.write_detections(path, bad)
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["t.parquet"]


@pytest.mark.parametrize("column", ["nx", "ny", "d", "roll_deg", "pitch_deg"])
@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_a_valid_detection_needs_a_finite_line_on_read_and_write(tmp_path, column, value):
    """A valid row whose line is not finite is refused, naming the row and the column; an invalid
    row's NaN line is what "no detection" means and stays allowed (row frame 0, camera cam1)."""
    bad = _detections()
    bad.loc[2, column] = value
    says = f"row frame 1, camera cam0 is valid but its '{column}' is {value!r}, not a finite number"
    path = tables.write_detections(tmp_path / "t.parquet", _detections())
    before = path.read_bytes()
    with pytest.raises(tables.TableError, match=re.escape(f"{path}: {says}")):
        tables.write_detections(path, bad)
    assert path.read_bytes() == before
    bad.to_parquet(path, index=False)  # written by something else
    with pytest.raises(tables.TableError) as exc:
        tables.read_detections(path)
    assert _one_line(exc, path).startswith(says)
