"""The resumable dataset writer: renders what a sequence directory still lacks.

Work is cut into chunks of frames; each chunk renders in a fresh ``render.worker`` process
(bpy's memory grows over long runs), sequentially or, with ``workers > 1``, scheduled over a
local Dask cluster. The worker protocol is ``render.protocol``: a job file in, one record per
finished item out through a results file; the renderer's own console output goes to
``SEQ/logs/render-<first frame>.log``, whose last lines a failure shows. Every finished image is
recorded in frames.parquet (path and SHA-256) as it arrives, so an interrupted run resumes:
items whose files exist and match their checksums are skipped.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path

import pandas as pd

from render import visibility
from render.base import REGISTRY
from render.protocol import Job, RecordReader
from scenes.errors import HorizonBenchError
from scenes.sequence import read_sequence
from scenes.tables import frames_path, write_frames

RENDERERS = tuple(REGISTRY)
WORKER = "render.worker"
RESULT_COLUMNS = ("image", "mask", "image_sha256", "mask_sha256")
WORK_DIR = ".work"  # per-run scratch files inside the sequence directory
LOG_DIR = "logs"  # the renderers' console output, one file per chunk
LOG_TAIL_LINES = 12
POLL_S = 0.05


@dataclass(frozen=True)
class RenderJob:
    renderer: str = "blender"
    workers: int = 1
    chunk_frames: int = 40
    exr: bool = False
    quality: dict | None = None
    share: bool = True  # link identical images from sibling sequences (``render.share``) first


def _file_ok(root: Path, rel, digest) -> bool:
    if not isinstance(rel, str) or not isinstance(digest, str):
        return False
    path = root / rel
    return path.is_file() and hashlib.sha256(path.read_bytes()).hexdigest() == digest


def pending(root: Path) -> list[tuple[int, str]]:
    """(frame, camera) items whose image or mask is missing or does not match its checksum."""
    seq = read_sequence(root)
    f = seq.frames
    todo = []
    for row in f.itertuples(index=False):
        d = row._asdict()
        if not (
            _file_ok(root, d.get("image"), d.get("image_sha256"))
            and _file_ok(root, d.get("mask"), d.get("mask_sha256"))
        ):
            todo.append((int(row.frame), str(row.camera)))
    return todo


def chunks(items: list[tuple[int, str]], frames_per_chunk: int) -> list[list[tuple[int, str]]]:
    """Consecutive items, ``frames_per_chunk`` frames (all their cameras) per chunk."""
    out, current, frames = [], [], set()
    for item in items:
        if item[0] not in frames and len(frames) == frames_per_chunk:
            out.append(current)
            current, frames = [], set()
        current.append(item)
        frames.add(item[0])
    if current:
        out.append(current)
    return out


def _worker_env() -> dict:
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def log_path(root: str | Path, items: list) -> Path:
    return Path(root) / LOG_DIR / f"render-{int(items[0][0]):06d}.log"


def _tail(path: Path, lines: int = LOG_TAIL_LINES) -> str:
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return "(no log)"
    return "\n".join(text.strip().splitlines()[-lines:])


def run_chunk_streaming(root: str, items: list, job: dict) -> Iterator[dict]:
    """Render one chunk in a fresh worker process, yielding each item's result row as its record
    arrives. ``job``: renderer, quality, exr, threads (see :class:`render.protocol.Job`)."""
    # Inside the sequence (SEQ/.work/), not /tmp: a killed run's job file is removed by the next run.
    work = Path(root) / WORK_DIR
    work.mkdir(parents=True, exist_ok=True)
    log = log_path(root, items)
    log.parent.mkdir(parents=True, exist_ok=True)
    fd, path = tempfile.mkstemp(suffix=".json", dir=work)
    os.close(fd)
    results = Path(path).with_suffix(".jsonl")
    Job(seq=str(root), items=[(int(f), str(c)) for f, c in items], **job).write(Path(path))
    expected = {(int(f), str(c)) for f, c in items}
    try:
        with open(log, "w", encoding="utf-8") as log_fh:
            proc = subprocess.Popen(
                [sys.executable, "-m", WORKER, path, str(results)],
                stdin=subprocess.DEVNULL,
                stdout=log_fh,
                stderr=subprocess.STDOUT,
                env=_worker_env(),
            )
        reader = RecordReader(results)
        try:
            while True:
                finished = proc.poll() is not None
                for rec in reader.read_new():
                    expected.discard((rec.frame, rec.camera))
                    yield rec.to_result()
                if finished:
                    break
                time.sleep(POLL_S)
        finally:
            if proc.poll() is None:  # the consumer stopped early (an error, a kill): stop the worker
                proc.kill()
                proc.wait()
        if proc.returncode != 0:
            raise HorizonBenchError(
                f"the {job.get('renderer')} worker failed (exit {proc.returncode});"
                f" the last lines of {log}:\n{_tail(log)}"
            )
        if expected:
            raise HorizonBenchError(
                f"the {job.get('renderer')} worker exited without rendering {len(expected)} item(s); see {log}"
            )
    finally:
        Path(path).unlink(missing_ok=True)
        results.unlink(missing_ok=True)


def run_chunk(root: str, items: list, job: dict) -> list[dict]:
    """:func:`run_chunk_streaming`, collected (for Dask workers)."""
    return list(run_chunk_streaming(root, items, job))


class _Recorder:
    """Writes results into frames.parquet as they arrive (atomically each time)."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.frames = read_sequence(root).frames.copy()
        for col in (*RESULT_COLUMNS, "exr"):
            if col not in self.frames:
                self.frames[col] = pd.Series([None] * len(self.frames), dtype="string")
            else:
                self.frames[col] = self.frames[col].astype("string")
        for col in visibility.COLUMNS:
            if col not in self.frames:
                self.frames[col] = pd.Series(
                    [pd.NA if col == "horizon_seen" else float("nan")] * len(self.frames),
                    dtype="boolean" if col == "horizon_seen" else "float64",
                )
        if "sky_fraction_analytic" not in self.frames:
            self.frames["sky_fraction_analytic"] = self.frames["sky_fraction"]
        self.index = {
            (int(f), str(c)): i for i, (f, c) in enumerate(zip(self.frames.frame, self.frames.camera, strict=True))
        }

    def record(self, results: list[dict]) -> None:
        for r in results:
            i = self.index[(int(r["frame"]), str(r["camera"]))]
            for col in (*RESULT_COLUMNS, "exr"):
                if col in r:
                    self.frames.loc[i, col] = r[col]
            # Per-pixel truth from the renderer: the share of rays that hit nothing.
            self.frames.loc[i, "sky_fraction"] = r["sky_fraction"]
            for col in visibility.COLUMNS:
                if col in r:
                    self.frames.loc[i, col] = r[col]
        write_frames(frames_path(self.root), self.frames)


def render_pending(
    root: Path,
    job: RenderJob,
    progress: Callable[[int], None] | None = None,
    todo: list[tuple[int, str]] | None = None,
) -> int:
    """Render every pending item of the sequence at ``root`` (``todo``: from :func:`pending`, if
    the caller has it already; checksumming every file is the slow part of a resume)."""
    if job.renderer not in REGISTRY:
        raise HorizonBenchError(f"--renderer {job.renderer!r} is not available; choose one of {', '.join(RENDERERS)}")
    todo = pending(root) if todo is None else todo
    if not todo:
        return 0
    # Job files left by a killed run (the caller holds the sequence's lock, so none is in use).
    shutil.rmtree(root / WORK_DIR, ignore_errors=True)
    recorder = _Recorder(root)
    shared = 0
    if job.share:
        from render.share import share_from_siblings

        rows = share_from_siblings(root, recorder.frames, todo)
        if rows:
            recorder.record(rows)
            shared = len(rows)
            if progress:
                progress(shared)
            got = {(int(r["frame"]), str(r["camera"])) for r in rows}
            todo = [t for t in todo if t not in got]
            if not todo:
                return shared
    parts = chunks(todo, job.chunk_frames)
    threads = 0 if job.workers == 1 else max(1, (os.cpu_count() or 1) // job.workers)
    spec = {"renderer": job.renderer, "quality": job.quality or {}, "exr": job.exr, "threads": threads}
    done = shared
    if job.workers == 1:
        for part in parts:
            for result in run_chunk_streaming(str(root), part, spec):
                recorder.record([result])
                done += 1
                if progress:
                    progress(1)
        return done
    from dask.distributed import Client, LocalCluster, as_completed

    with (
        LocalCluster(n_workers=job.workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster,
        Client(cluster) as client,
    ):
        futures = [client.submit(run_chunk, str(root), part, spec, pure=False) for part in parts]
        for fut in as_completed(futures):
            results = fut.result()
            recorder.record(results)
            done += len(results)
            if progress:
                progress(len(results))
    return done


def job_dict(job: RenderJob) -> dict:
    return asdict(job)
