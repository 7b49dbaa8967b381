"""Score the detections of a sequence: ``SEQ/scores/NAME.parquet`` and a summary per detector."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd
from horizon_bench.benchmark.agreement import unlabelled_summary
from horizon_bench.benchmark.metrics import checked_mask, score_detections, summarize
from horizon_bench.benchmark.published_metrics import published_scores
from horizon_bench.benchmark.reliability import confidence_rows, expected_calibration_error, reliability_table
from horizon_bench.core.errors import HorizonBenchError, InvalidParameterError, SequenceError
from horizon_bench.core.files import sha256_file
from horizon_bench.core.locking import Wait
from horizon_bench.core.names import check_name
from horizon_bench.core.tables import (
    RowValueError,
    detections_path,
    frames_path,
    read_detections,
    scores_path,
    write_scores,
)
from horizon_bench.core.tasks import map_tasks
from horizon_bench.core.version import project_version
from horizon_bench.detector.base import detector_class
from horizon_bench.scenes.sequence import Sequence, open_sequence, read_json_object, write_json


def detection_names(seq: Sequence) -> list[str]:
    """Names of the finished detection tables of a sequence."""
    d = seq.root / "detections"
    return sorted(p.stem for p in d.glob("*.parquet") if not p.stem.endswith(".partial")) if d.is_dir() else []


def _inputs(seq: Sequence, name: str) -> dict:
    """What a score depends on: the detection tables it reads, frames.parquet and the version."""
    names = detection_names(seq) if "labelled" in seq.frames else [name]  # agreement reads them all
    return {
        "detections_sha256": {n: sha256_file(detections_path(seq.root, n)) for n in names},
        "frames_sha256": sha256_file(frames_path(seq.root)),
        "version": project_version(),
    }


def _previous(seq: Sequence, name: str, inputs: dict) -> dict | None:
    """The summary of an earlier scoring of the same inputs, if its files are intact."""
    table, meta = scores_path(seq.root, name), seq.root / "scores" / f"{name}.json"
    try:
        summary = json.loads(meta.read_text(encoding="utf-8"))
        if summary.get("inputs") == inputs and summary.get("table_sha256") == sha256_file(table):
            return _nan_for_null(summary)
    except (OSError, UnicodeDecodeError, ValueError, AttributeError):
        pass
    return None


# Parts of a summary that are not metrics: their nulls are values, not numbers without a value.
NOT_METRICS = ("params", "inputs", "hardware")


def _nan_for_null(summary: dict) -> dict:
    """A summary read back from JSON as :func:`compute_scores` returns it: the metrics that JSON
    holds as ``null`` (no value; ``core.jsontext``) are NaN again, so reuse and recomputation agree."""

    def back(v):
        if isinstance(v, dict):
            return {k: back(x) for k, x in v.items()}
        if isinstance(v, list):
            return [back(x) for x in v]
        return math.nan if v is None else v

    return {k: v if k in NOT_METRICS else back(v) for k, v in summary.items()}


def _detect_again(seq: Sequence, name: str) -> str:
    """What makes the detections ``name`` anew: the detect command, with the detector NAME.json names."""
    try:
        detector = json.loads((seq.root / "detections" / f"{name}.json").read_text(encoding="utf-8"))["detector"]
    except (OSError, UnicodeDecodeError, ValueError, TypeError, KeyError):
        detector = None
    option = f" --detector {detector}" if isinstance(detector, str) else ""
    return f"rerun  horizon-bench detect {seq.root}{option} --name {name}"


def check_detections(seq: Sequence, name: str, table: pd.DataFrame) -> None:
    """Refuse, in one line naming the detections, a table that was not made on this sequence's
    images: a row of a frame and camera frames.parquet lacks, a row missing, or a row whose
    ``image_sha256`` differs from the image's checksum in frames.parquet."""
    where = detections_path(seq.root, name)
    keys = list(zip(seq.frames["frame"].astype(int), seq.frames["camera"].astype(str), strict=True))
    theirs = list(zip(table["frame"].astype(int), table["camera"].astype(str), strict=True))
    stray = sorted(set(theirs) - set(keys))
    if stray:
        raise SequenceError(
            f"{where}: detector {name} has a row of frame {stray[0][0]}, camera {stray[0][1]}, which frames.parquet"
            f" does not have ({len(stray)} such rows): made on another sequence; {_detect_again(seq, name)}"
        )
    have = set(theirs)
    absent = [k for k in keys if k not in have]
    if absent:
        raise SequenceError(
            f"{where}: detector {name} has no row of frame {absent[0][0]}, camera {absent[0][1]}"
            f" ({len(absent)} missing); {_detect_again(seq, name)}"
        )
    if "image_sha256" not in table or "image_sha256" not in seq.frames:
        return
    recorded = dict(zip(keys, seq.frames["image_sha256"], strict=True))
    for key, used in zip(theirs, table["image_sha256"], strict=True):
        want, used = recorded[key], used if isinstance(used, str) else None  # null: pandas' NA or None
        if isinstance(want, str) and used != want:  # a row made before its image existed too (used null)
            made = f"SHA-256 {used[:12]}..." if isinstance(used, str) else "no image"
            raise SequenceError(
                f"{where}: detector {name} ran on another image at frame {key[0]}, camera {key[1]}"
                f" ({made}, frames.parquet records {want[:12]}...); {_detect_again(seq, name)}"
            )


def read_checked_detections(seq: Sequence, name: str) -> pd.DataFrame:
    """``detections/NAME.parquet`` read through its schema (``tables.DETECTIONS``); a valid row
    without a finite line is one line ending with the detect command that remakes the table."""
    try:
        return read_detections(detections_path(seq.root, name))
    except RowValueError as exc:
        raise SequenceError(f"{exc}; {_detect_again(seq, name)}") from None


def _warn_unrecorded(seq: Sequence, name: str) -> None:
    """One line on stderr for a detection table without its ``NAME.json``: a table made elsewhere
    (allowed: docs/design.md) or a detect interrupted between its two writes; its score has no params."""
    if not (seq.root / "detections" / f"{name}.json").is_file():
        print(
            f"warning: {detections_path(seq.root, name)}: no {name}.json beside it (a table made outside"
            f" horizon-bench detect, or an interrupted detect): scored without its detector's parameters;"
            f" {_detect_again(seq, name)} to record them",
            file=sys.stderr,
            flush=True,
        )


def _params(seq: Sequence, name: str) -> Any:
    """The detector's parameters as ``detections/NAME.json`` records them; a corrupt file is one line."""
    path = seq.root / "detections" / f"{name}.json"
    meta = read_json_object(path, _detect_again(seq, name))
    params = meta.get("params")
    if not isinstance(params, dict):
        raise SequenceError(
            f"{path}: 'params' must be a table (JSON object) of the detector's parameters; {_detect_again(seq, name)}"
        )
    return params


def score_one(seq: Sequence, name: str) -> dict:
    """Score ``detections/NAME.parquet``; writes ``scores/NAME.parquet`` and ``scores/NAME.json``.

    Nothing is recomputed when the detection tables, frames.parquet and the project version are
    the ones the existing scores were made from (their checksums are recorded in NAME.json).
    """
    return score_all(seq, [name])[name]


def score_all(seq: Sequence, names: list[str], client: Any = None) -> dict[str, dict]:
    """:func:`score_one` for each of ``names``; the ones whose inputs changed are computed here, or
    as Dask tasks on ``client`` (each gets the tables and sky masks it reads, so workers need no
    view of the sequence directory), and written here. Refused in one line, before anything is
    written: an unfinished render, detections not made on the sequence's images
    (:func:`check_detections`), a corrupt ``detections/NAME.json``, a mask unlike its checksum."""
    names = [check_name("detection name", n) for n in names]
    for n in names:
        if not detections_path(seq.root, n).is_file():
            have = ", ".join(detection_names(seq)) or "none"
            raise HorizonBenchError(f"{seq.root}: no detections named {n} (have: {have})")
    pending = int(seq.frames["image"].isna().sum())
    if 0 < pending < len(seq.frames):  # an unfinished render: its missing pictures would count as misses
        raise SequenceError(
            f"{frames_path(seq.root)}: {pending} of {len(seq.frames)} rows have no image yet (an unfinished render);"
            f" finish it with  horizon-bench generate  (or run), then detect and score"
        )
    # Every table is checked against this sequence's images, up to date or not: a score means
    # nothing unless its detections were made on these pictures.
    tables = {n: read_checked_detections(seq, n) for n in names}
    for n, table in tables.items():
        check_detections(seq, n, table)
        _warn_unrecorded(seq, n)
    out: dict[str, dict] = {}
    todo: dict[str, dict] = {}
    for n in names:
        inputs = _inputs(seq, n)
        previous = _previous(seq, n, inputs)
        if previous is not None:
            out[n] = _with_hardware(previous, seq, n)
        else:
            todo[n] = inputs
    if not todo:
        return out
    # Agreement over unlabelled frames reads every detector's table; otherwise a score reads its own.
    for n in detection_names(seq) if _has_unlabelled(seq) else []:
        if n not in tables:
            tables[n] = read_checked_detections(seq, n)
            check_detections(seq, n, tables[n])
    # What NAME.json says of the detector, read before anything is computed or written.
    params = {n: _params(seq, n) for n in todo if (seq.root / "detections" / f"{n}.json").is_file()}
    if client is None:
        computed = {n: compute_scores(seq, n, tables) for n in todo}
    else:
        computed = _compute_on_cluster(client, seq, list(todo), tables)
    for n, inputs in todo.items():
        scores, summary = computed[n]
        summary.update(_reliability(seq, n, scores, tables[n]))
        table_path = write_scores(scores_path(seq.root, n), scores)
        if n in params:
            summary["params"] = params[n]
        summary["inputs"] = inputs
        summary["table_sha256"] = sha256_file(table_path)
        summary = _with_hardware(summary, seq, n)
        write_json(seq.root / "scores" / f"{n}.json", summary)
        out[n] = summary
    return {n: out[n] for n in names}


def compute_scores(
    seq: Sequence, name: str, tables: dict[str, pd.DataFrame], masks: Mapping[str, bytes] | None = None
) -> tuple[pd.DataFrame, dict]:
    """The per-frame scores of ``tables[name]`` and their summary, from what is in memory (and the
    sky masks: read from ``seq.root``, or given as ``masks``); writes nothing."""
    scores = score_detections(seq, tables[name], masks)
    summary = summarize(scores)
    summary["per_camera"] = {str(c): summarize(g) for c, g in scores.groupby("camera")}
    if summary["unseen_frames"]:
        summary["unseen"] = summarize(scores, seen=False)
    summary.update(_published_and_unlabelled(seq, name, tables))
    return scores, summary


def detached(seq: Sequence) -> tuple[Sequence, dict[str, bytes] | None]:
    """What scoring reads, for a machine without the sequence directory: the sequence's metadata
    and frame table (its root only names it), and its sky masks' bytes by path (None without masks)."""
    masks = None
    if "mask" in seq.frames and seq.frames["mask"].notna().any():
        rows = seq.frames[seq.frames["mask"].notna()]
        want = rows["mask_sha256"] if "mask_sha256" in rows else [None] * len(rows)
        # Checked here, before anything is sent, and again by the task that decodes them (metrics).
        masks = {
            rel: checked_mask(seq.root, rel, w, f"frame {f}, camera {c}")
            for rel, w, f, c in zip(rows["mask"], want, rows["frame"], rows["camera"], strict=True)
        }
    return Sequence(Path(seq.root.name), seq.meta, seq.frames), masks


def _compute_on_cluster(client: Any, seq: Sequence, names: list[str], tables: dict[str, pd.DataFrame]) -> dict:
    """:func:`compute_scores` of each name as a Dask task; the masks and tables go once to the cluster."""
    portable, masks = detached(seq)
    done = map_tasks(client, score_task, (portable, tables, masks), [(n,) for n in names])
    return dict(zip(names, done, strict=True))


def score_task(seq: Sequence, tables: dict[str, pd.DataFrame], masks, name: str) -> tuple[pd.DataFrame, dict]:
    """:func:`compute_scores` as a Dask task (the shared arguments first, as ``map_tasks`` sends them)."""
    return compute_scores(seq, name, tables, masks)


def _reliability(seq: Sequence, name: str, scores: pd.DataFrame, table: pd.DataFrame) -> dict:
    """``{"reliability": {"bins": [...], "ece": ...}}`` (``benchmark.reliability``) when the detector that
    ``detections/NAME.json`` names gives a confidence as its score (``Detector.confidence``); else {}
    (also for a detector not installed here, or a table without NAME.json)."""
    try:
        detector = json.loads((seq.root / "detections" / f"{name}.json").read_text(encoding="utf-8"))["detector"]
        confident = bool(detector_class(detector).confidence)
    except (OSError, UnicodeDecodeError, ValueError, TypeError, KeyError, HorizonBenchError):
        return {}
    if not confident:
        return {}
    try:
        bins = reliability_table(*confidence_rows(scores, table))
    except InvalidParameterError as exc:
        raise SequenceError(f"{detections_path(seq.root, name)}: {exc}; {_detect_again(seq, name)}") from None
    return {"reliability": {"bins": bins.to_dict(orient="records"), "ece": expected_calibration_error(bins)}}


def _with_hardware(summary: dict, seq: Sequence, name: str) -> dict:
    """The summary with the detections' ``hardware`` object (a fixed-point configuration's cycles, clock,
    ms per frame, LUT/FF/DSP/BRAM; ``detector.fpga.rtl.cost``) as ``detections/NAME.json`` has it now."""
    try:
        hw = json.loads((seq.root / "detections" / f"{name}.json").read_text(encoding="utf-8")).get("hardware")
    except (OSError, UnicodeDecodeError, ValueError, AttributeError):
        hw = None
    return {**summary, "hardware": hw} if isinstance(hw, dict) else summary


def score_sequence(
    sequence: str | Path | Sequence, names: list[str] | None = None, wait: Wait = False
) -> dict[str, dict]:
    """Scores of the named detections (default: all) of the sequence at ``sequence`` (a folder, or
    a :class:`Sequence`, whose root is used), by detection name; see :func:`score_all`.

    Under the sequence's lock (``scenes.sequence.open_sequence``: taken here unless this process
    holds it already, ``wait`` as ``core.locking.sequence_lock``), with a killed render's journal
    folded in and the sequence read afresh, so it is safe to call from Python on its own."""
    root = sequence.root if isinstance(sequence, Sequence) else Path(sequence)
    names = [check_name("detection name", n) for n in names or []]
    with open_sequence(root, "score", wait) as seq:
        names = names or detection_names(seq)
        if not names:
            raise HorizonBenchError(f"{root}: no detections to score; run  horizon-bench detect {root}  first")
        return score_all(seq, names)


def _has_unlabelled(seq: Sequence) -> bool:
    # Imported recordings mark their frames without a label; synthetic frames all have truth.
    return "labelled" in seq.frames and not seq.frames["labelled"].astype(bool).all()


def _published_and_unlabelled(seq: Sequence, name: str, tables: dict[str, pd.DataFrame]) -> dict:
    """The public benchmarks' scores over the labelled frames, and validity, jitter and agreement
    between detectors (every table in ``tables``) over the frames without truth (an imported
    recording without labels)."""
    out = {"published": published_scores(seq, tables[name])} if seq.frames.visible.any() else {}
    if _has_unlabelled(seq):
        unlabelled = seq.frames[~seq.frames["labelled"].astype(bool)]
        out["unlabelled"] = unlabelled_summary(unlabelled, name, tables)
    return out
