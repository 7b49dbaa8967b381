"""Suites: which sequences (preset, seed, frames, resolution, renderer, AHRS tier) and which
detectors (with parameters) a comparison runs. A suite is a TOML file in ``results/suites/``.

``run_suite`` renders what is missing, detects and scores, resuming after an interruption and
never recomputing what is there and unchanged (each step checks its own outputs).
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, Literal

from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.names import check_name
from horizon_bench.render.settings import MAX_SAMPLES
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
    renderer: Literal["blender", "mitsuba", "analytic"] = "blender"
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
    from horizon_bench.detector.base import make_detector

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
    return suite, hashlib.sha256(raw).hexdigest()


def sequence_dir(data: Path, entry: SequenceEntry) -> Path:
    """Where a suite's sequence lives: keyed by what it is, so suites and sweeps share it."""
    if entry.path is not None:
        return entry.path
    return data / "sequences" / entry.key


def generate_sequence(
    entry: SequenceEntry,
    root: Path,
    workers: int,
    progress: Callable[[str, int, int], None] | None,
    client: Any = None,
):
    """Labels, then every missing image, for one suite sequence (resumable); ``client``: a Dask
    client to render on (``core.tasks``), else ``workers`` local processes."""
    from importlib.metadata import version

    from horizon_bench.render.base import renderer_info
    from horizon_bench.render.create import create_or_open
    from horizon_bench.render.dataset import RenderJob, pending, render_pending
    from horizon_bench.render.settings import render_settings

    info = renderer_info(entry.renderer)
    create_or_open(root, entry.spec(), info, render_settings(info, entry.samples, False, False),
                   restart_hint="remove that directory to render it afresh")  # fmt: skip
    todo = pending(root)
    if todo:
        job = RenderJob(entry.renderer, workers, entry.chunk_frames, False, {"samples": entry.samples})
        total = len(todo)
        done = [0]

        def tick(n: int) -> None:
            done[0] += n
            if progress:
                progress(f"render {root.name}", done[0], total)

        render_pending(root, job, progress=tick, todo=todo, client=client)
    return version("horizon-bench")


def run_suite(
    suite: Suite,
    data: Path = DEFAULT_DATA,
    workers: int = 1,
    progress: Callable[[str, int, int], None] | None = None,
    wait: bool = False,
    scheduler: str | None = None,
) -> dict[str, dict[str, dict]]:
    """Render, detect and score everything in ``suite``; returns scores[sequence][detector].

    Each sequence directory is locked while its work runs (``wait``: wait for another holder).
    With ``scheduler`` (a Dask scheduler's address) or ``workers`` > 1, rendering, detection and
    scoring run as Dask tasks on that cluster; what they make is written here."""
    from horizon_bench.core.tasks import open_client

    with open_client(workers, scheduler) as client:
        return _run_suite(suite, data, workers, progress, wait, client)


def _run_suite(suite: Suite, data: Path, workers: int, progress, wait: bool, client) -> dict[str, dict[str, dict]]:
    from horizon_bench.benchmark.scoring import score_all
    from horizon_bench.core.locking import sequence_lock
    from horizon_bench.detector.base import make_detector
    from horizon_bench.detector.runner import run_on_sequence
    from horizon_bench.scenes.sequence import read_sequence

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
                total = len(seq.frames)
                done = [0]

                def tick(n: int, label=f"{d.label} on {entry.key}", total=total, done=done) -> None:
                    done[0] += n
                    if progress:
                        progress(label, done[0], total)

                run_on_sequence(seq, det, d.label, progress=tick, client=client)
            if progress:
                progress(f"score {entry.key}", 0, 1)
            results[entry.key] = score_all(seq, [d.label for d in suite.detectors], client)
            if progress:
                progress(f"score {entry.key}", 1, 1)
    return results
