"""Run a detector over a sequence directory: resumable, atomic, one row per frame and camera.

Results go to ``SEQ/detections/NAME.parquet`` (the columns of docs/design.md, "The sequence
directory", plus the distorted polyline as JSON), with ``NAME.json`` beside it recording the
detector, its parameters, the project version and the SHA-256 of every image read (each row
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

import numpy as np
import pandas as pd
from horizon_bench.core import images
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.files import sha256_file
from horizon_bench.core.names import check_name
from horizon_bench.core.tables import DETECTIONS, detections_path, read_detections, write_detections
from horizon_bench.detector.base import Detection, Detector, FrameInput
from horizon_bench.scenes.sequence import Sequence, verify_files, write_json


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


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("horizon-bench")
    except PackageNotFoundError:
        return "unknown"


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
        "version": _version(),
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


LINE_COLUMNS = DETECTIONS.finite_when[1]  # nx, ny, d, roll_deg, pitch_deg: finite on a valid row


def detection_row(row, det, image_sha256: str | None = None, detector: str = "the detector") -> dict:
    """The detection table's row of ``det`` on frame row ``row``. A valid detection without a
    finite line is a bug of ``detector`` (it must say valid=False): refused in one line."""
    line = det.line if det.valid else None
    if det.valid:
        values = (
            dict(zip(LINE_COLUMNS, (line.nx, line.ny, line.d, det.roll_deg, det.pitch_deg), strict=True))
            if line
            else {}
        )
        bad = next((c for c in LINE_COLUMNS if not np.isfinite(values.get(c, np.nan))), None)
        if bad is not None:
            raise HorizonBenchError(
                f"detector {detector}: frame {int(row.frame)}, camera {row.camera}: returned valid=True with"
                f" {bad} = {values.get(bad, 'no line')}; a detection without a finite line must be valid=False"
                " (a bug in the detector)"
            )
    return {
        "frame": int(row.frame),
        "camera": str(row.camera),
        "valid": bool(det.valid),
        "nx": line.nx if line else np.nan,
        "ny": line.ny if line else np.nan,
        "d": line.d if line else np.nan,
        "roll_deg": det.roll_deg,
        "pitch_deg": det.pitch_deg,
        "score": float(det.score),
        "runtime_s": float(det.runtime_s),
        "polyline_px": json.dumps([np.round(p, 2).tolist() for p in det.polyline_px]),
        "image_sha256": image_sha256,
        # A detector's own per-frame columns (the fixed-point detector's overflow counts).
        **det.extra.get("columns", {}),
    }


def run_on_sequence(
    seq: Sequence,
    detector: Detector,
    name: str | None = None,
    progress: Callable[[int], None] | None = None,
    flush_every: int = 50,
    client=None,
) -> RunResult:
    """Detect on every frame and camera with an image; returns where it wrote.

    ``client``: a Dask client whose workers detect, ``CHUNK_ROWS`` rows per task, from image
    bytes this process reads and checks (``detector.remote``); the table is the same.

    A row of an earlier run (finished or interrupted) is reused only when the detector, its
    parameters, the project version, the cameras and priors and the SHA-256 of the row's image
    are all unchanged; every other row is computed again.
    """
    out_dir = seq.root / "detections"
    name = check_name("detection name", name or detector.name)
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
    rows: list[dict] = []
    if client is not None:
        rows = _run_on_cluster(client, seq, detector, frames, reusable, checksums, flush, progress, flush_every)
    prepared: set[str] = set()
    for row in frames.itertuples(index=False) if client is None else ():
        key = (int(row.frame), str(row.camera))
        if key in reusable:
            rows.append(reusable[key])
            continue
        cal = seq.calibration(row.camera)
        if row.camera not in prepared:
            detector.prepare(cal)
            prepared.add(row.camera)
        if pd.isna(row.image):
            det_row = detection_row(row, Detection(valid=False))
        else:
            try:
                image = read_image(seq, row.image, row.camera)
            except HorizonBenchError as exc:
                if rows:
                    flush(rows)  # keep what is done
                raise HorizonBenchError(f"frame {key[0]}, camera {key[1]}: {exc}") from None
            frame = FrameInput(cal, row.ahrs_yaw_deg, row.ahrs_pitch_deg, row.ahrs_roll_deg)
            try:
                det_row = detection_row(row, detector.run(image, frame), checksums[key], detector.name)
            except HorizonBenchError:
                if rows:
                    flush(rows)  # keep what is done
                raise
        rows.append(det_row)
        if progress:
            progress(1)
        if len(rows) % flush_every == 0:
            flush(rows)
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


CHUNK_ROWS = 32  # rows per detection task
IN_FLIGHT_PER_WORKER = 2  # tasks queued per worker: bounds the image bytes held here at once


def _run_on_cluster(client, seq, detector, frames, reusable, checksums, flush, progress, flush_every) -> list[dict]:
    """The rows of the detection table, the missing ones computed as Dask tasks on ``client``."""
    from distributed import as_completed
    from horizon_bench.detector.remote import ROW_COLUMNS, detect_chunk_task

    rows: list[dict] = []
    todo = []
    for row in frames.itertuples(index=False):
        key = (int(row.frame), str(row.camera))
        if key in reusable:
            rows.append(reusable[key])
        elif pd.isna(row.image):
            rows.append(detection_row(row, Detection(valid=False)))
        else:
            todo.append({c: getattr(row, c) for c in ROW_COLUMNS} | {"frame": key[0], "camera": key[1]})
    if progress and rows:
        progress(len(rows) - len(reusable))
    cals = {c: seq.calibration(c) for c in sorted({r["camera"] for r in todo})}
    params = detector.params.model_dump(mode="json")
    parts = [todo[i : i + CHUNK_ROWS] for i in range(0, len(todo), CHUNK_ROWS)]

    def submit(part: list[dict]):
        images = []
        for r in part:
            data = (seq.root / r["image"]).read_bytes()
            digest = checksums[(r["frame"], r["camera"])]
            if hashlib.sha256(data).hexdigest() != digest:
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
