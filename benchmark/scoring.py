"""Score the detections of a sequence: ``SEQ/scores/NAME.parquet`` and a summary per detector."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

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
    return score_all(seq, [name])[name]


def score_all(seq: Sequence, names: list[str], client: Any = None) -> dict[str, dict]:
    """:func:`score_one` for each of ``names``; the ones whose inputs changed are computed here, or
    as Dask tasks on ``client`` (each gets the tables and sky masks it reads, so workers need no
    view of the sequence directory), and written here."""
    names = [check_name("detection name", n) for n in names]
    for n in names:
        if not detections_path(seq.root, n).is_file():
            have = ", ".join(detection_names(seq)) or "none"
            raise HorizonBenchError(f"{seq.root}: no detections named {n} (have: {have})")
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
    reads = detection_names(seq) if _has_unlabelled(seq) else list(todo)
    tables = {n: read_detections(detections_path(seq.root, n)) for n in dict.fromkeys([*todo, *reads])}
    if client is None:
        computed = {n: compute_scores(seq, n, tables) for n in todo}
    else:
        computed = _compute_on_cluster(client, seq, list(todo), tables)
    for n, inputs in todo.items():
        scores, summary = computed[n]
        table_path = write_scores(scores_path(seq.root, n), scores)
        meta_path = seq.root / "detections" / f"{n}.json"
        if meta_path.is_file():
            summary["params"] = json.loads(meta_path.read_text())["params"]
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
        masks = {rel: (seq.root / rel).read_bytes() for rel in seq.frames["mask"].dropna()}
    return Sequence(Path(seq.root.name), seq.meta, seq.frames), masks


def _compute_on_cluster(client: Any, seq: Sequence, names: list[str], tables: dict[str, pd.DataFrame]) -> dict:
    """:func:`compute_scores` of each name as a Dask task; the masks and tables go once to the cluster."""
    from horizon_bench.render.cluster import map_tasks

    portable, masks = detached(seq)
    done = map_tasks(client, score_task, (portable, tables, masks), [(n,) for n in names])
    return dict(zip(names, done, strict=True))


def score_task(seq: Sequence, tables: dict[str, pd.DataFrame], masks, name: str) -> tuple[pd.DataFrame, dict]:
    """:func:`compute_scores` as a Dask task (the shared arguments first, as ``map_tasks`` sends them)."""
    return compute_scores(seq, name, tables, masks)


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
    return score_all(seq, names)


def _has_unlabelled(seq: Sequence) -> bool:
    # Imported recordings mark their frames without a label; synthetic frames all have truth.
    return "labelled" in seq.frames and not seq.frames["labelled"].astype(bool).all()


def _published_and_unlabelled(seq: Sequence, name: str, tables: dict[str, pd.DataFrame]) -> dict:
    """The public benchmarks' scores over the labelled frames, and validity, jitter and agreement
    between detectors (every table in ``tables``) over the frames without truth (an imported
    recording without labels)."""
    from horizon_bench.benchmark.agreement import unlabelled_summary
    from horizon_bench.benchmark.published_metrics import published_scores

    out = {"published": published_scores(seq, tables[name])} if seq.frames.visible.any() else {}
    if _has_unlabelled(seq):
        unlabelled = seq.frames[~seq.frames["labelled"].astype(bool)]
        out["unlabelled"] = unlabelled_summary(unlabelled, name, tables)
    return out
