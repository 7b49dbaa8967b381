"""One chunk of a sequence rendered in a fresh ``render.worker`` process (bpy's memory grows over
long runs), its results streamed back as they arrive. The worker protocol is ``render.protocol``:
a job file in, one record per finished item out through a results file; the renderer's own
console output goes to ``SEQ/logs/render-<first frame>.log``, whose last lines a failure shows.
The job files and the worker's private ``TMPDIR`` live in ``SEQ/.work/`` (``WORK_DIR``). Used by
``render.dataset`` (chunks run here) and ``render.remote`` (a chunk as a Dask task)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.render.protocol import Job, RecordReader, scratch_folder, worker_env

WORKER = "horizon_bench.render.worker"
WORK_DIR = ".work"  # per-run scratch files inside the sequence directory
# Items staged for a lagged exposure (render.exposure_lag): they outlive a killed run, unlike the rest.
STAGED_DIR = f"{WORK_DIR}/linear"
LOG_DIR = "logs"  # the renderers' console output, one file per chunk
LOG_TAIL_LINES = 12
POLL_S = 0.05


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
    # The worker's TMPDIR: what its renderer leaves in a temporary folder (bpy's blender_XXXXXX,
    # which bpy removes only at an orderly exit) goes with this one, here or by the next run.
    scratch = scratch_folder(path)
    Job(seq=str(root), items=[(int(f), str(c)) for f, c in items], **job).write(Path(path))
    expected = {(int(f), str(c)) for f, c in items}
    try:
        scratch.mkdir()
        with open(log, "w", encoding="utf-8") as log_fh:
            proc = subprocess.Popen(
                [sys.executable, "-m", WORKER, path, str(results)],
                stdin=subprocess.DEVNULL,
                stdout=log_fh,
                stderr=subprocess.STDOUT,
                env=worker_env(scratch),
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
        shutil.rmtree(scratch, ignore_errors=True)
