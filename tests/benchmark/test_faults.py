"""Issue #13: resume, caching and input handling that lose nothing under faults.

Process-level faults (kills, concurrent runs, locks held by another process) are tested with real
processes of the command line; refusals of bad input run it in this process (``tests.conftest.here``).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from subprocess import PIPE

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from horizon_bench.benchmark.cli import app
from horizon_bench.benchmark.scoring import score_one
from horizon_bench.benchmark.suite import load_suite
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.files import atomic_write_bytes
from horizon_bench.core.images import read_image, write_png
from horizon_bench.core.locking import sequence_lock
from horizon_bench.core.names import check_name
from horizon_bench.detector.base import make_detector
from horizon_bench.detector.runner import run_on_sequence
from horizon_bench.scenes.sequence import SequenceError, read_sequence
from typer.testing import CliRunner

from tests.conftest import write_analytic_sequence

HB = [sys.executable, "-m", "horizon_bench.benchmark.cli"]
ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()


def cli(*args: str, **kw) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "200"}
    return subprocess.run([*HB, *map(str, args)], capture_output=True, text=True, env=env, timeout=300, **kw)


def invoke_ok(*args: str | Path) -> None:
    """A command in this process, which must succeed: for the runs a test compares with, which are
    not about processes."""
    res = runner.invoke(app, [str(a) for a in args])
    assert res.exit_code == 0, res.output


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def detections_digest(path: Path) -> str:
    """The detection table without its timings (which differ between runs)."""
    t = pd.read_parquet(path).drop(columns=["runtime_s"])
    return hashlib.sha256(t.to_csv(index=False).encode()).hexdigest()


@pytest.fixture(scope="session")
def small_seq(tmp_path_factory) -> Path:
    return write_analytic_sequence(tmp_path_factory.mktemp("faults") / "seq", frames=3, resolution=(320, 240))


@pytest.fixture
def seq(small_seq, tmp_path) -> Path:
    return shutil.copytree(small_seq, tmp_path / "seq")


# -- names are names ------------------------------------------------------------------------------
@pytest.mark.parametrize("bad", ["../frames", "../../x", "/abs/path", "a/b", "..", ".hidden", ""])
def test_names_with_separators_or_dot_dot_are_refused(bad):
    with pytest.raises(HorizonBenchError, match="not a path"):
        check_name("--name", bad)
    assert check_name("--name", "gs-fast_v1.2") == "gs-fast_v1.2"


def test_detect_name_cannot_overwrite_the_frame_table(seq, here):
    before = sha(seq / "frames.parquet")
    r = here("detect", seq, "--detector", "ahrs-only", "--name", "../frames")
    assert r.returncode == 2 and r.stderr.startswith("error: --name = '../frames'") and "Traceback" not in r.stderr
    assert sha(seq / "frames.parquet") == before


def test_suite_presets_and_detector_names_are_names(tmp_path):
    for body in (
        '[[sequences]]\npreset = "../../x.toml"\n[[detectors]]\ndetector = "ahrs-only"\n',
        '[[sequences]]\npreset = "/abs/x.toml"\n[[detectors]]\ndetector = "ahrs-only"\n',
        '[[sequences]]\npreset = "sea"\n[[detectors]]\ndetector = "ahrs-only"\nname = "../../../x"\n',
    ):
        p = tmp_path / "s.toml"
        p.write_text('name = "t"\n' + body)
        with pytest.raises(HorizonBenchError, match="not a path"):
            load_suite(p)


def test_a_suite_is_validated_whole_before_any_work(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('name = "t"\n[[sequences]]\npreset = "sea"\n[[detectors]]\ndetector = "no-such"\n')
    with pytest.raises(HorizonBenchError, match=r"detectors\[0\].*no-such"):
        load_suite(p)
    p.write_text('name = "t"\n[[sequences]]\npreset = "sea"\n[[detectors]]\ndetector = "hough"\nparams = {x = 1}\n')
    with pytest.raises(HorizonBenchError, match=r"detectors\[0\]"):
        load_suite(p)


# -- files honour the umask -----------------------------------------------------------------------
def test_atomic_writes_honour_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        atomic_write_bytes(tmp_path / "a.bin", b"x")
        os.umask(0o077)
        atomic_write_bytes(tmp_path / "b.bin", b"x")
    finally:
        os.umask(old)
    assert (tmp_path / "a.bin").stat().st_mode & 0o777 == 0o644
    assert (tmp_path / "b.bin").stat().st_mode & 0o777 == 0o600


# -- stale results ---------------------------------------------------------------------------------
def test_a_changed_image_recomputes_only_its_row(seq):
    det = make_detector("gradient-sampling")
    first = run_on_sequence(read_sequence(seq), det)
    table = pd.read_parquet(first.path)
    s = read_sequence(seq)
    row = s.frames.iloc[2]
    img = read_image(seq / row.image)
    write_png(seq / row.image, np.ascontiguousarray(img[:, ::-1]))  # same size, other content
    again = run_on_sequence(read_sequence(seq), det)
    assert not again.up_to_date and again.skipped == len(s.frames) - 1
    new = pd.read_parquet(again.path)
    assert new.image_sha256[2] == sha(seq / row.image) != table.image_sha256[2]
    assert run_on_sequence(read_sequence(seq), det).up_to_date


def test_an_image_that_differs_from_its_recorded_checksum_is_reported(seq, here):
    f = pd.read_parquet(seq / "frames.parquet")
    f["image_sha256"] = [sha(seq / p) for p in f.image]
    f.loc[1, "image_sha256"] = "0" * 64
    f.to_parquet(seq / "frames.parquet")
    r = here("detect", seq, "--detector", "ahrs-only")
    assert r.returncode == 2 and f.image[1] in r.stderr and "SHA-256" in r.stderr


def test_an_image_of_the_wrong_size_is_reported_by_frame(seq, here):
    s = read_sequence(seq)
    write_png(seq / s.frames.image[3], np.zeros((10, 10), np.uint16))
    r = here("detect", seq, "--detector", "ahrs-only")
    assert r.returncode == 2 and "frame 1" in r.stderr and "10x10" in r.stderr


def test_a_corrupt_detection_table_is_not_up_to_date(seq):
    det = make_detector("ahrs-only")
    res = run_on_sequence(read_sequence(seq), det)
    res.path.write_bytes(res.path.read_bytes()[:100])
    again = run_on_sequence(read_sequence(seq), det)
    assert not again.up_to_date and again.skipped == 0
    assert len(pd.read_parquet(again.path)) == len(read_sequence(seq).frames)


def test_scores_are_recomputed_only_when_their_inputs_change(seq):
    s = read_sequence(seq)
    run_on_sequence(s, make_detector("ahrs-only"))
    score_one(s, "ahrs-only")
    path = seq / "scores" / "ahrs-only.parquet"
    stamp = path.stat().st_mtime_ns
    score_one(read_sequence(seq), "ahrs-only")
    assert path.stat().st_mtime_ns == stamp  # same inputs: not rewritten
    run_on_sequence(read_sequence(seq), make_detector("gradient-sampling"), "ahrs-only")
    score_one(read_sequence(seq), "ahrs-only")
    assert path.stat().st_mtime_ns != stamp


def test_a_truncated_detection_table_is_one_line(seq, here):
    run_on_sequence(read_sequence(seq), make_detector("ahrs-only"))
    p = seq / "detections" / "ahrs-only.parquet"
    p.write_bytes(p.read_bytes()[:50])
    r = here("score", seq)
    assert r.returncode == 2 and r.stderr.startswith("error: ") and "Traceback" not in r.stderr


# -- bad sequence directories ------------------------------------------------------------------------
@pytest.mark.parametrize("what", ["list", "no-cameras", "truncated-frames", "corrupt-frames"])
def test_broken_sequences_are_one_line(seq, what, here):
    meta = json.loads((seq / "sequence.json").read_text())
    if what == "list":
        (seq / "sequence.json").write_text("[1, 2]")
    elif what == "no-cameras":
        del meta["cameras"]
        (seq / "sequence.json").write_text(json.dumps(meta))
    elif what == "truncated-frames":
        p = seq / "frames.parquet"
        p.write_bytes(p.read_bytes()[:200])
    else:
        (seq / "frames.parquet").write_bytes(b"not parquet at all" * 10)
    with pytest.raises(SequenceError):
        read_sequence(seq)
    r = here("detect", seq)
    assert r.returncode == 2 and r.stderr.startswith("error: ") and "Traceback" not in r.stderr


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("mount", [1, 2, 3], "cameras.cam0.mount must be a table of yaw_deg, pitch_deg, roll_deg (deg), got a list"),
        ("mount", "forward", "cameras.cam0.mount must be a table of yaw_deg, pitch_deg, roll_deg (deg), got a string"),
        ("mount_true", [0], "cameras.cam0.mount_true must be a table"),
        ("mount", {"yaw": 1.0}, "cameras.cam0.mount has unknown key(s) yaw; allowed: yaw_deg, pitch_deg, roll_deg"),
        ("world", [1], "'world' must be a table (JSON object), got a list"),
        ("spec", "paper-plains", "'spec' must be a table (JSON object), got a string"),
        ("render_settings", [4], "'render_settings' must be a table (JSON object), got a list"),
    ],
)
def test_sequence_fields_that_must_be_tables_are_one_line(seq, field, value, message, here):
    meta = json.loads((seq / "sequence.json").read_text())
    if field.startswith("mount"):
        meta["cameras"]["cam0"][field] = value
    else:
        meta[field] = value
    (seq / "sequence.json").write_text(json.dumps(meta))
    with pytest.raises(SequenceError, match=message.replace("(", r"\(").replace(")", r"\)")):
        read_sequence(seq)
    for args in (["detect", seq], ["check", seq]):
        r = here(*args)
        assert r.returncode == 2 and r.stderr.startswith("error: ") and message in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1


def test_sweep_takes_the_sequence_lock(tmp_path):
    """A sweep on a sequence another run holds is refused naming the holder, before any work."""
    from horizon_bench.benchmark.suite import SequenceEntry, sequence_dir

    entry = {"preset": "paper-plains", "frames": 2, "resolution": "64x48", "renderer": "analytic", "samples": 1}
    sweep = tmp_path / "s.toml"
    sweep.write_text(
        'name = "s"\nahrs = ["paper-like"]\ndetector = "gradient-sampling"\n[sequence]\n'
        + "".join(f"{k} = {json.dumps(v)}\n" for k, v in entry.items())
        + "[grid]\nsamples = [10]\n"
    )
    root = sequence_dir(tmp_path / "data", SequenceEntry(**entry, ahrs="paper-like"))
    with sequence_lock(root, what="test"):
        r = cli("sweep", sweep, "--data", tmp_path / "data", "--out", tmp_path / "out")
    assert r.returncode == 2 and f"pid {os.getpid()}" in r.stderr and "in use by another run" in r.stderr, r.stderr
    assert not (root / "sequence.json").exists() and not (tmp_path / "out").exists()


def test_check_remeasure_writes_only_under_the_sequence_lock(seq):
    """``check`` rewrites frames.parquet when it measures (``--remeasure``, or a table without the
    picture columns): while another run holds the lock that is refused naming the holder, and the
    table stays as it was; a ``check`` that only reads the stored columns needs no lock."""
    before = sha(seq / "frames.parquet")
    with sequence_lock(seq, what="test"):
        r = cli("check", seq)  # no picture columns yet: it must measure, so write
        assert r.returncode == 2 and f"pid {os.getpid()}" in r.stderr and "in use by another run" in r.stderr, r.stderr
        assert sha(seq / "frames.parquet") == before
    assert cli("check", seq).returncode == 0
    measured = sha(seq / "frames.parquet")
    assert measured != before
    with sequence_lock(seq, what="test"):
        assert cli("check", seq).returncode == 0
        r = cli("check", seq, "--remeasure")
        assert r.returncode == 2 and "in use by another run" in r.stderr, r.stderr
    assert sha(seq / "frames.parquet") == measured


LABELS_ONLY = ["generate", "sea", "--frames", "2", "--labels-only"]


@pytest.fixture(scope="session")
def labels_only(tmp_path_factory) -> Path:
    """A whole ``LABELS_ONLY`` sequence, made once in this process: the tests copy it to break it."""
    out = tmp_path_factory.mktemp("labels-only") / "out"
    invoke_ok(*LABELS_ONLY, "--out", out)
    return out


@pytest.mark.parametrize("what", ["file", "corrupt-json", "corrupt-frames", "under-a-file"])
def test_generate_onto_broken_places_is_one_line(tmp_path, what, request, here):
    out = tmp_path / "out"
    if what == "file":
        out.write_text("x")
    elif what == "under-a-file":
        (tmp_path / "f").write_text("x")
        out = tmp_path / "f" / "out"
    else:
        shutil.copytree(request.getfixturevalue("labels_only"), out)
        if what == "corrupt-json":
            (out / "sequence.json").write_text("{")
        else:
            (out / "frames.parquet").write_bytes(b"junk")
    r = here(*LABELS_ONLY, "--out", out)
    assert r.returncode == 2 and r.stderr.startswith("error: ") and "Traceback" not in r.stderr, r.stderr


def test_search_parameters_are_bounded_in_candidates():
    for param in ("deg_step=1e-7", "shift_step_px=1e-6"):
        with pytest.raises(HorizonBenchError, match=r"candidate lines; at most 1e\+06"):
            make_detector("gradient-sampling", [param])
    with pytest.raises(HorizonBenchError, match="rolls"):
        make_detector("ettinger", ["roll_step_deg=1e-6"])


# -- races -------------------------------------------------------------------------------------------
def test_a_held_sequence_is_refused_naming_the_holder(seq):
    with sequence_lock(seq, what="test"):
        r = cli("detect", seq, "--detector", "ahrs-only")
    assert r.returncode == 2 and f"pid {os.getpid()}" in r.stderr
    assert cli("detect", seq, "--detector", "ahrs-only").returncode == 0


@pytest.mark.slow
def test_concurrent_detects_never_abort(seq):
    """Eight pairs of concurrent runs (the second waits for the lock): both exit 0, every time."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for i in range(8):
        shutil.rmtree(seq / "detections", ignore_errors=True)
        procs = [
            subprocess.Popen([*HB, "detect", str(seq), "--wait"], env=env, stdout=PIPE, stderr=PIPE) for _ in range(2)
        ]
        codes = [p.wait(timeout=300) for p in procs]
        errs = [p.stderr.read().decode() for p in procs]
        assert codes == [0, 0], (i, errs)


# -- kills -------------------------------------------------------------------------------------------
# A command of the real command line that works until it is stopped; its ``finally`` stands for
# the cleanup of a real one (workers stopped, temporaries removed).
_NAP = """
import sys, time
from horizon_bench.benchmark.cli import app, run_cli

@app.command("nap")
def nap() -> None:
    try:
        print("ready", flush=True)
        time.sleep(120)
    finally:
        open(sys.argv[1], "w").write("cleaned up")

sys.exit(run_cli(["nap"]))
"""


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP], ids=lambda s: s.name)
def test_a_stop_signal_stops_as_ctrl_c_does(tmp_path, sig):
    """Issue #25: SIGTERM and SIGHUP stop a command as Ctrl-C does: its cleanup runs, one line says
    it was stopped and that a rerun resumes, and the status is 128 + the signal (130, 143, 129)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    mark = tmp_path / "cleaned"
    p = subprocess.Popen([sys.executable, "-c", _NAP, str(mark)], env=env, stdout=PIPE, stderr=PIPE, text=True)
    assert p.stdout.readline().strip() == "ready"
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 128 + sig and mark.read_text() == "cleaned up", err
    assert err.splitlines() == [f"stopped by {sig.name}: what was finished is kept; rerun the same command to resume"]


# Frames enough that a detection run flushes its partial table (every 50 rows) several times
# before it finishes: a kill is aimed at a flush, so it lands while work is in flight.
KILL_FRAMES = 100  # x 2 cameras = 200 rows


@pytest.fixture(scope="session")
def long_seq(tmp_path_factory) -> Path:
    return write_analytic_sequence(tmp_path_factory.mktemp("faults") / "seq", frames=KILL_FRAMES, resolution=(160, 120))


def _suite(root: Path, long_seq: Path) -> Path:
    """A suite of two detectors on a copy of ``long_seq`` at ``root/seq``; its file."""
    seq_dir = shutil.copytree(long_seq, root / "seq")
    p = root / "suite.toml"
    p.write_text(
        f'name = "t"\n[[sequences]]\npath = "{seq_dir}"\n'
        '[[detectors]]\ndetector = "gradient-sampling"\n[[detectors]]\ndetector = "ahrs-only"\n'
    )
    return p


@pytest.fixture(scope="session")
def uninterrupted(long_seq, tmp_path_factory) -> Path:
    """The sequence directory of an uninterrupted ``run`` of ``_suite`` (in this process, once):
    what every killed and resumed ``detect`` or ``run`` must equal (``detect`` writes the table
    ``run`` writes for the same detector)."""
    root = tmp_path_factory.mktemp("uninterrupted")
    invoke_ok("run", _suite(root, long_seq))
    return root / "seq"


def _rows(path: Path) -> int:
    """Rows of a (partial) detection table, 0 while there is none."""
    try:
        return pq.read_metadata(path).num_rows
    except (OSError, pa.ArrowException):
        return 0


def _kill_once(args: list[str], ready: Callable[[], bool], what: str) -> None:
    """Start the command ``args``; SIGKILL it as soon as ``ready()`` says work is in flight."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.Popen([*HB, *args], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 240
    while not ready():
        assert p.poll() is None, f"{args[0]} ended before {what}"
        assert time.monotonic() < deadline, f"no sign of {what} in 240 s"
        time.sleep(0.01)
    p.send_signal(signal.SIGKILL)
    assert p.wait() == -signal.SIGKILL, f"{args[0]} ended on its own after {what}"


@pytest.mark.slow
def test_detect_killed_at_several_points_then_rerun_equals_an_uninterrupted_run(long_seq, uninterrupted, tmp_path):
    b = shutil.copytree(long_seq, tmp_path / "b")
    name = "detections/gradient-sampling"
    final, partial = b / f"{name}.parquet", b / f"{name}.partial.parquet"
    rows = 2 * KILL_FRAMES
    # Killed after its first flush, then (resuming those rows) after a later one: each time some
    # rows are kept in the partial table, fewer than all, and there is no finished table yet.
    for at_least in (50, 150):
        _kill_once(["detect", str(b)], lambda n=at_least: _rows(partial) >= n, f"{at_least} rows were flushed")
        assert at_least <= _rows(partial) < rows and not final.exists()
    invoke_ok("detect", b)
    assert detections_digest(uninterrupted / f"{name}.parquet") == detections_digest(final)
    assert not partial.exists()
    assert not list((b / "detections").glob("*.tmp")) and not list((b / "detections").glob(".*"))


@pytest.mark.slow
def test_run_killed_at_several_points_then_rerun_equals_an_uninterrupted_run(long_seq, uninterrupted, tmp_path):
    b = _suite(tmp_path / "b", long_seq)
    det, scores = tmp_path / "b/seq/detections", tmp_path / "b/seq/scores"
    # Killed while it detects with the first detector (rows flushed, no table yet), then, resumed,
    # once that table is finished and the second detector runs (nothing scored yet).
    _kill_once(["run", str(b)], lambda: _rows(det / "gradient-sampling.partial.parquet") >= 50, "rows were flushed")
    assert not (det / "gradient-sampling.parquet").exists()
    _kill_once(["run", str(b)], (det / "gradient-sampling.json").is_file, "the first detector finished")
    assert not list(scores.glob("*.parquet")) and not (det / "ahrs-only.json").exists()
    invoke_ok("run", b)
    for name in ("gradient-sampling", "ahrs-only"):
        assert sha(uninterrupted / f"scores/{name}.parquet") == sha(tmp_path / f"b/seq/scores/{name}.parquet")
        db = tmp_path / f"b/seq/detections/{name}.parquet"
        assert detections_digest(uninterrupted / f"detections/{name}.parquet") == detections_digest(db)


# -- silently wrong inputs ---------------------------------------------------------------------------
def test_calibrations_refuse_unknown_keys_and_impossible_mounts(tmp_path):
    from horizon_bench.scenes.calibration import load_calibration

    form = {"width": 64, "height": 48, "fx": 50.0, "fy": 50.0, "cx": 31.5, "cy": 23.5, "k_1": -0.1}
    (tmp_path / "c.json").write_text(json.dumps(form))
    with pytest.raises(HorizonBenchError, match="k_1; allowed: width, height"):
        load_calibration(tmp_path / "c.json")
    del form["k_1"]
    (tmp_path / "c.json").write_text(json.dumps({**form, "mount": {"pitch_deg": 400}}))
    with pytest.raises(HorizonBenchError, match=r"mount.pitch_deg = 400.*\[-90, 90\]"):
        load_calibration(tmp_path / "c.json")


@pytest.mark.parametrize("matrix", ["hello", "[1, 0, 2, 0, 1, 2, 0, 0, 1]", "[[1, 0, 2], [0, 1], [0, 0, 1]]"])
def test_yaml_calibration_matrices_that_are_not_matrices_are_one_line(tmp_path, matrix, here):
    text = (
        "%YAML:1.0\n---\nimage_width: 64\nimage_height: 48\n"
        f"camera_matrix: {matrix}\ndistortion_coefficients: [0.0, 0.0, 0.0, 0.0, 0.0]\n"
    )
    (tmp_path / "c.yaml").write_text(text)
    r = here("camera", "check", tmp_path / "c.yaml")
    assert r.returncode == 2 and "camera_matrix" in r.stderr and "Traceback" not in r.stderr


def test_spec_not_utf8_and_a_mask_into_a_new_folder(tmp_path, here):
    (tmp_path / "s.toml").write_bytes(b'name = "\xff\xfe"\n')
    r = here("scene", "validate", tmp_path / "s.toml")
    assert r.returncode == 2 and "utf-8" in r.stderr and "Traceback" not in r.stderr
    calib = ROOT / "scenes/presets/cameras/basler-dart-60.yaml"
    r = here("horizon", "--calib", calib, "--yaw", 0, "--pitch", 0, "--roll", 0, "--mask", tmp_path / "new/dir/m.png")
    # Issue #25: no folder is made for it (tests/benchmark/test_writes.py has the other refusals).
    assert r.returncode == 2 and "does not exist" in r.stderr and not (tmp_path / "new").exists()


def test_a_resume_with_other_render_settings_is_refused():
    from horizon_bench.render.settings import check_resume, render_settings

    four = render_settings({"name": "blender", "version": "4.2"}, 4, False, False)
    one = render_settings({"name": "blender", "version": "4.2"}, 1, False, False)
    frames = pd.DataFrame({"image": pd.Series([None, "images/cam0/000000.png"], dtype="string")})
    assert check_resume("SEQ", {"render_settings": four}, frames, four) is False
    with pytest.raises(HorizonBenchError, match=r"samples 4 \(now 1\).*--restart"):
        check_resume("SEQ", {"render_settings": four}, frames, one)
    assert check_resume("SEQ", {"render_settings": four}, frames.iloc[:1], one) is True  # nothing rendered yet


def test_images_of_an_older_scene_revision_are_not_resumed_into(tmp_path):
    """A change to how the project builds a renderer's scene bumps its ``scene_revision``; a
    sequence begun before cannot be finished with the new pixels, in a suite either."""
    from horizon_bench.benchmark.suite import SequenceEntry, generate_sequence
    from horizon_bench.render.blender.renderer import SCENE_REVISION, BlenderRenderer
    from horizon_bench.render.settings import check_resume, render_settings
    from horizon_bench.scenes.sequence import read_json_object, write_json

    info = BlenderRenderer.info()
    assert info["scene_revision"] == SCENE_REVISION != "1" and info["name"] == "blender"
    old = render_settings({**info, "scene_revision": "1"}, 4, False, False)
    frames = pd.DataFrame({"image": pd.Series(["images/cam0/000000.png"], dtype="string")})
    with pytest.raises(HorizonBenchError, match=r"scene_revision.*'1'.*--restart"):
        check_resume("SEQ", {"render_settings": old}, frames, render_settings(info, 4, False, False))
    # A suite's sequence: the refusal names the directory and says to remove it.
    entry = SequenceEntry(preset="paper-plains", frames=1, resolution="32x24", renderer="analytic", samples=1)
    root = tmp_path / "seq"
    generate_sequence(entry, root, 1, None)
    meta = read_json_object(root / "sequence.json")
    meta["render_settings"]["renderer"]["version"] = "0.0.0-older"
    write_json(root / "sequence.json", meta)
    with pytest.raises(HorizonBenchError, match=rf"{root}: its images were rendered with .*remove that directory"):
        generate_sequence(entry, root, 1, None)
