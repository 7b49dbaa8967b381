"""Run a detector over a sequence directory: resumable, atomic, one row per frame and camera.

Results go to ``SEQ/detections/NAME.parquet`` (the columns of docs/design.md, "The sequence
directory", plus the distorted polyline as JSON), with ``NAME.json`` beside it recording the
detector, its parameters, the project version, a digest of the detectors' source (and of the
scenes' conventions they use: a code change recomputes the table) and the SHA-256 of every image read (each row
also carries its image's checksum). The table is written first and its JSON last, once, so a
``NAME.json`` always describes the ``NAME.parquet`` beside it (its ``table_sha256``), and a run that
fails leaves the earlier pair, if any, as it was. While running, finished rows are flushed to
``NAME.partial.parquet`` every ``flush_every`` rows, with ``NAME.partial.json`` (what they belong
to) beside it; a rerun with the same detector and parameters continues from there, and
recomputes only the rows whose image changed.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import horizon_bench.scenes as scenes_package
import numpy as np
import pandas as pd
from horizon_bench.core import images
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.files import sha256_bytes, sha256_file
from horizon_bench.core.locking import Wait
from horizon_bench.core.names import check_name
from horizon_bench.core.tables import detections_path, read_detections, write_detections
from horizon_bench.core.version import project_version, source_sha256
from horizon_bench.detector.base import Detector
from horizon_bench.detector.frames import detection_rows
from horizon_bench.detector.remote import ROW_COLUMNS, detect_chunk_task
from horizon_bench.scenes.sequence import Sequence, open_sequence, verify_files, write_json

# What a detection depends on besides its inputs: the detectors' code and the conventions they use.
CODE_DIRS = (Path(__file__).resolve().parent, Path(scenes_package.__file__).resolve().parent)


@dataclass(frozen=True)
class RunResult:
    path: Path
    rows: int
    skipped: int  # rows reused from an earlier run (same detector, parameters and image)
    up_to_date: bool
    missing_images: int = 0  # rows without an image yet (an unfinished render): invalid rows


def read_image(seq: Sequence, relpath: str, camera: str | None = None) -> np.ndarray:
    """An image of the sequence as stored (8- or 16-bit), checked against its camera's size."""
    size = None
    if camera is not None:
        cam = seq.calibration(camera).camera
        size = (cam.width, cam.height)
    return images.read_image(seq.root / relpath, size)


def _frame_inputs_sha256(seq: Sequence) -> str:
    """What a detector reads besides the pixels: the cameras and every frame's AHRS prior."""
    h = hashlib.sha256(json.dumps(seq.meta.get("cameras"), sort_keys=True).encode())
    prior = seq.frames[["frame", "camera", "ahrs_yaw_deg", "ahrs_pitch_deg", "ahrs_roll_deg"]]
    h.update(prior.to_csv(index=False, float_format="%.17g").encode())
    return h.hexdigest()


def _identity(detector: Detector, seq: Sequence) -> dict:
    """Everything a detection table depends on except the images (those are checked per row)."""
    return {
        "detector": detector.name,
        "params": detector.params.model_dump(mode="json"),
        "version": project_version(),
        "code_sha256": source_sha256(*CODE_DIRS),
        "sequence_seed": seq.meta.get("seed"),
        "rows": len(seq.frames),
        "frame_inputs_sha256": _frame_inputs_sha256(seq),
    }


def image_checksums(seq: Sequence) -> dict[tuple[int, str], str | None]:
    """The SHA-256 of every row's image (None where the row has none yet), checked against the
    checksums frames.parquet records, so a half-written or replaced image is reported, not detected."""
    sums, problems = verify_files(seq, "image")
    if problems:
        raise HorizonBenchError(
            f"{seq.root}: {len(problems)} image(s) missing or unlike the SHA-256 recorded in frames.parquet, first"
            f" {problems[0]}; rerun  horizon-bench generate  on it to render them again"
        )
    return sums


def _read_meta(path: Path) -> dict | None:
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    return meta if isinstance(meta, dict) else None


def _same(meta: dict | None, ident: dict) -> bool:
    return meta is not None and all(meta.get(k) == v for k, v in ident.items())


def _earlier_rows(
    final: Path, partial: Path, meta: dict | None, partial_meta: dict | None, ident: dict
) -> tuple[list[dict], bool]:
    """Rows of an earlier run with the same detector, parameters and version, and whether they
    come from an intact finished table (its checksum as recorded); corrupt files give nothing."""
    for path, finished, about in ((final, True, meta), (partial, False, partial_meta)):
        if not _same(about, ident) or not path.is_file():
            continue
        if finished and about.get("table_sha256") != sha256_file(path):
            continue  # edited or corrupted since it was written
        try:
            table = read_detections(path)
        except HorizonBenchError:
            continue
        if "image_sha256" in table:
            return table.to_dict("records"), finished
    return [], False


def run_on_sequence(
    seq: str | Path | Sequence,
    detector: Detector,
    name: str | None = None,
    progress: Callable[[int], None] | None = None,
    flush_every: int = 50,
    client=None,
    wait: Wait = False,
) -> RunResult:
    """Detect on every frame and camera with an image of the sequence at ``seq`` (its directory,
    or a :class:`Sequence` read from it: its ``root``); returns where it wrote.

    Works under the sequence's lock (``scenes.sequence.open_sequence``: ``wait`` False refuses a
    held lock, True waits, a number waits that many seconds) after folding a killed render's
    journal into frames.parquet, so it is safe to call from Python alone; a caller that already
    holds the lock (a suite, a sweep) may call it too (the lock is reentrant).
    ``progress(n)``: n more rows done. ``client``: a Dask client whose workers detect,
    ``CHUNK_ROWS`` rows per task, from image bytes this process reads and checks
    (``detector.remote``); the table is the same.

    A row of an earlier run (finished or interrupted) is reused only when the detector, its
    parameters, the project version, the cameras and priors and the SHA-256 of the row's image
    are all unchanged; every other row is computed again.
    """
    root = seq.root if isinstance(seq, Sequence) else Path(seq)
    name = check_name("detection name", name or detector.name)
    with open_sequence(root, "detect", wait) as current:
        return _run(current, detector, name, progress, flush_every, client)


def _key(row) -> tuple[int, str]:
    return int(row.frame), str(row.camera)


def _run(seq: Sequence, detector: Detector, name: str, progress, flush_every: int, client) -> RunResult:
    """:func:`run_on_sequence` on the sequence ``seq``, read under its lock."""
    out_dir = seq.root / "detections"
    final, meta_path, partial, partial_meta = (
        detections_path(seq.root, name),
        out_dir / f"{name}.json",
        out_dir / f"{name}.partial.parquet",
        out_dir / f"{name}.partial.json",
    )
    frames = seq.frames
    if frames["image"].isna().all():
        raise HorizonBenchError(f"{seq.root}: the sequence has no images (made with --labels-only?); render it first")
    ident = _identity(detector, seq)
    checksums = image_checksums(seq)
    earlier, finished_before = _earlier_rows(final, partial, _read_meta(meta_path), _read_meta(partial_meta), ident)
    reusable = {
        (int(r["frame"]), str(r["camera"])): r
        for r in earlier
        if checksums.get((int(r["frame"]), str(r["camera"])), "absent") == _text(r.get("image_sha256"))
    }
    missing = sum(v is None for v in checksums.values())
    if finished_before and len(reusable) == len(frames) == len(earlier):
        return RunResult(final, len(frames), len(frames), True, missing)
    partial_of = _read_meta(partial_meta)
    if partial_of is not None and not _same(partial_of, ident):  # another run's rows: of no use now
        partial.unlink(missing_ok=True)
        partial_meta.unlink(missing_ok=True)

    def flush(rows: list[dict]) -> None:
        """The rows so far to the partial table, then what they belong to (its JSON after it)."""
        write_detections(partial, pd.DataFrame(rows))
        write_json(partial_meta, ident)

    skipped = len(reusable)
    if progress and skipped:
        progress(skipped)
    if client is not None:
        rows = _run_on_cluster(client, seq, detector, frames, reusable, checksums, flush, progress, flush_every)
    else:
        rows = _run_here(seq, detector, frames, reusable, checksums, flush, progress, flush_every)
    table = pd.DataFrame(rows).sort_values(["frame", "camera"], kind="stable").reset_index(drop=True)
    table["image_sha256"] = table["image_sha256"].astype("string")
    describe = getattr(detector, "describe_cost", None)  # a hardware detector's cost (cycles, LUT, ...)
    cameras = sorted(set(frames["camera"].astype(str)))
    hardware = {} if describe is None else {"hardware": describe({c: seq.calibration(c) for c in cameras}, meta_path)}
    # The table first, its JSON last and whole: a reader never finds a JSON without its table
    # (a table newer than its JSON, for the moment between the renames, fails its table_sha256).
    write_detections(final, table)
    images = {f"{f}/{c}": v for (f, c), v in checksums.items()}
    write_json(meta_path, {**ident, "table_sha256": sha256_file(final), "images": images, **hardware})
    partial.unlink(missing_ok=True)
    partial_meta.unlink(missing_ok=True)
    return RunResult(final, len(table), skipped, False, missing)


def _run_here(seq, detector, frames, reusable, checksums, flush, progress, flush_every) -> list[dict]:
    """The rows of the detection table, the missing ones computed here (``detector.frames``);
    what is done is flushed to the partial table before an error passes on."""
    rows = [reusable[k] for k in map(_key, frames.itertuples(index=False)) if k in reusable]
    todo = [row for row in frames.itertuples(index=False) if _key(row) not in reusable]
    cals = {c: seq.calibration(c) for c in sorted({str(row.camera) for row in todo})}

    def image(row):
        if pd.isna(row.image):
            return None  # not rendered yet: an invalid row
        try:
            return read_image(seq, row.image, row.camera)
        except HorizonBenchError as exc:
            raise HorizonBenchError(f"frame {int(row.frame)}, camera {row.camera}: {exc}") from None

    try:
        for det_row in detection_rows(detector, todo, image, cals, lambda row: checksums[_key(row)]):
            rows.append(det_row)
            if progress:
                progress(1)
            if len(rows) % flush_every == 0:
                flush(rows)
    except HorizonBenchError:
        if rows:
            flush(rows)  # keep what is done
        raise
    return rows


CHUNK_ROWS = 32  # rows per detection task
IN_FLIGHT_PER_WORKER = 2  # tasks queued per worker: bounds the image bytes held here at once


def _run_on_cluster(client, seq, detector, frames, reusable, checksums, flush, progress, flush_every) -> list[dict]:
    """The rows of the detection table, the missing ones computed as Dask tasks on ``client``."""
    from distributed import as_completed  # Dask only when a cluster detects

    rows = [reusable[k] for k in map(_key, frames.itertuples(index=False)) if k in reusable]
    left = [row for row in frames.itertuples(index=False) if _key(row) not in reusable]
    unrendered = [row for row in left if pd.isna(row.image)]
    todo = [{c: getattr(row, c) for c in ROW_COLUMNS} | dict(zip(("frame", "camera"), _key(row), strict=True))
            for row in left if not pd.isna(row.image)]  # fmt: skip
    cals = {c: seq.calibration(c) for c in sorted({str(row.camera) for row in left})}
    # A row without an image is an invalid detection, by the loop's own rule (detector.frames).
    rows.extend(detection_rows(detector, unrendered, lambda row: None, cals, lambda row: checksums[_key(row)]))
    if progress and unrendered:
        progress(len(unrendered))
    params = detector.params.model_dump(mode="json")
    parts = [todo[i : i + CHUNK_ROWS] for i in range(0, len(todo), CHUNK_ROWS)]

    def submit(part: list[dict]):
        images = []
        for r in part:
            data = (seq.root / r["image"]).read_bytes()
            digest = checksums[(r["frame"], r["camera"])]
            if sha256_bytes(data) != digest:
                raise HorizonBenchError(f"{seq.root / r['image']}: changed while the detection ran; run it again")
            images.append((digest, data))
        needed = {c: cals[c] for c in {r["camera"] for r in part}}
        return client.submit(detect_chunk_task, detector.name, params, needed, part, images, pure=False)

    limit = max(1, IN_FLIGHT_PER_WORKER * max(1, len(client.scheduler_info().get("workers", {}))))
    queue = iter(parts)
    running = as_completed([submit(p) for p in itertools.islice(queue, limit)])
    for fut in running:
        got = fut.result()
        before = len(rows)
        rows.extend(got)
        if progress:
            progress(len(got))
        if len(rows) // flush_every > before // flush_every:
            flush(rows)
        fut.release()
        nxt = next(queue, None)
        if nxt is not None:
            running.add(submit(nxt))
    return rows


def _text(value) -> str | None:
    return value if isinstance(value, str) else None
