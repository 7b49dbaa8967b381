"""Score the detections of a sequence: ``SEQ/scores/NAME.parquet`` and a summary per detector."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
from horizon_bench.benchmark.metrics import score_detections, summarize
from horizon_bench.scenes.errors import HorizonBenchError
from horizon_bench.scenes.files import sha256_file
from horizon_bench.scenes.names import check_name
from horizon_bench.scenes.sequence import Sequence, write_json
from horizon_bench.scenes.tables import detections_path, frames_path, read_detections, scores_path, write_scores


def detection_names(seq: Sequence) -> list[str]:
    """Names of the finished detection tables of a sequence."""
    d = seq.root / "detections"
    return sorted(p.stem for p in d.glob("*.parquet") if not p.stem.endswith(".partial")) if d.is_dir() else []


def _inputs(seq: Sequence, name: str) -> dict:
    """What a score depends on: the detection tables it reads, frames.parquet and the version."""
    from horizon_bench.detector.runner import _version

    names = detection_names(seq) if "labelled" in seq.frames else [name]  # agreement reads them all
    return {
        "detections_sha256": {n: sha256_file(detections_path(seq.root, n)) for n in names},
        "frames_sha256": sha256_file(frames_path(seq.root)),
        "version": _version(),
    }


def _previous(seq: Sequence, name: str, inputs: dict) -> dict | None:
    """The summary of an earlier scoring of the same inputs, if its files are intact."""
    table, meta = scores_path(seq.root, name), seq.root / "scores" / f"{name}.json"
    try:
        summary = json.loads(meta.read_text(encoding="utf-8"))
        if summary.get("inputs") == inputs and summary.get("table_sha256") == sha256_file(table):
            return summary
    except (OSError, UnicodeDecodeError, ValueError, AttributeError):
        pass
    return None


def score_one(seq: Sequence, name: str) -> dict:
    """Score ``detections/NAME.parquet``; writes ``scores/NAME.parquet`` and ``scores/NAME.json``.

    Nothing is recomputed when the detection tables, frames.parquet and the project version are
    the ones the existing scores were made from (their checksums are recorded in NAME.json).
    """
    name = check_name("detection name", name)
    path = detections_path(seq.root, name)
    if not path.is_file():
        have = ", ".join(detection_names(seq)) or "none"
        raise HorizonBenchError(f"{seq.root}: no detections named {name} (have: {have})")
    detections = read_detections(path)
    inputs = _inputs(seq, name)
    previous = _previous(seq, name, inputs)
    if previous is not None:
        return _with_hardware(previous, seq, name)
    scores = score_detections(seq, detections)
    table_path = write_scores(scores_path(seq.root, name), scores)
    summary = summarize(scores)
    summary["per_camera"] = {str(c): summarize(g) for c, g in scores.groupby("camera")}
    if summary["unseen_frames"]:
        summary["unseen"] = summarize(scores, seen=False)
    summary.update(_published_and_unlabelled(seq, name))
    meta_path = seq.root / "detections" / f"{name}.json"
    if meta_path.is_file():
        summary["params"] = json.loads(meta_path.read_text())["params"]
    summary["inputs"] = inputs
    summary["table_sha256"] = sha256_file(table_path)
    summary = _with_hardware(summary, seq, name)
    write_json(seq.root / "scores" / f"{name}.json", summary)
    return summary


def _with_hardware(summary: dict, seq: Sequence, name: str) -> dict:
    """The summary with the detections' ``hardware`` object (a fixed-point configuration's cycles, clock,
    ms per frame, LUT/FF/DSP/BRAM; ``detector.fpga.rtl.cost``) as ``detections/NAME.json`` has it now."""
    try:
        hw = json.loads((seq.root / "detections" / f"{name}.json").read_text(encoding="utf-8")).get("hardware")
    except (OSError, UnicodeDecodeError, ValueError, AttributeError):
        hw = None
    return {**summary, "hardware": hw} if isinstance(hw, dict) else summary


def score_sequence(root: Path, names: list[str] | None = None) -> dict[str, dict]:
    """Scores of the named detections (default: all) of the sequence at ``root``."""
    from horizon_bench.scenes.sequence import read_sequence

    seq = read_sequence(root)
    names = names or detection_names(seq)
    if not names:
        raise HorizonBenchError(f"{root}: no detections to score; run  horizon-bench detect {root}  first")
    return {n: score_one(seq, n) for n in names}


def _published_and_unlabelled(seq: Sequence, name: str) -> dict:
    """The public benchmarks' scores over the labelled frames, and validity, jitter and agreement
    between detectors over the frames without truth (an imported recording without labels)."""
    from horizon_bench.benchmark.agreement import unlabelled_summary
    from horizon_bench.benchmark.published_metrics import published_scores

    def table(n: str) -> pd.DataFrame:
        return read_detections(detections_path(seq.root, n))

    out = {"published": published_scores(seq, table(name))} if seq.frames.visible.any() else {}
    # Imported recordings mark their frames without a label; synthetic frames all have truth.
    labelled = seq.frames["labelled"].astype(bool) if "labelled" in seq.frames else None
    unlabelled = seq.frames[~labelled] if labelled is not None else seq.frames.iloc[:0]
    if len(unlabelled):
        out["unlabelled"] = unlabelled_summary(unlabelled, name, {n: table(n) for n in detection_names(seq)})
    return out
