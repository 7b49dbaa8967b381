"""The resumable dataset writer: renders what a sequence directory still lacks.

Work is cut into chunks of frames; each chunk renders in a fresh ``render.worker`` process
(bpy's memory grows over long runs). With one worker (the default) the chunks run here, one after
another, straight into the sequence directory. With ``--workers N`` (a local Dask cluster) or
``--scheduler ADDRESS`` (an existing one) each chunk is a Dask task that renders in a private
temporary directory on its worker and returns its files as bytes with their checksums
(``render.remote``); this process checks them and writes them in. The worker protocol is
``render.protocol``: a job file in, one record per finished item out through a results file; the
renderer's own console output goes to ``SEQ/logs/render-<first frame>.log``, whose last lines a
failure shows. Every finished item is recorded in the journal (``core.journal``) as it arrives
and frames.parquet is rebuilt from it, so an interrupted run resumes: items whose files exist and
match their checksums are skipped. A worker dies with this process (``render.protocol``), so
nothing is written once the lock is gone; its job files and its private ``TMPDIR`` live in
``SEQ/.work/``, removed when the run ends, by the worker if this process is killed, and by the
next run under the lock if both are. A sequence whose auto-exposure lags across frames
(``SensorSpec.exposure_lag_s``) has its items staged by the workers and exposed here, in frame
order (``render.exposure_lag``); staged items outlive a killed run in ``SEQ/.work/linear/``.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import pandas as pd
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.files import remove_interrupted_writes, sha256_file
from horizon_bench.core.journal import Journal, replay, with_result_columns
from horizon_bench.core.locking import Wait
from horizon_bench.core.tasks import open_client
from horizon_bench.render.base import REGISTRY
from horizon_bench.render.chunk import LOG_DIR, STAGED_DIR, WORK_DIR, run_chunk_streaming
from horizon_bench.render.exposure_lag import LaggedDevelopment
from horizon_bench.render.frame_output import is_lagged
from horizon_bench.render.remote import render_chunk_task, store_item, store_log
from horizon_bench.render.share import share_from_siblings
from horizon_bench.scenes.sequence import Sequence, open_sequence
from horizon_bench.scenes.spec import parse_spec

RENDERERS = tuple(REGISTRY)


@dataclass(frozen=True)
class RenderJob:
    renderer: str = "blender"
    workers: int = 1
    chunk_frames: int = 40
    exr: bool = False
    quality: dict | None = None
    share: bool = True  # link identical images from sibling sequences (``render.share``) first
    scheduler: str | None = None  # a Dask scheduler's address (``core.tasks``)


def _file_ok(root: Path, rel, digest) -> bool:
    if not isinstance(rel, str) or not isinstance(digest, str):
        return False
    path = root / rel
    return path.is_file() and sha256_file(path) == digest


def pending(root: Path, wait: Wait = False) -> list[tuple[int, str]]:
    """(frame, camera) items of the sequence at ``root`` whose image or mask is missing or does
    not match its checksum. Under the sequence's lock (``scenes.sequence.open_sequence``, taken
    here unless the caller holds it; ``wait`` as ``core.locking.sequence_lock``): the journal of
    an interrupted run is folded into frames.parquet first, and its job files are removed."""
    with open_sequence(root, "render", wait) as seq:
        clear_work(root)
        return _pending_of(seq)


def _pending_of(seq: Sequence) -> list[tuple[int, str]]:
    """:func:`pending` of a sequence read under its lock."""
    root, f = seq.root, seq.frames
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


def clear_work(root: Path) -> None:
    """Remove ``SEQ/.work/``: the job files and worker temporary folders of runs killed before
    they could (only while holding the sequence's lock, so that none of it is in use). Staged
    items of a lagged exposure (``render.exposure_lag``) stay, for the next run to develop."""
    work, staged = Path(root) / WORK_DIR, Path(root) / STAGED_DIR
    if staged.is_dir():
        remove_interrupted_writes(staged)
        if any(staged.rglob("*.npz")):
            for path in work.iterdir():
                if path.is_dir() and path != staged:
                    shutil.rmtree(path, ignore_errors=True)
                elif not path.is_dir():
                    path.unlink(missing_ok=True)
            return
    shutil.rmtree(work, ignore_errors=True)


def _chunk_rows(frames: pd.DataFrame, items: list[tuple[int, str]]) -> pd.DataFrame:
    """The frame rows of ``items`` (what a remote task needs of frames.parquet)."""
    keys = set(items)
    sel = [(int(f), str(c)) in keys for f, c in zip(frames.frame, frames.camera, strict=True)]
    return frames[sel].reset_index(drop=True)


def _render_on_cluster(client, seq: Sequence, parts: list, spec: dict, record: Callable[[list[dict]], None]) -> int:
    """Render ``parts`` of ``seq`` as Dask tasks on ``client``'s cluster; every returned item is
    checked, written and recorded here as its chunk arrives (``render.remote``)."""
    from distributed import as_completed  # heavy: only for a cluster run

    root = seq.root
    running = as_completed(
        [client.submit(render_chunk_task, seq.meta, _chunk_rows(seq.frames, part), part, spec, pure=False)
         for part in parts]
    )  # fmt: skip
    done = 0
    for fut in running:
        payload = fut.result()
        rows = [store_item(root, item) for item in payload["items"]]
        store_log(root, payload["log"], LOG_DIR)
        record(rows)
        done += len(rows)
        # Written and journalled: let the cluster drop the chunk's bytes now, not at the end.
        fut.release()
        del payload
    return done


def render_pending(
    root: Path,
    job: RenderJob,
    progress: Callable[[int], None] | None = None,
    todo: list[tuple[int, str]] | None = None,
    client=None,
    wait: Wait = False,
) -> int:
    """Render every pending item of the sequence at ``root`` (``todo``: from :func:`pending`, if
    the caller has it already; checksumming every file is the slow part of a resume); returns how
    many items were rendered (or shared).

    Under the sequence's lock (``scenes.sequence.open_sequence``: taken here unless the caller
    holds it, ``wait`` as ``core.locking.sequence_lock``), so it is safe to call on its own.
    ``client``: a Dask client to render on (else one is opened for ``job.scheduler`` or
    ``job.workers`` > 1, or the chunks run here one after another). Every finished item goes to
    the journal (``core.journal``) as it arrives; frames.parquet is rebuilt from it at the end.
    """
    if job.renderer not in REGISTRY:
        raise HorizonBenchError(f"--renderer {job.renderer!r} is not available; choose one of {', '.join(RENDERERS)}")
    with open_sequence(root, "render", wait) as seq:
        clear_work(root)  # a killed run's job files (nothing of ours runs: we hold the lock)
        todo = _pending_of(seq) if todo is None else todo
        return _render(seq, job, todo, progress, client) if todo else 0


def _render(
    seq: Sequence, job: RenderJob, todo: list[tuple[int, str]], progress: Callable[[int], None] | None, client
) -> int:
    """The body of :func:`render_pending`, under the sequence's lock."""
    root = seq.root
    journal = Journal(root)
    done = 0
    made = parse_spec(seq.meta["spec"]) if isinstance(seq.meta.get("spec"), dict) else None
    lag = LaggedDevelopment(seq, made, todo) if made is not None and is_lagged(made.rig.sensor) else None

    def record(rows: list[dict]) -> None:
        nonlocal done
        if lag is not None:
            rows = lag.take(rows)  # staged items wait for their previous frame's exposure
        if not rows:
            return
        journal.append(rows)
        if lag is not None:
            lag.journalled(rows)
        done += len(rows)
        if progress:
            progress(len(rows))

    try:
        if lag is not None:
            staged = set(lag.resume())  # staged by a killed run: developed, not rendered again
            todo = [t for t in todo if t not in staged]
            record([])
        if job.share and todo:
            rows = share_from_siblings(root, with_result_columns(seq.frames), todo)
            if lag is not None:
                # A lagged item's successor needs its EV: one shared without it is rendered here.
                rows = [r for r in rows if r.get("exposure_ev") is not None]
            if rows:
                record(rows)
                got = {(int(r["frame"]), str(r["camera"])) for r in rows}
                todo = [t for t in todo if t not in got]
        if todo:
            parts = chunks(todo, job.chunk_frames)
            quality = {"renderer": job.renderer, "quality": job.quality or {}, "exr": job.exr}
            if client is None and job.scheduler is None and job.workers == 1:
                for part in parts:
                    for result in run_chunk_streaming(str(root), part, {**quality, "threads": 0}):
                        record([result])
            else:
                # A local cluster (workers > 1) splits this machine's cores; a remote worker (a
                # scheduler's, or a client given with one worker asked for) decides on its own.
                local = job.scheduler is None and job.workers > 1
                threads = max(1, (os.cpu_count() or 1) // job.workers) if local else None
                spec = {**quality, "threads": threads}
                if client is not None:
                    _render_on_cluster(client, seq, parts, spec, record)
                else:
                    with open_client(job.workers, job.scheduler) as own:
                        _render_on_cluster(own, seq, parts, spec, record)
        if lag is not None:
            lag.check_done()
    finally:
        journal.close()
        replay(root)
        clear_work(root)
    return done


def job_dict(job: RenderJob) -> dict:
    return asdict(job)
