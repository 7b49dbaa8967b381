"""Fixed-point sweeps: what each bit of the datapath costs in roll and pitch error.

A fixed-point sweep file names a base format file (``detector/fpga/formats/``), one sequence (the
``[sequence]`` table of a parameter sweep) and, per signal group of :data:`GROUPS`, a list of word
lengths. The float ``gradient-sampling`` detector runs once; ``gradient-sampling-fxp`` runs for the
base design, for each word length of each group with the others at the base (one at a time, or
every combination with ``grid = "full"``) and for the combination of every group's smallest word
length from which up all tried kept the float accuracy. Each run is scored by the project's scoring; the table and a
plot of roll and pitch error against the design's total bits go to ``results/sweeps/NAME.csv`` and
``NAME.png``.

A configuration *keeps the float accuracy* when its roll and pitch MAE are each at most the float
detector's plus ``tolerance_deg`` and it has as many valid frames.

What a hardware sweep (``sweeps.hardware``) shares with this one is here too: the base of its
file (:class:`DesignSweep`), the signal groups and :func:`vary`, the sequence and its images.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import pandas as pd
from horizon_bench.benchmark.fxp_compare import Agreement, frame_image, tally
from horizon_bench.benchmark.metrics import score_detections, summarize
from horizon_bench.benchmark.publish import publish_table
from horizon_bench.benchmark.scoring import detached
from horizon_bench.benchmark.suite import DEFAULT_DATA, SequenceEntry, generate_sequence, sequence_dir
from horizon_bench.benchmark.sweeps.common import (
    DEFAULT_OUT,
    Distinct,
    SweepFile,
    SweepFileError,
    SweepModel,
    grid_points,
    read_sweep_csv,
)
from horizon_bench.benchmark.sweeps.plots import plot_bits
from horizon_bench.core.errors import HorizonBenchError, InvalidParameterError
from horizon_bench.core.locking import Wait, sequence_lock
from horizon_bench.core.progress import Progress, Ticks
from horizon_bench.core.tasks import map_tasks, open_client
from horizon_bench.detector.base import Detection, Detector, make_detector
from horizon_bench.detector.fpga.formats import MAX_WORD, Design, design_from_dict, load_design, validated_design_name
from horizon_bench.detector.frames import detect_frames, detection_row
from horizon_bench.render.create import create_or_open
from horizon_bench.render.dataset import pending
from horizon_bench.scenes.sequence import Sequence, open_sequence, read_sequence
from horizon_bench.scenes.spec import load_toml_model
from pydantic import Field, field_validator

# The signal groups a sweep varies, and the format-file signals each one sets to its word length.
GROUPS: dict[str, tuple[str, ...]] = {
    "coordinates": ("coord",),  # ideal and distorted pixel coordinates, offsets, shifts
    "trig": ("euler_trig", "rot_trig"),  # the Euler and rotation-step sine ROMs' words
    "distortion": ("norm", "r2", "poly"),  # normalized coordinates, r^2, Horner stages
    "accumulator": ("acc",),  # the candidates' sums of differences
}
MAX_RUNS = 400  # a full grid beyond this takes more than minutes; refuse it rather than start it
Word = Annotated[int, Field(ge=1, le=MAX_WORD)]


class Words(SweepModel):
    """Word lengths (bits) to try per group; an empty list leaves the group at the base."""

    coordinates: Annotated[list[Word], Distinct] = Field(default_factory=list)
    trig: Annotated[list[Word], Distinct] = Field(default_factory=list)
    distortion: Annotated[list[Word], Distinct] = Field(default_factory=list)
    accumulator: Annotated[list[Word], Distinct] = Field(default_factory=list)


class DesignSweep(SweepFile):
    """Base of a sweep of the fixed-point detector's designs (fixed-point and hardware sweeps)."""

    formats: str = "default"  # the base design: a name in detector/fpga/formats/ or a path
    sequence: SequenceEntry
    # rendered: the sequence's images, rendered first where missing (as a parameter sweep does);
    # analytic: images from the exact truth (scenes/synthetic.py), labels only, no renderer.
    images: Literal["rendered", "analytic"] = "rendered"
    params: dict[str, Any] = Field(default_factory=dict)  # search parameters, the same for every run

    @field_validator("formats")
    @classmethod
    def _known_design(cls, v: str) -> str:
        return validated_design_name(v)


class FixedPointSweep(DesignSweep):
    tolerance_deg: Annotated[float, Field(gt=0.0, le=5.0)] = 0.02
    grid: Literal["one-at-a-time", "full"] = "one-at-a-time"
    words: Words


def load_fixed_point_sweep(path: str | Path) -> FixedPointSweep:
    """Read and check a fixed-point sweep file; every error names the file and the field."""
    p = Path(path)
    sweep = load_toml_model(p, FixedPointSweep, "fixed-point sweep")[0]
    if not sweep.sequence.imported:
        try:
            sweep.sequence.spec()  # the preset and its overrides, now rather than after the float run
        except HorizonBenchError as exc:
            raise HorizonBenchError(f"{p}: sequence: {exc}") from None
    try:
        make_detector("gradient-sampling", sweep.params)
    except HorizonBenchError as exc:
        raise HorizonBenchError(f"{p}: params: {exc}") from None
    check_cameras(p, sweep.sequence, {**sweep.params, "formats": sweep.formats})
    base = load_design(sweep.formats)
    for group, words in sweep.words.model_dump().items():
        lo, hi = word_range(base, group)
        for i, w in enumerate(words):
            if not lo <= w <= hi:
                allowed = f"must lie in [{lo}, {hi}] bits for the {base.name} design's {', '.join(GROUPS[group])}"
                raise HorizonBenchError(f"{p}: {InvalidParameterError(f'words.{group}.{i}', w, allowed)}")
    if not any(sweep.words.model_dump().values()):
        raise HorizonBenchError(f"{p}: words: give at least one word length for one of {', '.join(GROUPS)}")
    runs = len(design_points(sweep, base))
    if runs > MAX_RUNS:
        raise HorizonBenchError(f"{p}: grid = 'full' gives {runs} runs, more than {MAX_RUNS}; use 'one-at-a-time'")
    return sweep


def check_cameras(path: Path, entry: SequenceEntry, params: dict[str, Any]) -> None:
    """Refuse, naming the sweep file at ``path`` and the camera, a synthetic sequence ``entry`` whose
    cameras' constants do not fit the base design of ``params`` (an image too narrow for the
    formats, say): before any rendering or float run rather than after."""
    if entry.imported:
        return  # its cameras are known once the directory is read
    try:
        cameras = entry.spec().rig.model().cameras
    except HorizonBenchError as exc:
        raise HorizonBenchError(f"{path}: sequence: {exc}") from None
    det = make_detector("gradient-sampling-fxp", params)
    for cal in cameras:
        try:
            det.prepare(cal)
        except HorizonBenchError as exc:
            where = f"camera {cal.name}, {cal.camera.width}x{cal.camera.height}"
            raise HorizonBenchError(f"{path}: sequence ({where}): {exc}") from None


def vary(base: Design, words: dict[str, int], name: str | None = None) -> Design:
    """``base`` with each group of ``words`` (group -> bits) set on all of its signals.

    Signals with fraction bits keep their integer bits (``Design.with_words``): fewer bits cost
    resolution. An integer-valued signal (no fraction bits in the base: the accumulator) keeps its
    LSB of 1 instead, as a narrowed HLS integer does: fewer bits cost range, so too few saturate
    (or wrap) and show up as overflows, rather than the sums silently dropping low bits.
    """
    fractional: dict[str, int] = {}
    integers = dict(base.formats)
    for group, w in words.items():
        for sig in GROUPS[group]:
            if base[sig].frac == 0:
                try:
                    integers[sig] = dataclasses.replace(base[sig], word=int(w), integer=int(w))
                except InvalidParameterError as exc:
                    raise InvalidParameterError(f"{sig}.{exc.field}", exc.value, exc.allowed) from None
            else:
                fractional[sig] = int(w)
    design = dataclasses.replace(base, formats=integers, name=name or base.name)
    return design.with_words(fractional) if fractional else design


def word_range(base: Design, group: str) -> tuple[int, int]:
    """The smallest and largest word lengths (bits) that give a valid design for ``group``."""
    ok = []
    for w in range(1, MAX_WORD + 1):
        try:
            # Rebuilding from the tables applies the format file's structural checks too.
            design_from_dict(vary(base, {group: w}).to_dict(), base.name, "sweep")
            ok.append(w)
        except InvalidParameterError:
            pass
    if not ok:
        raise HorizonBenchError(f"the {base.name} design admits no word length for group {group}")
    return min(ok), max(ok)


def base_words(base: Design) -> dict[str, int]:
    """Each group's word length in the base design (the widest of its signals), bits."""
    return {g: max(base[s].word for s in sigs) for g, sigs in GROUPS.items()}


def design_points(sweep: FixedPointSweep, base: Design) -> list[tuple[str, dict[str, int]]]:
    """(varied, group -> bits) of every configuration: the base first, then the variations."""
    start = base_words(base)
    tried = {g: sorted(set(ws)) for g, ws in sweep.words.model_dump().items() if ws}
    points: list[tuple[str, dict[str, int]]] = [("base", start)]
    if sweep.grid == "full":
        points += [("grid", w) for w in ({**start, **p} for p in grid_points(tried)) if w != start]
        return points
    for g, ws in tried.items():
        points += [(g, {**start, g: w}) for w in ws if w != start[g]]
    return points


def prepare_sequence(
    sweep: DesignSweep, data: Path, progress: Progress | None, client: Any = None, wait: Wait = False
) -> Sequence:
    """The sweep's sequence: found or made under ``data/sequences/`` as a parameter sweep does;
    with ``images = "rendered"`` missing images are rendered (on the Dask ``client``'s cluster when
    given), with ``"analytic"`` only labels written; under the sequence's lock (``wait``)."""
    entry = sweep.sequence
    root = sequence_dir(data, entry)
    if entry.imported:
        return read_sequence(root)  # read only: the sweep detects in memory and writes nothing there
    what = f"sweep {sweep.name}"
    # The lock from before the sequence exists (it is made here), then open_sequence within it.
    with sequence_lock(root, wait, what):
        if sweep.images == "rendered":
            generate_sequence(entry, root, 1, progress, client)
        else:
            # Labels as ``generate --labels-only`` writes them; a later rendered run fills in the images.
            create_or_open(root, entry.spec(), None, None)
        with open_sequence(root, what) as seq:
            if sweep.images == "rendered" and pending(root):
                raise HorizonBenchError(f"{root}: images are still missing after rendering")
    return seq


def frame_images(seq: Sequence, analytic: bool) -> list[np.ndarray | None]:
    """Every frame's image, in ``seq.frames`` order (``fxp_compare.frame_image``): the file, or the
    analytic image from the truth (``analytic``); None where neither is (scored as a miss)."""
    return [frame_image(seq, row, analytic) for row in seq.frames.itertuples(index=False)]


def detect_all(seq: Sequence, detector: Detector, images: list[np.ndarray | None]) -> tuple[pd.DataFrame, list]:
    """The detections table (the runner's rows) and the detections themselves, for every frame
    (``images``: :func:`frame_images`)."""
    rows = seq.frames.reset_index(drop=True).itertuples()
    cals = {c: seq.calibration(c) for c in seq.camera_names}
    pairs = list(detect_frames(detector, rows, lambda row: images[row.Index], cals))
    dets: list[Detection] = [d for _, d in pairs]
    return pd.DataFrame([detection_row(row, d) for row, d in pairs]), dets


def score(seq: Sequence, table: pd.DataFrame, masks: dict[str, bytes] | None = None) -> dict:
    """The project's summary scores of one detections table (roll/pitch MAE in degrees, ...);
    ``masks``: the sky masks' bytes where the sequence directory is not at hand (``scoring.detached``)."""
    return summarize(score_detections(seq, table, masks))


def keeps_float(row: dict | pd.Series, ref: dict, tolerance_deg: float) -> bool:
    """Roll and pitch MAE within ``tolerance_deg`` of the float detector's, and no fewer valid frames."""
    ok = all(math.isfinite(row[k]) and row[k] <= ref[k] + tolerance_deg for k in ("roll_mae_deg", "pitch_mae_deg"))
    return bool(ok and row["valid_frames"] >= ref["valid_frames"])


def run_configuration(seq, images, masks, float_dets, ref: dict, sweep: FixedPointSweep, design: Design) -> dict:
    """Detect with ``design``, score and compare with the float detections; one row of the table
    (a Dask task on a cluster: it reads nothing from disk when given ``masks``)."""
    det = make_detector("gradient-sampling-fxp", {**sweep.params, "formats": sweep.formats})
    det.design = design  # the varied design lives in memory only; the parameters name its base file
    table, dets = detect_all(seq, det, images)
    s = score(seq, table, masks)
    agree = Agreement()
    for a, b in zip(float_dets, dets, strict=True):
        tally(a, b, det.params, agree)
    row = {"total_bits": design.total_bits, "roll_mae_deg": s["roll_mae_deg"], "pitch_mae_deg": s["pitch_mae_deg"],
           "valid_frames": s["valid_frames"], "frames": s["frames"], "same_pct": agree.same_pct,
           "neighbour_pct": 100.0 * agree.neighbour / agree.pairs if agree.pairs else math.nan,
           "overflow_total": int(table["ovf_total"].sum()), "overflow_frames": agree.overflow_frames}  # fmt: skip
    row["keeps_float"] = keeps_float(row, ref, sweep.tolerance_deg)
    return row


def run_fixed_point_sweep(
    path: str | Path,
    progress: Progress | None = None,
    data: Path = DEFAULT_DATA,
    out_dir: Path = DEFAULT_OUT,
    **cluster: Any,
) -> Path:
    """Run the fixed-point sweep file at ``path`` (sequences under ``data``); writes ``out_dir/NAME.csv``
    and ``out_dir/NAME.png`` and returns the CSV's path. ``cluster``: ``workers`` and ``scheduler``
    (:func:`core.tasks.open_client`: the designs, and any missing images, run there) and
    ``wait`` (for the sequence's lock)."""
    sweep = load_fixed_point_sweep(path)
    base = load_design(sweep.formats)
    with open_client(cluster.get("workers", 1), cluster.get("scheduler")) as client:
        seq = prepare_sequence(sweep, data, progress, client, cluster.get("wait", False))
        images = frame_images(seq, sweep.images == "analytic")
        float_table, float_dets = detect_all(seq, make_detector("gradient-sampling", sweep.params), images)
        ref = score(seq, float_table)
        points = design_points(sweep, base)
        ticks = Ticks(progress, f"fixed-point sweep {sweep.name}", len(points) + 1)
        portable, masks = detached(seq) if client is not None else (seq, None)
        shared = (portable, images, masks, float_dets, ref, sweep)
        got = map_tasks(client, run_configuration, shared, [(vary(base, w),) for _, w in points], ticks)
        rows = [{"config": _config_name(v, w), "varied": v, **w, **r} for (v, w), r in zip(points, got, strict=True)]
        # Every group at its smallest word length that kept the float accuracy on its own: a whole design.
        table = pd.DataFrame(rows)
        combined = {g: int(smallest_keeping(table, g, base_words(base)[g])) for g in GROUPS}
        if combined not in [w for _, w in points]:
            row = map_tasks(client, run_configuration, shared, [(vary(base, combined),)])[0]
            rows.append({"config": _config_name("combined", combined), "varied": "combined", **combined, **row})
    ticks.finish()
    table = pd.DataFrame(rows)
    table["float_roll_mae_deg"], table["float_pitch_mae_deg"] = ref["roll_mae_deg"], ref["pitch_mae_deg"]
    table["float_valid_frames"], table["tolerance_deg"] = ref["valid_frames"], sweep.tolerance_deg
    table["formats"], table["sequence"], table["images"] = base.name, seq.root.name, sweep.images
    return publish_table(out_dir, sweep.name, table, plot_bits(table, sweep.name, GROUPS))


def _config_name(varied: str, words: dict[str, int]) -> str:
    if varied in GROUPS:
        return f"{varied}={words[varied]}"
    if varied == "grid":
        return ",".join(f"{g}={words[g]}" for g in GROUPS)
    return varied


def smallest_keeping(table: pd.DataFrame, group: str, fallback: int) -> int:
    """The smallest word length (bits) of ``group`` from which up every word length tried, with the
    other groups at the base, kept the float accuracy; ``fallback`` when the widest did not.

    "From which up" because on a few dozen frames a narrower word can land within the tolerance by
    chance after a wider one missed it; the smallest passing word alone would overstate the saving.
    """
    start = table[table.varied == "base"].iloc[0]
    others = [g for g in GROUPS if g != group]
    sel = table[table.varied.isin([group, "base", "grid"])]
    sel = sel[(sel[others] == start[others]).all(axis=1)].sort_values(group, ascending=False)
    best = fallback
    for w, ok in zip(sel[group], sel.keeps_float.astype(bool), strict=True):
        if not ok:
            break
        best = int(w)
    return best


# The columns the leaderboard's section computes with.
SECTION_NUMBERS = ("roll_mae_deg", "pitch_mae_deg", "same_pct", "tolerance_deg", "float_roll_mae_deg",
                   "float_pitch_mae_deg")  # fmt: skip
SECTION_COUNTS = ("total_bits", "valid_frames", "frames", "overflow_total", *GROUPS)


def fixed_point_section(csv_path: Path, level: int = 2) -> str:
    """The leaderboard's Markdown section "Fixed point: what each bit costs" (a heading of ``level``)
    from a fixed-point sweep's CSV; "" when there is no such CSV or it is another sweep's, a
    :class:`~horizon_bench.benchmark.sweeps.common.SweepFileError` when it is not a readable one."""
    t = read_sweep_csv(csv_path, {"total_bits", "keeps_float", "varied", *GROUPS}, SECTION_NUMBERS, SECTION_COUNTS,
                       ("config", "formats", "sequence"))  # fmt: skip
    if t is None:
        return ""
    if not (t.varied == "base").any():
        raise SweepFileError(f"{csv_path}: the fixed-point sweep table has no row of its base design (varied = base)")
    first = t.iloc[0]
    tol, fr, fp = float(first.tolerance_deg), float(first.float_roll_mae_deg), float(first.float_pitch_mae_deg)
    base = t[t.varied == "base"].iloc[0]
    lines = [
        "#" * level + " Fixed point: what each bit costs",
        "",
        f"`gradient-sampling-fxp` with the `{first.formats}` formats on `{first.sequence}` "
        f"({int(base.frames)} frames and cameras, {first.get('images', 'rendered')} images), one signal "
        f"group's word length varied at a time "
        f"(`{csv_path.name}`, plot `{csv_path.with_suffix('.png').name}`). The float detector: roll "
        f"{fr:.3f}, pitch {fp:.3f} deg MAE. A design *keeps the float accuracy* when its roll and pitch "
        f"MAE are each at most {tol:g} deg above these and it has as many valid frames. Per group, the "
        f"smallest word length from which up every one tried keeps it, the others at the base; base design: "
        f"{int(base.total_bits)} bits in all, roll {base.roll_mae_deg:.3f}, pitch {base.pitch_mae_deg:.3f} deg, "
        f"{base.same_pct:.1f}% of picks the float detector's.",
        "",
        "| group | signals | base bits | keeps float from (bits) | roll MAE deg | pitch MAE deg "
        "| next narrower: roll / pitch deg, overflows |",
        "|---|---|---|---|---|---|---|",
    ]
    for g, sigs in GROUPS.items():
        w = smallest_keeping(t, g, -1)
        tried = t[(t.varied == g) | (t.varied == "base")]
        if w < 0:
            lines.append(f"| {g} | {', '.join(sigs)} | {int(base[g])} | none tried kept it | | | |")
            continue
        at = tried[tried[g] == w].iloc[0]
        narrower = tried[tried[g] < w].sort_values(g)
        nxt = "-"
        if len(narrower):
            n = narrower.iloc[-1]
            nxt = f"{int(n[g])} bits: {n.roll_mae_deg:.3f} / {n.pitch_mae_deg:.3f}, {int(n.overflow_total)}"
        lines.append(f"| {g} | {', '.join(sigs)} | {int(base[g])} | {w} | {at.roll_mae_deg:.3f} "
                     f"| {at.pitch_mae_deg:.3f} | {nxt} |")  # fmt: skip
    keep = t[t.keeps_float.astype(bool)].sort_values(["total_bits", "roll_mae_deg"])
    lines.append("")
    if len(keep):
        s = keep.iloc[0]
        words = ", ".join(f"{g} {int(s[g])}" for g in GROUPS)
        lines.append(f"Smallest whole configuration that keeps the float accuracy: `{s.config}` ({words} bits), "
                     f"{int(s.total_bits)} bits in all against the base's {int(base.total_bits)}; roll "
                     f"{s.roll_mae_deg:.3f}, pitch {s.pitch_mae_deg:.3f} deg, {s.same_pct:.1f}% of picks the "
                     f"float detector's, {int(s.overflow_total)} overflows.")  # fmt: skip
    else:
        lines.append("No configuration tried keeps the float accuracy.")
    return "\n".join(lines) + "\n"
