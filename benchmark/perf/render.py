"""``bench render``: seconds per rendered image for each preset at the default quality, each
renderer side by side in one run."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

from horizon_bench.benchmark.machine import machine
from horizon_bench.benchmark.perf.common import timed_sky_bake
from horizon_bench.core.tasks import open_client
from horizon_bench.render.base import renderer_class
from horizon_bench.render.create import create_or_open
from horizon_bench.render.dataset import RenderJob, render_pending
from horizon_bench.render.settings import render_settings
from horizon_bench.scenes.presets import preset_names
from horizon_bench.scenes.spec import SequenceSpec, first_camera, load_spec, parse_resolution, with_overrides


def render_speed(
    presets: list[str],
    resolution: str,
    frames: int,
    samples: dict[str, int],
    renderers: list[str],
    looks: list[str] | None = None,
    workers: int = 1,
) -> dict[str, Any]:
    """Each preset (``[]``: all) renders ``frames`` timed frames of its first camera at
    ``resolution`` (WxH) and ``samples[renderer]`` per pixel, after a warm-up frame per worker
    process (``workers`` of them; more than one is a local Dask cluster sharing the cores):
    seconds for the first frame (scene build, first-render start-up) apart from seconds per later
    frame (with several workers the run's throughput once each has its first frame), and
    Mitsuba's one-off sky bake (cached per sequence) apart from both (:func:`_time_one`). With ``looks`` (keys of
    ``scenes.spec.LOOKS``), each preset is timed in each look, side by side in this one run
    (``renderers -> r -> looks -> look -> preset``); without, in the spec's own fields."""
    infos = {r: renderer_class(r).info() for r in renderers}
    w, h = parse_resolution(resolution)
    timed: list[str | None] = list(looks) if looks else [None]  # None: the spec's own fields
    rows: dict[str, dict] = {r: {look: {} for look in timed} for r in renderers}
    for name in presets or preset_names():
        spec = with_overrides(load_spec(name), frames=frames + workers, resolution=(w, h))
        for r in renderers:
            for look in timed:
                one = first_camera(with_overrides(spec, look=look))
                rows[r][look][name] = _time_one(one, r, infos[r], frames, samples[r], workers)
    by_renderer = {r: {"renderer": infos[r], "samples": samples[r],
                       **({"looks": rows[r]} if looks else {"presets": rows[r][None]})} for r in renderers}  # fmt: skip
    result = {"machine": machine(), "resolution": resolution, "samples": samples, "workers": workers,
              "renderers": by_renderer}  # fmt: skip
    if len(renderers) == 1 and not looks:  # the single-renderer form earlier versions printed
        result.update({"renderer": " ".join(infos[renderers[0]].values()), "presets": rows[renderers[0]][None]})
    return result


def _time_one(spec: SequenceSpec, renderer: str, info: dict[str, str], frames: int, samples: int,
              workers: int) -> dict[str, float]:  # fmt: skip
    """One preset with one renderer, in sequences of its own that are removed afterwards.

    One process: the frames' arrival times. Several: a cluster returns a chunk's frames together
    when it ends, so on one cluster, after a warm-up run (whose worker processes compile and cache
    the renderer's kernels), the run is timed whole with one frame per worker and with the rest;
    the difference is the frames' time without the start-ups, which both runs pay alike."""
    if workers == 1:
        stamps, t0, bake = _render_timed(spec, renderer, info, samples, 1)
        return {"first_s": stamps[0] - t0, "s_per_frame": (stamps[-1] - stamps[0]) / max(1, len(stamps) - 1), **bake}
    short_spec = with_overrides(spec, frames=workers)
    with open_client(workers) as client:
        _render_timed(short_spec, renderer, info, samples, workers, client)
        short, t0, bake = _render_timed(short_spec, renderer, info, samples, workers, client)
        full, t1, _ = _render_timed(spec, renderer, info, samples, workers, client)
    first = short[-1] - t0
    # The longest chunk sets the run's end: its frames past the first, times the workers, is what
    # the cluster could have rendered in that time.
    extra = (-(-spec.frames // workers) - 1) * workers
    return {"first_s": first, "s_per_frame": (full[-1] - t1 - first) / max(1, extra), **bake}


def _render_timed(spec: SequenceSpec, renderer: str, info: dict[str, str], samples: int, workers: int,
                  client=None) -> tuple[list[float], float, dict[str, float]]:  # fmt: skip
    """Render all of ``spec`` (one chunk per worker; on ``client``'s cluster when given) in a
    temporary sequence: the times items arrived, the start time, and Mitsuba's sky bake (before
    the start, not in the times)."""
    with tempfile.TemporaryDirectory(prefix="hb-bench-") as tmp:
        root = Path(tmp)
        create_or_open(root, spec, info, render_settings(info, samples, False, False))
        bake = {"sky_bake_s": timed_sky_bake(root, spec)} if renderer == "mitsuba" else {}
        stamps: list[float] = []
        job = RenderJob(renderer=renderer, workers=workers, chunk_frames=-(-spec.frames // workers),
                        quality={"samples": samples}, share=False)  # fmt: skip
        t0 = time.perf_counter()
        render_pending(root, job, progress=lambda n: stamps.extend([time.perf_counter()] * n), client=client)
    return stamps, t0, bake
