"""A synthetic suite sequence and an imported real one on one leaderboard."""

import pandas as pd
from horizon_bench.benchmark.cli import app
from horizon_bench.benchmark.leaderboard import write_leaderboard
from horizon_bench.benchmark.scoring import score_one
from horizon_bench.benchmark.suite import load_suite, run_suite, sequence_dir
from horizon_bench.detector.base import make_detector
from horizon_bench.detector.runner import run_on_sequence
from horizon_bench.scenes.sequence import read_sequence
from typer.testing import CliRunner

from tests.benchmark.importers.test_flight import import_args, write_recording
from tests.conftest import write_analytic_sequence

runner = CliRunner()


def test_a_suite_names_an_imported_sequence_and_the_leaderboard_shows_both(tmp_path):
    data = tmp_path / "data"
    real = data / "real" / "myflight"
    files = write_recording(tmp_path / "raw")
    assert runner.invoke(app, import_args(files, real)).exit_code == 0
    suite_file = tmp_path / "side.toml"
    suite_file.write_text(
        'name = "side"\n'
        '[[sequences]]\npreset = "paper-plains"\nframes = 4\nresolution = "160x120"\n'
        f'[[sequences]]\npath = "{real}"\n'
        '[[detectors]]\ndetector = "ahrs-only"\n[[detectors]]\ndetector = "gradient-sampling"\n'
    )
    suite, sha = load_suite(suite_file)
    synthetic, imported = suite.sequences
    assert not synthetic.imported and imported.imported
    assert sequence_dir(data, imported) == real and imported.key == "myflight"
    # The synthetic sequence from analytic images (no renderer in the tests), where the suite keeps it.
    write_analytic_sequence(sequence_dir(data, synthetic), "paper-plains", frames=4, resolution=(160, 120))
    seq = read_sequence(sequence_dir(data, synthetic))
    for d in suite.detectors:
        run_on_sequence(seq, make_detector(d.detector), d.label)
        score_one(seq, d.label)
    # run_suite scores the imported sequence as it is, without rendering anything.
    only_real = suite.model_copy(update={"sequences": [imported]})
    results = run_suite(only_real, data)
    assert set(results["myflight"]) == {"ahrs-only", "gradient-sampling"}
    out = tmp_path / "results"
    write_leaderboard(suite, suite_file, sha, data, out, {"cpu": "test CPU", "cores": 2})
    md = (out / "LEADERBOARD.md").read_text()
    assert f"## {synthetic.key}" in md and "## myflight" in md and "Preset `imported`, seed none" in md
    csv = pd.read_csv(out / "leaderboard.csv")
    assert set(csv.sequence) == {synthetic.key, "myflight"} and len(csv) == 4
    row = csv[(csv.sequence == "myflight") & (csv.detector == "ahrs-only")].iloc[0]
    assert row.frames == 8 and row.ahrs == "recorded"


def test_an_imported_entry_takes_no_synthetic_overrides(tmp_path):
    import pytest
    from horizon_bench.core.errors import HorizonBenchError

    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[[sequences]]\npath = "data/real/a"\nframes = 3\n[[detectors]]\ndetector = "hough"\n')
    with pytest.raises(HorizonBenchError, match="used as it is"):
        load_suite(bad)
    bad.write_text('name = "x"\n[[sequences]]\nframes = 3\n[[detectors]]\ndetector = "hough"\n')
    with pytest.raises(HorizonBenchError, match="either preset"):
        load_suite(bad)


def test_an_imported_sequence_without_labels_still_gets_a_leaderboard(tmp_path):
    data = tmp_path / "data"
    real = data / "real" / "nolabels"
    files = write_recording(tmp_path / "raw")
    args = import_args(files, real)
    i = args.index("--labels")
    del args[i : i + 2]
    assert runner.invoke(app, args).exit_code == 0
    suite_file = tmp_path / "real.toml"
    suite_file.write_text(
        f'name = "real"\n[[sequences]]\npath = "{real}"\n'
        '[[detectors]]\ndetector = "ahrs-only"\n[[detectors]]\ndetector = "gradient-sampling"\n'
    )
    suite, sha = load_suite(suite_file)
    run_suite(suite, data)
    out = tmp_path / "results"
    write_leaderboard(suite, suite_file, sha, data, out, {"cpu": "test CPU", "cores": 2})
    md = (out / "LEADERBOARD.md").read_text()
    assert "## nolabels" in md and "0/0" in md  # nothing to score against, said as such
    assert (out / "figures" / "nolabels-frame.png").stat().st_size > 1000
