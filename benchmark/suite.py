"""Suites: which sequences (preset, seed, frames, resolution, renderer, AHRS tier) and which
detectors (with parameters) a comparison runs. A suite is a TOML file in ``results/suites/``.

``run_suite`` renders what is missing, detects and scores, resuming after an interruption and
never recomputing what is there and unchanged (each step checks its own outputs).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from horizon_bench.benchmark.scoring import score_all
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.files import sha256_bytes
from horizon_bench.core.locking import Wait, sequence_lock
from horizon_bench.core.names import check_name
from horizon_bench.core.progress import Progress, Ticks
from horizon_bench.core.tasks import open_client
from horizon_bench.detector.base import make_detector
from horizon_bench.detector.runner import run_on_sequence
from horizon_bench.render.base import REGISTRY, renderer_info
from horizon_bench.render.create import create_or_open
from horizon_bench.render.dataset import RenderJob, pending, render_pending
from horizon_bench.render.settings import MAX_SAMPLES, RESTART_HINT, render_settings
from horizon_bench.scenes.sequence import Sequence, read_sequence
from horizon_bench.scenes.spec import (
    AhrsTierName,
    SequenceSpec,
    load_spec,
    load_toml_model,
    parse_resolution,
    with_overrides,
)
from pydantic import BaseModel, ConfigDict, Field, model_validator

DEFAULT_DATA = Path("data")
RendererName = Literal[tuple(REGISTRY)]  # the renderers' names, as render.base registers them


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SequenceEntry(_Model):
    preset: str | None = None
    # Or an imported sequence directory (``horizon-bench import ...``), detected and scored as it is:
    # ``path = "data/real/myflight"``, relative to the working directory like ``data/``.
    path: Path | None = None
    seed: Annotated[int, Field(ge=0)] | None = None
    frames: Annotated[int, Field(ge=1)] | None = None
    resolution: str | None = None
    renderer: RendererName = "blender"
    ahrs: AhrsTierName | None = None
    samples: Annotated[int, Field(ge=1, le=MAX_SAMPLES)] = 4
    # Frames per render task (a worker process, or a Dask task): bounds memory, never the pixels.
    chunk_frames: Annotated[int, Field(ge=1, le=100_000)] = 40

    @model_validator(mode="after")
    def _preset_or_path(self) -> SequenceEntry:
        if self.preset is not None:
            # The preset becomes the sequence's directory name under data/: a path would escape it.
            check_name("preset", self.preset)
        if (self.preset is None) == (self.path is None):
            raise ValueError("give either preset (a synthetic sequence) or path (an imported sequence directory)")
        if self.path is not None and any(v is not None for v in (self.seed, self.frames, self.resolution, self.ahrs)):
            raise ValueError("an imported sequence (path) is used as it is: no seed, frames, resolution or ahrs")
        return self

    @property
    def imported(self) -> bool:
        return self.path is not None

    def spec(self) -> SequenceSpec:
        base = load_spec(self.preset)
        return with_overrides(
            base,
            frames=self.frames,
            resolution=parse_resolution(self.resolution) if self.resolution else None,
            ahrs_tier=self.ahrs,
            seed=self.seed,
        )

    @property
    def key(self) -> str:
        """A directory name that says what the sequence is."""
        if self.path is not None:
            return self.path.name
        s = self.spec()
        res = self.resolution or "native"
        # Blender's sequences keep the names they always had; other renderers' say which.
        tail = "" if self.renderer == "blender" else f"-{self.renderer}"
        return f"{self.preset}-{s.ahrs.tier}-s{s.seed}-{s.frames}f-{res}-{self.samples}spp{tail}"


class DetectorEntry(_Model):
    detector: str
    name: str | None = None  # the output name; defaults to the detector's
    params: dict[str, Any] = {}

    @model_validator(mode="after")
    def _names(self) -> DetectorEntry:
        # The label becomes detections/LABEL.parquet and scores/LABEL.parquet.
        check_name("name" if self.name is not None else "detector", self.label)
        return self

    @property
    def label(self) -> str:
        return self.name or self.detector


class Suite(_Model):
    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]{1,64}$")]
    description: str = ""
    sequences: Annotated[list[SequenceEntry], Field(min_length=1)]
    detectors: Annotated[list[DetectorEntry], Field(min_length=1)]


def load_suite(path: str | Path) -> tuple[Suite, str]:
    """The suite and the SHA-256 of its file (so results trace back to it)."""
    p = Path(path)
    suite, raw = load_toml_model(p, Suite, "suite")
    labels = [d.label for d in suite.detectors]
    if len(set(labels)) != len(labels):
        raise HorizonBenchError(f"{p}: detector names must be unique, got {labels}")
    # Everything is checked before any work: a bad detector must not wait for hours of rendering.
    for s in suite.sequences:
        if not s.imported:
            s.spec()  # validates preset names and overrides now, not halfway through a run
    # Results, the leaderboard's sections and its figures are keyed by the sequence's folder name.
    seen: dict[str, int] = {}
    for i, s in enumerate(suite.sequences):
        j = seen.setdefault(s.key, i)
        if j != i:
            first, again = (f"path {e.path}" if e.imported else f"preset {e.preset}" for e in (suite.sequences[j], s))
            raise HorizonBenchError(
                f"{p}: sequences[{j}] ({first}) and sequences[{i}] ({again}) share the name {s.key!r}, which keys"
                " their results and the leaderboard; give each sequence its own folder name"
            )
    for i, d in enumerate(suite.detectors):
        try:
            make_detector(d.detector, d.params)
        except HorizonBenchError as exc:
            raise HorizonBenchError(f"{p}: detectors[{i}] ({d.label}): {exc}") from None
    return suite, sha256_bytes(raw)


def sequence_dir(data: Path, entry: SequenceEntry) -> Path:
    """Where a suite's sequence lives: keyed by what it is, so suites and sweeps share it."""
    if entry.path is not None:
        return entry.path
    return data / "sequences" / entry.key


@dataclass(frozen=True)
class Generated:
    """What :func:`make_sequence` found and did at a sequence directory."""

    seq: Sequence  # the sequence as it stands afterwards
    made: bool  # its labels were written now
    pending: int  # images missing (or not matching their checksums) before rendering
    rendered: int  # images rendered now
    renderer: dict[str, str] | None  # the renderer's name and version; None for labels only


def make_sequence(
    root: Path,
    spec: SequenceSpec,
    job: RenderJob | None,
    restart: bool = False,
    wait: Wait = False,
    progress: Progress | None = None,
    removed: Callable[[list[str]], None] | None = None,
    client: Any = None,
    restart_hint: str = RESTART_HINT,
) -> Generated:
    """Labels, then every missing image, of ``spec`` at ``root``, resumable (files that exist and
    match their checksums are kept); ``job`` None writes labels only.

    Under the sequence's lock (``wait`` as ``core.locking.sequence_lock``; a caller that holds it
    may call this too). ``restart`` removes the sequence's files first (``removed`` gets their
    names); a directory holding another spec's sequence is refused. ``progress(label, done,
    total)`` for the labels and the images. ``client``: a Dask client to render on; else one is
    opened for ``job.scheduler`` before anything is written (an unreachable scheduler leaves
    ``root`` as it was), or ``job.workers`` local processes render."""
    info = None if job is None else renderer_info(job.renderer)
    quality = {} if job is None else job.quality or {}
    settings = None if job is None else render_settings(info, quality.get("samples", 4), quality.get("denoise", False),
                                                        job.exr)  # fmt: skip
    opened = open_client(1, job.scheduler if job and client is None else None)
    with opened as own, sequence_lock(root, wait, "generate"):
        rows = len(spec.rig.cameras) * spec.frames
        seq, made = create_or_open(root, spec, info, settings, restart=restart, removed=removed,
                                   progress=Ticks(progress, f"labels {root.name}", rows),
                                   restart_hint=restart_hint)  # fmt: skip
        todo = [] if job is None else pending(root)
        if not todo:
            return Generated(seq, made, 0, 0, info)
        tick = Ticks(progress, f"render {root.name}", len(todo))
        n = render_pending(root, job, progress=tick, todo=todo, client=client or own)
        return Generated(read_sequence(root), made, len(todo), n, info)


def generate_sequence(
    entry: SequenceEntry, root: Path, workers: int, progress: Progress | None, client: Any = None
) -> Generated:
    """:func:`make_sequence` of one suite sequence (resumable); ``client``: a Dask client to
    render on (``core.tasks``), else ``workers`` local processes."""
    job = RenderJob(entry.renderer, workers, entry.chunk_frames, False, {"samples": entry.samples})
    return make_sequence(root, entry.spec(), job, progress=progress, client=client,
                         restart_hint="remove that directory to render it afresh")  # fmt: skip


def run_suite(
    suite: Suite,
    data: Path = DEFAULT_DATA,
    workers: int = 1,
    progress: Progress | None = None,
    wait: Wait = False,
    scheduler: str | None = None,
) -> dict[str, dict[str, dict]]:
    """Render, detect and score everything in ``suite``; returns scores[sequence][detector].

    Each sequence directory is locked while its work runs (``wait``: wait for another holder).
    With ``scheduler`` (a Dask scheduler's address) or ``workers`` > 1, rendering, detection and
    scoring run as Dask tasks on that cluster; what they make is written here."""
    with open_client(workers, scheduler) as client:
        return _run_suite(suite, data, workers, progress, wait, client)


def _run_suite(suite: Suite, data: Path, workers: int, progress, wait: Wait, client) -> dict[str, dict[str, dict]]:
    results: dict[str, dict[str, dict]] = {}
    for entry in suite.sequences:
        root = sequence_dir(data, entry)
        if entry.imported:
            read_sequence(root)  # an imported sequence is there already, or this says it is not
        with sequence_lock(root, wait, f"run {entry.key}"):
            if not entry.imported:
                generate_sequence(entry, root, workers, progress, client)
            seq = read_sequence(root)
            for d in suite.detectors:
                det = make_detector(d.detector, d.params)
                tick = Ticks(progress, f"{d.label} on {entry.key}", len(seq.frames))
                run_on_sequence(seq, det, d.label, progress=tick, client=client)
            if progress:
                progress(f"score {entry.key}", 0, 1)
            results[entry.key] = score_all(seq, [d.label for d in suite.detectors], client)
            if progress:
                progress(f"score {entry.key}", 1, 1)
    return results
