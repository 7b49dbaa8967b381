"""A chunk rendered where no shared filesystem is assumed: its files come back as bytes.

:func:`render_chunk_task` runs on a Dask worker (any machine with the project and its renderer
installed). It lays out a private sequence directory in the worker's temporary folder (the
sequence.json it is given and the frame rows of its items), renders the chunk there with the
ordinary worker process (``render.chunk.run_chunk_streaming``) and returns what it made: per
item the frame table's result row and every file (image, mask, EXR; an item staged for a lagged
exposure, ``render.exposure_lag``, its staged light) as bytes with its SHA-256, plus the
renderer's log. The client (:func:`store_item`) checks every checksum, writes the files
atomically into the sequence directory and only then records the item. Renderer caches that
depend only on the spec (Mitsuba's baked sky) live in a per-machine folder of the worker, so a
machine bakes a sky once.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import pandas as pd
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.files import atomic_write_bytes, atomic_write_text, sha256_bytes
from horizon_bench.core.tables import write_frames
from horizon_bench.render.chunk import log_path, run_chunk_streaming
from horizon_bench.render.protocol import process_temp_folder
from horizon_bench.scenes.sequence import write_json

CACHE_DIR = "horizon-bench-cache"  # in the worker's temporary folder: renderer caches by spec hash
FILE_KEYS = ("image", "mask", "exr", "linear")  # linear: an item staged for a lagged exposure


def _threads(job: dict[str, Any]) -> int:
    """Renderer threads per task: the job's, or the worker machine's cores over its task slots."""
    if job.get("threads") is not None:
        return int(job["threads"])
    try:
        from distributed import get_worker

        slots = int(get_worker().state.nthreads)
    except (ImportError, ValueError, AttributeError):
        slots = 1
    return max(1, (os.cpu_count() or 1) // max(1, slots))


def render_chunk_task(meta: dict[str, Any], rows: pd.DataFrame, items: list, job: dict[str, Any]) -> dict[str, Any]:
    """Render ``items`` of the sequence ``meta`` (sequence.json) whose frame ``rows`` are given, in
    a private temporary directory; returns ``{"items": [{"result", "files"}], "log": (name, text)}``,
    ``files`` mapping each path relative to the sequence to ``(sha256, bytes)``."""
    base = Path(tempfile.gettempdir())
    # In a folder of this worker process's own: if it is killed (with its client), the next
    # worker process on this machine removes what the chunk left.
    work = Path(tempfile.mkdtemp(prefix="chunk-", dir=process_temp_folder("horizon-bench-chunks")))
    try:
        write_json(work / "sequence.json", meta)
        write_frames(work / "frames.parquet", rows)
        cache = base / CACHE_DIR
        cache.mkdir(exist_ok=True)
        (work / "cache").symlink_to(cache, target_is_directory=True)
        spec = {**job, "threads": _threads(job)}
        out = []
        for result in run_chunk_streaming(str(work), items, spec):
            files = {}
            for key in FILE_KEYS:
                rel = result.get(key)
                if isinstance(rel, str):
                    data = (work / rel).read_bytes()
                    files[rel] = (sha256_bytes(data), data)
            out.append({"result": result, "files": files})
        log = log_path(work, items)
        text = log.read_text(encoding="utf-8", errors="replace") if log.is_file() else ""
        return {"items": out, "log": (log.name, text)}
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _inside(root: Path, rel: str) -> Path:
    """``root / rel``, refusing a path that would leave the sequence directory."""
    p = Path(rel)
    if p.is_absolute() or ".." in p.parts:
        raise HorizonBenchError(f"a render worker returned the path {rel!r}, outside the sequence directory")
    return root / p


def store_item(root: Path, item: dict[str, Any]) -> dict[str, Any]:
    """Write one returned item's files into the sequence at ``root`` (checksums verified, each
    file atomically) and return its result row for the frame table."""
    result = item["result"]
    recorded = {result.get("image"): result.get("image_sha256"), result.get("mask"): result.get("mask_sha256")}
    for rel, (digest, data) in item["files"].items():
        actual = sha256_bytes(data)
        want = recorded.get(rel, digest)
        if actual != digest or actual != want:
            raise HorizonBenchError(
                f"{root}: {rel} of frame {result['frame']}, camera {result['camera']} arrived damaged"
                f" (SHA-256 {actual[:12]}..., expected {want[:12]}...)"
            )
        atomic_write_bytes(_inside(root, rel), data)
    return result


def store_log(root: Path, log: tuple[str, str], log_dir: str) -> None:
    name, text = log
    atomic_write_text(root / log_dir / Path(name).name, text)
