"""The published comparison of a suite: results/LEADERBOARD.md, results/leaderboard.csv (with the
pictures' appearance per sequence in appearance.csv beside it) and a self-contained HTML report
with plots. Every figure comes from the suite's sequence directories,
which come from the suite file and its seeds; rerunning reproduces every number but the timings
(which are measurements of the machine named in the report)."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
from horizon_bench.benchmark.appearance import ISSUE_STATISTICS, STATISTICS, sequence_appearance
from horizon_bench.benchmark.confusion import CONFUSION_KEYS
from horizon_bench.benchmark.figures import error_distributions, frame_figure
from horizon_bench.benchmark.importers.simulated_ahrs import prior_source
from horizon_bench.benchmark.machine import machine
from horizon_bench.benchmark.metrics import summarize
from horizon_bench.benchmark.publish import publish
from horizon_bench.benchmark.published_metrics import PUBLIC_COLUMNS, public_line_errors
from horizon_bench.benchmark.reliability import (
    confidence_rows,
    expected_calibration_error,
    reliability_table,
)
from horizon_bench.benchmark.report_html import PublicSection, SequenceSection, SweepSection, TablePart, render_page
from horizon_bench.benchmark.search_gain import GAIN_CAPTION, SEGMENTS_NOTE, gain_markdown
from horizon_bench.benchmark.suite import Suite, load_suite, sequence_dir
from horizon_bench.benchmark.sweeps.common import SweepFileError
from horizon_bench.benchmark.sweeps.files import display_grid
from horizon_bench.benchmark.sweeps.fixed_point import fixed_point_section
from horizon_bench.benchmark.sweeps.grid import grid_table_markdown
from horizon_bench.benchmark.sweeps.hardware import hardware_section
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.files import require_output_folder
from horizon_bench.core.images import decode_image
from horizon_bench.core.locking import output_lock
from horizon_bench.core.tables import detections_path, read_detections, read_scores, scores_path
from horizon_bench.detector.base import RIGHT_DEG, RIGHT_HEIGHT_SHARE, detector_class
from horizon_bench.render import visibility
from horizon_bench.scenes.sequence import Sequence, read_sequence

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
PAPER = {"ahrs-only": (4.01, 6.75), "gradient-sampling": (1.73, 1.08)}
COLUMNS = [
    ("valid", "valid"), ("unseen_frames", "unseen"), ("roll_mae_deg", "roll MAE deg"),
    ("pitch_mae_deg", "pitch MAE deg"),
    ("mask_error_pct", "mask err %"), ("auc_hlw", "AUC HLW"), ("auc_hlw_published", "AUC HLW pub."),
    ("success_1deg", "<=1 deg"),
    ("roll_jitter_deg", "roll jitter"), ("att_roll_mae_deg", "att roll MAE"), ("att_pitch_mae_deg", "att pitch MAE"),
    ("ms_per_frame", "ms/frame"),
]  # fmt: skip
# A fixed-point configuration's hardware cost (detections/NAME.json "hardware", detector.fpga.rtl.cost):
# cycles per frame, ms per frame at its clock, Yosys xcup LUT and DSP; shown when a detector has it.
# Against the visible skyline (benchmark.metrics): shown when a sequence records one.
SKYLINE_COLUMNS = [
    ("skyline_above_frames", "ridge frames"), ("skyline_roll_mae_deg", "skyline roll MAE"),
    ("skyline_pitch_mae_deg", "skyline pitch MAE"),
]  # fmt: skip
HW_COLUMNS = [("hw_cycles", "hw cycles"), ("hw_ms", "hw ms/frame"), ("hw_LUT", "hw LUT"), ("hw_DSP", "hw DSP")]
# The public horizon benchmark (benchmark.published_metrics), horizon / no horizon (benchmark.confusion)
# and, for a detector whose score is a confidence, its expected calibration error (benchmark.reliability).
PUBLIC_TABLE_COLUMNS = [
    ("public_pass_rate", "pass"), ("public_angle_mean_deg", "angle mean deg"),
    ("public_angle_median_deg", "angle median deg"), ("public_hesse_mean_px", "Hesse mean px"),
]  # fmt: skip
CONFUSION_COLUMNS = [
    ("horizon_tp", "TP"), ("horizon_fn", "FN"), ("horizon_fp", "FP"), ("horizon_tn", "TN"),
    ("no_horizon_answered_invalid_rate", "no horizon: answered invalid"),
    ("horizon_answered_invalid_rate", "horizon: answered invalid"),
]  # fmt: skip
CONFIDENCE_COLUMNS = [("confidence_frames", "confident frames"), ("ece", "ECE")]
# Appended to leaderboard.csv after its older columns, in this order.
NEW_CSV_COLUMNS = [
    "public_pass_rate", "public_angle_mean_deg", "public_angle_median_deg", "public_hesse_mean_px",
    "public_hesse_mean_share", *CONFUSION_KEYS, "confidence_frames", "ece",
]  # fmt: skip
PUBLIC_NOTE = (
    "The public horizon benchmark's scores, in the ideal (undistorted) image: `angle` is the angle between the"
    " detected and the true line (0-90 deg), `Hesse` the difference of the two lines' distances from the top-left"
    " pixel in Hesse normal form; a frame passes with an angle error below 5 deg and a Hesse error below 5 % of"
    " the image height, over the frames where the horizon is visible and seen (a missing detection fails)."
)
CONFUSION_NOTE = (
    "Horizon / no horizon: the truth is whether the true horizon lies inside the frame, the answer whether the"
    " detector gave a valid line (TP: horizon and a line, FN: horizon and none, FP: no horizon and a line, TN:"
    " neither)."
)
RELIABILITY_NOTE = (
    f"Reliability of the detectors whose score is a confidence: a detection is right within {RIGHT_DEG:g} deg"
    f" and {100 * RIGHT_HEIGHT_SHARE:g} % of the image height (angle and Hesse distance); over the valid"
    " detections on frames whose horizon is visible and seen, pooled over the suite's sequences. ECE: the"
    " count-weighted mean of |share right - mean confidence| over the bins."
)


def _fmt(key: str, v) -> str:
    if isinstance(v, str):
        return v
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if key in ("success_1deg", "public_pass_rate", "no_horizon_answered_invalid_rate",
               "horizon_answered_invalid_rate", "share_right"):  # fmt: skip
        return f"{100 * v:.1f}%"
    if key in ("ece", "mean_confidence"):
        return f"{v:.3f}"
    if key in (*CONFUSION_KEYS[:4], "confidence_frames", "count"):
        return str(int(v))
    if key in ("auc_hlw", "auc_hlw_published"):
        return f"{v:.3f}"
    if key == "ms_per_frame":
        return f"{v:.2f}"
    if key in ("unseen_frames", "skyline_above_frames"):
        return str(int(v))
    if key.startswith("hw_"):
        return f"{v:.3f}" if key == "hw_ms" else f"{int(v):,}"
    return f"{v:.2f}"


def is_confidence(detector: str, warn: Callable[[str], None] | None = None) -> bool:
    """Whether the registered detector ``detector``'s score is a confidence (``Detector.confidence``);
    a detector not installed here is not, with one ``warn`` line (default: :func:`warning`)."""
    try:
        return bool(detector_class(detector).confidence)
    except HorizonBenchError as exc:
        (warn or warning)(f"{exc}; its reliability is left out of the leaderboard")
        return False


def with_public_errors(seq: Sequence, scores: pd.DataFrame, detections: pd.DataFrame) -> pd.DataFrame:
    """``scores`` with the horizon benchmark's per-frame errors (``published_metrics.PUBLIC_COLUMNS``),
    computed from the detections when the table was scored before they existed."""
    if set(PUBLIC_COLUMNS) <= set(scores.columns):
        return scores
    f = seq.frames.merge(detections, on=["frame", "camera"], how="left", suffixes=("", "_det"))
    errors = public_line_errors(seq, f)
    errors["frame"], errors["camera"] = f["frame"].to_numpy(), f["camera"].to_numpy()
    return scores.drop(columns=[c for c in PUBLIC_COLUMNS if c in scores]).merge(errors, on=["frame", "camera"])


def sequence_scores(suite: Suite, data: Path):
    """Per sequence entry and detector entry of the suite: the sequence, its score table (with
    :func:`with_public_errors`) and its detection table."""
    for entry in suite.sequences:
        root = sequence_dir(data, entry)
        seq = read_sequence(root)
        for d in suite.detectors:
            det = read_detections(detections_path(root, d.label))
            scores = with_public_errors(seq, read_scores(scores_path(root, d.label)), det)
            yield entry, seq, d, scores, det


def collect(suite: Suite, data: Path) -> pd.DataFrame:
    """One row per sequence and detector with the summary metrics."""
    rows = []
    confident = {d.label: is_confidence(d.detector) for d in suite.detectors}
    for entry, seq, d, scores, det in sequence_scores(suite, data):
        root = seq.root
        s = summarize(scores)
        conf = {"confidence_frames": math.nan, "ece": math.nan}
        if confident[d.label]:
            c, right = confidence_rows(scores, det)
            conf = {"confidence_frames": len(c), "ece": expected_calibration_error(reliability_table(c, right))}
        rows.append({
            "sequence": entry.key, "preset": entry.preset or "imported", "ahrs": prior_source(seq.meta),
            "seed": seq.meta["seed"], "detector": d.label, "valid": f"{s['valid_frames']}/{s['frames']}",
            **s, "ms_per_frame": 1000.0 * float(np.median(det.runtime_s)),
            **hardware_columns(root / "detections" / f"{d.label}.json"), **conf,
        })  # fmt: skip
    return pd.DataFrame(rows)


def pooled_reliability(suite: Suite, data: Path) -> dict[str, pd.DataFrame]:
    """Per detector label whose score is a confidence: its reliability table
    (``benchmark.reliability``) pooled over the suite's sequences."""
    confident = {d.label for d in suite.detectors if is_confidence(d.detector, warn=lambda _: None)}
    parts: dict[str, list] = {label: [] for label in confident}
    for _, _, d, scores, det in sequence_scores(suite, data):
        if d.label in confident:
            parts[d.label].append(confidence_rows(scores, det))
    out = {}
    for label, pieces in parts.items():
        c = np.concatenate([p[0] for p in pieces]) if pieces else np.empty(0)
        right = np.concatenate([p[1] for p in pieces]) if pieces else np.empty(0, bool)
        out[label] = reliability_table(c, right)
    return out


def part_markdown(part: TablePart) -> str:
    """A :class:`TablePart` as Markdown: its note, then its table (the text columns, the others by :func:`_fmt`)."""
    if part.table is None:
        return part.note
    first, cols = list(part.text_columns), list(part.columns)
    lines = [part.note, "", "| " + " | ".join(label for _, label in first + cols) + " |"]
    lines.append("|" + "---|" * (len(first) + len(cols)))
    for _, r in part.table.iterrows():
        cells = [str(r[k]) for k, _ in first] + [_fmt(k, r.get(k)) for k, _ in cols]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def public_sections(table: pd.DataFrame, reliability: dict[str, pd.DataFrame]) -> list[TablePart]:
    """The compact section of the public metrics, horizon / no horizon and reliability, in order. The
    confusion table holds only sequences with frames without a horizon; each confidence detector's
    reliability table has its ECE in its note."""
    who = [("sequence", "sequence"), ("detector", "detector")]
    parts = [TablePart(PUBLIC_NOTE, table, who, PUBLIC_TABLE_COLUMNS)]
    negatives = table[(table["horizon_fp"] + table["horizon_tn"]) > 0] if "horizon_fp" in table else table.iloc[:0]
    if len(negatives):
        parts.append(TablePart(CONFUSION_NOTE, negatives, who, CONFUSION_COLUMNS))
    else:
        parts.append(
            TablePart(CONFUSION_NOTE + " No sequence of this suite has frames without a horizon in view.", None)
        )
    cols = [("count", "count"), ("mean_confidence", "mean confidence"), ("share_right", "share right")]
    for i, (label, rel) in enumerate(sorted(reliability.items())):
        rel = rel.assign(bin=[f"{lo:.1f}-{hi:.1f}" for lo, hi in zip(rel.bin_lo, rel.bin_hi, strict=True)])
        ece = _fmt("ece", expected_calibration_error(rel))
        first = RELIABILITY_NOTE + " " if i == 0 else ""
        note = f"{first}`{label}`: ECE {ece} over {int(rel['count'].sum())} detections."
        parts.append(TablePart(note, rel, [("bin", "confidence")], cols))
    return parts


def hardware_columns(meta_path: Path) -> dict[str, float]:
    """``hw_cycles``, ``hw_ms`` (per frame), ``hw_LUT``, ``hw_DSP`` from a detection's ``hardware``
    object ({} when it has none; NaN for counts not yet synthesized)."""
    try:
        hw = json.loads(meta_path.read_text(encoding="utf-8")).get("hardware")
    except (OSError, UnicodeDecodeError, ValueError, AttributeError):
        return {}
    if not isinstance(hw, dict) or hw.get("cycles") is None:
        return {}
    keys = {"hw_cycles": "cycles", "hw_ms": "time_ms", "hw_LUT": "LUT", "hw_DSP": "DSP"}
    return {k: float("nan") if hw.get(v) is None else float(hw[v]) for k, v in keys.items()}


def table_columns(df: pd.DataFrame) -> list[tuple[str, str]]:
    """The detector table's columns: :data:`COLUMNS`, :data:`SKYLINE_COLUMNS` when a sequence has a
    skyline, and :data:`HW_COLUMNS` when a detector has them."""
    skyline = "skyline_roll_mae_deg" in df and df["skyline_roll_mae_deg"].notna().any()
    hw = "hw_cycles" in df and df["hw_cycles"].notna().any()
    return COLUMNS + (SKYLINE_COLUMNS if skyline else []) + (HW_COLUMNS if hw else [])


def _md_table(df: pd.DataFrame) -> str:
    cols = table_columns(df)
    head = "| detector | " + " | ".join(label for _, label in cols) + " |"
    sep = "|---|" + "---|" * len(cols)
    lines = [head, sep]
    for _, r in df.iterrows():
        lines.append(f"| {r.detector} | " + " | ".join(_fmt(k, r.get(k)) for k, _ in cols) + " |")
    return "\n".join(lines)


def headline(table: pd.DataFrame) -> str | None:
    """AHRS-only against gradient sampling on paper-plains with the paper-like tier, beside the paper."""
    sub = table[(table.preset == "paper-plains") & (table.ahrs == "paper-like")]
    if sub.empty or not set(PAPER) <= set(sub.detector):
        return None
    lines = ["| | paper: roll | ours: roll | paper: pitch | ours: pitch |", "|---|---|---|---|---|"]
    for name, (pr, pp) in PAPER.items():
        r = sub[sub.detector == name].iloc[0]
        lines.append(f"| {name} | {pr:.2f} | {r.roll_mae_deg:.2f} | {pp:.2f} | {r.pitch_mae_deg:.2f} |")
    return "\n".join(lines)


HEADLINE_NOTES = """How to read it against the paper:
- The prior errors come from the `paper-like` tier, calibrated on the full 1,220-frame
  paper-plains so that the AHRS-only horizon errs as the paper's did (3.95 and 6.79 deg there).
  They are mostly constant biases, so a short sequence shows about the same; the slow drifts
  make them vary by a degree or so between seeds and lengths.
- The search works in pixels (5 px shift steps, +-120 px, 1 deg rotation steps). On small
  images a step is a larger angle (at 640x480 and 60 deg, 5 px is 0.5 deg and +-120 px reaches
  +-12 deg); at the paper's 1280x960, +-120 px is about +-6 deg, and the camera whose prior a
  pitch bias and a roll bias push apart (the two cameras look 27.5 deg left and right) can lie
  beyond it: such frames keep the prior's error.
- The truth is the geometric horizon (the spherical earth's dip included), and the pictures show
  it there: each sequence's picture check gives the step at the label (in linear light) and where
  the strongest step lies. Much of the pitch error is the search's grid. A shift step is 5 px
  (0.47 deg at 640x480), and since aerial perspective darkens the ground away from the horizon, a
  candidate just below the true line (its sky samples still in the sky, its ground samples on
  darker ground) outscores one just above it: the search errs towards the ground by up to half a
  shift step (a mean of +0.19 to +0.53 deg on the clear presets, results/presets/; the camera's
  film curve, which moves the steepest point of the soft horizon 0.2-0.4 px towards the ground in
  code values, adds to it). The paper chose 5 px on 1280-px frames; 2.5 px is its step in angle at
  640 px, and there the bias falls to +0.06..+0.14 deg on the presets whose ground holds no edge
  that outscores the horizon (`gradient-sampling-fine` in results/presets/; see also the sweep).
- The pictures are made to look like real footage: a colour camera's film curve, Bayer mosaic and
  JPEG, textured farmland, a hazy summer sky (their appearance statistics against real footage's
  band are given per sequence). On them, as on real flights, the vision-only detectors part ways:
  `hough`, which refits the strongest straight edges, takes field boundaries, hedges and tree
  lines for the horizon, while `ettinger`'s split of the image into two coherent regions holds.
  What the AHRS prior buys is a fixed, tiny cost (20 sample pairs per candidate, no full-image
  pass), and a horizon where the picture offers many edges.
- The paper's truth was labelled by hand on real footage, ours is exact; the paper names hills and
  long white urban structures as what disturbed its fit (see the hills and urban-edge presets)."""


def picture_check(seq) -> str | None:
    """One sentence on what the pictures show at their labels (``render.visibility``)."""
    if "horizon_contrast" not in seq.frames or seq.frames["horizon_contrast"].isna().all():
        return None
    r = visibility.summary(seq, seq.frames)
    unseen = r["measured"] - r["shown"]
    at_skyline = f", {r['shown'] - r['seen']} of them at a ridge's skyline" if r["shown"] > r["seen"] else ""
    text = (
        f"Picture check: the horizon is seen in {r['shown']} of {r['measured']} frames with the horizon in view"
        f"{at_skyline}"
        f" (median contrast {r['median_contrast']:.3f} of full scale, sky brighter; strongest step a median"
        f" {r['median_edge_offset_px']:+.2f} px from the label, + towards the ground)."
    )
    if unseen:
        text += f" {unseen} frame(s) whose horizon cannot be seen are scored apart (column `unseen`)."
    if r.get("skyline_above"):
        text += (f" In {r['skyline_above']} frame(s) distant ridges stand above the geometric horizon: judged at"
                 " their skyline, and scored against it apart (columns `skyline ...`).")  # fmt: skip
    if r.get("hidden"):
        text += f" {r['hidden']} frame(s) show sky below the horizon (hidden) and are not judged."
    if r["failures"]:
        text += f" **{len(r['failures'])} clear-air frame(s) fail the check.**"
    return text


def appearance_table(looks: dict) -> str | None:
    """The issue #21 appearance medians of a sequence (``benchmark.appearance.sequence_appearance``)
    as a Markdown table, each marked inside or outside real footage's range; None without pictures."""
    if not looks["medians"]:
        return None
    mark = {True: "in", False: "**out**", None: "-"}
    head = "| | " + " | ".join(ISSUE_STATISTICS) + " |"
    median = " | ".join(f"{looks['medians'][s]:.3g} {mark[looks['in_band'][s]]}" for s in ISSUE_STATISTICS)
    band = " | ".join(looks["band"][s] for s in ISSUE_STATISTICS)
    return "\n".join([
        head, "|---|" + "---|" * len(ISSUE_STATISTICS), f"| median over {frames_shown(looks)} | {median} |",
        f"| real footage, 10-90 % | {band} |",
    ])  # fmt: skip


APPEARANCE_NOTE = (
    "Appearance (`horizon-bench appearance`, issue #21): medians over the frames that show a horizon, as real"
    " footage does, with the true sky mask eroded by 3 px, against the 10-90 % range of real aerial footage;"
    " reported, not required."
)


def frames_shown(looks: dict) -> str:
    """How many frames the appearance medians are over, and how many images showed no horizon."""
    left = looks["no_horizon_images"]
    return f"{looks['frames']} frames" + (f"; {left} images without a horizon left out" if left else "")


def appearance_row(key: str, preset: str, looks: dict) -> dict:
    """A sequence's row of appearance.csv: its medians (over ``frames``), whether each of the five
    is in the band, and the images left out for showing no horizon."""
    row = {"sequence": key, "preset": preset, "frames": looks["frames"], "open_water": looks["open_water"]}
    row.update({s: looks["medians"].get(s, math.nan) for s in STATISTICS})
    row.update({f"{s}_in_band": looks["in_band"].get(s) for s in ISSUE_STATISTICS})
    row["no_horizon_images"] = looks["no_horizon_images"]
    return row


def ranked(rows: pd.DataFrame) -> pd.DataFrame:
    """One sequence's rows, best AUC HLW first. AUCs equal to the CSV's 6 significant digits are
    a tie, broken by the detector's name: the last digits of a float differ between CPU kinds,
    and must not reorder a published ranking."""
    shown = rows.auc_hlw.map(lambda v: float(f"{v:.6g}"))
    return rows.assign(_auc=shown).sort_values(["_auc", "detector"], ascending=[False, True]).drop(columns="_auc")


def warning(message: str) -> None:
    """One warning line on stderr (a file the leaderboard leaves out, and why)."""
    print(f"warning: {message}", file=sys.stderr, flush=True)


def sweep_section(png: Path) -> tuple[list[str], SweepSection]:
    """One published sweep, its plot ``png`` and the table beside it (``NAME.csv``): its Markdown lines
    and the HTML report's section. A plot that is not a PNG image, a missing table, or a table that is
    not a grid, fixed-point or hardware sweep's, is a :class:`SweepFileError` naming the file."""
    csv = png.with_suffix(".csv")
    try:
        image = png.read_bytes()
    except OSError as exc:
        raise SweepFileError(f"{png}: unreadable ({exc.strerror or exc})") from None
    if not image.startswith(PNG_SIGNATURE):
        raise SweepFileError(f"{png}: not a PNG image")
    try:
        decode_image(image, str(png))  # a truncated or corrupt PNG is no plot either
    except HorizonBenchError as exc:
        raise SweepFileError(str(exc)) from None
    if not csv.is_file():
        raise SweepFileError(f"{png}: no sweep table {csv.name} beside it")
    md = [f"![{png.stem}](sweeps/{png.name})", ""]
    grid = grid_table_markdown(csv)
    if grid:
        md += [f"The whole grid of `{png.stem}`:", "", grid, ""]
    sections = [s for s in (fixed_point_section(csv, level=3), hardware_section(csv, level=3)) if s]
    if not grid and not sections:
        raise SweepFileError(f"{csv}: not a grid, fixed-point or hardware sweep's table")
    for section in sections:
        md += [section, ""]
    return md, SweepSection(png.stem, image, display_grid(csv))


def sweeps_sections(
    folder: Path, suite_name: str, warn: Callable[[str], None] = warning
) -> tuple[list[str], list[SweepSection]]:
    """The sweeps published in ``folder``: Markdown lines (their plots, linked as ``sweeps/NAME.png``,
    and tables) and the HTML report's sections. Read under the folder's lock, so a sweep that
    publishes meanwhile is seen whole, before or after, in both. A corrupt or foreign file is left
    out, with one ``warn`` line naming it: the other sweeps' sections stay true without it."""
    if not folder.is_dir():
        return [], []
    md: list[str] = []
    parts: list[SweepSection] = []
    with output_lock(folder, [], f"leaderboard {suite_name} reading"):
        for p in sorted(folder.glob("*.png")):
            try:
                lines, part = sweep_section(p)
            except SweepFileError as exc:
                warn(f"{exc}; sweep {p.stem} is left out of the leaderboard")
                continue
            md += lines
            parts.append(part)
        for csv in sorted(folder.glob("*.csv")):
            if not csv.with_suffix(".png").is_file():
                warn(f"{csv}: no plot {csv.stem}.png beside it; sweep {csv.stem} is left out of the leaderboard")
    return md, parts


def publish_leaderboard(suite_path: Path, data: Path, out_dir: Path) -> Path:
    """The leaderboard of the suite file at ``suite_path`` (sequences under ``data``) written into
    ``out_dir`` (:func:`write_leaderboard`), with this machine recorded; returns LEADERBOARD.md's
    path. A suite with a sequence not yet scored is refused, naming it."""
    suite, sha = load_suite(suite_path)
    missing = [e.key for e in suite.sequences if not (sequence_dir(data, e) / "scores").is_dir()]
    if missing:
        raise HorizonBenchError(f"no scores yet for {', '.join(missing)}; run  horizon-bench run {suite_path}  first")
    return write_leaderboard(suite, suite_path, sha, data, out_dir, machine())


def write_leaderboard(suite: Suite, suite_path: Path, suite_sha: str, data: Path, out_dir: Path, machine: dict) -> Path:
    """Write LEADERBOARD.md, leaderboard.csv, appearance.csv, leaderboard.html and the figures into ``out_dir``
    (all made first, then published together: ``benchmark.publish``); an ``out_dir`` that is a
    plain file is refused first (``core.files.require_output_folder``)."""
    require_output_folder(out_dir, "--out")  # before the work, not when it comes to write
    table = collect(suite, data)
    files: dict[str, bytes] = {}
    csv_cols = [
        "sequence", "preset", "ahrs", "seed", "detector", "frames", "valid_frames", *[k for k, _ in COLUMNS[1:]],
        "roll_median_deg", "pitch_median_deg", "roll_p95_deg", "pitch_p95_deg", "success_0.5deg", "success_2deg",
        "no_detection_rate", "center_mae_px", *[k for k, _ in SKYLINE_COLUMNS], *NEW_CSV_COLUMNS,
    ]  # fmt: skip
    files["leaderboard.csv"] = table[csv_cols].to_csv(index=False, float_format="%.6g").encode("utf-8")
    md = [f"# Leaderboard: {suite.name}", "", suite.description, ""]
    provenance = (f"Suite file `{suite_path}` (sha256 `{suite_sha[:16]}`); timings measured on {machine['cpu']}"
              f" ({machine['cores']} cores). Mean absolute errors over the frames where the true horizon is visible"
              " and the picture shows it (frames it cannot be seen in are counted under `unseen`); detectors ranked"
              " by AUC of the HLW edge error within each sequence (equal AUCs by name). `AUC HLW` is the exact"
              " area under the empirical error curve up to 0.25; `AUC HLW pub.` follows the published HLW"
              " evaluation procedure (sorted errors, trapezoids, the curve closed at the cut-off;"
              " benchmark/published_metrics.py).")  # fmt: skip
    md += [provenance, ""]
    head = headline(table)
    if head:
        md += ["## The paper's headline", "", head, "", HEADLINE_NOTES, ""]
    sections = []
    looks_rows = []
    for entry in suite.sequences:
        sub = ranked(table[table.sequence == entry.key])
        seed = "none" if pd.isna(sub.seed.iloc[0]) else int(sub.seed.iloc[0])  # imported sequences have none
        preset = entry.preset or "imported"
        seq = read_sequence(sequence_dir(data, entry))
        check = picture_check(seq)
        looks = sequence_appearance(seq)
        looks_rows.append(appearance_row(entry.key, preset, looks))
        looks_md = appearance_table(looks)
        md += [f"## {entry.key}", "", f"Preset `{preset}`, seed {seed}, AHRS tier `{sub.ahrs.iloc[0]}`.", ""]
        if check:
            md += [check, ""]
        if looks_md:
            md += [APPEARANCE_NOTE, "", looks_md, ""]
        md += [_md_table(sub), ""]
        scores = {d.label: read_scores(scores_path(seq.root, d.label)) for d in suite.detectors}
        dist_png = error_distributions(scores, f"{entry.key}: error distributions")
        mid = int(seq.frames.frame.median())
        cam = seq.camera_names[0]
        if "labelled" in seq.frames and seq.frames.visible.any():  # imported: show a labelled frame
            shown = seq.frames[seq.frames.visible.astype(bool)].sort_values(["frame", "camera"]).iloc[0]
            mid, cam = int(shown.frame), str(shown.camera)
        shown_det = "gradient-sampling" if "gradient-sampling" in scores else suite.detectors[0].label
        canvas, _ = frame_figure(seq, mid, cam, shown_det)
        _, frame_png = cv2.imencode(".png", canvas)
        files[f"figures/{entry.key}-errors.png"] = dist_png
        files[f"figures/{entry.key}-frame.png"] = frame_png.tobytes()
        md += [f"![errors](figures/{entry.key}-errors.png)", "",
               f"![frame {mid}](figures/{entry.key}-frame.png) frame {mid}, {cam}: true (blue), AHRS (red),"
               f" {shown_det} (cyan)", ""]  # fmt: skip
        detectors = {d.label: (d.detector, dict(d.params)) for d in suite.detectors}
        gain_md, gain_png, segments, fixed = gain_markdown(seq, entry.key, scores, detectors)
        md += gain_md
        if gain_png is not None:
            files[f"figures/{entry.key}-search-gain.png"] = gain_png
        sections.append(SequenceSection(
            key=entry.key, about=f"Preset `{preset}`, seed {seed}, AHRS tier `{sub.ahrs.iloc[0]}`.", check=check,
            table=sub, errors_png=dist_png, frame_png=frame_png.tobytes(),
            errors_caption="Distributions of the absolute roll, pitch and mask errors of each detector over the frames"
            " where the true horizon is visible and the detector gave a line; the legend gives each mean.",
            frame_caption=f"Frame {mid}, camera `{cam}`: the true horizon (blue), the AHRS prior's (red) and"
            f" `{shown_det}`'s (cyan).",
            appearance=looks_md, appearance_note=APPEARANCE_NOTE, gain_png=gain_png, gain_caption=GAIN_CAPTION,
            segments=segments, segments_note=SEGMENTS_NOTE, fixed_point=fixed,
        ))  # fmt: skip
    files["appearance.csv"] = pd.DataFrame(looks_rows).to_csv(index=False, float_format="%.6g").encode("utf-8")
    public = public_sections(table, pooled_reliability(suite, data))
    md += ["## Public benchmark metrics", ""]
    for part in public:
        md += [part_markdown(part), ""]
    sweep_md, sweep_parts = sweeps_sections(out_dir / "sweeps", suite.name)
    if sweep_md:
        md += ["## Sweeps", "", *sweep_md]
    md += [f"Reproduce: `horizon-bench run {suite_path}` then `horizon-bench leaderboard {suite_path}`.", ""]
    files["LEADERBOARD.md"] = "\n".join(md).encode("utf-8")
    page = render_page(suite.name, suite.description, provenance, head, HEADLINE_NOTES, sections, sweep_parts,
                       table_columns(table), _fmt, reproduce=md[-2],
                       public=PublicSection("Public benchmark metrics", public))  # fmt: skip
    files["leaderboard.html"] = page.encode("utf-8")
    publish(out_dir, files, f"leaderboard {suite.name}")
    return out_dir / "LEADERBOARD.md"
