"""Issue #25: whatever scores or checks a sequence verifies what it relies on (the checksums of
images, masks and detections, the rows sequence.json promises, labels that are numbers) and
refuses, in one line, anything that is not what the sequence records; JSON output is valid JSON."""

from __future__ import annotations

import json
import math
import shutil

import cv2
import numpy as np
import pandas as pd
import pytest
from horizon_bench.benchmark import scoring
from horizon_bench.benchmark.cli import run_cli
from horizon_bench.core.errors import HorizonBenchError, SequenceError
from horizon_bench.core.jsontext import json_text
from horizon_bench.core.tables import detections_path, frames_path, scores_path
from horizon_bench.detector.base import Detection, Detector
from horizon_bench.detector.runner import run_on_sequence
from horizon_bench.scenes.lines import HorizonLine
from horizon_bench.scenes.sequence import read_sequence

GENERATE = ["--frames", "3", "--resolution", "64x48", "--renderer", "analytic", "--samples", "1"]


def _made(root, seed: int):
    assert run_cli(["generate", "paper-plains", "--out", str(root), "--seed", str(seed), *GENERATE]) == 0
    assert run_cli(["detect", str(root), "--detector", "ahrs-only"]) == 0
    return root


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """Two tiny analytic renders of different seeds, each with ahrs-only detections."""
    base = tmp_path_factory.mktemp("integrity")
    return _made(base / "seq", 1), _made(base / "other", 2)


@pytest.fixture
def seq(rendered, tmp_path):
    return shutil.copytree(rendered[0], tmp_path / "seq")


def _one_line_error(args, capsys, code: int = 2) -> str:
    capsys.readouterr()
    assert run_cli([str(a) for a in args]) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and "Traceback" not in err, err
    return err


def _strict_json(text: str):
    """JSON as any strict reader takes it: a bare NaN or Infinity token is an error."""
    return json.loads(text, parse_constant=lambda token: pytest.fail(f"not JSON: {token}"))


def _first_mask(seq):
    f = pd.read_parquet(frames_path(seq))
    return seq / f["mask"].iloc[0]


def _zero_masks(seq):
    for p in (seq / "masks").rglob("*.png"):
        cv2.imwrite(str(p), np.zeros((48, 64), np.uint8))


def _unrendered(seq, row: int):
    f = pd.read_parquet(frames_path(seq))
    f.loc[row, ["image", "image_sha256"]] = None  # as a killed render leaves a row (its item in the journal)
    f.to_parquet(frames_path(seq), index=False)


def _other_detections(seq, other):
    for suffix in (".parquet", ".json"):
        shutil.copy(other / "detections" / f"ahrs-only{suffix}", seq / "detections" / f"ahrs-only{suffix}")


@pytest.mark.parametrize(
    ("fault", "says"),
    [
        (lambda seq, other: _other_detections(seq, other),
         "detector ahrs-only ran on another image at frame 0, camera cam0"),
        (lambda seq, other: _zero_masks(seq), "the mask of frame 0, camera cam0 differs from the SHA-256"),
        (lambda seq, other: _first_mask(seq).unlink(), "the mask of frame 0, camera cam0 cannot be read"),
        (lambda seq, other: detections_path(seq, "ahrs-only").write_bytes(
            pd.read_parquet(detections_path(seq, "ahrs-only")).iloc[1:].to_parquet(index=False)),
         "detector ahrs-only has no row of frame 0, camera cam0"),
        (lambda seq, other: _unrendered(seq, 5), "1 of 6 rows have no image yet (an unfinished render)"),
    ],
)  # fmt: skip
def test_score_refuses_inputs_that_are_not_what_the_sequence_records(rendered, seq, capsys, fault, says):
    fault(seq, rendered[1])
    err = _one_line_error(["score", seq], capsys)
    assert says in err and str(seq) in err
    assert not scores_path(seq, "ahrs-only").exists()


def test_the_cluster_path_verifies_masks_too(seq):
    """``detached`` (the client) and ``score_task`` (a worker, given bytes) both check each mask."""
    s = read_sequence(seq)
    portable, masks = scoring.detached(s)
    tables = {"ahrs-only": pd.read_parquet(detections_path(seq, "ahrs-only"))}
    rel = s.frames["mask"].iloc[1]
    tampered = {**masks, rel: cv2.imencode(".png", np.zeros((48, 64), np.uint8))[1].tobytes()}
    with pytest.raises(SequenceError, match="the mask of frame 0, camera cam1 differs from the SHA-256"):
        scoring.score_task(portable, tables, tampered, "ahrs-only")
    _zero_masks(seq)
    with pytest.raises(SequenceError, match="the mask of frame 0, camera cam0 differs from the SHA-256"):
        scoring.detached(s)


@pytest.mark.parametrize(
    "content",
    [b"\x8f\x00\xffrandom bytes\x01", b'{"detector": "ahrs-only", "par', b'{"params": [1, 2]}', b"[1, 2]"],
    ids=["random-bytes", "truncated", "params-not-a-table", "not-an-object"],
)
def test_score_with_a_corrupt_detection_record_is_one_line(seq, capsys, content):
    path = seq / "detections" / "ahrs-only.json"
    path.write_bytes(content)
    err = _one_line_error(["score", seq], capsys)
    assert f"{path}: " in err and "horizon-bench detect" in err
    assert not scores_path(seq, "ahrs-only").exists()


def _nan_label(f: pd.DataFrame) -> pd.DataFrame:
    f = f.copy()
    f.loc[3, "gt_roll_deg"] = math.nan
    return f


@pytest.mark.parametrize(
    ("change", "says"),
    [
        (lambda f: pd.concat([f, f.iloc[:2]]), "frame 0, camera cam0 appears more than once in the frames table"),
        (lambda f: f.iloc[:-1], "5 rows, sequence.json promises 6 rows (3 frames x 2 cameras); no row of frame 2,"
                                " camera cam1"),
        (lambda f: pd.concat([f, f.iloc[:1].assign(frame=7)]), "row frame 7, camera cam0 lies outside the 3 frames"),
        (_nan_label, "label column 'gt_roll_deg' is nan, not a finite number, at frame 1, camera cam1"),
        (lambda f: f.assign(t_s=f.t_s.where(f.index != 3)), "column 't_s' is nan at frame 1, camera cam1;"
                                                             " the time must be a finite number on every row"),
        (lambda f: f.assign(altitude_m=f.altitude_m.where(f.index != 3, math.inf)),
         "column 'altitude_m' is inf at frame 1, camera cam1; a rendered sequence's altitude must be a finite"),
        (lambda f: f.assign(ahrs_pitch_deg=f.ahrs_pitch_deg.where(f.index != 3)),
         "column 'ahrs_pitch_deg' is nan at frame 1, camera cam1; the AHRS prior must be finite on every row,"
         " or NaN on every row (no AHRS), not a mix"),
    ],
    ids=["duplicated", "missing", "outside", "nan-label", "nan-time", "inf-altitude", "ahrs-mix"],
)  # fmt: skip
@pytest.mark.parametrize("command", [["score"], ["check"], ["detect", "--detector", "ahrs-only"]])
def test_a_frame_table_unlike_its_promise_is_refused_by_every_consumer(seq, capsys, change, says, command):
    path = frames_path(seq)
    change(pd.read_parquet(path)).to_parquet(path, index=False)
    before = path.read_bytes()
    err = _one_line_error([command[0], seq, *command[1:]], capsys)
    assert err.startswith(f"error: {path}: {says}"), err
    assert path.read_bytes() == before


def _replace(seq, rel):
    f = pd.read_parquet(frames_path(seq))
    shutil.copy(seq / f.image.iloc[0], seq / rel)


@pytest.mark.parametrize(
    ("fault", "says"),
    [
        (lambda seq, rel: (seq / rel).unlink(), "is missing"),
        (_replace, "differs from the SHA-256 frames.parquet records"),
        (lambda seq, rel: (seq / rel).write_bytes((seq / rel).read_bytes()[:100]),
         "differs from the SHA-256 frames.parquet records"),
    ],
    ids=["deleted", "replaced", "truncated"],
)  # fmt: skip
@pytest.mark.parametrize("remeasure", [False, True])
def test_check_verifies_every_image_before_it_measures(seq, capsys, fault, says, remeasure):
    f = pd.read_parquet(frames_path(seq))
    rel = f.image.iloc[3]
    fault(seq, rel)
    before = frames_path(seq).read_bytes()
    capsys.readouterr()
    assert run_cli(["check", str(seq), "--json", *(["--remeasure"] if remeasure else [])]) == 1
    out = _strict_json(capsys.readouterr().out)
    assert len(out["problems"]) == 1 and out["problems"][0].startswith(f"frame 1, camera cam1: image {rel} {says}")
    assert frames_path(seq).read_bytes() == before  # nothing measured, nothing stored
    assert run_cli(["check", str(seq)]) == 1
    text = capsys.readouterr().out
    assert f"  frame 1, camera cam1: image {rel} {says}" in text and "shows its horizon" not in text


def test_check_of_a_labels_only_sequence_says_there_are_no_images(tmp_path, capsys):
    root = tmp_path / "labels"
    assert run_cli(["generate", "paper-plains", "--out", str(root), "--frames", "2", "--labels-only"]) == 0
    capsys.readouterr()
    assert run_cli(["check", str(root)]) == 0
    out = capsys.readouterr().out
    assert "no images to check" in out and "4 rows" in out and "shows its horizon" not in out
    assert run_cli(["check", str(root), "--json"]) == 0
    r = _strict_json(capsys.readouterr().out)
    assert r["images"] == 0 and r["measured"] == 0 and r["median_contrast"] is None


def test_score_json_is_valid_json_and_the_same_when_reused(seq, capsys):
    """No detection at all: every error statistic is undefined, written as null, read back as NaN."""
    path = detections_path(seq, "ahrs-only")
    pd.read_parquet(path).assign(valid=False).to_parquet(path, index=False)
    outputs = []
    for _ in range(2):  # computed, then reused from scores/NAME.json
        capsys.readouterr()
        assert run_cli(["score", str(seq), "--json"]) == 0
        outputs.append(capsys.readouterr().out)
    assert outputs[0] == outputs[1]
    summary = _strict_json(outputs[0])["detectors"]["ahrs-only"]
    assert summary["valid_frames"] == 0 and summary["roll_mae_deg"] is None
    assert _strict_json((seq / "scores" / "ahrs-only.json").read_text())["roll_mae_deg"] is None
    assert math.isnan(scoring.score_one(read_sequence(seq), "ahrs-only")["roll_mae_deg"])


def test_json_text_writes_null_for_every_non_finite_number():
    data = {"a": math.nan, "b": [math.inf, -math.inf, 1.5], "c": (np.float64("nan"), {"d": 2})}
    assert json_text(data) == '{"a": null, "b": [null, null, 1.5], "c": [null, {"d": 2}]}'
    assert json_text({"x": object()}, default=lambda o: math.nan) == '{"x": null}'


def test_a_sequence_without_ahrs_has_nan_priors_on_every_row(seq, capsys):
    """What the public datasets' importers write: no AHRS at all is not a mix, and reads."""
    path = frames_path(seq)
    f = pd.read_parquet(path)
    f.assign(ahrs_yaw_deg=math.nan, ahrs_pitch_deg=math.nan, ahrs_roll_deg=math.nan).to_parquet(path, index=False)
    assert read_sequence(seq).frames["ahrs_roll_deg"].isna().all()


@pytest.mark.parametrize(
    ("value", "shown"),
    [(None, "= null is not allowed"), (4.5, "= 4.5 is not allowed"), (math.inf, "= Infinity is not allowed"),
     (True, "= true is not allowed"), (-3, "= -3 is not allowed"), (0, "= 0 is not allowed"),
     ("3", '= "3" is not allowed'), ("absent", "is missing")],
)  # fmt: skip
@pytest.mark.parametrize("command", ["score", "check"])
def test_a_frame_count_that_is_not_a_whole_number_is_refused(seq, capsys, value, shown, command):
    path = seq / "sequence.json"
    meta = json.loads(path.read_text())
    if value == "absent":
        del meta["frames"]
    else:
        meta["frames"] = value
    path.write_text(json.dumps(meta))  # Python writes inf as Infinity; 1e400 reads back as inf too
    err = _one_line_error([command, seq], capsys)
    assert err.startswith(f"error: {path}: frames {shown}: must be a whole number >= 1"), err
    assert not scores_path(seq, "ahrs-only").exists()


@pytest.mark.parametrize("column", ["nx", "d", "roll_deg", "pitch_deg"])
def test_score_refuses_a_valid_detection_without_a_finite_line(seq, capsys, column):
    path = detections_path(seq, "ahrs-only")
    t = pd.read_parquet(path)
    t.loc[4, column] = math.nan  # frame 2, camera cam0; frames 0 and 1 are intact
    t.to_parquet(path, index=False)
    err = _one_line_error(["score", seq, "--json"], capsys)
    assert err.startswith(f"error: {path}: row frame 2, camera cam0 is valid but its '{column}' is nan"), err
    assert err.rstrip().endswith(f"rerun  horizon-bench detect {seq} --detector ahrs-only --name ahrs-only")
    assert not scores_path(seq, "ahrs-only").exists()


class _Broken(Detector):
    """Says it found a horizon, but its line is not a line."""

    name = "broken"
    line: HorizonLine | None = None

    def detect(self, image, frame):
        return Detection(valid=True, line=self.line, polyline_px=[np.zeros((2, 2))])


@pytest.mark.parametrize(
    ("line", "says"),
    [(HorizonLine(0.0, 1.0, math.nan), "d = nan"), (HorizonLine(math.inf, 1.0, 0.0), "nx = inf"),
     (None, "nx = no line")],
)  # fmt: skip
def test_detect_refuses_a_valid_detection_without_a_finite_line(seq, line, says):
    s = read_sequence(seq)
    det = _Broken()
    det.line = line
    with pytest.raises(HorizonBenchError) as exc:
        run_on_sequence(s, det)
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith(f"detector broken: frame 0, camera cam0: returned valid=True with {says};"), msg
    assert not detections_path(seq, "broken").exists() and not (seq / "detections" / "broken.json").exists()


def test_a_detection_table_without_its_record_is_scored_with_a_warning(seq, capsys):
    """A table made outside detect (docs/design.md) or a detect cut between its two writes."""
    (seq / "detections" / "ahrs-only.json").unlink()
    capsys.readouterr()
    assert run_cli(["score", str(seq), "--json"]) == 0
    out, err = capsys.readouterr()
    assert err.count("\n") == 1 and err.startswith(f"warning: {detections_path(seq, 'ahrs-only')}: no ahrs-only.json")
    summary = _strict_json(out)["detectors"]["ahrs-only"]
    assert summary["valid_frames"] == 6 and "params" not in summary
