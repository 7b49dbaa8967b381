"""The leaderboard page in a real browser: headless Chromium renders it, and its sorting script runs.

The suite's sequence comes from analytic images (no renderer); its sweep from a small hand-made
table drawn with ``plot_sweep``.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
from horizon_bench.benchmark.leaderboard import write_leaderboard
from horizon_bench.benchmark.report_html import anchor
from horizon_bench.benchmark.scoring import score_one
from horizon_bench.benchmark.sweeps.common import pareto_front
from horizon_bench.benchmark.sweeps.grid import plot_sweep
from horizon_bench.detector.base import make_detector
from horizon_bench.detector.runner import run_on_sequence
from horizon_bench.scenes.sequence import read_sequence

from tests.benchmark.tiny_suite import analytic_suite_sequence, suite_toml, tiny_suite

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
SUITE = suite_toml("page", "a tiny suite for the page's tests", 4, "160x120",
                   [{"detector": "ahrs-only"}, {"detector": "gradient-sampling"}])  # fmt: skip


def _sweep_csv(path: Path) -> Path:
    rng = np.random.default_rng(3)
    rows = []
    for tier in ("paper-like", "typical"):
        for samples in (10, 20, 40):
            for step in (0.5, 1.0):
                roll, pitch = rng.uniform(0.2, 3.0, 2)
                rows.append({"ahrs": tier, "deg_step": step, "samples": samples, "roll_mae_deg": roll,
                             "pitch_mae_deg": pitch, "mask_error_pct": 2.0, "auc_hlw": 0.9, "valid_frames": 8,
                             "frames": 8, "ms_per_frame": samples * (1.5 - step) * rng.uniform(0.02, 0.03),
                             })  # fmt: skip
    t = pd.DataFrame(rows)
    t["error_deg"] = 0.5 * (t.roll_mae_deg + t.pitch_mae_deg)
    t["pareto"] = False
    for tier in ("paper-like", "typical"):
        sel = t.ahrs == tier
        t.loc[sel, "pareto"] = pareto_front(t[sel].ms_per_frame.to_numpy(), t[sel].error_deg.to_numpy())
    path.parent.mkdir(parents=True, exist_ok=True)
    t.to_csv(path, index=False)
    return path


@pytest.fixture(scope="session")
def page(tmp_path_factory) -> Path:
    tmp, suite_file, suite, sha = tiny_suite(tmp_path_factory, "page", SUITE)
    data, out = tmp / "data", tmp / "results"
    root = analytic_suite_sequence(data, suite.sequences[0])
    seq = read_sequence(root)
    for d in suite.detectors:
        run_on_sequence(seq, make_detector(d.detector), d.label)
        score_one(seq, d.label)
    csv = _sweep_csv(out / "sweeps" / "tiny-grid.csv")
    plot_sweep(csv, csv.with_suffix(".png"), detector="gradient-sampling")
    write_leaderboard(suite, suite_file, sha, data, out, {"cpu": "test CPU", "cores": 2})
    return out / "leaderboard.html"


def _chromium(tmp: Path, *args: str) -> subprocess.CompletedProcess:
    if not Path(CHROMIUM).exists():
        pytest.fail("Chromium is missing: `make test` installs it (apt-get install chromium)")
    profile = tmp / f"profile-{len(list(tmp.glob('profile-*')))}"  # a fresh one each run
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={profile}"]  # fmt: skip
    return subprocess.run([CHROMIUM, *flags, *args], capture_output=True, text=True, timeout=120, check=False)


def test_the_page_is_self_contained_and_structured(page):
    text = page.read_text()
    assert not re.search(r"""(src|href)=['"]?(https?:)?//""", text) and "<link" not in text  # nothing fetched
    assert "<pre>" not in text  # the headline is a table now, not raw Markdown
    # errors, frame, the prior and the search before and after (benchmark.search_gain), sweep
    assert text.count("<figure>") == text.count("<figcaption>") == 4
    assert "(cyan)" in text and "camera <code>cam0</code>" in text
    key = next(s for s in re.findall(r"<h2>([^<]+)</h2>", text) if s.startswith("paper-plains"))
    assert f"href='#{anchor(key)}'" in text and f"id='{anchor(key)}'" in text
    assert "href='#s-sweeps'" in text and "href='#s-headline'" in text
    assert "<li>The prior errors come from the <code>paper-like</code> tier" in text  # the notes as a list
    # Headline, the sequence, the public benchmark's metrics, the sweep's grid (every frame of the
    # suite shows a horizon: no confusion table; no detector's score is a confidence: no reliability).
    assert text.count("<table class='sortable'>") == 4
    assert "href='#s-public'" in text and "frames without a horizon in view." in text and "ECE" not in text
    md = (page.parent / "LEADERBOARD.md").read_text()
    assert "The whole grid of `tiny-grid`:" in md and "| AHRS | deg_step | samples |" in md


@pytest.mark.slow
def test_chromium_renders_the_page(page, tmp_path):
    shot = tmp_path / "page.png"
    res = _chromium(tmp_path, f"--screenshot={shot}", "--window-size=1280,2000", page.as_uri())
    assert shot.is_file(), res.stderr[-2000:]
    img = cv2.imread(str(shot))
    assert img is not None and img.shape[:2] == (2000, 1280)
    colours = len(np.unique(img.reshape(-1, 3), axis=0))
    assert colours > 500, f"only {colours} colours: blank or an error page"  # figures bring thousands
    grey = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    assert (grey > 240).mean() > 0.4  # mostly the light page
    # Text: the title's band has dark strokes, many dark/light changes along a row.
    band = grey[:120, :900] < 100
    assert band.mean() > 0.005 and (np.diff(band.astype(np.int8), axis=1) != 0).sum(axis=1).max() > 40


def _tables(dom: str) -> list[list[list[str]]]:
    """Each sortable table's body: rows of cells, each its data-sort value or else its text."""
    out = []
    for body in re.findall(r"<table class=\"sortable\">.*?<tbody>(.*?)</tbody>", dom, re.S):
        rows = []
        for tr in re.findall(r"<tr>(.*?)</tr>", body, re.S):
            cells = re.findall(r"<td(?: data-sort=\"([^\"]*)\")?>(.*?)</td>", tr, re.S)
            rows.append([v if v else re.sub(r"<[^>]+>", "", t) for v, t in cells])
        out.append(rows)
    return out


def test_the_sort_script_runs_and_sorts(page, tmp_path):
    res = _chromium(tmp_path, "--dump-dom", page.as_uri() + "?selftest")
    dom = res.stdout
    body = re.search(r"<body([^>]*)>", dom)
    assert body, res.stderr[-2000:]
    # Set at the script's end and by its self-test: an error anywhere in it leaves them unset.
    assert 'data-sort-ready="4"' in body.group(1), f"the sort script did not finish (a JS error?): {body.group(0)}"
    assert 'data-selftest="ok"' in body.group(1), f"the sort script's self-test: {body.group(0)}"
    # The self-test clicked each table's second header: check the order here, independently.
    tables = _tables(dom)
    assert len(tables) == 4 and all(len(t) >= 2 for t in tables)
    for t in tables:
        col = [r[1] for r in t]
        values = [v for v in col if v not in ("", "-")]
        if all(re.fullmatch(r"[-+.\deE]+", v) for v in values):  # numbers as numbers, else as text
            values = [float(v) for v in values]
        assert values == sorted(values), col
        assert col[: len(values)] == [c for c in col if c not in ("", "-")]  # blanks last
