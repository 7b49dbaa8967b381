"""``benchmark.checking``: verify the pictures, then measure (and store) or read the picture columns."""

import hashlib
import json
import shutil

import pandas as pd
import pytest
from horizon_bench.benchmark.checking import check_sequence
from horizon_bench.benchmark.suite import make_sequence
from horizon_bench.render.dataset import RenderJob
from horizon_bench.scenes.spec import load_spec, with_overrides


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """A tiny analytic render, with the checksums of its images and masks recorded."""
    spec = with_overrides(load_spec("paper-plains"), frames=2, resolution=(96, 72))
    job = RenderJob("analytic", quality={"samples": 1})
    return make_sequence(tmp_path_factory.mktemp("check") / "seq", spec, job).seq.root


def _sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_check_measures_once_stores_the_columns_then_reads_them(analytic_sequence, tmp_path):
    seq = shutil.copytree(analytic_sequence, tmp_path / "seq")  # no picture columns stored
    reports = []
    first = check_sequence(seq, progress=lambda *a: reports.append(a))
    rows = len(pd.read_parquet(seq / "frames.parquet"))
    assert first["images"] == rows and first["problems"] == [] and not first["imported"]
    assert first["measured"] > 0 and first["failures"] == []  # analytic pictures show their horizon
    assert reports and reports[-1][0] == "measure" and reports[-1][1] == reports[-1][2] == first["measured"]
    stored = pd.read_parquet(seq / "frames.parquet")
    assert stored["horizon_contrast"].notna().sum() == first["measured"]
    before = _sha(seq / "frames.parquet")
    reports.clear()
    again = check_sequence(seq, progress=lambda *a: reports.append(a))
    assert again == first and reports == [] and _sha(seq / "frames.parquet") == before  # read, not measured


def test_a_file_that_differs_from_its_checksum_is_a_problem_and_nothing_is_measured(rendered, tmp_path):
    seq = shutil.copytree(rendered, tmp_path / "seq")
    image = seq / pd.read_parquet(seq / "frames.parquet").image.iloc[0]
    image.write_bytes(image.read_bytes()[:50])
    before = _sha(seq / "frames.parquet")
    r = check_sequence(seq, remeasure_images=True)
    assert len(r["problems"]) == 1 and "differs from the SHA-256" in r["problems"][0]
    assert _sha(seq / "frames.parquet") == before


def test_a_labels_only_sequence_has_no_images_to_check(tmp_path):
    spec = with_overrides(load_spec("sea"), frames=2, resolution=(32, 24))
    made = make_sequence(tmp_path / "labels", spec, None)
    r = check_sequence(made.seq.root)
    assert r["images"] == 0 and r["problems"] == [] and r["measured"] == 0


def test_a_glare_camera_whose_table_lacks_the_glare_is_measured_anew(rendered, tmp_path):
    """A render whose check was not given the sun leaves ``horizon_glare`` empty; with glare in the
    camera, ``check`` measures the pictures again so that a glare-hidden frame can be flagged."""
    seq = shutil.copytree(rendered, tmp_path / "seq")
    frames = pd.read_parquet(seq / "frames.parquet")
    check_sequence(seq)  # paper-plains' camera has no glare: the stored columns are read as they are
    assert pd.read_parquet(seq / "frames.parquet").equals(frames)
    meta = json.loads((seq / "sequence.json").read_text())
    meta["spec"]["rig"]["sensor"].update(glare=0.02, bloom=0.05)
    (seq / "sequence.json").write_text(json.dumps(meta))
    frames["horizon_glare"] = float("nan")
    frames.to_parquet(seq / "frames.parquet")
    r = check_sequence(seq)
    again = pd.read_parquet(seq / "frames.parquet")
    assert again["horizon_glare"].notna().all() and r["glare_hidden"] == 0 and r["failures"] == []
