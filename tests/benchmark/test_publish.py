"""Publishing into shared output folders: folders are made before any file is replaced, the
leaderboard reads a sweeps folder only while no sweep is publishing into it, and its ranking is
the same on any CPU."""

import threading
import time

import pandas as pd
import pytest
from horizon_bench.benchmark.leaderboard import ranked, sweeps_sections
from horizon_bench.benchmark.publish import publish, publish_table
from horizon_bench.scenes.files import FileWriteError
from horizon_bench.scenes.locking import output_lock


def test_a_folder_that_cannot_be_made_leaves_every_file_as_it_was(tmp_path):
    publish(tmp_path, {"a.csv": b"old", "z.md": b"old"})
    (tmp_path / "figures").write_bytes(b"a plain file where a folder belongs")
    with pytest.raises(FileWriteError, match="figures"):
        publish(tmp_path, {"a.csv": b"new", "figures/f.png": b"new", "z.md": b"new"})
    assert (tmp_path / "a.csv").read_bytes() == b"old" and (tmp_path / "z.md").read_bytes() == b"old"


def test_the_leaderboard_reads_a_sweep_whole(tmp_path):
    sweeps = tmp_path / "sweeps"
    publish_table(sweeps, "s", pd.DataFrame({"x": [1]}), b"\x89PNG old")
    started, order = threading.Event(), []

    def sweep():
        with output_lock(sweeps, ["s.csv", "s.png"], "a sweep"):
            started.set()
            time.sleep(0.3)  # the leaderboard is waiting by now
            (sweeps / "s.png").write_bytes(b"\x89PNG new")
            order.append("sweep published")

    t = threading.Thread(target=sweep)
    t.start()
    started.wait(5)
    md, parts = sweeps_sections(sweeps, "suite")
    order.append("leaderboard read")
    t.join()
    assert order == ["sweep published", "leaderboard read"]
    assert [p.png for p in parts] == [b"\x89PNG new"] and "![s](sweeps/s.png)" in md


def test_a_ranking_does_not_depend_on_digits_the_csv_does_not_print():
    rows = pd.DataFrame({"detector": ["undistort-then-search", "hough", "gradient-sampling", "broken"],
                         "auc_hlw": [0.95612345678901, 0.999, 0.95612345678902, float("nan")]})  # fmt: skip
    assert list(ranked(rows).detector) == ["hough", "gradient-sampling", "undistort-then-search", "broken"]
    rows.loc[0, "auc_hlw"] = 0.95612345678903  # the other CPU's last digits
    assert list(ranked(rows).detector) == ["hough", "gradient-sampling", "undistort-then-search", "broken"]
