"""Publishing into shared output folders: folders are made before any file is replaced, the
leaderboard reads a sweeps folder only while no sweep is publishing into it, leaves out a corrupt
or foreign file there with one warning naming it, and its ranking is the same on any CPU."""

import shutil
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
from horizon_bench.benchmark.leaderboard import ranked, sweeps_sections
from horizon_bench.benchmark.publish import publish, publish_table
from horizon_bench.core.files import FileWriteError
from horizon_bench.core.locking import output_lock

SWEEPS = Path(__file__).parents[2] / "results" / "sweeps"


def png(value: int) -> bytes:
    """A small real PNG image (the leaderboard decodes each sweep's plot)."""
    return cv2.imencode(".png", np.full((4, 6), value, np.uint8))[1].tobytes()


def test_a_folder_that_cannot_be_made_leaves_every_file_as_it_was(tmp_path):
    publish(tmp_path, {"a.csv": b"old", "z.md": b"old"})
    (tmp_path / "figures").write_bytes(b"a plain file where a folder belongs")
    with pytest.raises(FileWriteError, match="figures"):
        publish(tmp_path, {"a.csv": b"new", "figures/f.png": b"new", "z.md": b"new"})
    assert (tmp_path / "a.csv").read_bytes() == b"old" and (tmp_path / "z.md").read_bytes() == b"old"


def test_the_leaderboard_reads_a_sweep_whole(tmp_path):
    sweeps = tmp_path / "sweeps"
    publish_table(sweeps, "s", pd.read_csv(SWEEPS / "gradient-sampling.csv"), png(0))
    started, order = threading.Event(), []

    def sweep():
        with output_lock(sweeps, ["s.csv", "s.png"], "a sweep"):
            started.set()
            time.sleep(0.3)  # the leaderboard is waiting by now
            (sweeps / "s.png").write_bytes(png(255))
            order.append("sweep published")

    t = threading.Thread(target=sweep)
    t.start()
    started.wait(5)
    md, parts = sweeps_sections(sweeps, "suite")
    order.append("leaderboard read")
    t.join()
    assert order == ["sweep published", "leaderboard read"]
    assert [p.png for p in parts] == [png(255)] and "![s](sweeps/s.png)" in md


def _truncated(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _fixed_point_without_base(path: Path) -> None:
    t = pd.read_csv(path)
    t[t.varied != "base"].to_csv(path, index=False)


def _text_in_a_number_column(path: Path) -> None:
    t = pd.read_csv(path)
    t["ms_per_frame"] = "fast"
    t.to_csv(path, index=False)


# What is done to the sweep "bad" (a copy of a published one), and the file the warning must name.
FAULTS = [
    ("gradient-sampling", lambda p: p.with_suffix(".csv").write_bytes(np.random.default_rng(1).bytes(3000)), ".csv",
     "not a sweep table"),
    ("gradient-sampling", lambda p: p.write_bytes(np.random.default_rng(2).bytes(3000)), ".png", "not a PNG image"),
    ("gradient-sampling", lambda p: _truncated(p), ".png", "unreadable image"),
    ("hardware", lambda p: _truncated(p.with_suffix(".csv")), ".csv", "misses values"),
    ("gradient-sampling", lambda p: p.with_suffix(".csv").write_bytes(b""), ".csv", "not a sweep table"),
    ("gradient-sampling", lambda p: p.with_suffix(".csv").write_text("x,y\n1,2\n"), ".csv",
     "not a grid, fixed-point or hardware sweep's table"),
    ("gradient-sampling", lambda p: _text_in_a_number_column(p.with_suffix(".csv")), ".csv",
     "column 'ms_per_frame' of the sweep table holds 'fast', must be numbers"),
    ("fixed-point", lambda p: _fixed_point_without_base(p.with_suffix(".csv")), ".csv", "no row of its base design"),
    ("hardware", lambda p: p.with_suffix(".csv").unlink(), ".png", "no sweep table bad.csv beside it"),
    ("hardware", lambda p: p.unlink(), ".csv", "no plot bad.png beside it"),
]  # fmt: skip


@pytest.mark.parametrize(("kind", "fault", "named", "says"), FAULTS, ids=[f[3] for f in FAULTS])
def test_a_corrupt_or_foreign_sweep_file_is_left_out_with_one_warning(tmp_path, capsys, kind, fault, named, says):
    sweeps = tmp_path / "sweeps"
    sweeps.mkdir()
    for name, source in (("bad", kind), ("good", "gradient-sampling")):
        for ext in (".csv", ".png"):
            shutil.copy(SWEEPS / f"{source}{ext}", sweeps / f"{name}{ext}")
    fault(sweeps / "bad.png")
    capsys.readouterr()
    md, parts = sweeps_sections(sweeps, "suite")
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"warning: {sweeps / 'bad'}{named}: ") and says in err[0], err
    assert err[0].endswith("sweep bad is left out of the leaderboard")
    # The other sweep is shown whole, the bad one not at all.
    assert [p.name for p in parts] == ["good"] and parts[0].grid is not None
    assert "![good](sweeps/good.png)" in md and not any("bad" in line for line in md)


def test_a_ranking_does_not_depend_on_digits_the_csv_does_not_print():
    rows = pd.DataFrame({"detector": ["undistort-then-search", "hough", "gradient-sampling", "broken"],
                         "auc_hlw": [0.95612345678901, 0.999, 0.95612345678902, float("nan")]})  # fmt: skip
    assert list(ranked(rows).detector) == ["hough", "gradient-sampling", "undistort-then-search", "broken"]
    rows.loc[0, "auc_hlw"] = 0.95612345678903  # the other CPU's last digits
    assert list(ranked(rows).detector) == ["hough", "gradient-sampling", "undistort-then-search", "broken"]
